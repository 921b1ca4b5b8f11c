"""A fast subset of the problem matrix of benchmarks/ocp_matrix.py (the whole matrix: python benchmarks/ocp_matrix.py)."""

import importlib.util
import math
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("ocp_matrix", Path(__file__).parents[1] / "benchmarks" / "ocp_matrix.py")
matrix = importlib.util.module_from_spec(_spec)
sys.modules["ocp_matrix"] = matrix              # dataclasses look the module up while the class is made
_spec.loader.exec_module(matrix)

FAST = ("paper, 1 mode", "S1 1e4, S2 1e5, 2 modes", "5 deg in 1 s", "infeasible: |T| <= 1 N m",
        "infeasible: 90 deg in 1 s, |T| <= 50 N m", "infeasible: 3.76 s at |T| <= 5 N m (bang-bang 3.75 s)")


def test_the_matrix_is_what_the_issue_asks_for():
    cases = matrix.CASES
    assert len(cases) >= 40
    assert min(c.angle_deg for c in cases) <= 5 and max(c.angle_deg for c in cases) >= 180
    assert min(c.duration for c in cases) <= 1 and max(c.duration for c in cases) >= 10
    assert {0.0, 90.0} <= {c.setting_angle_deg for c in cases}
    assert any(math.isinf(c.S1) for c in cases) and any(c.S1 == 100.0 for c in cases)
    assert any(c.S1 != c.S2 for c in cases)
    assert {len(c.modes) for c in cases} >= {1, 2, 3, 4, 5}
    assert any(math.isfinite(c.torque_bound) for c in cases) and any(c.expect == "infeasible" for c in cases)


@pytest.mark.parametrize("name", FAST)
def test_a_matrix_case_is_solved_and_verified_or_says_why_not(name):
    case = next(c for c in matrix.CASES if c.name == name)
    row = matrix.run(case)
    assert row["ok"], row
    assert row["wall"] <= case.max_time + 60.0          # iterations stop at max_time; verification runs after
    if case.expect != "solved":
        assert "not possible within |T|" in row["message"]


@pytest.mark.slow
def test_a_half_turn_goes_on_linearised_along_its_trajectory_and_is_never_solved_above_the_bar():
    """180 deg in 5 s: the linearisation at rest predicts a half turn badly and single shooting's iterations
    on it stalled near 1 um, wherever rounding left them (3e-7 m, 8.6e-7 m, 1.16e-6 m in runs that differed
    only in the last digits). Now they go on linearised along the best iterate's trajectory, and the result
    says so. Whatever the digits: solved means within the bar on the richer model, anything else is
    not_converged with its cause named. Never "solved" above the bar."""
    row = matrix.run(next(c for c in matrix.CASES if c.name == "180 deg"))
    assert row["ok"], row
    assert "linearised along the best iterate's trajectory" in row["message"], row
    if row["status"] == "solved":
        assert row["richer"] <= matrix.BAR, row
    else:
        assert row["status"] == "not_converged" and row["richer"] > matrix.BAR, row
        assert "converged in modes" in row["message"] or "the terminal residual stopped at" in row["message"], row
