"""Robust designs over a range of an uncertain parameter (RestToRest.robust_ranges, armocp.ocp.ranges)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import armocp
from armocp.errors import InvalidArgument, InvalidType
from armocp.ocp import Collocation, RangeCheck, RestToRest, SingleShooting, solve_rest_to_rest
from armocp.report import replay
from armocp.signals import residual_amplitude

ANGLE, DURATION = math.radians(22.5), 5.0


@pytest.fixture(scope="module")
def model() -> armocp.ArmModel:
    return armocp.ArmModel(armocp.ArmParameters.paper(), modes=(1,))


@pytest.mark.parametrize(("ranges", "words"), [
    ({"rigidity": (1.2, 0.8)}, "reversed"),
    ({"rigidity": ()}, "not a range"),
    ({"rigidity": (0.0, 1.2)}, "out of range"),
    ({"rigidity": (0.9, float("nan"))}, "not finite"),
    ({"tip_mass": (-1.0, 2.0)}, "out of range"),
    ({"rigidity": (1.1, 1.3)}, "does not hold the design model's value 1"),
    ({"stiffness": (0.8, 1.2)}, "unknown parameter 'stiffness'"),
    ({"setting_angle": (0.0, 2.0)}, "out of range"),
    ({"damping": (0.0, 1.0)}, "out of range"),
])
def test_bad_ranges_are_refused_naming_the_key(model, ranges, words):
    with pytest.raises(InvalidArgument, match="robust_ranges") as err:
        RestToRest(model, ANGLE, DURATION, robust_ranges=ranges)
    assert words in str(err.value)


def test_a_base_stiffness_range_needs_a_compliant_base():
    rigid = armocp.ArmModel(armocp.ArmParameters.paper(S1=math.inf, S2=math.inf), modes=(1,))
    with pytest.raises(InvalidArgument, match="rigid base"):
        RestToRest(rigid, ANGLE, DURATION, robust_ranges={"base_stiffness": (0.5, 2.0)})


def test_ranges_must_be_a_mapping(model):
    with pytest.raises(InvalidType, match="robust_ranges"):
        RestToRest(model, ANGLE, DURATION, robust_ranges=[("rigidity", (0.8, 1.2))])


def test_range_model_changes_the_parameter_and_keeps_the_rest(model):
    pr = RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (0.8, 1.2), "tip_mass": (0, 12)})
    assert pr.robust_ranges == {"rigidity": (0.8, 1.2), "tip_mass": (0.0, 12.0)}
    m = pr.range_model({"rigidity": 0.9, "tip_mass": 3.0})
    assert m.params == model.params.with_rigidity_error(0.9).replace(tip_mass=3.0)
    assert m.params.K_X == pytest.approx(model.params.K_X, rel=1e-12)      # the physical base stiffness kept
    assert m.modes == model.modes and m.nodes == model.nodes
    assert pr.range_model({"rigidity": 0.9, "tip_mass": 3.0}) is m
    assert pr.range_model({"rigidity": 1.0}) is model
    with pytest.raises(InvalidArgument, match="point"):
        pr.range_model({"rigidity": 1.3})
    with pytest.raises(InvalidArgument, match="'damping'"):
        pr.range_model({"damping": 0.01})


def test_range_grid_spans_the_box_first_key_slowest(model):
    pr = RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (0.8, 1.2), "tip_mass": (0, 12)})
    grid = pr.range_grid()
    assert len(grid) == 121
    assert grid[0] == {"rigidity": 0.8, "tip_mass": 0.0} and grid[-1] == {"rigidity": 1.2, "tip_mass": 12.0}
    assert grid[1]["rigidity"] == 0.8 and grid[11]["rigidity"] == pytest.approx(0.84)
    one = RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (1.0, 1.0)})
    assert one.range_grid() == [{"rigidity": 1.0}]
    assert len(RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (0.8, 1.2)}).range_grid()) == 41


def test_range_check_reports_the_max_of_its_grid():
    pts = np.linspace(0.8, 1.2, 5)[:, None]
    chk = RangeCheck.from_residuals(("rigidity",), pts, np.array([1e-7, 3e-7, 0.0, 2e-7, 1e-7]),
                                    np.array([1e-7, 2e-7, 1e-9, 9e-7, np.nan]), 1e-6, pts[[0, -1]])
    assert chk.worst == 9e-7 and chk.worst_point == {"rigidity": pytest.approx(1.1)} and chk.met
    assert chk.worst_design == 3e-7 and chk.worst_richer == 9e-7


@pytest.fixture(scope="module")
def ei_design(model):
    """One mode, EI within +- 20 %, checked on five points (the design's own grid aside)."""
    pr = RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (0.8, 1.2)})
    return pr, solve_rest_to_rest(pr, range_points=5, richer_modes=0)


