"""The tasks of problem files: summaries against the API, atomic results, sweeps kept case by case and resumed."""

import importlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import check_bundled_run

from armocp import ArmModel, ArmParameters, Trajectory, cycloidal_torque, simulate
from armocp.errors import InvalidArgument, ProblemError
from armocp.problems import SUMMARY_SECTIONS, SWEEP_OUTPUTS, load_problem, parse_problem
from armocp.report import manoeuvre_summary
from armocp.signals import RESIDUAL_DEFINITION
from armocp.tasks import STATUS_FILE, TASKS, run, run_problem

ROOT = Path(__file__).resolve().parent.parent
#: bundled problems run once each, by the test of their task that also checks their figures (with the same
#: check_bundled_run as here), or by the benchmark that checks a study's figures: a second run of the same file
#: would check nothing more. The benchmarks' files are studies at their size (a 41-point range on five and seven
#: modes, five payloads on five modes, an eleven-mode plant under MPC, a five-mode plant under the closed loop), 25-60 s
#: each; the suite tests the same task
#: paths on small inputs (benchmarks/bundled_problems.py names the tests)
RUN_ELSEWHERE = {"rest_to_rest": "test_cli.py::test_the_main_job_prints_both_models_and_which_torque_is_best",
                 "closed_loop": "benchmarks/bundled_problems.py",
                 "closed_loop_adaptive": "benchmarks/closed_loop_adaptive_problem.py",
                 "robust_range": "benchmarks/bundled_problems.py", "payload_robust": "benchmarks/bundled_problems.py",
                 "mpc": "benchmarks/bundled_problems.py"}
PROBLEMS = sorted(p for p in (ROOT / "problems").glob("*.toml") if p.stem not in RUN_ELSEWHERE)
#: the bundled problems that take over ~10 s each on 2 cores
SLOW = {"floquet_anisotropic_base", "robust_rest_to_rest", "sweep_setting_angle", "rest_to_rest_constrained",
        "rest_to_rest_restart"}


def test_every_bundled_problem_is_run_by_a_test():
    """Here, or (RUN_ELSEWHERE) by the test that names it; a bundled file renamed or removed shows here too."""
    bundled = {p.stem for p in (ROOT / "problems").glob("*.toml")}
    assert set(RUN_ELSEWHERE) <= bundled and {p.stem for p in PROBLEMS} | set(RUN_ELSEWHERE) == bundled
    for stem, where in RUN_ELSEWHERE.items():
        if where.startswith("benchmarks/"):
            assert f'"{stem}"' in (ROOT / where).read_text(), where
        else:
            module, name = where.split("::")
            assert f"def {name}(" in (ROOT / "tests" / module).read_text(), where


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW else p for p in PROBLEMS],
                         ids=[p.stem for p in PROBLEMS])
def test_run_every_bundled_problem(path, tmp_path):
    out = tmp_path / "out"
    returned = run_problem(path, out)
    summary, problem = check_bundled_run(path, out)
    assert summary["task"] == returned["task"]
    if problem.task == "floquet":      # docs/guide/linear.md: the steady rotation is stable at 5, 7.5, 10 and 20 rad/s
        f = summary["floquet"]         # (7.5 rad/s: the branch followed from 5 rad/s; from rest, a bent orbit, 6.7 /s)
        assert f["unstable_speeds_rad_s"] == [] and f["largest_growth_rate_1_s"] < 1e-6
        # the arm bends by at most 0.134 l over the period on the steady rotation (7.5 rad/s), by 1.29 l on the bent orbit
        assert f["found_by"][1] != "rest" and max(f["tip_amplitude_over_length"]) < 0.2
    if problem.task in ("rest_to_rest", "minimum_time"):
        assert summary["ocp"]["status"] == "solved"
        assert summary["ocp"]["verification"]["residual_tip_amplitude_m"] < problem.options["residual_tol"]
        bounds = problem.options.get("constraints", {})           # rest_to_rest_constrained: met on the design model
        assert [c["name"] for c in summary["ocp"]["constraints"]] == list(bounds)
        assert all(c["design"]["satisfied"] and c["richer"] is not None for c in summary["ocp"]["constraints"])
        start = summary["ocp"].get("start")                      # rest_to_rest_restart: where the paper's torque is
        assert (start and start["simulated"]) == problem.options.get("start")
        # a range check exactly where the problem has a range (the bundled range problem and its 41-point check:
        # benchmarks/bundled_problems.py; the task's range check: test_a_range_design_reports_its_check_over_the_range)
        assert (summary.get("range_check") is not None) == bool(problem.options.get("robust", {}).get("ranges"))
    if problem.task in ("simulate", "rest_to_rest", "minimum_time"):
        assert summary["residual_definition"] == RESIDUAL_DEFINITION
    if problem.task == "simulate":                 # "auto" resolved: exact on one mode's SX form, rest from two
        assert summary["simulation"]["jacobian"] == ("exact" if len(problem.modes) == 1 else "rest")


