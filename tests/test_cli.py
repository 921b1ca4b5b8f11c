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


OUTPUTS = {"simulate": ("trajectory.csv", "trajectory.npz", "trajectory.png"),
           "rest_to_rest": ("trajectory.csv", "trajectory.npz", "trajectory.png", "torque.csv", "comparison.png"),
           "minimum_time": ("trajectory.csv", "trajectory.npz", "trajectory.png", "torque.csv", "comparison.png"),
           "campbell": ("campbell.csv", "campbell.npz", "campbell.png"),
           "floquet": ("floquet.csv", "floquet.png"),
           "sweep": ("sweep.csv", "sweep.png")}


@pytest.mark.parametrize("path", PROBLEMS, ids=[p.stem for p in PROBLEMS])
def test_run_every_bundled_problem(path, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    problem = load_problem(path)
    for f in OUTPUTS[problem.task]:
        assert (out / f).is_file(), f
    assert summary["problem"] == problem.name and summary["task"] == problem.task
    if problem.task == "floquet":      # docs/linear.md: stable at 5, 10, 20 rad/s, unstable at 7.5 (6.7 /s)
        f = summary["floquet"]
        assert f["unstable_speeds_rad_s"] == [7.5] and f["largest_growth_rate_1_s"] == pytest.approx(6.70, abs=0.05)
    if problem.task in ("rest_to_rest", "minimum_time"):
        assert summary["ocp"]["status"] == "solved"
        assert summary["ocp"]["verification"]["residual_tip_amplitude_m"] < problem.options["residual_tol"]
    assert "written to" in capsys.readouterr().out


def test_bundled_problems_cover_the_paper_and_the_tasks():
    tasks = {load_problem(p).task for p in PROBLEMS}
    assert tasks == {"simulate", "rest_to_rest", "minimum_time", "campbell", "floquet", "sweep"}
    sims = [load_problem(p) for p in PROBLEMS if load_problem(p).task == "simulate"]
    cases = {(round(math.degrees(p.params.setting_angle)), p.modes, p.params.S1, p.params.S2) for p in sims}
    for psi in (0, 90):
        for mode in ((1,), (3,)):
            for base in ((1e6, 1e6), (100.0, 100.0), (100.0, 1e6)):     # the paper's, "low" (our choice), S1 = 100
                assert (psi, mode, *base) in cases, (psi, mode, base)
    assert (45, (1,), 1e6, 1e6) in cases and (45, (3,), 1e6, 1e6) in cases
    assert any(p.params.rigid_base for p in sims)


def test_ocp_summary_matches_the_api(tmp_path, capsys):
    from armocp.ocp import Collocation, RestToRest, solve_rest_to_rest
    path = Path(__file__).resolve().parent.parent / "problems" / "rest_to_rest.toml"
    out = tmp_path / "r"
    assert main(["run", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    m = ArmModel(ArmParameters.paper(), (1,))
    r = solve_rest_to_rest(RestToRest(m, math.radians(22.5), 5.0), Collocation(30, 7, "radau"), base="flexible")
    assert "end state is free" in r.stats["transcription_base"]
    assert s["ocp"]["verification"]["residual_tip_amplitude_m"] == pytest.approx(r.verification.residual_tip_amplitude,
                                                                                 rel=1e-6)
    assert s["ocp"]["verification"]["residual_tip_amplitude_m"] < 1e-6
    assert s["ocp"]["verification"]["final_angle_error_rad"] < 1e-6
    assert s["comparison"]["optimal"]["peak_torque_Nm"] == pytest.approx(r.stats["peak_torque"], rel=1e-3)
    tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 5.0), 10.0, rtol=1e-10, atol=1e-13,
                  t_eval=np.linspace(0, 10, 2001))
    ref = manoeuvre_summary(tr, 5.0)
    assert s["comparison"]["paper"]["residual_tip_amplitude_m"] == pytest.approx(ref["residual_tip_amplitude_m"], rel=1e-6)
    assert "times less residual vibration than the paper's" in printed
    # the torque table replays the optimal torque
    header = (out / "torque.csv").read_text().splitlines()[0].split(",")
    tab = np.loadtxt(out / "torque.csv", delimiter=",", skiprows=1)
    assert header[0] == "t [s]" and "optimal [N m]" in header and "paper [N m]" in header
    np.testing.assert_allclose(tab[:, header.index("optimal [N m]")], r.torque(tab[:, 0]), atol=1e-9)
    np.testing.assert_allclose(tab[:, header.index("paper [N m]")], cycloidal_torque(m, math.radians(22.5), 5.0)(tab[:, 0]),
                               atol=1e-12)


def test_sweep_rows_match_single_runs(tmp_path):
    doc = ("[problem]\ntask = \"sweep\"\n[sweep]\ntask = \"simulate\"\nparameter = \"parameters.setting_angle_deg\"\n"
           "values = [0.0, 45.0]\nexecutor = \"serial\"\n[torque]\nkind = \"cycloidal\"\n[simulate]\nt_final = 7.0\n")
    f = tmp_path / "sw.toml"
    f.write_text(doc)
    out = tmp_path / "sw"
    assert main(["run", str(f), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["n_cases"] == 2 and s["n_failed"] == 0
    for row, psi in zip(s["rows"], (0.0, 45.0)):
        m = ArmModel(ArmParameters.paper(setting_angle=math.radians(psi)), (1,))
        tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 5.0), 7.0, rtol=1e-10, atol=1e-12,
                      t_eval=np.linspace(0, 7, 701))
        ref = manoeuvre_summary(tr, 5.0)
        assert row["manoeuvre.residual_tip_amplitude_m"] == pytest.approx(ref["residual_tip_amplitude_m"], rel=1e-9)
        assert (out / "cases" / f"{row['case']:03d}" / "summary.json").is_file()
    header = (out / "sweep.csv").read_text().splitlines()[0]
    assert header.startswith("case,parameters.setting_angle_deg,error,manoeuvre.residual_tip_amplitude_m")


def test_campbell_summary_matches_the_api(tmp_path):
    from armocp import campbell
    out = tmp_path / "c"
    assert main(["campbell", "--modes", "1", "2", "--speed-max", "10", "--n-speeds", "11", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    ref = campbell(ArmModel(ArmParameters.paper(), (1, 2)), np.linspace(0, 10, 11), hub="free")
    np.testing.assert_allclose(s["campbell"]["frequencies_at_speed_max_rad_s"], ref.frequencies[-1], rtol=1e-12)
    tab = np.loadtxt(out / "campbell.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(tab[:, 1:1 + ref.frequencies.shape[1]], ref.frequencies, rtol=1e-12)


def test_solve_shortcut_reports_an_unsolved_ocp_with_exit_1(tmp_path, capsys):
    out = tmp_path / "inf"
    code = main(["solve", "--duration", "0.5", "--torque-bound", "1", "--intervals", "20", "--residual-tol", "1e-3",
                 "--out", str(out)])
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["ocp"]["status"] == "infeasible" and "|T| <= 1 N m" in s["ocp"]["message"]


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
    ("[problem]\ntask = \"rest_to_rest\"\n[simulate]\nt_final = 1.0\n", "simulate", "not used by task"),
    ("[problem]\ntask = \"rest2rest\"\n", "problem.task", "did you mean 'rest_to_rest'"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nduration = -1.0\n", "ocp.duration", "> 0"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nobjective = {jerks = 1.0}\n", "ocp.objective.jerks", "did you mean"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\ndegree = 9\n", "ocp.degree", "<= 7"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\ncompare = [\"zz\"]\n", "ocp.compare", "allowed"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nbase = \"soft\"\n", "ocp.base", "allowed: 'auto'"),
    ("[problem]\ntask = \"rest_to_rest\"\n[robust]\nrigidity_factors = []\n", "robust.rigidity_factors", "non-empty"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\nangle_deg = 10.0\n", "ocp.torque_bound", "required"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\nduration = 3.0\n", "ocp.duration", "finds"),
    ("[problem]\ntask = \"campbell\"\n[campbell]\nn_speeds = 10\n", "campbell.speed_max", "required"),
    ("[problem]\ntask = \"floquet\"\n[floquet]\nspeeds = [0.0]\n", "floquet.speeds", "> 0"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = inf\n", "ocp.torque_bound", "> 0"),
    ("[problem]\ntask = \"minimum_time\"\n[ocp]\ntorque_bound = 5.0\nmax_intervals = 100\n", "ocp.max_intervals",
     "not used"),
    ("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nduration = 900.0\n", "", "max_intervals"),
    ("[problem]\ntask = \"floquet\"\n[floquet]\nhub = \"free\"\n", "floquet.speeds", "required"),
    ("[problem]\ntask = \"campbell\"\n[campbell]\nspeed_max = 10.0\nhub = \"fixed\"\n", "campbell.hub", "allowed"),
    ("[simulate]\nt_final = 1e4\nsamples_per_second = 1e5\n", "simulate.samples_per_second", "2e6"),
    ("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angel_deg\"\nvalues = [1.0]\n"
     "[simulate]\nt_final = 1.0\n", "sweep.parameter", "did you mean 'parameters.setting_angle_deg'"),
    ("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\nvalues = [0.0, 120.0]\n"
     "[simulate]\nt_final = 1.0\n", "sweep case 1", "setting_angle"),
    ("[problem]\ntask = \"sweep\"\n[sweep]\ntask = \"campbell\"\nparameter = \"campbell.speed_max\"\nvalues = [1.0]\n"
     "[simulate]\nt_final = 1.0\n", "simulate", "not used by task"),
]


@pytest.mark.parametrize("text,key,msg", BAD)
def test_bad_problem_files_give_one_line_and_exit_2(text, key, msg, tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err and msg in err
    assert str(f) in err or "needs at least" in err          # a load error names the file; a run error what to change
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


def test_parse_problem_rigid_and_stiffness_keys():
    p = parse_problem({"parameters": {"S1": math.inf, "S2": math.inf, "setting_angle_deg": 90.0},
                       "simulate": {"t_final": 1.0}})
    assert p.params.rigid_base and p.params.setting_angle == pytest.approx(math.pi / 2)
    q = parse_problem({"parameters": {"K_X": 2.8e7, "K_Y": 2.8e7}, "simulate": {"t_final": 1.0}})
    assert q.params.S1 == pytest.approx(2.8e7 * 27 / 756)
    with pytest.raises(ProblemError, match="not both"):
        parse_problem({"parameters": {"K_X": 1.0, "S1": 1.0}, "simulate": {"t_final": 1.0}})


def test_a_failure_during_the_run_leaves_no_partial_output(tmp_path, monkeypatch):
    import armocp.cli as cli

    def broken(problem, tmp, *, quiet, verbose):
        (tmp / "trajectory.csv").write_text("half a result")
        raise RuntimeError("integrator exploded")

    monkeypatch.setattr(cli, "_run_simulate", broken)
    paper_case = Path(__file__).resolve().parent.parent / "problems" / "paper_case.toml"
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="exploded"):
        cli.run_problem(paper_case, out)
    assert not out.exists() and not list(tmp_path.glob(".out.*"))
    # an existing result survives a failed --force run
    monkeypatch.undo()
    assert main(["run", str(paper_case), "--out", str(out)]) == 0
    before = (out / "summary.json").read_text()
    monkeypatch.setattr(cli, "_run_simulate", broken)
    with pytest.raises(RuntimeError):
        cli.run_problem(paper_case, out, force=True)
    assert (out / "summary.json").read_text() == before and not list(tmp_path.glob(".out.*"))
    assert oct(out.stat().st_mode & 0o777) != oct(0o700)


def test_a_sweep_with_failed_cases_exits_1(tmp_path):
    doc = ("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\nvalues = [0.0]\n"
           "executor = \"serial\"\noutputs = [\"manoeuvre.no_such_key\"]\n[simulate]\nt_final = 6.0\n")
    f = tmp_path / "sw.toml"
    f.write_text(doc)
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 1
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["n_failed"] == 1 and "no_such_key" in s["rows"][0]["error"]
