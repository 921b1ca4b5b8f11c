"""The problem-file task closed_loop: validation of [closed_loop] and one run end to end."""

import json
import math

import pytest
from conftest import check_bundled_run

from armocp.closed_loop import COLLOCATED_DEFAULTS
from armocp.problems import ProblemError, parse_problem

BASE = {"problem": {"task": "closed_loop"}, "model": {"modes": [1]}, "ocp": {"angle_deg": 22.5, "duration": 5.0}}


def doc(**closed_loop):
    return {**BASE, "closed_loop": closed_loop}


@pytest.mark.parametrize("table,key", [
    ({"sample_time": -0.01}, "closed_loop.sample_time"),
    ({"sensors": []}, "closed_loop.sensors"),
    ({"sensors": ["tip_camera"]}, "closed_loop.sensors[0]"),
    ({"noise_std": {"hub_angle": -1e-6}}, "closed_loop.noise_std.hub_angle"),
    ({"sensors": ["hub_angle"], "noise_std": {"root_moment": 1e-3}}, "closed_loop.noise_std.root_moment"),
    ({"weights": "aggressive"}, "closed_loop.weights"),
    ({"torque_bound": 0.0}, "closed_loop.torque_bound"),
    ({"seed": -1}, "closed_loop.seed"),
    ({"plant": {"tip_mass": -2.0}}, "closed_loop.plant.tip_mass"),
    ({"plant": {"rigidity_factor": 0.0}}, "closed_loop.plant.rigidity_factor"),
    ({"plant": {"stiffness": 2.0}}, "closed_loop.plant.stiffness"),
    ({"plant": {"modes": [0]}}, "closed_loop.plant.modes"),
    ({"disturbance": {"amplitude": 1.0}}, "closed_loop.disturbance"),
    ({"window": 0.0}, "closed_loop.window"),
    ({"replan_at": 5.0}, "closed_loop.replan_at"),
    ({"replan_at": 0.05}, "closed_loop.replan_at"),
    ({"fit_damping": True}, "closed_loop.fit_damping"),                # without replan_at: nothing would fit it
    ({"fit_damping": 1, "replan_at": 1.5}, "closed_loop.fit_damping"),
    ({"second_weights": "light"}, "closed_loop.second_weights"),            # without replan_at
    ({"second_weights": "quiet", "replan_at": 1.5}, "closed_loop.second_weights"),
    ({"window": 0.001}, "closed_loop.window"),                          # shorter than the 5 ms sample time
    ({"sample_time": 0.6}, "closed_loop.sample_time"),                  # fewer than 10 samples of the 5 s manoeuvre
    ({"sensors": ["hub_angle", "hub_angle"]}, "closed_loop.sensors"),
    ({"collocated": {"strain_gain": 1.0}}, "closed_loop.collocated.strain_gain"),      # the inertia shaping's bound
    ({"collocated": {"rate_delay": 3}}, "closed_loop.collocated.rate_delay"),
    ({"collocated": {"rate_gain": 0.0}}, "closed_loop.collocated.rate_gain"),
    ({"collocated": {"strain": 0.5}}, "closed_loop.collocated.strain"),
    ({"collocated": 0.5}, "closed_loop.collocated"),
    ({"collocated": {"base_band": 0.0}}, "closed_loop.collocated.base_band"),
    ({"collocated": {"base_band": 400.0}}, "closed_loop.collocated.base_band"),       # over pi / (2 T_s) at 5 ms
    ({"collocated": {"base_frequencies": 744.0}}, "closed_loop.collocated.base_frequencies"),
    ({"collocated": {"base_frequencies": [744.0, -1.0]}}, "closed_loop.collocated.base_frequencies[1]"),
])
def test_bad_closed_loop_tables_name_the_key(table, key):
    with pytest.raises(ProblemError, match=f"t.toml: {key.replace('[', '.').replace(']', '.')}"):
        parse_problem(doc(**table), source="t.toml")


def test_the_collocated_loops_base_shaping_is_read_from_the_file():
    """base_frequencies and base_band reach collocated_controller as given ([] turns the shaping off)."""
    got = parse_problem(doc(collocated={"base_frequencies": [], "base_band": 30.0}), source="t.toml")
    assert got.options["closed_loop"]["collocated"] == {"base_frequencies": (), "base_band": 30.0}
    got = parse_problem(doc(collocated={"base_frequencies": [744, 700.5]}), source="t.toml")
    assert got.options["closed_loop"]["collocated"] == {"base_frequencies": (744.0, 700.5)}