def test_a_simulate_problem_chooses_the_newton_jacobian(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[model]\nmodes = [1, 2]\n[simulate]\nt_final = 1.0\njacobian = \"exact\"\n")
    assert load_problem(f).jacobian == "exact"
    run_problem(f, tmp_path / "out")
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["simulation"]["jacobian"] == "exact"


ONE_MODE_COLLOCATION = """[problem]
name = "rest_to_rest"
task = "rest_to_rest"

[model]
modes = [1]

[ocp]
angle_deg = 22.5
duration = 5.0
objective = { jerk = 1.0 }
method = "collocation"
intervals = 30
degree = 7
scheme = "radau"
base = "flexible"
residual_tol = 1e-6
compare = ["paper", "zv", "zvd"]

[output]
plots = false                # the test reads the summary and torque.csv
"""


def test_ocp_summary_matches_the_api_and_names_its_units(tmp_path, monkeypatch):
    from armocp.ocp import Collocation, RestToRest, solve_rest_to_rest, verification
    replays = []
    real_replay = verification.replay_coasting

    def spy(model, torque, t_end, **kw):
        replays.append((type(torque).__name__, t_end, kw))
        return real_replay(model, torque, t_end, **kw)

    monkeypatch.setattr(verification, "replay_coasting", spy)
    out = tmp_path / "r"
    f = tmp_path / "one_mode.toml"       # the earlier main job: one mode, 30 x Radau-7, the base in the NLP
    f.write_text(ONE_MODE_COLLOCATION)
    run_problem(f, out)
    s = json.loads((out / "summary.json").read_text())
    m = ArmModel(ArmParameters.paper(), (1,))
    r = solve_rest_to_rest(RestToRest(m, math.radians(22.5), 5.0), Collocation(30, 7, "radau"), base="flexible")
    assert s["ocp"]["richer"]["residual_tip_amplitude_m"] == pytest.approx(r.richer.residual_tip_amplitude, rel=1e-6)
    assert s["comparison"]["paper"]["richer_residual_tip_amplitude_m"] > 1e-4          # 3 modes: ~0.5 mm
    ver = s["ocp"]["verification"]
    assert ver["residual_tip_amplitude_m"] == pytest.approx(r.verification.residual_tip_amplitude, rel=1e-6)
    assert ver["residual_tip_amplitude_m"] < 1e-6 and ver["final_angle_error_rad"] < 1e-6
    assert s["ocp"]["cost"] == pytest.approx(r.cost, rel=1e-6) and s["ocp"]["cost_unit"].startswith("s ")
    assert ver["state_mismatch_unit"].startswith("1 (dimensionless")
    assert s["residual_definition"] == RESIDUAL_DEFINITION
    assert s["comparison"]["optimal"]["peak_torque_Nm"] == pytest.approx(r.stats["peak_torque"], rel=1e-3)
    # every baseline is replayed as the verification replays the optimum (paper, zv, zvd; replay_coasting)
    kinds = [k for k, _, _ in replays]
    assert kinds.count("SinusoidalTorque") == 2 and kinds.count("ShapedTorque") == 4   # design and richer model
    assert all(kw.get("coast") == 5.0 for k, _, kw in replays if k != "PiecewiseQuadraticTorque")
    tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 5.0), 10.0, rtol=1e-10, atol=1e-13,
                  t_eval=np.linspace(0, 10, 2001))
    ref = manoeuvre_summary(tr, 5.0)
    assert s["comparison"]["paper"]["residual_tip_amplitude_m"] == pytest.approx(ref["residual_tip_amplitude_m"], rel=1e-6)
    # the torque table replays the optimal torque
    header = (out / "torque.csv").read_text().splitlines()[0].split(",")
    tab = np.loadtxt(out / "torque.csv", delimiter=",", skiprows=1)
    assert header[0] == "t [s]" and "optimal [N m]" in header and "paper [N m]" in header
    np.testing.assert_allclose(tab[:, header.index("optimal [N m]")], r.torque(tab[:, 0]), atol=1e-9)
    np.testing.assert_allclose(tab[:, header.index("paper [N m]")], cycloidal_torque(m, math.radians(22.5), 5.0)(tab[:, 0]),
                               atol=1e-12)


def test_summary_figures_match_the_api(tmp_path):
    out = tmp_path / "pc"
    run_problem(ROOT / "problems" / "paper_case.toml", out)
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
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header.startswith("t [s],X [-],Y [-],theta [rad],q1 [-],X_dot [1/s],Y_dot [1/s],theta_dot [rad/s],q1_dot [1/s],"
                             "torque [N m],tip_deflection [m],hub_angle [rad],hub_speed [rad/s],base_X [m],base_Y [m],")
    np.testing.assert_array_equal(Trajectory.load(out / "trajectory.csv").x, back.x)


