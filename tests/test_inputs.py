"""Hub torque inputs (armocp.inputs): the cycloid, tables, callables, and the checks on their arguments."""

import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from armocp import (
    ArmModel,
    ArmParameters,
    CallableTorque,
    SinusoidalTorque,
    TabulatedTorque,
    cycloidal_torque,
    simulate,
)


@pytest.fixture(scope="module")
def model():
    return ArmModel(ArmParameters.paper(), (1,))


def test_cycloidal_torque_is_rigid_inverse_dynamics(model):
    T = cycloidal_torque(model, math.radians(22.5), 5.0)
    J = model.params.rigid_inertia
    t = np.linspace(0, 5, 11)
    theta_ddot = math.radians(22.5) * 2 * np.pi / 25 * np.sin(2 * np.pi * t / 5)
    np.testing.assert_allclose(T(t[:-1]), J * theta_ddot[:-1], rtol=1e-14, atol=1e-14)
    assert T(5.0) == 0.0 and T(7.0) == 0.0 and T(-1.0) == 0.0
    # a rigid arm on a rigid base (no flexibility: arm stiff) follows the cycloid exactly
    stiff = ArmModel(ArmParameters.paper(flexural_rigidity=756e6, S1=math.inf, S2=math.inf), (1,))
    tr = simulate(stiff, cycloidal_torque(stiff, math.radians(22.5), 5.0), 6.0, rtol=1e-10, atol=1e-12)
    assert tr.hub_angle[-1] == pytest.approx(math.radians(22.5), rel=1e-6)


def test_tabulated_torque_interpolates():
    t = np.linspace(0, 3, 7)
    y = np.sin(t)
    lin = TabulatedTorque(t, y)
    cub = TabulatedTorque(t, y, kind="cubic")
    s = np.linspace(0, 3, 50)[:-1]
    np.testing.assert_allclose(lin(s), np.interp(s, t, y), atol=1e-15)
    np.testing.assert_allclose(cub(s), CubicSpline(t, y)(s), atol=1e-14)
    assert lin(3.5) == 0.0 and cub(-0.1) == 0.0


@pytest.mark.parametrize("kind", ["linear", "cubic"])
def test_tabulated_torque_in_casadi_matches_numpy(kind):
    import casadi as ca
    t = np.linspace(0, 3, 7)
    tab = TabulatedTorque(t, np.cos(2 * t), kind=kind)
    s = np.array([-0.5, 0.0, 0.1, 0.5, 0.7, 1.55, 2.9, 3.0, 3.2])
    ts = ca.SX.sym("t")
    f = ca.Function("f", [ts], [tab.expression(ts)])
    got = np.array(f.map(s.size)(s)).ravel()
    np.testing.assert_allclose(got, tab(s), atol=1e-14)


def test_callable_torque_equals_builtin(model):
    T = cycloidal_torque(model, math.radians(22.5), 5.0)
    a = simulate(model, T, 6.0, rtol=1e-10, atol=1e-12)
    b = simulate(model, CallableTorque(lambda t: float(T(t)), breakpoints=[5.0]), 6.0, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(b.hub_angle, a.hub_angle, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.tip_deflection, a.tip_deflection, rtol=0, atol=1e-8 * np.abs(a.tip_deflection).max())  # 100 rtol
    c = simulate(model, lambda t: float(T(t)), 1.0)                     # plain function
    assert c.success


@pytest.mark.parametrize("args,match", [
    ((math.nan, 1.0), "amplitude"), ((1.0, 0.0), "duration"), ((1.0, math.inf), "duration")])
def test_bad_torques(args, match):
    with pytest.raises(ValueError, match=match):
        SinusoidalTorque(*args)


def test_bad_tabulated():
    with pytest.raises(ValueError, match="strictly increasing"):
        TabulatedTorque([0, 1, 1], [0, 1, 2])
    with pytest.raises(ValueError, match="finite"):
        TabulatedTorque([0, 1], [0, math.nan])
    with pytest.raises(ValueError, match="kind="):
        TabulatedTorque([0, 1], [0, 1], kind="spline")
    with pytest.raises(TypeError, match="torque must be"):
        simulate(ArmModel(ArmParameters.paper(), (1,)), "fast", 1.0)


def test_piecewise_torques_evaluate_as_scipys_ppoly_bit_for_bit():
    """The pieces are evaluated without scipy.interpolate: the same values as PPoly's, and its derivative's, on
    random polynomials of degree 0-5 at random times, at every knot and outside."""
    from scipy.interpolate import PPoly

    from armocp.inputs import PiecewisePolynomialTorque, PiecewiseQuadraticTorque

    rng = np.random.default_rng(7)
    for _ in range(40):
        n, k = int(rng.integers(1, 40)), int(rng.integers(1, 7))
        x = np.sort(rng.uniform(-2.0, 6.0, n + 1))
        c = rng.normal(size=(k, n)) * 10.0 ** rng.integers(-3, 3)
        t = np.r_[rng.uniform(x[0] - 1.0, x[-1] + 1.0, 300), x]
        inside = (t >= x[0]) & (t < x[-1])
        at = np.where(inside, t, x[0])
        pp = PPoly(c, x, extrapolate=False)
        np.testing.assert_array_equal(PiecewisePolynomialTorque(pp, fill=0.5)(t), np.where(inside, pp(at), 0.5))
        q = PiecewiseQuadraticTorque(x, rng.normal(), rng.normal(), rng.normal(size=n))
        qq = PPoly(q._c, x, extrapolate=False)
        np.testing.assert_array_equal(q(t), np.where(inside, qq(at), 0.0))
        np.testing.assert_array_equal(q.rate(t), np.where(inside, qq.derivative()(at), 0.0))
    assert isinstance(q(x[1]), float) and q.rate(np.array(x[1])).shape == ()


def test_a_piecewise_torque_refuses_pieces_that_are_not_one_polynomial_each():
    from armocp.errors import InvalidArgument
    from armocp.inputs import PiecewisePolynomialTorque

    class Pieces:
        def __init__(self, c, x):
            self.c, self.x = np.asarray(c, dtype=float), np.asarray(x, dtype=float)

    with pytest.raises(InvalidArgument, match=r"ppoly.c of shape \(2, 3\); allowed: \(k, 2\)"):
        PiecewisePolynomialTorque(Pieces(np.ones((2, 3)), [0.0, 1.0, 2.0]))
    with pytest.raises(InvalidArgument, match="ppoly.x is not increasing"):
        PiecewisePolynomialTorque(Pieces(np.ones((2, 2)), [0.0, 2.0, 1.0]))
    with pytest.raises(InvalidArgument, match=r"ppoly.x of shape \(1,\)"):
        PiecewisePolynomialTorque(Pieces(np.ones((2, 0)), [0.0]))
