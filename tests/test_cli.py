"""The armocp command: exit codes from the error hierarchy, printed tables, bundled problems by name, early checks,
interrupting and resuming a sweep. What the tasks compute is tested in tests/test_tasks.py."""

import inspect
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import check_bundled_run

import armocp
from armocp.cli import main
from armocp.signals import RESIDUAL_DEFINITION
from armocp.tasks import STATUS_FILE, TASKS, run_problem

ROOT = Path(__file__).resolve().parent.parent
PAPER_CASE = ROOT / "problems" / "paper_case.toml"


def test_run_prints_the_summary_and_exits_0(tmp_path, capsys):
    out = tmp_path / "pc"
    assert main(["run", str(PAPER_CASE), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "residual tip amplitude" in printed and "largest |tip deflection| over the 5 s coast" in printed
    assert f"written to               {out}/" in printed and (out / "summary.json").is_file()


@pytest.mark.slow
def test_the_main_job_prints_both_models_and_which_torque_is_best(tmp_path, capsys):
    """The bundled main job: designed on five modes, every torque replayed on five and on seven modes. (Its only run
    in the suite: it also gets the checks of tests/test_tasks.py's test_run_every_bundled_problem.)"""
    assert main(["run", str(ROOT / "problems" / "rest_to_rest.toml"), "--out", str(tmp_path / "r")]) == 0
    printed = capsys.readouterr().out
    summary, problem = check_bundled_run(ROOT / "problems" / "rest_to_rest.toml", tmp_path / "r")
    assert summary["ocp"]["status"] == "solved" and summary["residual_definition"] == RESIDUAL_DEFINITION
    assert summary["ocp"]["verification"]["residual_tip_amplitude_m"] < problem.options["residual_tol"]
    assert "(residual: max |tip|, coast)" in printed and "max |tip - mean|" not in printed
    assert "residual tip, 5 modes" in printed and "residual tip, 7 modes" in printed
    assert "on the richer model the optimal torque leaves the least residual" in printed
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["ocp"]["richer"]["modes"] == [1, 2, 3, 4, 5, 6, 7] and s["ocp"]["best"]["optimal_is_best"]
    comp = s["comparison"]
    assert comp["optimal"]["richer_residual_tip_amplitude_m"] < 1e-6 < comp["zvd"]["richer_residual_tip_amplitude_m"]


def test_a_baseline_better_than_the_optimal_torque_is_named(tmp_path):
    """'Optimal' means best, or says so: the verdict names the better baseline (no ratio that hides it)."""
    from armocp.tasks import best_torque
    comp = {"paper": {"residual_tip_amplitude_m": 1e-3, "richer_residual_tip_amplitude_m": 1e-3},
            "zv": {"residual_tip_amplitude_m": 2e-8, "richer_residual_tip_amplitude_m": 3e-8},
            "optimal": {"residual_tip_amplitude_m": 1e-9, "richer_residual_tip_amplitude_m": 2e-7}}
    b = best_torque(comp)
    assert b["design"] == "optimal" and b["richer"] == "zv" and not b["optimal_is_best"]
    assert "zv torque leaves less residual" in b["verdict"] and "times less" not in b["verdict"]
    only_design = {k: {"residual_tip_amplitude_m": v["residual_tip_amplitude_m"]} for k, v in comp.items()}
    assert best_torque(only_design)["optimal_is_best"]


def test_run_problem_runs_a_file_into_its_directory(tmp_path):
    s = run_problem(PAPER_CASE, tmp_path / "o")
    assert s["task"] == "simulate" and json.loads((tmp_path / "o" / "summary.json").read_text())["problem"] == "paper_case"


# --------------------------------------------------------------------------- exit codes
def test_an_existing_output_is_an_armocp_error_exit_2_one_line(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    assert main(["run", str(PAPER_CASE), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("armocp: error: ") and "exists" in err and "--force" in err and len(err.strip().splitlines()) == 1
    assert not any(out.iterdir())


@pytest.mark.parametrize("out, match", [("afile/sub", "afile is a file, not a directory"),
                                        ("", "the output directory is empty")])
def test_an_output_that_cannot_be_created_is_an_armocp_error_exit_2(tmp_path, capsys, monkeypatch, out, match):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("")
    assert main(["campbell", "--speed-max", "5", "--n-speeds", "3", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("armocp: error: ") and match in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "results").exists()


def test_campbell_prints_each_run_of_unstable_speeds(tmp_path, capsys):
    """A soft base (S = 100) with a prescribed hub: unstable at 7 rad/s and again from 15 to 19 rad/s, stable in between; the
    summary lists both runs and the table does not print them as one range."""
    out = tmp_path / "c"
    assert main(["campbell", "--S1", "100", "--S2", "100", "--speed-max", "30", "--n-speeds", "31", "--hub",
                 "prescribed", "--out", str(out)]) == 0
    runs = json.loads((out / "summary.json").read_text())["campbell"]["unstable_ranges_rad_s"]
    assert len(runs) >= 2 and all(b >= a for a, b in runs) and runs[1][0] > runs[0][1] + 1.0
    printed = capsys.readouterr().out
    assert ", ".join(f"{a:g} ... {b:g}" if b > a else f"{a:g}" for a, b in runs) in printed


def test_a_bad_problem_file_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text("[parameters]\nlenght = 3.0\n[simulate]\nt_final = 1.0\n")
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"armocp: error: {f}: parameters.lenght: unknown key (did you mean 'length'?); allowed: " \
                  "preset, length, flexural_rigidity, mass_per_length, hub_radius, hub_mass, setting_angle, S1, S2, " \
                  "damping_ratio, tip_mass, tip_inertia, setting_angle_deg, K_X, K_Y"
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


def test_an_error_found_while_solving_exits_2_naming_the_file(tmp_path, capsys):
    f = tmp_path / "long.toml"
    f.write_text("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nduration = 900.0\nmethod = \"collocation\"\n")
    assert main(["run", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"armocp: error: {f}: ") and "max_intervals" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("bug", [ZeroDivisionError("division by zero"), ValueError("a ValueError that is not armocp's")])
def test_a_bug_is_a_traceback_and_exit_1_not_a_usage_error(bug, tmp_path, monkeypatch, capsys):
    def broken(problem, out, *, progress=False):
        raise bug

    monkeypatch.setitem(TASKS, "simulate", broken)
    out = tmp_path / "o"
    assert main(["run", str(PAPER_CASE), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and f"{type(bug).__name__}: {bug}" in err
    assert "this is a bug in armocp" in err and "armocp: error:" not in err
    assert not out.exists()


def test_solve_shortcut_reports_an_unsolved_ocp_with_exit_1(tmp_path, capsys):
    out = tmp_path / "inf"
    code = main(["solve", "--duration", "0.5", "--torque-bound", "1", "--intervals", "20", "--residual-tol", "1e-3",
                 "--out", str(out)])
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["ocp"]["status"] == "infeasible" and "|T| <= 1 N m" in s["ocp"]["message"]


def test_a_sweep_with_failed_cases_exits_1(tmp_path):
    doc = ("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\nvalues = [0.0]\n"
           "executor = \"serial\"\noutputs = [\"manoeuvre.no_such_key\"]\n[simulate]\nt_final = 6.0\n")
    f = tmp_path / "sw.toml"
    f.write_text(doc)
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 1
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["n_failed"] == 1 and "no_such_key" in s["rows"][0]["error"]


# --------------------------------------------------------------------------- finding problems, checking early
def test_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "paper_case.toml" in out and "armocp run NAME" in out


def test_a_bundled_problem_runs_by_name_from_any_directory(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ARMOCP_PROBLEMS", raising=False)
    assert main(["run", "paper_case"]) == 0
    assert json.loads((tmp_path / "results" / "paper_case" / "summary.json").read_text())["problem"] == "paper_case"


def test_list_and_a_bundled_name_say_what_is_wrong_with_the_folder(tmp_path, monkeypatch, capsys):
    """A directory named like a problem file is not listed (it was an IsADirectoryError), a missing --dir is
    named as missing, and a failed look-up names an ARMOCP_PROBLEMS folder that it skipped (silently, before)."""
    (tmp_path / "d" / "bad.toml").mkdir(parents=True)
    assert main(["list", "--dir", str(tmp_path / "d")]) == 2
    assert "no problem files (*.toml) there" in capsys.readouterr().err
    assert main(["list", "--dir", str(tmp_path / "none")]) == 2
    assert "no such directory" in capsys.readouterr().err
    monkeypatch.setenv("ARMOCP_PROBLEMS", str(tmp_path / "none"))     # the look-up falls back, and says so
    assert main(["run", "no_such_case", "--out", str(tmp_path / "o")]) == 2
    assert f"(ARMOCP_PROBLEMS={tmp_path / 'none'} is not used: no such folder)" in capsys.readouterr().err
    monkeypatch.setenv("ARMOCP_PROBLEMS", str(tmp_path / "d"))
    assert main(["run", "no_such_case", "--out", str(tmp_path / "o")]) == 2
    assert "is not used: no paper_case.toml there" in capsys.readouterr().err


def test_a_directory_as_the_problem_file_says_it_is_a_directory(tmp_path, capsys):
    assert main(["run", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert f"{tmp_path}: is a directory, not a problem file" in capsys.readouterr().err


def test_the_existing_output_is_refused_before_casadi_is_imported(tmp_path):
    (tmp_path / "o").mkdir()
    code = ("import sys, time; t = time.perf_counter(); from armocp.cli import main; "
            f"c = main(['run', {str(ROOT / 'problems' / 'rest_to_rest.toml')!r}, '--out', {str(tmp_path / 'o')!r}]); "
            "print(c, 'casadi' in sys.modules, 'numpy' in sys.modules, time.perf_counter() - t)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    exit_code, casadi, numpy_, seconds = done.stdout.split()
    assert (exit_code, casadi, numpy_) == ("2", "False", "False"), done.stdout
    assert "exists; use --force" in done.stderr
    assert float(seconds) < 1.0


def test_simulate_shortcut(tmp_path):
    out = tmp_path / "s"
    assert main(["simulate", "--modes", "1", "--t-final", "6", "--setting-angle-deg", "45", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["parameters"]["setting_angle"] == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("value", ["nan", "95", "-1"])
def test_a_setting_angle_in_degrees_is_reported_in_degrees(value, tmp_path, capsys):
    assert main(["simulate", "--setting-angle-deg", value, "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("armocp: error: command line: --setting-angle-deg=")
    assert err.endswith("allowed: [0, 90] deg") and "1.57" not in err


@pytest.mark.parametrize("argv, message", [
    (["campbell", "--n-speeds", "1"], "command line: --n-speeds=1 is out of range; allowed: an integer in [2, 10000]"),
    (["solve", "--method", "shooting", "--degree", "3"],
     "command line: --degree: is a collocation setting; method is 'shooting' (give --method collocation to use it)"),
    (["solve", "--torque-bound", "-1"], "(leave the option out for no bound)"),
    (["simulate", "--modes", "1", "300"], "command line: --modes: modes=(1, 300): mode number 300 is above 100"),
])
def test_a_bad_option_is_named_as_the_option(argv, message, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and not (tmp_path / "o").exists()


def test_campbell_shortcut(tmp_path):
    out = tmp_path / "c"
    assert main(["campbell", "--modes", "1", "2", "--speed-max", "10", "--n-speeds", "11", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["campbell"]["hub"] == "prescribed" and len(s["campbell"]["frequencies_at_rest_rad_s"]) == 4
    # the default hub is the API's and the problem file's
    from armocp.problems import parse_problem
    assert parse_problem({"problem": {"task": "campbell"}, "campbell": {"speed_max": 10.0}}).options["hub"] == "prescribed"
    assert inspect.signature(armocp.campbell).parameters["hub"].default == "prescribed"


# --------------------------------------------------------------------------- interrupting a sweep
def _sweep(tmp_path, executor, values, t_final, *, plots=False):
    f = tmp_path / "sw.toml"
    f.write_text("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\n"
                 f"values = [{', '.join(map(repr, values))}]\nexecutor = \"{executor}\"\n"
                 f"[simulate]\nt_final = {t_final!r}\n[output]\nplots = {str(plots).lower()}\n")
    return f


def test_ctrl_c_in_a_sweep_exits_130_and_says_how_to_resume(tmp_path, monkeypatch, capsys):
    real = TASKS["simulate"]

    def interrupted(problem, out, *, progress=False):
        if "sweep case 1:" in problem.source:
            raise KeyboardInterrupt
        return real(problem, out)

    f = _sweep(tmp_path, "serial", (0.0, 45.0, 90.0), 6.0)
    out = tmp_path / "o"
    monkeypatch.setitem(TASKS, "simulate", interrupted)
    assert main(["run", str(f), "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "armocp: interrupted" in err and f"kept 1 of 3 cases in {out}/cases/" in err
    assert f"armocp run {f} --out {out} --resume" in err
    monkeypatch.undo()
    assert main(["run", str(f), "--out", str(out), "--resume"]) == 0
    assert "(2 run now, the others resumed)" in capsys.readouterr().out


def _as_from_a_terminal() -> None:
    """In the child, before exec: SIGINT as a command started from a shell has it (default action, not
    blocked). An ignored or blocked signal is inherited through exec, and the test process's may be
    either, depending on what ran before it in the same session (in the full suite, SIGINT reached the
    child and was not acted on); Python installs its KeyboardInterrupt handler only over the default."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_sigint_stops_a_process_pool_sweep_and_resume_gives_the_uninterrupted_table(tmp_path):
    """A real Ctrl-C (SIGINT to the process group) during a sweep on worker processes, then --resume."""
    values = tuple(float(v) for v in range(0, 91, 18))          # 6 cases, ~1 s each on 2 workers: some are left
    f = _sweep(tmp_path, "process", values, 30.0, plots=True)        # with its plots each case takes ~1 s
    out = tmp_path / "o"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-m", "armocp.cli", "run", str(f), "--out", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_as_from_a_terminal)
    deadline = time.monotonic() + 120
    while not (out / "cases" / "001").is_dir():                    # some cases have finished
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    status = json.loads((out / STATUS_FILE).read_text())
    assert status["state"] == "stopped" and 0 < status["n_done"] < len(values), status
    assert "--resume" in stderr and not (out / "sweep.csv").exists()
    done = subprocess.run([sys.executable, "-m", "armocp.cli", "run", str(f), "--out", str(out), "--resume"], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"({len(status['missing'])} run now, the others resumed)" in done.stdout
    (tmp_path / "ref").mkdir()
    reference = _sweep(tmp_path / "ref", "serial", values, 30.0)      # the same sweep (its table), without plots
    assert main(["run", str(reference), "--out", str(tmp_path / "ref" / "o")]) == 0
    assert (out / "sweep.csv").read_text() == (tmp_path / "ref" / "o" / "sweep.csv").read_text()
    assert json.loads((out / "summary.json").read_text())["residual_definition"] == RESIDUAL_DEFINITION


def test_a_closed_pipe_is_not_a_bug(monkeypatch, capsys):
    """armocp list | head: the reader closes the pipe; the command ends quietly (141), no traceback."""
    read_end, write_end = os.pipe()
    os.close(read_end)                                   # the reader has gone: every write fails with EPIPE
    with os.fdopen(write_end, "w", buffering=1) as closed:
        monkeypatch.setattr(sys, "stdout", closed)
        assert main(["list"]) == 141
        monkeypatch.undo()
    err = capsys.readouterr().err
    assert "Traceback" not in err and "bug" not in err


def test_verbose_shows_the_newton_iterations_of_single_shooting(tmp_path, capsys):
    """--verbose printed nothing with the default method (single shooting): IPOPT's log is collocation's only."""
    assert main(["solve", "--modes", "1", "--richer-modes", "0", "--verbose", "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert "single shooting, iteration 0: predicted residual tip" in err and "single shooting, iteration 1" in err



def test_lengths_are_printed_to_four_digits_and_bars_as_given():
    from armocp.cli.printing import _length
    # a measured 5.99999 um is 6.000 um: the digits it has, not a round "6 um" beside "8.298 um"
    assert [_length(v) for v in (5.99999e-6, 5.75e-6, 1.35e-2, 4.348e-10, 1.0)] == \
        ["6.000 um", "5.750 um", "13.50 mm", "0.4348 nm", "1.000 m"]
    assert _length(1e-6, trim=True) == "1 um" and _length(math.inf) == "inf"


# --------------------------------------------------------------------------- path constraints and the design modes
def test_solve_designs_on_the_main_jobs_modes_without_modes():
    """armocp solve without --modes designs on the modes of the main job (problems/rest_to_rest.toml), not on one."""
    import tomllib

    from armocp.cli.parser import SOLVE_MODES, build_parser
    main_job = tomllib.loads((ROOT / "problems" / "rest_to_rest.toml").read_text())["model"]["modes"]
    assert list(SOLVE_MODES) == main_job
    parser = build_parser()
    assert parser.parse_args(["solve"]).modes == main_job
    assert parser.parse_args(["simulate"]).modes == [1] and parser.parse_args(["campbell"]).modes == [1]


@pytest.mark.parametrize("argv, message", [
    (["--max-tip", "-0.01"], "command line: --max-tip=-0.01 is out of range; allowed: (0, inf) m"),
    (["--max-tip", "nan"], "command line: --max-tip=nan is not finite; allowed: (0, inf) m"),
    (["--max-hub-speed", "0"], "command line: --max-hub-speed=0.0 is out of range; allowed: (0, inf) rad/s"),
    (["--max-base", "0.001", "--S1", "inf", "--S2", "inf"], "command line: --max-base: bounds the base, but the base is "
                                                            "rigid (--S1 inf --S2 inf)"),
])
def test_a_bad_bound_exits_2_naming_the_option_and_writes_nothing(argv, message, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["solve", "--modes", "1", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("armocp: error: ") and message in err, err
    assert not out.exists() and not list(tmp_path.glob(".o.*"))


def test_a_bound_exceeded_is_printed_with_its_excess_and_one_sided_bounds_as_given(capsys):
    from armocp.cli.printing import _print_constraints

    def check(extreme, t, violation):
        return {"extreme": extreme, "t_extreme_s": t, "violation": violation, "satisfied": violation == 0.0}
    o = {"constraints": [
        {"name": "tip_deflection", "unit": "m", "lower": -0.01, "upper": 0.01, "design": check(0.0100036, 3.5, 3.6e-6),
         "richer": check(0.0101, 3.51, 1e-4)},
        {"name": "hub_speed", "unit": "rad/s", "lower": None, "upper": 0.12, "design": check(0.11, 2.5, 0.0),
         "richer": None},
        {"name": "root_moment", "unit": "N m", "lower": -50.0, "upper": None, "design": None, "richer": None}]}
    _print_constraints(o, 5, 7)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["path", "constraint", "bound", "verified,", "5", "modes", "verified,", "7", "modes"]
    assert lines[1].split() == ["tip_deflection", "|y|", "<=", "10.00", "mm", "10.00", "mm", "at", "3.500", "s", "OVER",
                                "by", "3.600", "um", "10.10", "mm", "at", "3.510", "s", "OVER", "by", "100.0", "um"]
    assert lines[2].split() == ["hub_speed", "y", "<=", "0.1200", "rad/s", "0.1100", "rad/s", "at", "2.500", "s", "-"]
    assert lines[3].split() == ["root_moment", "y", ">=", "-50.00", "N", "m", "-", "-"]


def test_a_bad_start_in_a_file_exits_2_and_writes_nothing(tmp_path, capsys):
    f = tmp_path / "start.toml"
    f.write_text("[problem]\ntask = \"rest_to_rest\"\n[ocp]\ninitial_state = [0.0, 0.1, 0.2]\n")
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"armocp: error: {f}: ocp.initial_state: has 3 entries; allowed: 8") and len(err.splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


# --------------------------------------------------------------------------- robust over a range
@pytest.mark.parametrize("value, message", [
    ("1.5", "command line: --robust-ei=1.5 is out of range; allowed: (0, 1)"),
    ("0", "command line: --robust-ei=0.0 is out of range; allowed: (0, 1)"),
    ("nan", "command line: --robust-ei=nan is not finite; allowed: (0, 1)"),
    ("0.2 --method collocation", "command line: --method: 'collocation' beside --robust-ei: a range design takes "
                                 "single shooting's torque grid and step; allowed: 'auto', 'shooting'"),
    ("0.2 --degree 3", "command line: --degree: is a collocation setting; a range design (--robust-ei) takes single "
                       "shooting"),
    ("0.2 --max-tip 0.01", "command line: --robust-ei: robust_ranges={'rigidity': (0.8, 1.2)} with path constraints: a "
                           "range design takes a fixed-time manoeuvre"),
])
def test_a_bad_robust_ei_exits_2_naming_the_option_and_writes_nothing(value, message, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["solve", "--modes", "1", "--robust-ei", *value.split(), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("armocp: error: ") and message in err, err
    assert not out.exists() and not list(tmp_path.glob(".o.*"))


@pytest.mark.parametrize("method", ["auto", "shooting"])
def test_robust_ei_is_the_files_rigidity_range(method, tmp_path, monkeypatch, capsys):
    """--robust-ei F asks for EI x (1 - F) ... (1 + F), as [robust] rigidity_range would, by single shooting."""
    import armocp.tasks
    from armocp.errors import ProblemError
    from armocp.ocp import SingleShooting

    seen = []

    def run(problem, out, **kwargs):
        seen.append(problem)
        raise ProblemError("stopped before the solve")
    monkeypatch.setattr(armocp.tasks, "run", run)
    assert main(["solve", "--modes", "1", "--robust-ei", "0.25", "--method", method, "--out", str(tmp_path / "o")]) == 2
    robust = seen[0].options["robust"]
    assert robust["ranges"] == {"rigidity": (0.75, 1.25)} and seen[0].options["method"] == SingleShooting()
    assert robust["range_tolerance"] == seen[0].options["residual_tol"]


def test_the_range_check_is_printed_with_its_worst_where_and_the_bar(capsys):
    from armocp.cli.printing import _print_range_check

    rc = {"ranges": {"rigidity": [0.8, 1.2], "tip_mass": [0.0, 24.08]}, "tolerance_m": 1e-6, "checked": True,
          "points": [[0.8, 0.0]] * 121, "design_points": [[1.0, 0.0], [0.8, 24.08]], "worst_m": 2.5e-6,
          "worst_point": {"rigidity": 0.84, "tip_mass": 24.08}, "worst_design_m": 2e-6, "worst_richer_m": 2.5e-6,
          "met": False}
    _print_range_check(rc, 5, 7)
    _print_range_check({**rc, "worst_m": 8e-7, "worst_richer_m": 8e-7, "worst_design_m": 5e-7, "met": True}, 5, 0)
    _print_range_check({"ranges": {"damping": [0.0, 0.02]}, "tolerance_m": 1e-6, "checked": False}, 1, 0)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["robust", "over", "the", "range", "EI", "x", "0.8", "...", "1.2,", "m_t", "0", "...",
                                "24.08", "kg:", "worst", "residual", "tip", "2.500", "um", "at", "EI", "x", "0.84,",
                                "m_t", "24.08", "kg", "(NOT", "met:", "2.5", "times", "the", "bar", "of", "1", "um;",
                                "121", "points)"]
    assert lines[1].split() == ["range", "worst", "by", "model", "5", "modes:", "2.000", "um;", "7", "modes:", "2.500",
                                "um;", "designed", "on", "2", "points", "of", "the", "range"]
    assert "(met: within the bar of 1 um; 121 points)" in lines[2] and "7 modes" not in lines[3]
    assert lines[4] == "  robust over the range    zeta 0 ... 0.02: not checked (no torque came out)"