def test_campbell_summary_matches_the_api(tmp_path):
    from armocp import campbell
    problem = parse_problem({"problem": {"task": "campbell"}, "model": {"modes": [1, 2]},
                             "campbell": {"speed_max": 10.0, "n_speeds": 11, "hub": "free"}})
    s = run(problem, tmp_path / "c")
    ref = campbell(ArmModel(ArmParameters.paper(), (1, 2)), np.linspace(0, 10, 11), hub="free")
    np.testing.assert_allclose(s["campbell"]["frequencies_at_speed_max_rad_s"], ref.frequencies[-1], rtol=1e-12)
    tab = np.loadtxt(tmp_path / "c" / "campbell.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(tab[:, 1:1 + ref.frequencies.shape[1]], ref.frequencies, rtol=1e-12)


def test_a_failure_during_the_run_leaves_no_partial_output(tmp_path, monkeypatch):
    def broken(problem, out, *, progress=False):
        (out / "trajectory.csv").write_text("half a result")
        raise RuntimeError("integrator exploded")

    paper_case = ROOT / "problems" / "paper_case.toml"
    out = tmp_path / "out"
    monkeypatch.setitem(TASKS, "simulate", broken)
    with pytest.raises(RuntimeError, match="exploded"):
        run_problem(paper_case, out)
    assert not out.exists() and not list(tmp_path.glob(".out.*"))
    # an existing result survives a failed --force run
    monkeypatch.undo()
    run_problem(paper_case, out)
    before = (out / "summary.json").read_text()
    monkeypatch.setitem(TASKS, "simulate", broken)
    with pytest.raises(RuntimeError):
        run_problem(paper_case, out, force=True)
    assert (out / "summary.json").read_text() == before and not list(tmp_path.glob(".out.*"))
    assert oct(out.stat().st_mode & 0o777) != oct(0o700)


def test_an_existing_output_is_refused_before_anything_runs(tmp_path, monkeypatch):
    monkeypatch.setitem(TASKS, "simulate", lambda *a, **k: pytest.fail("the task ran"))
    (tmp_path / "o").mkdir()
    with pytest.raises(InvalidArgument, match=r"o exists; use --force"):
        run_problem(ROOT / "problems" / "paper_case.toml", tmp_path / "o")
    with pytest.raises(InvalidArgument, match=r"resume=True \(--resume\) continues a sweep"):
        run_problem(ROOT / "problems" / "paper_case.toml", tmp_path / "p", resume=True)


def test_force_replaces_only_a_result_directory(tmp_path, monkeypatch):
    """--force deletes the output directory: never the working directory or a parent of it, a symbolic link,
    a directory that is not an armocp result, or the one that holds the problem file (a sweep's --out . --force
    emptied the working directory, problem file included)."""
    monkeypatch.setitem(TASKS, "simulate", lambda *a, **k: pytest.fail("the task ran"))
    monkeypatch.setitem(TASKS, "sweep", lambda *a, **k: pytest.fail("the task ran"))
    work = tmp_path / "work"
    work.mkdir()
    (work / "precious.txt").write_text("keep me")
    sweep = _sweep_file(work, values=(0.0, 15.0))
    monkeypatch.chdir(work)
    for out in (".", "..", str(work)):
        with pytest.raises(InvalidArgument, match="the working directory or one of its parents"):
            run_problem(sweep, out, force=True)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(InvalidArgument, match="holds files but no summary.json or sweep_status.json"):
        run_problem(ROOT / "problems" / "paper_case.toml", mine, force=True)
    (tmp_path / "link").symlink_to(mine, target_is_directory=True)
    with pytest.raises(InvalidArgument, match="is a symbolic link"):
        run_problem(ROOT / "problems" / "paper_case.toml", tmp_path / "link", force=True)
    result = tmp_path / "result"
    result.mkdir()
    (result / "summary.json").write_text("{}")
    inside = _sweep_file(result, values=(0.0, 15.0))
    with pytest.raises(InvalidArgument, match="is inside --out .* which --force would delete"):
        run_problem(inside, result, force=True)
    assert (work / "precious.txt").read_text() == "keep me" and sweep.exists() and (mine / "notes.txt").exists()
    assert inside.exists()


def test_a_request_the_solver_refuses_names_the_file(tmp_path):
    f = tmp_path / "long.toml"
    f.write_text("[problem]\ntask = \"rest_to_rest\"\n[ocp]\nduration = 900.0\nmethod = \"collocation\"\n")
    with pytest.raises(ProblemError, match=rf"^{f}: resolving the arm's highest mode .* more than max_intervals=320"):
        run_problem(f, tmp_path / "out")
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- sweeps
def _sweep_file(tmp_path, values=(0.0, 15.0, 30.0, 45.0, 60.0), executor="serial", t_final=6.0):
    """A sweep of simulations over the setting angle, without plots (the tests read its tables and files; the plots
    of every task are test_run_every_bundled_problem's)."""
    f = tmp_path / "sw.toml"
    f.write_text("[problem]\ntask = \"sweep\"\n[sweep]\ntask = \"simulate\"\nparameter = \"parameters.setting_angle_deg\"\n"
                 f"values = [{', '.join(map(repr, values))}]\nexecutor = \"{executor}\"\n[torque]\nkind = \"cycloidal\"\n"
                 f"[simulate]\nt_final = {t_final!r}\n[output]\nplots = false\n")
    return f


def test_a_sweep_row_says_why_a_case_lacks_an_output_and_unsolved_cases_set_the_exit_code(tmp_path):
    """An infeasible OCP case has no verification: its row keeps the outputs it has, says the OCP's status for the one
    it lacks (not "correct sweep.outputs"), and the sweep counts it unsolved, so the command exits 1 even when
    ocp.status is not one of the outputs. A simulation that ends before the manoeuvre has no manoeuvre section:
    the row says so."""
    from armocp.cli import main

    f = tmp_path / "uns.toml"
    f.write_text("[problem]\ntask = \"sweep\"\n[sweep]\ntask = \"rest_to_rest\"\nparameter = \"ocp.duration\"\n"
                 "values = [0.5]\noutputs = [\"ocp.stats.iterations\", \"ocp.verification.residual_tip_amplitude_m\"]\n"
                 "executor = \"serial\"\n[ocp]\nangle_deg = 90.0\ntorque_bound = 0.01\nricher_modes = 0\ncompare = []\n")
    s = run_problem(f, tmp_path / "a")
    row = s["rows"][0]
    assert s["n_unsolved"] == 1 and s["n_failed"] == 1
    assert list(s["unsolved_cases"]) == ["0"] and s["unsolved_cases"]["0"].startswith("the OCP ended 'infeasible'")
    assert row["ocp.stats.iterations"] == 0 and math.isnan(row["ocp.verification.residual_tip_amplitude_m"])
    assert "is missing: the OCP ended 'infeasible'" in row["error"] and "sweep.outputs" not in row["error"]
    assert main(["run", str(f), "--out", str(tmp_path / "b")]) == 1
    short = run_problem(_sweep_file(tmp_path, values=(0.0,), t_final=4.0), tmp_path / "c")
    assert "the run ends before the manoeuvre does" in short["rows"][0]["error"] and short["n_unsolved"] == 0


def test_a_sweep_resumes_with_another_executor_and_its_numbers_written_as_integers(tmp_path):
    """The executor runs the same cases, and 5 is 5.0: neither makes it another sweep. Each case is named after the
    sweep (the case's name was the stem of "sw.toml (sweep case 0: campbell.speed_max = 5.0)", cut at its dot)."""
    f = tmp_path / "cs.toml"
    text = ("[problem]\ntask = \"sweep\"\n[sweep]\ntask = \"campbell\"\nparameter = \"campbell.speed_max\"\n"
            "values = [5.0, 6.0]\nexecutor = \"serial\"\n[campbell]\nspeed_max = 5.0\nn_speeds = 5\n")
    f.write_text(text)
    out = tmp_path / "o"
    run_problem(f, out)
    assert json.loads((out / "cases" / "000" / "summary.json").read_text())["problem"] == "cs case 0"
    f.write_text(text.replace("[5.0, 6.0]", "[5, 6]").replace("\"serial\"", "\"process\""))
    again = run_problem(f, out, resume=True)
    assert again["cases_run"] == 0 and again["n_failed"] == 0
    # a case directory without its summary.json (a case cut off while it was moved into place) is run again
    (out / "cases" / "001" / "summary.json").unlink()
    third = run_problem(f, out, resume=True)
    assert third["cases_run"] == 1 and third["n_failed"] == 0 and (out / "cases" / "001" / "summary.json").is_file()


def test_a_second_run_on_a_sweep_in_progress_is_refused(tmp_path, monkeypatch):
    """Two runs on one sweep directory corrupted each other (the second deleted the first's case in progress): the
    sweep holds a lock beside its directory while it runs, and a second run is refused before it touches it."""
    from armocp.tasks.sweep import sweep_lock

    monkeypatch.setitem(TASKS, "simulate", lambda *a, **k: pytest.fail("the task ran"))
    out = tmp_path / "sw"
    with sweep_lock(out):
        with pytest.raises(InvalidArgument, match=r"another armocp run is writing the sweep in .*sw"):
            run_problem(_sweep_file(tmp_path, values=(0.0,)), out)
    assert not out.exists() and not (tmp_path / ".sw.lock").exists()


def test_sweep_rows_match_single_runs(tmp_path):
    out = tmp_path / "sw"
    s = run_problem(_sweep_file(tmp_path, values=(0.0, 45.0), t_final=7.0), out)
    assert s["n_cases"] == 2 and s["n_failed"] == 0 and s["cases_run"] == 2
    for row, psi in zip(s["rows"], (0.0, 45.0)):
        m = ArmModel(ArmParameters.paper(setting_angle=math.radians(psi)), (1,))
        tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 5.0), 7.0, rtol=1e-10, atol=1e-12,
                      t_eval=np.linspace(0, 7, 701))
        ref = manoeuvre_summary(tr, 5.0)
        assert row["manoeuvre.residual_tip_amplitude_m"] == pytest.approx(ref["residual_tip_amplitude_m"], rel=1e-9)
        assert (out / "cases" / f"{row['case']:03d}" / "summary.json").is_file()
    header = (out / "sweep.csv").read_text().splitlines()[0]
    assert header.startswith("case,parameters.setting_angle_deg,error,manoeuvre.residual_tip_amplitude_m")
    assert s["residual_definition"] == RESIDUAL_DEFINITION
    assert json.loads((out / STATUS_FILE).read_text())["state"] == "complete"


