"""The paper's case: physical claims the simulation must satisfy (docs/guide/paper.md)."""

import math

import numpy as np
import pytest
from scipy.linalg import eigh

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.report import manoeuvre_summary

T_EVAL = np.linspace(0.0, 10.0, 5001)


def free_hub_frequencies(model):
    M, _, K = model.linear_matrices()
    w2 = eigh(K, M, eigvals_only=True)
    return np.sqrt(w2[w2 > 1e-9 * w2.max()])


def run(modes=(1,), **kw):
    m = ArmModel(ArmParameters.paper(**kw), modes)
    tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 5.0), 10.0, t_eval=T_EVAL, rtol=1e-10, atol=1e-13)
    return m, tr, manoeuvre_summary(tr, 5.0)


@pytest.fixture(scope="module")
def paper_case():
    return run()


def test_residual_frequency_is_the_free_hub_linear_frequency(paper_case):
    """Two routes: FFT of the simulated coast vs. the eigenvalue of the linearised free-hub model."""
    m, tr, s = paper_case
    w = free_hub_frequencies(m)
    assert s["residual_tip_frequency_rad_s"] == pytest.approx(w[0], rel=2e-4)
    assert w[0] > 3 * m.natural_frequencies[0]            # far from the clamped frequency, above it


def test_paper_case_figures(paper_case):
    m, tr, s = paper_case
    assert s["final_hub_angle_deg"] == pytest.approx(22.5, abs=0.05)   # flexibility shifts it slightly
    assert 1e-3 < s["residual_tip_amplitude_m"] < 3e-3                  # "about a millimetre"
    assert s["peak_torque_Nm"] == pytest.approx(m.params.rigid_inertia * math.radians(22.5) * 2 * math.pi / 25)
    assert s["max_slope"] < 0.01                                        # small-slope expansion holds


def test_flapwise_arm_is_not_excited():
    _, tr, s = run(setting_angle=math.pi / 2)
    assert np.abs(tr.tip_deflection).max() < 1e-12
    assert s["final_hub_angle_deg"] == pytest.approx(22.5, abs=1e-5)    # only the base compliance remains
    _, tr, s = run(setting_angle=math.pi / 2, S1=math.inf, S2=math.inf)
    assert s["final_hub_angle_deg"] == pytest.approx(22.5, abs=1e-7)    # a rigid body follows the cycloid (rtol 1e-10)


@pytest.mark.slow          # three 10 s simulations up to 5 modes: 5-8 s alone on 2 cores, ~15 s on a busy machine
def test_mode_convergence_of_residual():
    res = {modes: run(modes)[2]["residual_tip_amplitude_m"] for modes in [(1,), (1, 2, 3), (1, 2, 3, 4, 5)]}
    assert res[(1, 2, 3)] == pytest.approx(res[(1, 2, 3, 4, 5)], rel=0.03)
    assert res[(1,)] > 2.5 * res[(1, 2, 3, 4, 5)]                        # one mode over-estimates it