def test_what_the_task_would_not_use_is_refused_naming_the_key():
    """A base stiffness factor on a rigid base, [ocp] keys of rest_to_rest's refinement and baselines, a re-plan to a
    manoeuvre end that is not a sample time: each named, none silently dropped."""
    rigid = {**doc(plant={"base_stiffness_factor": 0.5}), "parameters": {"S1": math.inf, "S2": math.inf}}
    with pytest.raises(ProblemError, match=r"closed_loop.plant.base_stiffness_factor: 0.5 has nothing to scale"):
        parse_problem(rigid, source="t.toml")
    for key, value in (("residual_tol", 1e-8), ("max_intervals", 80), ("converged", True), ("max_modes", 4),
                       ("compare", ["zv"])):
        bad = {**doc(), "ocp": {**BASE["ocp"], key: value}}
        with pytest.raises(ProblemError, match=rf"t.toml: ocp.{key}: not used by task 'closed_loop'"):
            parse_problem(bad, source="t.toml")
    off_grid = {**doc(replan_at=1.5), "ocp": {**BASE["ocp"], "duration": 5.0021}}
    with pytest.raises(ProblemError, match=r"closed_loop.replan_at: .* ocp.duration = 5.0021 s is not a multiple"):
        parse_problem(off_grid, source="t.toml")
    parse_problem({**doc(plant={"base_stiffness_factor": 1.0}), "parameters": {"S1": math.inf, "S2": math.inf}},
                  source="t.toml")                                     # 1 changes nothing: allowed


def test_a_sweep_over_the_closed_loop_task_records_each_rows_figures(tmp_path):
    """One case (a 1 s manoeuvre, one mode, the window right after the end): the sweep table names the
    feedforward's and the loop's residuals by configuration and the closed loop's residual definition."""
    from armocp.closed_loop.metrics import RESIDUAL_AFTER_DEFINITION
    from armocp.tasks import run
    problem = parse_problem({"problem": {"task": "sweep"}, "model": {"modes": [1]},
                             "sweep": {"task": "closed_loop", "parameter": "closed_loop.seed", "values": [3]},
                             "ocp": {"angle_deg": 10.0, "duration": 1.0},
                             "closed_loop": {"delay": 0.1, "window": 0.2, "plant": {"modes": [1]}},
                             "output": {"plots": False}}, source="sw.toml")
    s = run(problem, tmp_path / "o")
    assert s["n_failed"] == 0 and s["residual_definition"] == RESIDUAL_AFTER_DEFINITION
    row = s["rows"][0]
    case = json.loads(next((tmp_path / "o" / "cases").glob("*/summary.json")).read_text())["closed_loop"]
    assert row["closed_loop.residual_tip_m.lqg"] == case["rows"][2]["residual_tip"] == case["residual_tip_m"]["lqg"]
    assert row["closed_loop.residual_tip_m.feedforward"] == case["rows"][0]["residual_tip"]
    assert row["closed_loop.improvement"] == pytest.approx(case["improvement"])
    assert case["seed"] == 3 and case["pd"]["encoder_noise_std_rad"] == 1e-6
    # the collocated row beside it, with its gains and its ratio
    assert row["closed_loop.residual_tip_m.collocated"] == case["rows"][3]["residual_tip"]
    assert row["closed_loop.collocated.improvement"] == pytest.approx(case["collocated"]["improvement"])
    assert case["collocated"]["improvement"] == pytest.approx(case["rows"][0]["residual_tip"] / case["rows"][3]["residual_tip"])
    assert case["collocated"]["strain_gain"] == COLLOCATED_DEFAULTS["strain_gain"] and case["collocated"]["rate_delay"] == 1