def test_a_sweep_case_runs_its_validated_problem_without_parsing_again(tmp_path, monkeypatch):
    problem = load_problem(_sweep_file(tmp_path, values=(0.0, 30.0)))
    import armocp.problems
    import armocp.problems.parse

    def no_parsing(*args, **kwargs):
        raise AssertionError("a sweep case was parsed again")

    monkeypatch.setattr(armocp.problems.parse, "_parse", no_parsing)
    monkeypatch.setattr(armocp.problems.parse, "parse_problem", no_parsing)
    monkeypatch.setattr(armocp.problems, "parse_problem", no_parsing)
    s = run(problem, tmp_path / "o")
    assert s["n_failed"] == 0 and len(s["rows"]) == 2


def test_a_failing_output_key_is_the_error_of_its_row(tmp_path):
    f = tmp_path / "sw.toml"
    f.write_text("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\nvalues = [0.0]\n"
                 "executor = \"serial\"\noutputs = [\"manoeuvre.no_such_key\", \"parameters\"]\n[simulate]\nt_final = 6.0\n")
    s = run_problem(f, tmp_path / "o")
    assert s["n_failed"] == 1 and "'manoeuvre.no_such_key' is not in the summary of a simulate case" in s["rows"][0]["error"]


def test_an_interrupted_sweep_keeps_its_cases_and_resumes_to_the_uninterrupted_table(tmp_path, monkeypatch):
    f = _sweep_file(tmp_path)
    reference = tmp_path / "reference"
    full = run_problem(f, reference)

    ran = []
    real = TASKS["simulate"]

    def interrupted_at_case_2(problem, out, *, progress=False):
        ran.append(problem.source)
        if "sweep case 2:" in problem.source:
            raise KeyboardInterrupt
        return real(problem, out, progress=progress)

    monkeypatch.setitem(TASKS, "simulate", interrupted_at_case_2)
    out = tmp_path / "sw"
    with pytest.raises(KeyboardInterrupt):
        run_problem(f, out)
    status = json.loads((out / STATUS_FILE).read_text())
    assert status["state"] == "stopped" and status["stopped_by"] == "KeyboardInterrupt"
    assert status["n_done"] == 2 and status["missing"] == [2, 3, 4]
    assert sorted(p.name for p in (out / "cases").iterdir()) == ["000", "001"]      # no half-written case
    assert not (out / "summary.json").exists() and not (out / "sweep.csv").exists()

    monkeypatch.setitem(TASKS, "simulate", lambda problem, out, *, progress=False: (ran.append(problem.source),
                                                                                      real(problem, out))[1])
    ran.clear()
    with pytest.raises(InvalidArgument, match="exists; use --force"):
        run_problem(f, out)                                   # neither --resume nor --force
    resumed = run_problem(f, out, resume=True)
    assert [s.split("sweep case ")[1][0] for s in ran] == ["2", "3", "4"]            # only the missing cases
    assert resumed["cases_run"] == 3 and json.loads((out / STATUS_FILE).read_text())["state"] == "complete"
    assert (out / "sweep.csv").read_text() == (reference / "sweep.csv").read_text()
    assert resumed["rows"] == full["rows"]
    assert json.loads((out / "summary.json").read_text())["rows"] == json.loads((reference / "summary.json").read_text())["rows"]
    ran.clear()
    again = run_problem(f, out, resume=True)                  # nothing missing: only the table is written again
    assert ran == [] and again["cases_run"] == 0 and again["rows"] == full["rows"]