def test_a_range_design_holds_its_bar_on_its_grid(ei_design):
    pr, res = ei_design
    chk = res.range_check
    assert res.status == "solved" and chk.met
    assert chk.points[:, 0] == pytest.approx(np.linspace(0.8, 1.2, 5))
    assert chk.worst == np.max(chk.residual) <= pr.range_tolerance
    assert chk.worst_point == {"rigidity": float(chk.points[np.argmax(chk.residual), 0])}
    assert res.stats["range_rounds"] and res.stats["range_rounds"][-1][1] <= pr.range_tolerance


def test_the_grid_check_agrees_with_an_independent_replay(ei_design):
    """Each grid point's residual (the manoeuvre simulated, the coast by the linearised arm) against a replay of
    the whole coast by armocp.report.replay at the same point."""
    pr, res = ei_design
    chk = res.range_check
    i = 1                                              # EI x 0.9, not a point the design was solved on
    m = pr.range_model({"rigidity": float(chk.points[i, 0])})
    traj = replay(m, res.torque, DURATION, coast=5.0)
    direct = residual_amplitude(traj.t, traj.tip_deflection, DURATION)
    assert chk.residual[i] == pytest.approx(direct, rel=1e-3, abs=1e-10)
    # and at the design model's value, the result's own verification
    j = int(np.argmin(np.abs(chk.points[:, 0] - 1.0)))
    assert chk.residual[j] == pytest.approx(res.verification.residual_tip_amplitude, rel=1e-3, abs=1e-10)


def test_the_range_check_tolerance_holds_the_residual_to_a_thousandth_of_the_bar(ei_design, monkeypatch):
    """The check grid's simulations run at CHECK_RTOL (looser than the verification's 1e-10): on the design's own
    torque, on the design modes and with a richer mode, its residuals are those of rtol 1e-11 to 1e-3 of the
    bar (measured on the five-mode EI +- 20 % design: 1.2e-10 m, 1.2e-4 of it)."""
    from armocp.ocp import check_range, ranges
    pr, res = ei_design
    assert ranges.CHECK_RTOL > 1e-11
    coarse = check_range(pr, res.torque, points=3, richer_modes=1)
    monkeypatch.setattr(ranges, "CHECK_RTOL", 1e-11)
    monkeypatch.setattr(ranges, "CHECK_ATOL", 1e-14)
    fine = check_range(pr, res.torque, points=3, richer_modes=1)
    assert np.abs(coarse.residual - fine.residual).max() <= 1e-3 * pr.range_tolerance
    assert np.abs(coarse.residual_richer - fine.residual_richer).max() <= 1e-3 * pr.range_tolerance
    assert fine.residual.max() > 1e-2 * pr.range_tolerance       # residuals the comparison can tell apart


def test_a_range_of_zero_width_is_the_nominal_design(model):
    """A range that is one point: the design model alone, as single shooting solves it."""
    pr = RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (1.0, 1.0)})
    res = solve_rest_to_rest(pr, richer_modes=0)
    nominal = solve_rest_to_rest(RestToRest(model, ANGLE, DURATION), SingleShooting(linear_modes=0), richer_modes=0)
    assert res.status == "solved" and res.range_check.points.shape == (1, 1)
    assert res.range_check.residual[0] < 1e-7 and nominal.verification.residual_tip_amplitude < 1e-7
    # the same torque but for the weight of the residual (1e8 per um^2 here, single shooting's 1e10): within 1 %
    t = np.linspace(0.0, DURATION, 201)
    peak = np.abs(nominal.torque(t)).max()
    assert np.abs(res.torque(t) - nominal.torque(t)).max() <= 1e-2 * peak
    assert res.cost == pytest.approx(nominal.cost, rel=1e-2)