@pytest.mark.slow
def test_a_sweep_counts_a_case_whose_loop_is_unstable_and_says_why(tmp_path):
    """A one-mode design over the damping (design and plant): undamped, the loop grows in the third arm mode of the plant with
    every mode a 5 ms loop can move (modes 1-10, |z| = 1.024); at 5 % it is stable. The unstable case is counted in
    n_unsolved with its reason (as the CLI's exit code 1 for one run: armocp.tasks.outcome.goal_missed), the other not,
    and the command exits 1 for it (a sweep whose every case met its goal exits 0: tests/test_cli.py)."""
    from armocp import cli
    from armocp.tasks.outcome import goal_missed
    f = tmp_path / "sw.toml"
    f.write_text('[problem]\ntask = "sweep"\n[model]\nmodes = [1]\n[sweep]\ntask = "closed_loop"\n'
                 'parameter = "parameters.damping_ratio"\nvalues = [0.0, 0.05]\nexecutor = "serial"\n'
                 '[ocp]\nangle_deg = 10.0\nduration = 1.0\n[closed_loop]\ndelay = 0.1\nwindow = 0.2\n'
                 '[closed_loop.plant]\nmodes = [1]\n[output]\nplots = false\n')
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o")]) == cli.EXIT_NOT_SOLVED
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["n_failed"] == 0 and s["n_unsolved"] == 1 and list(s["unsolved_cases"]) == ["0"]
    assert s["unsolved_cases"]["0"].startswith("the closed loop is unstable on the plant with every mode it can move "
                                               "(modes 1-10): ")
    cases = sorted((tmp_path / "o" / "cases").glob("*/summary.json"))
    verdicts = [goal_missed(json.loads(c.read_text())) for c in cases]
    assert verdicts[0] == s["unsolved_cases"]["0"] and verdicts[1] == ""


def test_the_closed_loop_table_is_only_for_its_task():
    with pytest.raises(ProblemError, match=r"table \[closed_loop\] is not used by task 'rest_to_rest'"):
        parse_problem({**doc(), "problem": {"task": "rest_to_rest"}}, source="t.toml")


def test_the_plant_defaults_to_the_design_arm_with_two_more_modes():
    p = parse_problem(doc(plant={"rigidity_factor": 0.8, "tip_mass": 3.0}), source="t.toml")
    plant = p.options["closed_loop"]["plant"]
    assert plant["modes"] == (1, 2, 3) and plant["params"].tip_mass == 3.0
    assert plant["params"].flexural_rigidity == pytest.approx(0.8 * 756.0)
    assert plant["params"].K_X == pytest.approx(p.params.K_X)          # EI error at the same base stiffness


# The bundled problem closed_loop (a three-mode design's DAMPING_FIRST loop on the five-mode plant with EI - 20 % and
# 0.2 % damping: stable on every mode the 5 ms loop can move, more than 10x less vibration than the torque alone) is
# a study's figure at its size: benchmarks/bundled_problems.py runs it as ``armocp run closed_loop`` and checks those
# bars. The task's path, its files and its written summary are tested here on one mode
# (test_a_loop_that_grows_only_in_modes_the_plant_leaves_out_is_reported_and_exits_1,
# test_a_sweep_over_the_closed_loop_task_records_each_rows_figures).


# The bundled problem closed_loop_adaptive (five design modes, the plant with eleven, the default sensors: at least
# 100x less vibration than the torque alone, both phases stable on modes 1-13) is a study's figure on an eleven-mode
# plant: benchmarks/closed_loop_adaptive_problem.py runs it through the command line and says whether each bar is
# met. The same path (the task's adaptive loop with fit_damping and a light second phase, the summary, the files and
# the printed lines) is tested here on one mode.