def test_a_lost_worker_keeps_the_finished_cases(tmp_path, monkeypatch):
    """The executor failing part-way (a killed worker, a lost Dask worker) leaves what finished, and a status."""
    from concurrent.futures.process import BrokenProcessPool
    sweep_module = importlib.import_module("armocp.sweeps")
    real = sweep_module.sweep

    def dies_after_two(function, grid, **kw):
        real(function, grid[:2], **kw)
        raise BrokenProcessPool("A process in the process pool was terminated abruptly")

    monkeypatch.setattr(sweep_module, "sweep", dies_after_two)
    f = _sweep_file(tmp_path, values=(0.0, 30.0, 60.0))
    out = tmp_path / "sw"
    with pytest.raises(BrokenProcessPool):
        run_problem(f, out)
    status = json.loads((out / STATUS_FILE).read_text())
    assert status["state"] == "stopped" and status["missing"] == [2] and "terminated abruptly" in status["stopped_by"]
    monkeypatch.undo()
    assert run_problem(f, out, resume=True)["cases_run"] == 1


def test_resume_refuses_another_sweep_and_a_foreign_directory(tmp_path):
    out = tmp_path / "sw"
    run_problem(_sweep_file(tmp_path, values=(0.0,)), out)
    with pytest.raises(InvalidArgument, match="holds another sweep"):
        run_problem(_sweep_file(tmp_path, values=(0.0, 10.0)), out, resume=True)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(InvalidArgument, match="is not a sweep's output directory"):
        run_problem(_sweep_file(tmp_path, values=(0.0,)), tmp_path / "other", resume=True)
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"
    with pytest.raises(InvalidArgument, match="choose one"):
        run_problem(_sweep_file(tmp_path, values=(0.0,)), out, resume=True, force=True)


