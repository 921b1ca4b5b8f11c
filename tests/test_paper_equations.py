"""The derived equations against the paper's printed eqs. (29)-(32), term by term."""

import math

import pytest

from armocp import ArmModel, ArmParameters, paper_betas
from armocp.terms import compare_formulations, equation_terms

# Terms (up to the paper's cubic order) where the printed equations, after the typo corrections
# in armocp.model.PAPER_CORRECTIONS, still differ from the derivation. docs/guide/model.md explains each.
EXPECTED_DIFFERENCES = {
    "X": set(),
    "Y": set(),
    "theta": {"q1^2*theta_ddot", "q1*q1_dot*theta_dot",      # C beta4 sign: (C - xi) for -(C + xi) in (20)
              "q1_ddot",                                      # beta7 definition and C beta3 sign
              "q1^2*q1_ddot", "q1*q1_dot^2"},                 # beta5: inner upper limit 1 for xi
    "q1": {"q1*theta_dot^2",                                  # C beta4 sign
           "theta_ddot", "q1^2*theta_ddot",                   # missing from (31) (present in (32))
           "X_ddot*q1^3", "Y_ddot*q1^3", "q1^3*theta_dot^2"},  # quartic terms of L dropped by (25)
}


@pytest.fixture(scope="module", params=[0.0, 0.6])
def comparison(request):
    p = ArmParameters.paper(setting_angle=request.param)
    return compare_formulations(ArmModel(p, (1,)), ArmModel(p, (1,), "paper")), p


@pytest.mark.parametrize("eq", ["X", "Y", "theta", "q1"])
def test_printed_equations_differ_exactly_in_the_named_terms(comparison, eq):
    c, _ = comparison
    assert set(c.differ[eq]) == EXPECTED_DIFFERENCES[eq]
    assert len(c.agree[eq]) >= 7          # the rest agree to 1e-9


def test_differences_are_explained_by_the_stated_causes(comparison):
    c, p = comparison
    b = paper_betas(1)
    C, cP = p.C, math.cos(p.setting_angle)
    # derived coefficients, from the corrected integrals
    d = {k: v[0] for k, v in c.differ["theta"].items()}
    assert d["q1_ddot"] == pytest.approx(cP * (C * b["beta3"] + b["beta7_derived"]), rel=1e-10)
    assert d["q1^2*q1_ddot"] == pytest.approx(0.5 * cP * b["beta5_derived"], rel=1e-10)
    assert d["q1*q1_dot^2"] == pytest.approx(cP * b["beta5_derived"], rel=1e-10)
    assert d["q1^2*theta_ddot"] == pytest.approx(b["beta1"] * cP**2 - C * b["beta4"] - b["beta6"], rel=1e-10)
    q = {k: v for k, v in c.differ["q1"].items()}
    assert q["theta_ddot"][1] == 0.0 and q["theta_ddot"][0] == pytest.approx(d["q1_ddot"], rel=1e-12)  # symmetric M
    assert q["q1*theta_dot^2"][0] == pytest.approx(-d["q1^2*theta_ddot"], rel=1e-10)


def test_hub_radius_sign_error_vanishes_with_C_zero():
    p = ArmParameters.paper(hub_radius=0.0)
    c = compare_formulations(ArmModel(p, (1,)), ArmModel(p, (1,), "paper"))
    assert "q1^2*theta_ddot" in c.agree["theta"] and "q1*theta_dot^2" in c.agree["q1"]


def test_flapwise_removes_in_plane_couplings():
    p = ArmParameters.paper(setting_angle=math.pi / 2)
    terms = equation_terms(ArmModel(p, (1,)), [0.4])
    assert abs(terms["q1"]["theta_ddot"][0]) < 1e-15 and abs(terms["theta"]["q1_ddot"][0]) < 1e-15


def test_all_fixes_leave_only_the_dropped_quartic_terms():
    from armocp.model import PAPER_FIXES
    p = ArmParameters.paper(setting_angle=0.6)
    c = compare_formulations(ArmModel(p, (1,)), ArmModel(p, (1,), "paper", paper_fixes=PAPER_FIXES))
    differ = {eq: set(t) for eq, t in c.differ.items()}
    assert differ == {"X": set(), "Y": set(), "theta": set(), "q1": {"X_ddot*q1^3", "Y_ddot*q1^3", "q1^3*theta_dot^2"}}
