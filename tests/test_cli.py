import json
import math
from pathlib import Path

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, Trajectory, cycloidal_torque, simulate
from armocp.cli import main
from armocp.problems import ProblemError, load_problem, parse_problem
from armocp.report import manoeuvre_summary

PROBLEMS = sorted((Path(__file__).resolve().parent.parent / "problems").glob("*.toml"))


@pytest.mark.parametrize("path", PROBLEMS, ids=[p.stem for p in PROBLEMS])
def test_run_every_bundled_problem(path, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for f in ("trajectory.csv", "trajectory.npz", "trajectory.png"):
        assert (out / f).is_file()
    assert summary["problem"] == load_problem(path).name
    assert "written to" in capsys.readouterr().out


def test_summary_figures_match_the_api(tmp_path):
    path = Path(__file__).resolve().parent.parent / "problems" / "paper_case.toml"
    out = tmp_path / "pc"
    assert main(["run", str(path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    m = ArmModel(ArmParameters.paper(), (1,))
    tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 5.0), 10.0, rtol=1e-10, atol=1e-12,
                  t_eval=np.linspace(0, 10, 2001))
    ref = manoeuvre_summary(tr, 5.0)
    for key in ("final_hub_angle_deg", "peak_tip_deflection_m", "residual_tip_amplitude_m",
                "residual_tip_frequency_rad_s", "peak_torque_Nm"):
        assert summary["manoeuvre"][key] == pytest.approx(ref[key], rel=1e-9)
    back = Trajectory.load(out / "trajectory.npz")
    np.testing.assert_allclose(back.x, tr.x, rtol=0, atol=1e-15)


def test_refuses_to_overwrite(tmp_path, capsys):
    path = str(PROBLEMS[0])
    out = tmp_path / "o"
    out.mkdir()
    assert main(["run", path, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--force" in err and len(err.strip().splitlines()) == 1
    assert not any(out.iterdir())


def test_list(capsys):
    assert main(["list"]) == 0
    assert "paper_case.toml" in capsys.readouterr().out


def test_simulate_shortcut(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["simulate", "--modes", "1", "--t-final", "6", "--setting-angle-deg", "45", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["parameters"]["setting_angle"] == pytest.approx(math.pi / 4)


BAD = [
    ("[parameters]\nlenght = 3.0\n[simulate]\nt_final = 1.0\n", "parameters.lenght", "did you mean 'length'"),
    ("[paramters]\n", "paramters", "did you mean 'parameters'"),
    ("[parameters]\nlength = -1.0\n[simulate]\nt_final = 1.0\n", "parameters.length", "out of range"),
    ("[parameters]\nsetting_angle_deg = 120.0\n[simulate]\nt_final = 1.0\n", "parameters.setting_angle", "allowed"),
    ("[parameters]\nS1 = inf\n[simulate]\nt_final = 1.0\n", "parameters", "rigid base needs both"),
    ("[model]\nmodes = [1, 1]\n[simulate]\nt_final = 1.0\n", "model.modes", "unique"),
    ("[model]\nmodes = \"1\"\n[simulate]\nt_final = 1.0\n", "model.modes", "expected list"),
    ("[model]\nformulation = \"paper\"\nmodes = [1, 2]\n[simulate]\nt_final = 1.0\n", "model.modes", "one mode"),
    ("[torque]\nkind = \"step\"\n[simulate]\nt_final = 1.0\n", "torque.kind", "allowed"),
    ("[torque]\nkind = \"cycloidal\"\nvalue = 2.0\n[simulate]\nt_final = 1.0\n", "torque.value", "not used"),
    ("[torque]\nkind = \"cycloidal\"\nduration = 0.0\n[simulate]\nt_final = 1.0\n", "torque.duration", "> 0"),
    ("[simulate]\nrtol = 1e-8\n", "simulate.t_final", "required"),
    ("[simulate]\nt_final = 1.0\nmethod = \"rk4\"\n", "simulate.method", "cvodes"),
    ("[simulate]\nt_final = 1.0\ninitial = {q3 = 0.1}\n", "simulate.initial.q3", "unknown state"),
    ("[simulate]\nt_final = \"10\"\n", "simulate.t_final", "expected float"),
    ("not toml = = 1", "not valid TOML", ""),
]


@pytest.mark.parametrize("text,key,msg", BAD)
def test_bad_problem_files_give_one_line_and_exit_2(text, key, msg, tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(f) in err and key in err and msg in err
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


def test_parse_problem_rigid_and_stiffness_keys():
    p = parse_problem({"parameters": {"S1": math.inf, "S2": math.inf, "setting_angle_deg": 90.0},
                       "simulate": {"t_final": 1.0}})
    assert p.params.rigid_base and p.params.setting_angle == pytest.approx(math.pi / 2)
    q = parse_problem({"parameters": {"K_X": 2.8e7, "K_Y": 2.8e7}, "simulate": {"t_final": 1.0}})
    assert q.params.S1 == pytest.approx(2.8e7 * 27 / 756)
    with pytest.raises(ProblemError, match="not both"):
        parse_problem({"parameters": {"K_X": 1.0, "S1": 1.0}, "simulate": {"t_final": 1.0}})