@pytest.mark.parametrize("value, has_manoeuvre", [(1.0, False), (0.0, True)])
def test_a_constant_torque_has_no_after_the_manoeuvre_unless_it_is_zero(tmp_path, value, has_manoeuvre):
    """A torque that never stops leaves no residual to report; a zero one is the free response from the start."""
    problem = parse_problem({"torque": {"kind": "constant", "value": value}, "model": {"modes": [1]},
                             "simulate": {"t_final": 0.5, "initial": {"q1": 1e-3}}, "output": {"plots": False}},
                            source="c.toml")
    assert problem.manoeuvre_end == (0.0 if has_manoeuvre else math.inf)
    s = run(problem, tmp_path / "o")
    assert ("manoeuvre" in s) == has_manoeuvre and ("residual_definition" in s) == has_manoeuvre
    assert s["simulation"]["t_final_s"] == 0.5 and s["simulation"]["manoeuvre_end_s"] == (0.0 if has_manoeuvre else None)
    assert ("no_manoeuvre_section" in s["simulation"]) != has_manoeuvre


def test_a_run_that_ends_before_the_torque_does_says_why_it_has_no_manoeuvre_figures(tmp_path, capsys):
    from armocp import cli
    args = ["simulate", "--modes", "1", "--duration", "5", "--t-final", "3", "--out", str(tmp_path / "o")]
    assert cli.main(args) == 0
    printed = capsys.readouterr().out
    assert "no manoeuvre figures     the run ends at t_final = 3 s, not after the torque's end at 5 s" in printed
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert "manoeuvre" not in s and s["simulation"]["t_final_s"] == 3.0 and s["simulation"]["manoeuvre_end_s"] == 5.0


def test_every_default_sweep_output_starts_with_a_section_of_its_tasks_summary():
    for task, outputs in SWEEP_OUTPUTS.items():
        assert {p.split(".")[0] for p in outputs} <= SUMMARY_SECTIONS[task], task


def test_a_corrected_output_list_resumes_the_same_sweep_without_running_a_case(tmp_path, monkeypatch):
    f = tmp_path / "sw.toml"
    body = ("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\nvalues = [0.0]\n"
            "executor = \"serial\"\noutputs = [{}]\n[simulate]\nt_final = 6.0\n")
    f.write_text(body.format('"manoeuvre.residual_tip_amplitud_m"'))
    out = tmp_path / "o"
    first = run_problem(f, out)
    assert "run again with --resume" in first["rows"][0]["error"]
    f.write_text(body.format('"manoeuvre.residual_tip_amplitude_m"'))
    monkeypatch.setitem(TASKS, "simulate", lambda *a, **k: pytest.fail("a finished case ran again"))
    again = run_problem(f, out, resume=True)
    assert again["cases_run"] == 0 and again["n_failed"] == 0
    assert again["rows"][0]["manoeuvre.residual_tip_amplitude_m"] > 0


