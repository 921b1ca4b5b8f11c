"""Robust designs over a range of an uncertain parameter (RestToRest.robust_ranges, armocp.ocp.ranges)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import armocp
from armocp.errors import InvalidArgument, InvalidType
from armocp.ocp import RangeCheck, RestToRest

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
