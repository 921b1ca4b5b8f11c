"""Identification from a recording (armocp.identification): the fit recovers a simulated truth within its intervals,
every bad recording is refused naming what and where, and the command line's round trip recording -> identified
problem file -> re-design."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

import armocp
from armocp.cli.app import main
from armocp.closed_loop import simulate_closed_loop
from armocp.errors import InvalidArgument
from armocp.identification import Recording, identify, read_recording

#: a rigid base and one mode keep the simulations short; the truth is the fit model's structure at other values
NOMINAL = armocp.ArmParameters.paper(S1=math.inf, S2=math.inf)
TRUTH = NOMINAL.with_rigidity_error(0.9).replace(tip_mass=3.0)
SIGMA = {"hub_angle": 1e-6, "root_moment": 1e-3}
TS, T_FINAL = 0.01, 3.0


@pytest.fixture(scope="module")
def run():
    plant = armocp.ArmModel(TRUTH, (1,))
    torque = armocp.cycloidal_torque(plant, math.radians(22.5), 2.0)
    return simulate_closed_loop(plant, torque, T_FINAL, sample_time=TS, noise=False)


def _noisy(run, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {k: run.measurements[k] + s * rng.standard_normal(run.t.size) for k, s in SIGMA.items()}


def _csv(path, columns: dict[str, np.ndarray], units: dict[str, str]) -> None:
    names = list(columns)
    rows = np.column_stack([columns[k] for k in names])
    header = ",".join(f"{k} [{units[k]}]" for k in names)
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.17g")


UNITS = {"t": "s", "torque": "N m", "hub_angle": "rad", "root_moment": "N m", "tip_deflection": "m", "base_X": "m",
         "strain": "-"}


def test_fit_recovers_the_truth_within_its_intervals(run):
    rec = Recording.from_arrays(run.t, run.torque, _noisy(run, 0), noise=SIGMA)
    # the truth is the fit model's own structure (one mode): no truncation to measure
    fit = identify(armocp.ArmModel(NOMINAL, (1,)), rec, ("rigidity", "tip_mass"), truncation_modes=0)
    assert fit.status == "success", fit.message
    truth = np.array([0.9, 3.0])
    # one seed: the truth within 3 standard deviations (a 95 % interval misses one seed in twenty by definition;
    # benchmarks/bench_identify.py counts the 95 % coverage over twenty seeds)
    assert np.all(np.abs(fit.values - truth) <= 3.0 * fit.std), (fit.values, fit.std)
    lo, hi = fit.intervals.T
    np.testing.assert_allclose(hi - lo, 2 * 1.959963984540054 * fit.std)
    # the intervals are the noise's: a thousandth of the value here, and the residuals down to the noise
    assert np.all(fit.std < 1e-3 * truth)
    assert all(0.8 < r < 1.2 for r in fit.rms.values()), fit.rms
    assert "larger than the noise" not in fit.message
    assert fit.parameters.tip_mass == pytest.approx(fit.value("tip_mass"))
    assert fit.parameters.flexural_rigidity == pytest.approx(fit.value("rigidity") * NOMINAL.flexural_rigidity)


@pytest.mark.slow
def test_the_windows_from_a_far_start_end_at_the_minimum_a_start_at_the_truth_reaches():
    """A recording long enough for every window (651 samples: windows of 40, 81, 162 samples, then all 651): the fit
    of the payload from none (3 kg the truth), whose earlier windows end at a step of up to WINDOW_TOLERANCE of their
    standard deviations, converges where the fit started at the truth does, to a few hundredths of a standard
    deviation (each converged to STEP_TOLERANCE, 0.01)."""
    from armocp.identification.fit import STEP_TOLERANCE

    plant = armocp.ArmModel(TRUTH, (1,))
    run4 = simulate_closed_loop(plant, armocp.cycloidal_torque(plant, math.radians(22.5), 2.0), 2.6,
                                sample_time=0.004, noise=False)
    rec = Recording.from_arrays(run4.t, run4.torque, _noisy(run4, 2), noise=SIGMA)
    model = armocp.ArmModel(NOMINAL.with_rigidity_error(0.9), (1,))
    far = identify(model, rec, ("tip_mass",), truncation_modes=0)
    near = identify(model, rec, ("tip_mass",), truncation_modes=0, initial={"tip_mass": 3.0})
    assert far.status == near.status == "success", (far.message, near.message)
    assert far.iterations > near.iterations                  # the far start did iterate in the windows
    assert abs(far.value("tip_mass") - near.value("tip_mass")) <= 4 * STEP_TOLERANCE * far.std[0], (far.values,
                                                                                                   near.values)


def test_estimated_noise_is_the_noise(run):
    rec = Recording.from_arrays(run.t, run.torque, _noisy(run, 1))           # no noise given: estimated
    fit = identify(armocp.ArmModel(NOMINAL, (1,)), rec, ("rigidity", "tip_mass"), truncation_modes=0)
    assert fit.status == "success", fit.message
    assert all(fit.noise_estimated.values())
    n = run.t.size
    for k, s in SIGMA.items():       # an estimate of a std from n samples is within a few 1/sqrt(2n) of it
        assert abs(fit.noise[k] / s - 1.0) < 4.0 / math.sqrt(2 * n), (k, fit.noise[k])
    assert np.all(np.abs(fit.values - [0.9, 3.0]) <= 3.0 * fit.std), (fit.values, fit.std)


def test_a_parameter_driven_to_its_bound_is_named_with_what_its_interval_means():
    """A fit model 20 % softer than a payload-free arm: only a negative tip mass would stiffen it, so tip_mass runs to
    its bound 0. Converged there, the message says the interval is not a confidence interval at a bound; stopped
    there, that the recording barely determines it (and what to do)."""
    arm = armocp.ArmParameters.paper(S1=math.inf, S2=math.inf)
    plant = armocp.ArmModel(arm, (1,))
    truth = simulate_closed_loop(plant, armocp.cycloidal_torque(plant, math.radians(22.5), 2.0), T_FINAL,
                                 sample_time=TS, noise=False)
    rec = Recording.from_arrays(truth.t, truth.torque, _noisy(truth, 0), noise=SIGMA)
    softer = armocp.ArmModel(arm.with_rigidity_error(0.8).replace(tip_mass=1.0), (1,))
    fit = identify(softer, rec, ("tip_mass",), truncation_modes=0)
    assert fit.status == "success" and fit.value("tip_mass") == 0.0
    assert "tip_mass ran to its bound 0 kg (from 1): its interval is not a confidence interval at a bound" in fit.message
    stopped = identify(softer, rec, ("tip_mass",), truncation_modes=0, max_iterations=1)
    assert stopped.status == "not_converged" and stopped.value("tip_mass") == 0.0
    assert "tip_mass ran to its bound 0 kg (from 1): the recording barely determines it" in stopped.message
    assert "a base stiffness" not in stopped.message                   # that note is for base stiffnesses only


def test_truncation_check_measures_the_fit_models_truncation():
    """A plant of modes 1-2 fitted on mode 1 (the hub angle, its noise 1e-4 rad): the one-mode answer is biased far
    beyond its noise interval; the truncation check (modes 1-2, the plant's own structure) removes nine tenths of
    that bias and its interval holds the truth; the move is the truncation term, and the covariance is the
    noise's plus its outer product."""
    truth = NOMINAL.with_rigidity_error(0.9)
    plant = armocp.ArmModel(truth, (1, 2))
    torque = armocp.cycloidal_torque(armocp.ArmModel(truth, (1,)), math.radians(22.5), 2.0)
    run2 = simulate_closed_loop(plant, torque, T_FINAL, sample_time=TS, noise=False)
    rng = np.random.default_rng(3)
    rec = Recording.from_arrays(run2.t, run2.torque, {"hub_angle": run2.measurements["hub_angle"]
                                                      + 1e-4 * rng.standard_normal(run2.t.size)},
                                noise={"hub_angle": 1e-4})
    fit = identify(armocp.ArmModel(NOMINAL, (1,)), rec, ("rigidity",), truncation_modes=1, aliased_modes=False,
                   max_iterations=60)
    assert fit.status == "success", fit.message
    assert fit.truncation_model_modes == (1, 2)
    bias = abs(fit.fit_model_values[0] - 0.9)
    assert bias > 10.0 * fit.std_noise[0]                                        # the one-mode answer: biased
    assert abs(fit.value("rigidity") - 0.9) < 0.1 * bias                         # the check removes most of it
    lo, hi = fit.intervals[0]
    assert lo <= 0.9 <= hi
    np.testing.assert_allclose(fit.truncation, fit.values - fit.fit_model_values, rtol=0, atol=1e-15)
    np.testing.assert_allclose(fit.covariance, fit.covariance_noise + np.outer(fit.truncation, fit.truncation),
                               rtol=1e-12)


def test_redesign_problem_holds_the_fitted_damping_interval():
    """The re-design's robust models: the fitted damping ratio -+ max(2 %, 3 std), the design model's modes."""
    from armocp.identification import DAMPING_MARGIN, DAMPING_STDS, redesign_problem
    from armocp.identification.fit import IdentificationResult

    p = NOMINAL.replace(damping_ratio=0.005)
    names = ("rigidity", "damping_ratio")
    for std, half in ((1e-6, DAMPING_MARGIN * 0.005), (1e-4, DAMPING_STDS * 1e-4)):
        fit = IdentificationResult(
            names=names, units=("-", "-"), values=np.array([1.0, 0.005]), std=np.array([1e-5, std]),
            intervals=np.zeros((2, 2)), covariance=np.eye(2), initial=np.zeros(2), parameters=p,
            model=armocp.ArmModel(p, (1,)), noise={}, noise_estimated={}, residuals={}, fitted={}, rms={},
            t=np.zeros(1), status="success", message="", iterations=1, evaluations=1, wall_time=0.0, cpu_time=0.0,
            source="test")
        pr = redesign_problem(fit, 0.4, 5.0, modes=(1, 2))
        assert pr.model.modes == (1, 2) and pr.model.params.damping_ratio == 0.005
        assert [m.params.damping_ratio for m in pr.robust_models] == pytest.approx([0.005 - half, 0.005 + half],
                                                                                   rel=1e-12)
        assert all(m.modes == (1, 2) for m in pr.robust_models)
    assert redesign_problem(fit, 0.4, 5.0, robust=False).robust_models == ()


def test_the_identified_problem_file_holds_the_redesigns_damping_ratios(tmp_path):
    """identified.toml as the identify task writes it: [robust] damping_ratios are redesign_problem's robust models'
    (a problem file's extra models at those ratios, the rest of the fitted arm kept); an undamped fit writes none."""
    from armocp.identification import redesign_problem, robust_damping_ratios
    from armocp.identification.fit import IdentificationResult
    from armocp.problems import load_problem

    def result(zeta: float) -> IdentificationResult:
        p = NOMINAL.replace(damping_ratio=zeta)
        return IdentificationResult(
            names=("rigidity", "damping_ratio"), units=("-", "-"), values=np.array([1.0, zeta]),
            std=np.array([1e-5, 1e-4]), intervals=np.zeros((2, 2)), covariance=np.eye(2), initial=np.zeros(2),
            parameters=p, model=armocp.ArmModel(p, (1,)), noise={}, noise_estimated={}, residuals={}, fitted={},
            rms={}, t=np.zeros(1), status="success", message="", iterations=1, evaluations=1, wall_time=0.0,
            cpu_time=0.0, source="test")

    fit = result(0.005)
    ratios = robust_damping_ratios(fit)
    assert ratios == pytest.approx([0.005 - 3e-4, 0.005 + 3e-4], rel=1e-12)
    path = fit.write_problem(tmp_path / "identified.toml", robust={"damping_ratios": list(ratios)})
    extra = load_problem(path).options["robust"]["variants"]
    assert [(key, value) for key, value, _ in extra] == [("damping_ratio", ratios[0]), ("damping_ratio", ratios[1])]
    assert [v.replace(damping_ratio=0.005) for _, _, v in extra] == [NOMINAL.replace(damping_ratio=0.005)] * 2
    assert [m.params.damping_ratio for m in redesign_problem(fit, 0.4, 5.0).robust_models] == list(ratios)
    assert robust_damping_ratios(result(0.0)) == ()
    bad = tmp_path / "bad.toml"
    bad.write_text(path.read_text().replace(repr(ratios[1]), "1.5"))
    with pytest.raises(armocp.errors.InvalidArgument, match=r"robust\.damping_ratios\[1\]"):
        load_problem(bad)


# ------------------------------------------------------------------ bad recordings
def _good(n: int = 50) -> dict[str, np.ndarray]:
    t = np.arange(n) * TS
    return {"t": t, "torque": np.sin(t), "hub_angle": 0.1 * t**2}


@pytest.mark.parametrize("change, match", [
    (lambda c: c["t"].__setitem__(7, c["t"][5]), r"t is out of order at row 8"),
    (lambda c: c["t"].__setitem__(7, c["t"][6]), r"t is repeated at row 8"),
    (lambda c: c["hub_angle"].__setitem__(9, np.nan), r"hub_angle is nan at row 10 \(t = 0.09 s\)"),
    (lambda c: c["torque"].__setitem__(3, np.inf), r"torque is inf at row 4"),
])
def test_bad_values_are_refused(tmp_path, change, match):
    c = _good()
    change(c)
    if "torque" in match:          # an empty torque cell is "not logged"; inf is a bad value
        with pytest.raises(InvalidArgument, match=match):
            Recording.from_arrays(c["t"], c["torque"], {"hub_angle": c["hub_angle"]})
        return
    path = tmp_path / "rec.csv"
    _csv(path, c, UNITS)
    with pytest.raises(InvalidArgument, match=match) as err:
        read_recording(path)
    assert str(path) in str(err.value)


def test_unknown_column_is_refused(tmp_path):
    c = {**_good(), "strain": np.zeros(50)}
    path = tmp_path / "rec.csv"
    _csv(path, c, UNITS)
    with pytest.raises(InvalidArgument, match=r"column 'strain' is no output of the model.*allowed: t \[s\], torque"):
        read_recording(path)


def test_base_column_on_a_rigid_base_is_refused(tmp_path):
    c = {**_good(), "base_X": np.zeros(50)}
    path = tmp_path / "rec.csv"
    _csv(path, c, UNITS)
    rec = read_recording(path)                     # a compliant base could have it
    with pytest.raises(InvalidArgument, match=r"column 'base_X' is no output of a model on a rigid base"):
        identify(armocp.ArmModel(NOMINAL, (1,)), rec, ("rigidity",))


def test_too_few_samples_for_the_parameters_is_refused():
    c = _good(25)
    rec = Recording.from_arrays(c["t"], c["torque"], {"hub_angle": c["hub_angle"]})
    with pytest.raises(InvalidArgument, match=r"25 samples for 3 parameter\(s\).*at least 30"):
        identify(armocp.ArmModel(NOMINAL, (1,)), rec, ("rigidity", "tip_mass", "damping_ratio"))


def test_torque_sampled_coarser_than_the_outputs_is_refused(tmp_path):
    c = _good()
    torque = c["torque"].copy()
    torque[np.arange(50) % 4 != 0] = np.nan        # logged at every fourth row: held over four samples
    path = tmp_path / "rec.csv"
    _csv(path, {**c, "torque": torque}, UNITS)
    text = path.read_text().replace("nan", "")
    path.write_text(text)
    with pytest.raises(InvalidArgument, match=r"sampled more coarsely than the outputs: 0.04 s without a torque sample "
                                              r"after t = 0 s, the outputs every 0.01 s"):
        read_recording(path)
    # on its own grid, as coarse: the same refusal; as fine: accepted, and held between its samples
    with pytest.raises(InvalidArgument, match="more coarsely"):
        Recording.from_arrays(c["t"], c["torque"][::4], {"hub_angle": c["hub_angle"]}, torque_t=c["t"][::4])
    rec = Recording.from_arrays(c["t"], c["torque"][::1], {"hub_angle": c["hub_angle"]}, torque_t=c["t"] - 0.005)
    assert rec.torque_at(c["t"][3]) == c["torque"][3]


def test_missing_torque_is_refused(tmp_path):
    c = _good()
    del c["torque"]
    path = tmp_path / "rec.csv"
    _csv(path, c, UNITS)
    with pytest.raises(InvalidArgument, match=r"no column 'torque'"):
        read_recording(path)
    np.savez(tmp_path / "rec.npz", t=c["t"], hub_angle=c["hub_angle"])
    with pytest.raises(InvalidArgument, match=r"no array 'torque'"):
        read_recording(tmp_path / "rec.npz")


def test_npz_reads_noise_and_a_trajectory_csv_reads_as_it_is(tmp_path):
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    traj = armocp.simulate(model, armocp.cycloidal_torque(model, 0.1, 1.0), 1.0)
    traj.save(tmp_path / "trajectory.csv")
    rec = read_recording(tmp_path / "trajectory.csv")
    assert rec.names == model.output_names[:0] + ("hub_angle", "hub_speed", "tip_deflection", "root_moment",
                                                   "base_X", "base_Y")
    assert "q1" in rec.ignored and "energy" in rec.ignored
    np.testing.assert_array_equal(rec.outputs["root_moment"], traj.outputs["root_moment"])
    c = _good()
    np.savez(tmp_path / "rec.npz", **c, noise_hub_angle=2e-6)
    assert read_recording(tmp_path / "rec.npz").noise == {"hub_angle": 2e-6}
    assert read_recording(tmp_path / "rec.npz", noise={"hub_angle": 3e-6}).noise == {"hub_angle": 3e-6}


# ------------------------------------------------------------------ the command line and the task
@pytest.mark.slow
def test_cli_round_trip(run, tmp_path, capsys):
    """recording -> armocp identify -> identified.toml -> armocp run re-designs on the identified arm; the task
    ``identify`` of a problem file gives the same fit."""
    noisy = _noisy(run, 2)
    _csv(tmp_path / "rec.csv", {"t": run.t, "torque": run.torque, **noisy}, UNITS)
    (tmp_path / "arm.toml").write_text('[problem]\ntask = "rest_to_rest"\n[parameters]\nS1 = inf\nS2 = inf\n'
                                       '[model]\nmodes = [1]\n[ocp]\nangle_deg = 22.5\nduration = 2.0\n'
                                       'richer_modes = 1\n')
    out = tmp_path / "fit"
    assert main(["identify", str(tmp_path / "missing.csv"), "--problem", str(tmp_path / "arm.toml"), "--out",
                 str(out)]) == 2
    assert not out.exists()                                  # bad input: nothing written
    assert main(["identify", str(tmp_path / "rec.csv"), "--problem", str(tmp_path / "arm.toml"), "--out",
                 str(out)]) == 0
    report = json.loads((out / "fit_report.json").read_text())
    assert report["status"] == "success"
    for name, truth in (("rigidity", 0.9), ("tip_mass", 3.0)):
        p = report["parameters_fitted"][name]
        assert abs(p["value"] - truth) <= 3.0 * p["std"]
    assert (out / "fit.png").stat().st_size > 0 and (out / "fit_report.txt").exists()
    doc = tomllib.loads((out / "identified.toml").read_text())
    assert doc["problem"]["task"] == "rest_to_rest" and doc["ocp"]["duration"] == 2.0
    fitted = armocp.problems.load_problem(out / "identified.toml").params
    assert fitted.tip_mass == pytest.approx(report["parameters_fitted"]["tip_mass"]["value"], rel=1e-15)
    assert fitted.flexural_rigidity == pytest.approx(
        report["parameters_fitted"]["rigidity"]["value"] * NOMINAL.flexural_rigidity, rel=1e-15)
    assert main(["run", str(out / "identified.toml"), "--out", str(tmp_path / "redesign")]) == 0
    summary = json.loads((tmp_path / "redesign" / "summary.json").read_text())
    assert summary["parameters"]["tip_mass"] == pytest.approx(fitted.tip_mass)
    # the same fit as a task of a problem file (the recording relative to the file)
    (tmp_path / "identify.toml").write_text('[problem]\ntask = "identify"\n[parameters]\nS1 = inf\nS2 = inf\n'
                                            '[identify]\nrecording = "rec.csv"\n[output]\nplots = false\n')
    assert main(["run", str(tmp_path / "identify.toml"), "--out", str(tmp_path / "task")]) == 0
    task = json.loads((tmp_path / "task" / "summary.json").read_text())["identification"]
    assert task["parameters_fitted"]["rigidity"]["value"] == pytest.approx(
        report["parameters_fitted"]["rigidity"]["value"], rel=1e-12)
    capsys.readouterr()


def test_sensitivities_match_a_central_difference_of_simulations():
    """The integrated sensitivities (one CVODES run of x and dx/dtheta) against a central difference of two
    simulations by armocp.simulate of ArmModels at theta +- h, in the payload's own modes and with damping (the
    payload's mode shapes and clamped frequencies moving with tip_mass), and the outputs against armocp.simulate."""
    from armocp.identification.sensitivity import Sensitivities

    nominal = NOMINAL.replace(tip_mass=2.0, damping_ratio=0.01)
    model = armocp.ArmModel(nominal, (1, 2))
    names = ("rigidity", "tip_mass", "damping_ratio")
    sens = Sensitivities(model, names, ("hub_angle", "root_moment"), 1e-9, 1e-11)
    t = np.linspace(0.0, 0.5, 26)
    level = 2.0 * np.sin(6.0 * t[:-1])
    theta = np.array([0.9, 3.0, 0.02])
    Y, dY = sens.evaluate(theta, t, level, np.ones(t.size, dtype=bool), np.zeros(model.n_states))
    from scipy.interpolate import PPoly

    torque = armocp.inputs.PiecewisePolynomialTorque(PPoly(level.reshape(1, -1), t))

    def simulated(values):
        p = nominal.with_rigidity_error(values[0]).replace(tip_mass=values[1], damping_ratio=values[2])
        traj = armocp.simulate(armocp.ArmModel(p, (1, 2)), torque, 0.5, t_eval=t, rtol=1e-11, atol=1e-13,
                               method="cvodes")
        return np.vstack([traj.outputs["hub_angle"], traj.outputs["root_moment"]])

    ref = simulated(theta)
    assert np.max(np.abs(Y - ref) / np.max(np.abs(ref), axis=1, keepdims=True)) < 1e-7
    for j, h in enumerate((1e-4, 1e-3, 1e-4)):
        e = np.zeros(3)
        e[j] = h
        cd = (simulated(theta + e) - simulated(theta - e)) / (2 * h)
        scale = np.max(np.abs(cd), axis=1, keepdims=True)
        assert np.max(np.abs(dY[:, :, j] - cd) / scale) < 1e-4, names[j]


@pytest.mark.parametrize("basis", ["auto", "clamped_free"])
def test_outputs_from_the_linear_map_equal_the_per_sample_function(basis):
    """The outputs and their derivatives from y = C(theta) x + y0(theta) (two matrix products over the samples) equal
    those of the per-sample output function mapped over the samples, to rounding, at random states and
    sensitivities, on a compliant base with a payload moving the payload's own mode shapes (basis "auto") and in
    fixed mode shapes, every output the model has."""
    from armocp.identification.sensitivity import Sensitivities

    nominal = armocp.ArmParameters.paper().replace(tip_mass=2.0)
    model = armocp.ArmModel(nominal, (1, 2), basis=basis)
    names = ("rigidity", "tip_mass", "base_stiffness")
    outputs = ("tip_deflection", "hub_angle", "hub_speed", "base_X", "base_Y", "root_moment")
    sens = Sensitivities(model, names, outputs, 1e-8, 1e-10)
    assert sens._linear is not None
    rng = np.random.default_rng(3)
    theta = np.array([0.9, 3.0, 1.2])
    b0, Db = sens._basis(theta)
    Z = 1e-2 * rng.standard_normal((sens.ns * (1 + sens.k), 9))
    Y, dY = sens._outputs(Z, theta, b0, Db)
    sens._linear = None                                 # the per-sample function, mapped
    Yr, dYr = sens._outputs(Z, theta, b0, Db)
    assert Y.shape == Yr.shape == (6, 9) and dY.shape == dYr.shape == (6, 9, 3)
    np.testing.assert_allclose(Y, Yr, rtol=1e-12, atol=1e-14 * np.max(np.abs(Yr)))
    np.testing.assert_allclose(dY, dYr, rtol=1e-12, atol=1e-14 * np.max(np.abs(dYr)))


def test_the_bounded_step_is_the_box_constrained_least_squares_step():
    """The fit's step with an unknown at its bound that the step pushes past it (a tip mass fitted at 0, correlated
    with EI) is the minimiser of the linearised residuals over the box (scipy's lsq_linear, another route), not the
    full step clipped; without a bound reached it is the full Gauss-Newton step."""
    from scipy.optimize import lsq_linear

    from armocp.identification.fit import _bounded_step

    rng = np.random.default_rng(5)
    J = rng.standard_normal((40, 3)) @ np.array([[1.0, 0.9, 0.0], [0.0, 0.4, 0.3], [0.0, 0.0, 1.0]])
    r = rng.standard_normal(40)
    lo, hi = np.array([0.05, 0.0, 0.0]), np.array([20.0, np.inf, 0.5])
    full = np.linalg.solve(J.T @ J, -(J.T @ r))
    z = np.array([1.0, 0.0, 0.2])                      # the second unknown at its bound 0
    if full[1] > 0:
        r = -r                                          # the full step pushes it below 0
        full = -full
    dz = _bounded_step(J.T @ J, J.T @ r, z, lo, hi)
    ref = lsq_linear(J, -r, bounds=(lo - z, hi - z), tol=1e-14).x
    assert dz[1] == 0.0
    np.testing.assert_allclose(dz, ref, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs((np.clip(z + full, lo, hi) - z) - ref)) > 1e-3     # the clipped full step is not it
    inside = np.array([1.0, 5.0, 0.2])                  # far from every bound: the full step
    np.testing.assert_allclose(_bounded_step(J.T @ J, J.T @ r, inside, lo, hi), full, rtol=1e-12)


def test_plain_simulation_gives_the_sensitivities_outputs():
    """``Sensitivities(derivatives=False)`` (the truncation check's simulation: the state alone) gives the outputs of
    the integration with the sensitivities (the same model, torque and grid) and of armocp.simulate, and no
    derivatives (NaN)."""
    from scipy.interpolate import PPoly

    from armocp.identification.sensitivity import Sensitivities

    nominal = NOMINAL.replace(tip_mass=2.0, damping_ratio=0.01)
    model = armocp.ArmModel(nominal, (1, 2))
    names = ("rigidity", "tip_mass", "damping_ratio")
    t = np.linspace(0.0, 0.5, 26)
    level = 2.0 * np.sin(6.0 * t[:-1])
    theta = np.array([0.9, 3.0, 0.02])
    args = (theta, t, level, np.ones(t.size, dtype=bool), np.zeros(model.n_states))
    Y, dY = Sensitivities(model, names, ("hub_angle", "root_moment"), 1e-11, 1e-13).evaluate(*args)
    Yp, dYp = Sensitivities(model, names, ("hub_angle", "root_moment"), 1e-11, 1e-13, derivatives=False).evaluate(*args)
    assert dYp.shape == dY.shape and np.all(np.isnan(dYp))
    p = nominal.with_rigidity_error(0.9).replace(tip_mass=3.0, damping_ratio=0.02)
    traj = armocp.simulate(armocp.ArmModel(p, (1, 2)), armocp.inputs.PiecewisePolynomialTorque(
        PPoly(level.reshape(1, -1), t)), 0.5, t_eval=t, rtol=1e-11, atol=1e-13, method="cvodes")
    ref = np.vstack([traj.outputs["hub_angle"], traj.outputs["root_moment"]])
    size = np.max(np.abs(ref), axis=1, keepdims=True)
    assert np.max(np.abs(Yp - Y) / size) < 1e-7
    assert np.max(np.abs(Yp - ref) / size) < 1e-7


def test_the_truncation_checks_modes_reach_past_the_sampling_frequency():
    """The check's model (``aliased_modes``): the fit model's modes, ``truncation_modes`` more, then the next ones up to
    the first whose clamped frequency at the fitted values (ArmModel.natural_frequencies, the payload's own) exceeds
    the sampling frequency 2 pi / h; without the rule (h inf) the extra ones alone; at most ALIAS_MODES above."""
    from armocp.identification.fit import ALIAS_MODES, _check_modes

    fitted = NOMINAL.replace(tip_mass=3.0)
    model = armocp.ArmModel(NOMINAL, (1, 2))
    h = 0.01
    modes = _check_modes(model, fitted, 1, h)
    assert modes == tuple(range(1, len(modes) + 1)) and len(modes) > 3
    freqs = armocp.ArmModel(fitted, modes).natural_frequencies
    assert freqs[-1] > 2.0 * math.pi / h >= freqs[-2]
    assert _check_modes(model, fitted, 1, math.inf) == (1, 2, 3)
    assert _check_modes(model, fitted, 1, 1e-5) == tuple(range(1, 2 + ALIAS_MODES + 1))


def test_the_checks_held_simulation_is_armocp_simulate():
    """The truncation check's plain simulation (``_held_outputs``: an ArmModel at the fitted values, the torque held
    on the recording's grid, one integrator in scaled time) gives the outputs of armocp.simulate with the same held
    torque, on a grid whose torque is sampled twice as finely as the outputs."""
    from scipy.interpolate import PPoly

    from armocp.identification.fit import _Fit, _held_outputs

    p = NOMINAL.replace(tip_mass=2.0, damping_ratio=0.01)
    model = armocp.ArmModel(p, (1, 2, 3))
    t = np.linspace(0.0, 0.5, 26)
    tau = np.linspace(0.0, 0.5, 51)[:-1]
    level = 2.0 * np.sin(6.0 * tau)
    rec = Recording.from_arrays(t, level, {"hub_angle": np.zeros(t.size), "root_moment": np.zeros(t.size)},
                                torque_t=tau)
    fit = _Fit(model, rec, ("rigidity",), np.zeros(model.n_states), 1e-8, 1e-10, math.inf, derivatives=False)
    Y = _held_outputs(model, fit, np.zeros(model.n_states), 1e-11, 1e-13)
    traj = armocp.simulate(model, armocp.inputs.PiecewisePolynomialTorque(PPoly(level.reshape(1, -1),
                                                                                np.append(tau, 0.5))),
                           0.5, t_eval=t, rtol=1e-11, atol=1e-13, method="cvodes")
    ref = np.vstack([traj.outputs["hub_angle"], traj.outputs["root_moment"]])
    size = np.max(np.abs(ref), axis=1, keepdims=True)
    assert Y.shape == ref.shape
    assert np.max(np.abs(Y - ref) / size) < 1e-7