def test_an_output_outside_the_tasks_summary_is_refused_before_anything_runs(tmp_path):
    f = tmp_path / "sw.toml"
    f.write_text("[problem]\ntask = \"sweep\"\n[sweep]\nparameter = \"parameters.setting_angle_deg\"\nvalues = [0.0]\n"
                 "outputs = [\"manouevre.residual_tip_amplitude_m\"]\n[simulate]\nt_final = 6.0\n")
    with pytest.raises(ProblemError, match=r"sweep\.outputs.*'manouevre\.residual_tip_amplitude_m'.*did you mean 'manoeuvre'"):
        load_problem(f)


ROBUST_FILE = """[problem]
task = "rest_to_rest"
[model]
modes = [1]
[ocp]
compare = []
richer_modes = 0
[robust]
tip_masses = [0.6]
base_stiffness_factors = [0.5]
rigidity_factors = [0.9]
measure = "sum"
[output]
plots = false
"""


def test_robust_models_over_ei_base_stiffness_and_payload_are_the_arms_the_file_names(tmp_path, monkeypatch):
    """Each value of [robust] is one extra model changing one thing; the summary reports each under its key."""
    import armocp.ocp
    solves = []
    real_solve = armocp.ocp.solve_refined

    def spy(problem, *args, **kw):
        solves.append((problem, real_solve(problem, *args, **kw)))
        return solves[-1][1]

    monkeypatch.setattr(armocp.ocp, "solve_refined", spy)
    f = tmp_path / "robust.toml"
    f.write_text(ROBUST_FILE)
    summary = run_problem(f, tmp_path / "out")
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["robust"] == summary["robust"]
    assert [{k: v for k, v in r.items() if k != "residual_tip_amplitude_m"} for r in s["robust"]] == \
        [{"rigidity_factor": 0.9}, {"base_stiffness_factor": 0.5}, {"tip_mass_kg": 0.6}]
    p = ArmParameters.paper()
    (problem, result), = solves
    assert [m.params for m in problem.robust_models] == [p.with_rigidity_error(0.9), p.replace(S1=0.5 * p.S1, S2=0.5 * p.S2),
                                                         p.replace(tip_mass=0.6)]
    assert [m.basis for m in problem.robust_models] == ["clamped_free", "clamped_free", "payload"]
    assert problem.robust_measure == "sum" and problem.model.params == p
    assert result.status == s["ocp"]["status"] == "solved"
    for entry, verified in zip(s["robust"], result.robust, strict=True):
        assert entry["residual_tip_amplitude_m"] == verified.residual_tip_amplitude < 1e-6


def test_a_killed_runs_temporary_directory_is_removed_by_the_next_write(tmp_path):
    """SIGKILL or SIGTERM leaves the temporary sibling behind; the next write of the same result removes it
    when its process is gone, and leaves one whose process is alive."""
    import socket
    import subprocess
    import sys

    from armocp.tasks.resultdir import write_result_dir
    host = socket.gethostname()
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                          check=True)
    dead = tmp_path / f".res.{host}-{int(gone.stdout)}.x1y2"
    alive = tmp_path / f".res.{host}-1.a3b4"                 # process 1 is always alive
    other = tmp_path / ".res.otherhost-123.c5d6"              # another host's run: not ours to judge
    for d in (dead, alive, other):
        (d / "partial").mkdir(parents=True)
    assert write_result_dir(tmp_path / "res", lambda d: (d / "summary.json").write_text("{}")) > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["res", alive.name, other.name])