@pytest.mark.slow
@pytest.mark.parametrize("zeta,fit_damping,second", [(0.0, False, "same"), (0.01, True, "light")])
def test_with_replan_at_the_task_adds_the_adaptive_loop_and_what_it_identified(tmp_path, capsys, zeta, fit_damping,
                                                                               second):
    """One design mode, a 1-mode plant with a 1 kg payload the design does not have and EI x 0.9 (and, with
    fit_damping, 1 % damping the design lacks, the second phase light), 10 deg in 2.5 s, re-planned at 1.5 s, the
    rows compared over 0.1-0.3 s after the end: the fifth row is the adaptive loop, the summary says what it
    identified (to 1 %), and the files hold its run."""
    from armocp.tasks import run
    problem = parse_problem({**doc(plant={"modes": [1], "tip_mass": 1.0, "rigidity_factor": 0.9, "damping_ratio": zeta},
                                   replan_at=1.5, torque_bound=10.0, fit_damping=fit_damping, second_weights=second,
                                   delay=0.1, window=0.2),
                             "ocp": {"angle_deg": 10.0, "duration": 2.5}, "output": {"plots": False}}, source="t.toml")
    assert problem.options["closed_loop"]["replan_at"] == 1.5
    assert problem.options["closed_loop"]["fit_damping"] is fit_damping
    s = run(problem, tmp_path / "o")
    c = s["closed_loop"]
    rows = {r["configuration"]: r for r in c["rows"]}
    assert set(rows) == {"feedforward", "pd", "lqg", "collocated", "lqg_replan"}
    a = c["adaptive"]
    assert a["identified_tip_mass_kg"] == pytest.approx(1.0, rel=1e-2)
    assert a["identified_rigidity_factor"] == pytest.approx(0.9, rel=1e-2)
    assert a["fit_damping"] is fit_damping and a["second_weights"] == second
    if fit_damping:
        assert a["identified_damping_ratio"] == pytest.approx(zeta, rel=1e-2)
        assert 0.0 < a["identification_std"]["damping_ratio"] < 1e-3
    else:
        assert a["identified_damping_ratio"] == 0.0 and a["identification_std"]["damping_ratio"] is None
    assert a["replan_status"] == "success" and a["replan_at_s"] == pytest.approx(1.5)
    assert a["improvement"] == pytest.approx(rows["feedforward"]["residual_tip"] / rows["lqg_replan"]["residual_tip"])
    assert rows["lqg_replan"]["peak_torque"] <= 10.0
    header = (tmp_path / "o" / "closed_loop.csv").read_text().splitlines()[0]
    assert "lqg_replan_tip_m" in header
    written = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert written["closed_loop"]["adaptive"]["identification_status"] == "success"
    from armocp.cli.printing import PRINTERS as _PRINTERS
    _PRINTERS["closed_loop"](s, tmp_path / "o")
    ratio = a["improvement"]
    printed = capsys.readouterr().out
    assert f"identify + re-plan leaves {max(ratio, 1 / ratio):.3g} times {'less' if ratio >= 1 else 'MORE'} tip " \
        "vibration than the feedforward alone" in printed
    second = a["second_loop_spillover_plant"]              # the second phase's own analysis, on every mode it can move
    assert second["modes"] == c["loop_spillover_plant"]["modes"] and a["second_controller_status"] == "stable"
    assert f"On modes 1-{second['modes'][-1]} the second phase is {'stable' if second['stable'] else 'UNSTABLE'}." \
        in printed


@pytest.mark.slow
def test_a_loop_unstable_on_the_true_plant_says_feedback_made_it_worse_and_exits_1(tmp_path, capsys):
    """One design mode, the default plant of three: the second mode, which the design lacks, goes unstable (the rows
    compared over 0.1-0.3 s after the end: the loop's tip is already a million times the feedforward's there)."""
    from armocp import cli
    f = tmp_path / "unstable.toml"
    f.write_text('[problem]\ntask = "closed_loop"\n[model]\nmodes = [1]\n[ocp]\nangle_deg = 10.0\nduration = 2.5\n'
                 '[closed_loop]\nseed = 1\ndelay = 0.1\nwindow = 0.2\n[output]\nplots = false\n')
    assert cli.main(["run", str(f), "--out", str(tmp_path / "out")]) == cli.EXIT_NOT_SOLVED
    printed = capsys.readouterr().out
    c = json.loads((tmp_path / "out" / "summary.json").read_text())["closed_loop"]
    assert c["loop"]["stable"] is False and c["improvement"] < 1e-3
    assert "UNSTABLE" in printed and "times MORE tip vibration than the feedforward alone (the loop is unstable on the " \
        "true plant)" in printed and "times less" not in printed


@pytest.mark.parametrize("zeta", [-0.01, 1.0, "0.1", math.nan])
def test_the_plants_damping_ratio_is_checked_and_defaults_to_the_designs(zeta):
    with pytest.raises(ProblemError, match="closed_loop.plant.damping_ratio"):
        parse_problem(doc(plant={"damping_ratio": zeta}), source="cl.toml")
    assert parse_problem(doc(plant={"damping_ratio": 0.01}), source="cl.toml").options["closed_loop"]["plant"][
        "params"].damping_ratio == 0.01
    damped = {**doc(), "parameters": {"preset": "paper", "damping_ratio": 0.003}}
    assert parse_problem(damped, source="cl.toml").options["closed_loop"]["plant"]["params"].damping_ratio == 0.003


