"""The node form's projection equations (armocp.projection) against the Euler-Lagrange step by AD."""

import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.errors import InvalidArgument

PAPER = ArmParameters.paper()
CASES = {
    "paper": PAPER,
    "psi45-soft-damped": PAPER.replace(setting_angle=math.radians(45), S1=100.0, damping_ratio=0.03),
    "flap-rigid": PAPER.replace(setting_angle=math.pi / 2, S1=math.inf, S2=math.inf),
    "payload-psi": PAPER.replace(tip_mass=0.5, tip_inertia=0.01, setting_angle=0.3),
    "payload-rigid-C0": PAPER.replace(tip_mass=1.2, tip_inertia=0.002, hub_radius=0.0, S1=math.inf, S2=math.inf),
}


@pytest.mark.parametrize("modes", [(1, 2, 3), (1, 2, 3, 4, 5), (2, 4)])
@pytest.mark.parametrize("case", CASES)
def test_projection_equations_are_the_euler_lagrange_equations(case, modes):
    """M, f and x' of the two routes agree to rounding at general states (large angles, rates and deflections)."""
    p = CASES[case]
    a = ArmModel(p, modes, span_integrals="nodes", equations="projection")
    b = ArmModel(p, modes, span_integrals="nodes", equations="euler_lagrange")
    rng = np.random.default_rng(len(modes))
    for _ in range(4):
        x = rng.normal(size=a.n_states) * np.r_[np.full(a.n_dof, 0.05), np.full(a.n_dof, 2.0)]
        x[a.i_theta] = rng.uniform(-3.0, 3.0)
        g, gd = x[:a.n_dof], x[a.n_dof:]
        Ma, Mb = np.array(a.mass_matrix(g)), np.array(b.mass_matrix(g))
        np.testing.assert_allclose(Ma, Mb, rtol=0, atol=1e-13 * np.abs(Mb).max())
        fa, fb = np.array(a.forces(g, gd)), np.array(b.forces(g, gd))
        np.testing.assert_allclose(fa, fb, rtol=0, atol=1e-12 * np.abs(fb).max())
        ya, yb = np.array(a.ode(x, 1.7)).ravel(), np.array(b.ode(x, 1.7)).ravel()
        np.testing.assert_allclose(ya, yb, rtol=0, atol=1e-11 * np.abs(yb).max())


def test_auto_takes_projection_for_the_node_form_only():
    assert ArmModel(PAPER, (1, 2, 3)).equations == "projection"
    assert ArmModel(PAPER, (1,)).equations == "euler_lagrange"                  # the monomial form
    assert ArmModel(PAPER, (1,), span_integrals="nodes").equations == "projection"
    assert ArmModel(PAPER, (1,), formulation="paper").equations == "euler_lagrange"


@pytest.mark.parametrize("kw, match", [
    (dict(equations="newton"), "equations='newton'"),
    (dict(equations="projection", span_integrals="monomial"), "needs the node form"),
    (dict(equations="projection", formulation="paper"), "needs the node form"),
])
def test_bad_equations_are_refused_with_the_allowed_values(kw, match):
    with pytest.raises(InvalidArgument, match=match):
        ArmModel(PAPER, (1,), **kw)


def test_projection_form_conserves_energy_with_a_payload_and_no_torque():
    """The projection equations against the energy of node_energies, which they were not built from."""
    p = PAPER.replace(tip_mass=0.6, tip_inertia=0.02, setting_angle=0.4)
    model = ArmModel(p, (1, 2, 3))
    assert model.equations == "projection"
    x0 = model.state(theta_dot=1.5, q1=0.02, q2=-0.003, X=1e-5)
    tr = simulate(model, 0.0, 5.0, x0=x0, rtol=1e-10, atol=1e-14)
    assert np.abs(tr.energy / tr.energy[0] - 1.0).max() < 1e-8


def test_projection_form_gains_the_torque_work_with_a_payload():
    """E(t) - E(0) = int T theta' dt along the paper's manoeuvre on three modes with a payload (1e-7 relative)."""
    model = ArmModel(PAPER.replace(tip_mass=0.3, tip_inertia=0.005), (1, 2, 3))
    tr = simulate(model, cycloidal_torque(model, math.radians(22.5), 5.0), 6.0, rtol=1e-10, atol=1e-13)
    gained = tr.energy - tr.energy[0]
    assert np.abs(gained - tr.work).max() <= 1e-7 * np.abs(gained).max()