def test_a_constrained_rest_to_rest_reports_each_bound_verified_on_both_models(tmp_path, capsys):
    """[constraints] loose enough for the unconstrained optimum (one mode): summary.json and the printed table give each
    bound, its verified extreme on the design and the richer model and when; the extreme is the trajectory's
    (trajectory.csv, the verification's own run at 200 samples/s, read back)."""
    from armocp.cli.printing import report
    doc = {"problem": {"task": "rest_to_rest", "name": "c"}, "model": {"modes": [1]},
           "ocp": {"richer_modes": 1, "compare": []}, "constraints": {"tip_deflection": 0.05, "hub_speed": [-0.1, 0.5]},
           "output": {"plots": False, "npz": False}}
    out = tmp_path / "c"
    report(run(parse_problem(doc), out), out)
    printed = capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    rows = {r["name"]: r for r in s["ocp"]["constraints"]}
    assert list(rows) == ["tip_deflection", "hub_speed"] and s["ocp"]["status"] == "solved"
    assert [(r["lower"], r["upper"], r["unit"]) for r in rows.values()] == [(-0.05, 0.05, "m"), (-0.1, 0.5, "rad/s")]
    traj = Trajectory.load(out / "trajectory.csv")
    inside = traj.t <= 5.0
    for name, series in (("tip_deflection", traj.tip_deflection), ("hub_speed", traj.outputs["hub_speed"])):
        d = rows[name]["design"]
        assert d["satisfied"] and d["violation"] == 0.0 and rows[name]["richer"]["satisfied"]
        y = series[inside]
        # the constraints are measured at 1000 samples/s, the file holds 200/s: the extremes agree to a sample's bend
        assert abs(d["largest"] - y.max()) <= 1e-3 * abs(y).max() and abs(d["smallest"] - y.min()) <= 1e-3 * abs(y).max()
    tip, speed = rows["tip_deflection"]["design"], rows["hub_speed"]["design"]
    assert abs(tip["extreme"]) == max(abs(tip["largest"]), abs(tip["smallest"]))     # symmetric: the larger |y|
    # the hub speed from rest peaks near 0.17 rad/s: the lower bound (-0.1, 0.1 from its smallest) is the nearer one
    assert speed["extreme"] == speed["smallest"] and speed["largest"] < 0.5 - (speed["smallest"] + 0.1)
    assert abs(traj.t[inside][np.argmax(np.abs(traj.tip_deflection[inside]))] - tip["t_extreme_s"]) <= 0.01
    assert "path constraint" in printed and "verified, 1 mode" in printed and "verified, 2 modes" in printed
    assert "|y| <= 50.00 mm" in printed and "-0.1000 ... 0.5000 rad/s" in printed
    assert f"{tip['extreme'] * 1e3:#.4g} mm at {tip['t_extreme_s']:.3f} s" in printed


def test_baseline_replays_are_run_once_each_in_order_and_by_a_thread_that_waits():
    """The OCP task's background replays (tasks.ocp._Replays): a thread that waits for results runs the calls among
    them not started itself (here the one worker is held on the first call until the waiting thread has run the
    second and the third); each call runs once; the first failed call raises its error; close drops the calls not
    started and waits for the running."""
    import threading
    from concurrent.futures import CancelledError

    from armocp.tasks.ocp import _Replays

    started, gate, ran = threading.Event(), threading.Event(), []

    def call(k):
        def run():
            if k == 0:
                started.set()
                assert gate.wait(60)
            ran.append((k, threading.current_thread() is threading.main_thread()))
            if k == 2:
                gate.set()
            if k == 3:
                raise ValueError("call 3 failed")
            return k * k
        return run

    replays = _Replays([call(k) for k in range(5)], workers=1)
    assert started.wait(60)
    assert replays.results(3) == [0, 1, 4]
    assert ran[:2] == [(1, True), (2, True)] and (0, False) in ran
    with pytest.raises(ValueError, match="call 3 failed"):
        replays.results(5)
    replays.close()
    assert sorted(k for k, _ in ran) == [0, 1, 2, 3, 4]

    started.clear()
    gate.clear()
    ran.clear()
    held = _Replays([call(k) for k in range(3)], workers=1)
    assert started.wait(60)
    threading.Timer(0.2, gate.set).start()
    held.close()                                       # call 0 finishes; 1 and 2 never start
    assert ran == [(0, False)]
    with pytest.raises(CancelledError):
        held.results(2)


def test_a_range_design_reports_its_check_over_the_range(tmp_path):
    """[robust] rigidity_range: summary.json's range_check is the grid the torque was verified on, its worst is the
    largest residual on either model and where, met against the bar, and the status says what the design modes did."""
    f = tmp_path / "range.toml"
    f.write_text("[problem]\ntask = \"rest_to_rest\"\n[model]\nmodes = [1]\n[ocp]\ncompare = []\nricher_modes = 1\n"
                 "[robust]\nrigidity_range = [0.95, 1.05]\nrange_points = 5\n")
    summary = run_problem(f, tmp_path / "out")
    rc = summary["range_check"]
    assert rc["checked"] and rc["ranges"] == {"rigidity": [0.95, 1.05]} and rc["parameters"] == ["rigidity"]
    assert np.allclose(np.ravel(rc["points"]), np.linspace(0.95, 1.05, 5))
    design, richer = np.array(rc["residual_m"]), np.array(rc["residual_richer_m"], dtype=float)
    assert rc["worst_design_m"] == design.max() and rc["worst_richer_m"] == richer.max()
    worst = max(design.max(), richer.max())
    k = int(np.argmax(np.maximum(design, richer)))
    assert rc["worst_m"] == worst and rc["worst_point"] == {"rigidity": rc["points"][k][0]}
    assert rc["tolerance_m"] == 1e-6 and rc["met"] == (worst <= 1e-6) and rc["met_design"] == (design.max() <= 1e-6)
    assert (summary["ocp"]["status"] == "solved") == rc["met_design"]
    assert len(summary["ocp"]["stats"]["range_rounds"]) >= 1 and len(rc["design_points"]) >= 2
    assert (tmp_path / "out" / "robust_range.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