def test_a_loop_that_grows_only_in_modes_the_plant_leaves_out_is_reported_and_exits_1(tmp_path, capsys):
    """One design mode, a one-mode plant: the loop is stable on it, but on modes 1-10 (every mode the 5 ms loop
    can move) the third arm mode (192 rad/s) grows; the summary, the printed table and the exit code say so."""
    from armocp import cli
    f = tmp_path / "spill.toml"
    f.write_text('[problem]\nname = "spill"\ntask = "closed_loop"\n[model]\nmodes = [1]\n[ocp]\nangle_deg = 10.0\n'
                 'duration = 2.5\n[closed_loop]\ndelay = 0.1\nwindow = 0.2\n[closed_loop.plant]\nmodes = [1]\n')
    assert cli.main(["run", str(f), "--out", str(tmp_path / "out")]) == cli.EXIT_NOT_SOLVED
    printed = capsys.readouterr().out
    check_bundled_run(f, tmp_path / "out")          # the task's files (its plot too) and only the task's sections
    c = json.loads((tmp_path / "out" / "summary.json").read_text())["closed_loop"]
    sp = c["loop_spillover_plant"]
    assert c["loop"]["stable"] and not sp["stable"] and sp["modes"] == list(range(1, 11))
    # what the summary writes of every run (the bundled problem closed_loop's: benchmarks/bundled_problems.py)
    assert c["status"] == "done" and c["controller_status"] == "stable"
    assert c["units"]["residual_tip"] == "m" and c["noise_std"] == {"hub_angle": 1e-6, "root_moment": 1e-3}
    assert c["noise_std_units"] == {"hub_angle": "rad", "root_moment": "N m"}
    assert c["pd"]["encoder_noise_std_rad"] == 1e-6                  # the PD row reads the same encoder
    assert math.isfinite(c["loop"]["phase_margin_deg"])
    rows = {r["configuration"]: r for r in c["rows"]}
    assert set(rows) == {"feedforward", "pd", "lqg", "collocated"}
    assert c["improvement"] == pytest.approx(rows["feedforward"]["residual_tip"] / rows["lqg"]["residual_tip"])
    col = c["collocated"]                            # the collocated loop analysed on the same modes
    assert col["loop_spillover_plant"]["modes"] == sp["modes"]
    assert col["improvement"] == pytest.approx(rows["feedforward"]["residual_tip"] / rows["collocated"]["residual_tip"])
    assert abs(sp["largest_pole_open_loop_frequency_rad_s"] - 192.4) < 1.0 and sp["growth_rate_per_s"] > 1.0
    assert "on modes 1-10" in printed and "UNSTABLE: the mode at 192.4 rad/s grows" in printed
    assert "on modes 1-10 the loop is unstable" in printed


@pytest.mark.parametrize("table, message", [
    ({"plant": {"rigidity_factr": 0.8}}, "closed_loop.plant.rigidity_factr: unknown key (did you mean 'rigidity_factor'?)"),
    ({"disturbance": {"amplitud": 1.0, "start": 1.0, "duration": 0.1}}, "unknown amplitud (did you mean 'amplitude'?)"),
])
def test_a_misspelt_key_of_a_closed_loop_sub_table_gets_the_closest_key(table, message):
    with pytest.raises(ProblemError) as info:
        parse_problem(doc(**table), source="cl.toml")
    assert message in str(info.value)


@pytest.mark.parametrize("name", ["default", "damping_first"])
def test_the_files_weights_are_the_controllers_design_weights(tmp_path, monkeypatch, name):
    """[closed_loop] weights = "damping_first" designs the tracking controller with DAMPING_FIRST's weights, the
    default with design_tracking_controller's own; the controller so designed is stable on its model."""
    import armocp.closed_loop
    from armocp.closed_loop import DAMPING_FIRST, design_tracking_controller, loop_analysis
    from armocp.tasks import run

    seen = []

    class Stop(Exception):
        pass

    def capture(model, **kwargs):
        seen.append((model, kwargs))
        raise Stop

    monkeypatch.setattr(armocp.closed_loop, "design_tracking_controller", capture)
    with pytest.raises(Stop):
        run(parse_problem(doc(weights=name)), tmp_path / "o")
    model, kwargs = seen[0]
    weights = {k: v for k, v in kwargs.items() if k not in ("sample_time", "sensors", "noise_std")}
    assert weights == (dict(DAMPING_FIRST) if name == "damping_first" else {})
    monkeypatch.undo()
    assert loop_analysis(design_tracking_controller(model, **kwargs), model).stable