def test_a_range_design_refuses_collocation(model):
    pr = RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (0.9, 1.1)})
    with pytest.raises(InvalidArgument, match="robust_ranges"):
        solve_rest_to_rest(pr, Collocation(20, 3))


def test_range_points_without_a_range_is_refused_not_ignored(model):
    with pytest.raises(InvalidArgument, match=r"range_points=5 is given without a range"):
        solve_rest_to_rest(RestToRest(model, 0.4, 5.0), range_points=5)


@pytest.mark.parametrize("extra", [{"constraints": {"tip_deflection": 0.01}}, {"objective": {"vibration": 1.0}},
                                   {"zero_end_torque": False}])
def test_a_range_design_refuses_what_it_does_not_take(model, extra):
    with pytest.raises(InvalidArgument, match="robust_ranges"):
        RestToRest(model, ANGLE, DURATION, robust_ranges={"rigidity": (0.9, 1.1)}, **extra)


def test_zvdd_cancels_its_frequency_to_third_order():
    """The undamped residual |sum A_i exp(i w t_i)| of ZVDD vanishes at its frequency with two derivatives: it
    grows as the cube of the frequency error (ZVD's as the square)."""
    from armocp.shaping import zvd, zvdd

    w = 20.0

    def residual(shaper, ratio: float) -> float:
        A, t = shaper(w)
        return abs(np.sum(A * np.exp(1j * ratio * w * t)))

    A, t = zvdd(w)
    assert A.sum() == pytest.approx(1.0) and t[0] == 0.0 and residual(zvdd, 1.0) < 1e-12
    assert residual(zvdd, 1.02) / residual(zvdd, 1.01) == pytest.approx(8.0, rel=0.05)
    assert residual(zvd, 1.02) / residual(zvd, 1.01) == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize(("ranges", "points", "extra"), [({"rigidity": (0.85, 1.15)}, 3, 1), ({"tip_mass": (0.0, 12.0)}, 3, 1),
                                                       ({"rigidity": (0.9, 1.1), "base_stiffness": (0.5, 2.0)}, 2, 0)],
                         ids=["rigidity", "tip_mass", "box"])
def test_the_parametric_check_gives_the_per_point_models_residuals(ranges, points, extra):
    """The check grid by one parametric model (armocp.parametric) against a model built and simulated per point:
    the same residuals to 1e-6 of each (CVODES at rtol 1e-10 both ways; measured 5e-8). Over a range of the tip
    mass the design model keeps the design model's cantilever modes at every point and the richer model takes each
    point's payload's own modes (basis='payload' of the parametric model)."""
    from armocp.ocp.ranges import _Family, _grid_residuals

    model = armocp.ArmModel(armocp.ArmParameters.paper(), modes=(1, 2))
    duration = 2.0
    torque = armocp.cycloidal_torque(model, angle=ANGLE, duration=duration)
    pr = RestToRest(model, ANGLE, duration, robust_ranges=ranges)
    design, rich = _Family(pr, 0), _Family(pr, extra) if extra else None
    assert design.param is not None and design.param.basis == "model"
    assert rich is None or rich.param.basis == ("payload" if "tip_mass" in ranges else "model")
    new = _grid_residuals(pr, torque, design, rich, points=points, coast=duration)
    old = _grid_residuals(pr, torque, _Family(pr, 0, parametric=False),
                          _Family(pr, extra, parametric=False) if extra else None, points=points, coast=duration)
    for a, b in zip(new[:2] if extra else new[:1], old[:2] if extra else old[:1]):
        assert np.all(b > 1e-6) and np.max(np.abs(a - b) / b) <= 1e-6
