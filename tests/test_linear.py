"""Linear analysis: python-control models, Campbell diagrams, Southwell, Floquet."""

import math

import casadi as ca
import control
import numpy as np
import pytest
from conftest import read_table
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from armocp import ArmModel, ArmParameters
from armocp.linear import (
    RotatingFrame,
    campbell,
    equilibrium,
    floquet,
    linearize,
    linearize_trajectory,
    monodromy,
    southwell,
    stability_map,
)
from armocp.linear.floquet_analysis import _frozen_equilibrium, _quasi_static_start, _shooting

RIGID = dict(S1=math.inf, S2=math.inf)
WRIGHT = [{k: (float(v) if v else None) for k, v in r.items()} for r in read_table("rotating_cantilever_flapwise_wright1982.csv")]


@pytest.fixture(scope="module")
def flap8():
    p = ArmParameters.paper(hub_radius=0.0, setting_angle=math.pi / 2, **RIGID)
    return ArmModel(p, tuple(range(1, 9)))


@pytest.mark.parametrize("row", WRIGHT, ids=[f"gamma={r['gamma']:g}" for r in WRIGHT])
def test_flapwise_frequencies_match_wright_1982(flap8, row):
    beta = flap8.params.beta
    res = campbell(flap8, [row["gamma"] * beta])
    w = np.sort(res.frequencies[0]) / beta
    for k in range(3):
        ref = row[f"mode{k + 1}"]
        if ref is not None:
            assert w[k] == pytest.approx(ref, rel=1e-3)


def test_convergence_with_modes_is_monotone_from_above():
    """Rayleigh-Ritz: more modes lower the frequencies towards Wright's values (gamma = 12)."""
    errs = []
    for n in (2, 3, 5, 8):
        p = ArmParameters.paper(hub_radius=0.0, setting_angle=math.pi / 2, **RIGID)
        m = ArmModel(p, tuple(range(1, n + 1)))
        w = np.sort(campbell(m, [12 * p.beta]).frequencies[0])[0] / p.beta
        errs.append(w - 13.170)
    assert all(e > -2e-3 for e in errs) and errs[0] > errs[1] > errs[2] > errs[3] - 1e-3
    assert errs[0] > 1e-2 and abs(errs[3]) < 1.3e-3


@pytest.mark.parametrize("psi", [0.0, 0.4, 1.0])
def test_in_plane_relation_omega2_minus_Omega2_cos2psi(psi):
    """Prescribed speed, rigid base: omega^2(Psi) = omega^2(90 deg) - Omega^2 cos^2 Psi for every mode."""
    base = ArmParameters.paper(**RIGID)
    speeds = np.array([0.0, 3.0, 8.0, 15.0])
    flap = campbell(ArmModel(base.replace(setting_angle=math.pi / 2), (1, 2, 3)), speeds).frequencies
    other = campbell(ArmModel(base.replace(setting_angle=psi), (1, 2, 3)), speeds).frequencies
    expected = np.sqrt(np.maximum(flap**2 - (speeds[:, None] * math.cos(psi)) ** 2, 0))
    np.testing.assert_allclose(other, expected, rtol=1e-9)


def test_a_step_or_tolerance_that_is_not_positive_is_refused(flap8):
    with pytest.raises(ValueError, match="step=0.0"):
        southwell(flap8, step=0.0)
    m = ArmModel(ArmParameters.paper(), (1,))
    with pytest.raises(ValueError, match="rtol=-1"):
        floquet(m, 1.0, rtol=-1)


def test_southwell_coefficients_of_the_uniform_cantilever(flap8):
    k = southwell(flap8)
    # Southwell coefficient of the first flapwise mode of a uniform cantilever, hub radius 0: 1.193
    assert k[0] == pytest.approx(1.1933, rel=1e-3)
    # consistency with the Campbell curve: omega^2 ~ omega0^2 + K Omega^2 at small speed
    beta = flap8.params.beta
    w = np.sort(campbell(flap8, [0.0, 0.05 * beta]).frequencies, axis=1)
    assert (w[1, 0] ** 2 - w[0, 0] ** 2) / (0.05 * beta) ** 2 == pytest.approx(k[0], rel=1e-3)


@pytest.mark.parametrize("modes", [(1,), (1, 2), (1, 2, 3)])
def test_free_hub_at_rest_two_routes(modes):
    """Poles of linearize(hub='free') = eigenvalues of the Jacobian of the full nonlinear ODE at rest
    (scalar SX for one mode, the node form's MX from two)."""
    m = ArmModel(ArmParameters.paper(), modes)
    sys = linearize(m, 0.0, hub="free")
    A, _ = linearize_trajectory(m, np.zeros(m.n_states))
    a, b = control.poles(sys), np.linalg.eigvals(A)
    np.testing.assert_allclose(np.sort(a.imag), np.sort(b.imag), rtol=1e-9, atol=1e-6)
    assert np.abs(a.real).max() < 1e-6 and np.abs(b.real).max() < 1e-6     # undamped
    assert sys.ninputs == 1 and sys.input_labels == ["T"]
    assert "tip_deflection" in sys.output_labels and "q1" in sys.state_labels


def test_free_hub_frequencies_between_clamped_and_pinned():
    """The free-hub arm frequency lies above the clamped one and below the pinned-free beam limit
    (hub inertia -> 0 gives pinned-free: p = 3.9266, omega = beta p^2)."""
    p = ArmParameters.paper(**RIGID)
    m = ArmModel(p, (1, 2, 3, 4, 5))
    w_free = campbell(m, [0.0], hub="free").frequencies[0]
    w_clamped = campbell(m, [0.0], hub="prescribed").frequencies[0]
    pinned = p.beta * 3.926602**2
    assert np.sort(w_clamped)[0] < np.sort(w_free)[0] < pinned
    # a vanishing hub (no radius, no mass) converges to the pinned-free beam
    bare = ArmModel(p.replace(hub_radius=0.0, hub_mass=0.0), (1, 2, 3, 4, 5, 6))
    w_bare = np.sort(campbell(bare, [0.0], hub="free").frequencies[0])[0]
    assert w_bare == pytest.approx(pinned, rel=2e-3)


def test_equilibrium_base_displaced_by_centrifugal_load():
    p = ArmParameters.paper(S1=100.0, S2=100.0)
    m = ArmModel(p, (1,))
    Om = 2.0
    h = equilibrium(m, Om)
    # radial force balance: K r l = (m_b (C + 1/2) + (m_b + m_H) r) l Omega^2
    mb, mh = p.arm_mass, p.hub_mass
    r = mb * (p.C + 0.5) * Om**2 / (p.K_X - (mb + mh) * Om**2)
    assert h[0] == pytest.approx(r, rel=1e-9) and abs(h[1]) < 1e-14 and np.all(h[3:] == 0)


def test_damping_carried_through():
    m = ArmModel(ArmParameters.paper(damping_ratio=0.02, **RIGID), (1,))
    poles = control.poles(linearize(m, 0.0, hub="prescribed"))
    osc = poles[np.abs(poles.imag) > 1]
    zeta = -osc.real / np.abs(osc)
    np.testing.assert_allclose(zeta, 0.02, rtol=1e-9)


def test_hub_radius_effect_derived_vs_printed():
    """A larger hub stiffens the rotating arm (derived); the printed equations soften it."""
    speeds = [0.0, 10.0]
    for C in (0.2, 0.5):
        p = ArmParameters.paper(hub_radius=3.0 * C, **RIGID)
        d = campbell(ArmModel(p, (1,)), speeds).frequencies[:, 0]
        pp = campbell(ArmModel(p, (1,), "paper"), speeds).frequencies[:, 0]
        assert d[1] > d[0] and pp[1] < pp[0]
    p0 = ArmParameters.paper(hub_radius=0.0, **RIGID)
    np.testing.assert_allclose(campbell(ArmModel(p0, (1,)), speeds).frequencies,
                               campbell(ArmModel(p0, (1,), "paper"), speeds).frequencies, rtol=1e-9)


def test_campbell_tracks_modes_through_crossings():
    """Flapwise arm on a soft isotropic base: the flap mode crosses the base whirl |omega_b - Omega|
    (between 3 and 5 rad/s), so sorting by value would swap columns. The tracked flap column must equal,
    at every speed, the rigid-base arm whose hub radius is C + r (r: the base's steady radial offset)."""
    p = ArmParameters.paper(S1=300.0, S2=300.0, setting_angle=math.pi / 2)
    m = ArmModel(p, (1,))
    speeds = np.linspace(0, 10, 101)
    res = campbell(m, speeds)
    k = int(np.argmin(np.abs(res.frequencies[0] - m.natural_frequencies[0])))
    order0 = np.argsort(res.frequencies[30])
    order1 = np.argsort(res.frequencies[50])
    assert list(order0) != list(order1)                      # a crossing happens in between
    for i in (30, 50, 70, 100):
        r = equilibrium(m, speeds[i])[0]
        arm = ArmModel(p.replace(S1=math.inf, S2=math.inf, hub_radius=p.hub_radius + r * p.length), (1,))
        assert res.frequencies[i, k] == pytest.approx(campbell(arm, [speeds[i]]).frequencies[0, 0], rel=1e-10)


def test_stability_map_and_first_unstable_speed():
    """Lead-lag (Psi = 0) with a printed-equation hub sign error diverges; the derived model does not."""
    speeds = np.linspace(0.0, 12.0, 25)
    smap = stability_map(lambda c: ArmModel(ArmParameters.paper(hub_radius=3 * c, **RIGID), (1,), "paper"),
                         speeds, "C", [0.0, 0.5])
    # printed (31): stiffness beta^2 beta2 - (C beta4 - beta6 + beta1) Omega^2 vanishes at the divergence speed
    from armocp import paper_betas
    b, p = paper_betas(1), ArmParameters.paper()
    divergence = math.sqrt(p.beta**2 * b["beta2"] / (0.5 * b["beta4"] - b["beta6"] + b["beta1"]))
    assert np.isnan(smap.first_unstable_speed[0])
    assert divergence <= smap.first_unstable_speed[1] <= divergence + 0.5 + 1e-12
    good = stability_map(lambda c: ArmModel(ArmParameters.paper(hub_radius=3 * c, **RIGID), (1,)), speeds, "C", [0.5])
    assert np.isnan(good.first_unstable_speed[0])
    # the lowest unstable speed, whatever the order of the grid
    backwards = stability_map(lambda c: ArmModel(ArmParameters.paper(hub_radius=3 * c, **RIGID), (1,), "paper"),
                              speeds[::-1], "C", [0.5])
    assert backwards.first_unstable_speed[0] == smap.first_unstable_speed[1]


@pytest.mark.parametrize("hub", ["prescribed", "free"])
def test_lagrangian_state_spaces_equal_the_jacobian_of_the_exact_rotating_frame_ode(hub):
    """Two routes to A at many speeds at once: second derivatives of the quadratic rotating-frame
    Lagrangian (mapped over the speeds) and, one speed at a time, the Jacobian of the exact
    transformed ODE (symbolic solve of the node-form model's mass matrix, 3 modes, displaced base)."""
    m = ArmModel(ArmParameters.paper(S1=300.0, S2=300.0), (1, 2, 3))
    assert m.symbolic is ca.MX
    fr = RotatingFrame(m, hub)
    speeds = np.array([0.0, 2.0, 5.0, 9.0, 14.0])
    H = np.array([equilibrium(m, w, hub) for w in speeds])
    assert np.abs(H[1:, 0]).min() > 1e-4                      # the base is displaced: not a trivial point
    A, B = fr.state_spaces(H, speeds)
    z = ca.SX.sym("z", 2 * fr.n)
    w, u = ca.SX.sym("w"), ca.SX.sym("u")
    zd = fr.ode(z, u, w, 0.0)
    jac = ca.Function("ode_jacobian", [z, u, w], [ca.jacobian(zd, z), ca.jacobian(zd, u)])
    for i, Om in enumerate(speeds):
        A_ref, B_ref = (np.array(v) for v in jac(np.r_[H[i], np.zeros(fr.n)], 0.0, Om))
        np.testing.assert_allclose(A[i], A_ref, rtol=0, atol=1e-9 * np.abs(A_ref).max())
        np.testing.assert_allclose(B[i], B_ref, rtol=0, atol=1e-9 * np.abs(B_ref).max())


def test_campbell_at_all_speeds_equals_campbell_at_each_speed():
    """The mapped evaluation and the batched Newton and eig give, speed by speed, what one speed alone gives."""
    m = ArmModel(ArmParameters.paper(S1=300.0, S2=300.0, setting_angle=0.3), (1, 2))
    speeds = np.linspace(0.0, 12.0, 7)
    together = campbell(m, speeds, hub="free")
    for i, Om in enumerate(speeds):
        alone = campbell(m, [Om], hub="free")
        np.testing.assert_allclose(np.sort(together.frequencies[i]), np.sort(alone.frequencies[0]), rtol=1e-12)
        np.testing.assert_allclose(np.sort(together.growth[i]), np.sort(alone.growth[0]), rtol=0, atol=1e-9)


# ------------------------------------------------------------------ Floquet
def mathieu_trace(delta, eps=0.2):
    z, t = ca.SX.sym("z", 2), ca.SX.sym("t")
    rhs = ca.Function("m", [z, t], [ca.vertcat(z[1], -(delta + eps * ca.cos(t)) * z[0])])
    return float(np.trace(monodromy(rhs, 2, 2 * math.pi)))


def hill_boundaries(eps, half):
    """Transition curves of x'' + (delta + eps cos t) x = 0 by Hill's determinant (independent route)."""
    k = np.arange(-20, 21) + (0.5 if half else 0.0)
    T = np.diag(k**2) - 0.5 * eps * (np.eye(k.size, k=1) + np.eye(k.size, k=-1))
    return np.sort(np.linalg.eigvalsh(T))


@pytest.mark.parametrize("tongue,guess", [(1, 0.25), (2, 1.0)])
def test_floquet_reproduces_mathieu_tongues(tongue, guess):
    eps = 0.2
    ev = hill_boundaries(eps, half=(tongue == 1))
    near = ev[np.argsort(np.abs(ev - guess))[:2]]
    lo, hi = np.sort(near)
    target = -2.0 if tongue == 1 else 2.0
    a = brentq(lambda d: mathieu_trace(d) - target, lo - 0.04, (lo + hi) / 2, xtol=1e-12)
    b = brentq(lambda d: mathieu_trace(d) - target, (lo + hi) / 2, hi + 0.04, xtol=1e-12)
    assert abs(a - lo) < 1e-4 and abs(b - hi) < 1e-4
    assert abs(mathieu_trace((a + b) / 2)) > 2.0            # inside the tongue: unstable
    assert abs(mathieu_trace(b + 0.05)) < 2.0                # outside: stable


def test_floquet_isotropic_equals_lti():
    m = ArmModel(ArmParameters.paper(S1=100.0, S2=100.0), (1,))
    r = floquet(m, 4.0)
    lam = np.linalg.eigvals(linearize(m, 4.0).A)
    mu = np.exp(lam * r.period)
    np.testing.assert_allclose(np.sort(np.angle(r.multipliers)), np.sort(np.angle(mu)), atol=1e-6)
    np.testing.assert_allclose(np.abs(r.multipliers), 1.0, atol=1e-6)


PAPER_BASE = dict(S1=100.0, S2=1e6)        # the paper's anisotropic base (Figs. 18-21)


@pytest.fixture(scope="module")
def paper_base():
    return ArmModel(ArmParameters.paper(**PAPER_BASE), (1,))


@pytest.fixture(scope="module")
def bent_at_7_5(paper_base):
    """floquet(paper_base, 7.5) from rest (the bent, unstable orbit): shared by the tests of group floquet_7_5."""
    return floquet(paper_base, 7.5)


@pytest.fixture(scope="module")
def two_modes_at_20():
    """floquet on modes 1-2 of the paper's base at 20 rad/s, from rest: shared by the tests of group
    floquet_two_modes."""
    return floquet(ArmModel(ArmParameters.paper(**PAPER_BASE), (1, 2)), 20.0)


@pytest.mark.xdist_group("floquet_7_5")
def test_floquet_unstable_speed_of_the_paper_base_as_the_replaced_route_found(bent_at_7_5):
    """7.5 rad/s: benchmarks/floquet_map.csv holds 16.51989356 from armocp 0.1.0's route (state and variational
    equations by CVODES BDF in every Newton shot, rtol 1e-9); the route of Adams state shots, Broyden
    updates and one monodromy integration finds the same orbit and multiplier from rest. That orbit has the
    arm bent by 1.25 times its length: it is not the steady rotation, which is stable there (the next tests)."""
    r = bent_at_7_5
    assert r.max_multiplier == pytest.approx(16.51989356, rel=1e-8)
    assert np.log(r.max_multiplier) / r.period == pytest.approx(6.695406521, rel=1e-8)


def test_floquet_adams_and_bdf_agree(paper_base):
    """Two CVODES methods (Adams orders 1-12, BDF 1-5) give the same orbit and multipliers at 10 rad/s."""
    a = floquet(paper_base, 10.0, rtol=1e-11, atol=1e-13, method="adams")
    b = floquet(paper_base, 10.0, rtol=1e-11, atol=1e-13, method="bdf")
    np.testing.assert_allclose(a.orbit, b.orbit, rtol=0, atol=1e-9 * np.abs(a.orbit).max())
    np.testing.assert_allclose(np.sort_complex(a.multipliers), np.sort_complex(b.multipliers), rtol=0, atol=1e-7)


def numeric(f):
    """f (a CasADi Function of dense inputs) as a function of numbers returning its outputs as dense arrays, evaluated
    through CasADi's buffer interface: the same function, without the DM conversions of each f(...) call (70 us a call
    here, 8 us through the buffers), which made most of the time of the DOP853 routes below."""
    symbols = f.mx_in()
    f = ca.Function(f.name(), symbols, [ca.densify(o) for o in f.call(symbols)])
    args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
    outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
    buf, _ = f.buffer()
    for i, a in enumerate(args):
        buf.set_arg(i, memoryview(a))
    for i, o in enumerate(outs):
        buf.set_res(i, memoryview(o))
    shapes = [f.size_out(i) for i in range(f.n_out())]

    def call(*values):
        for a, v in zip(args, values):
            a[:] = np.ravel(v)
        buf._eval()
        return [o.reshape(shape, order="F").copy() for o, shape in zip(outs, shapes)]
    return call


def dop853_period(model, Om, orbit, period):
    """z(T) and the monodromy matrix from scipy's DOP853 (explicit Runge-Kutta of order 8, an integrator
    independent of CVODES) on the exact rotating-frame ODE and its variational equations, from z(0) = orbit."""
    fr = RotatingFrame(model, "prescribed")
    n2 = 2 * fr.n
    z, t = ca.SX.sym("z", n2), ca.SX.sym("t")
    zd = fr.ode(z, 0.0, Om, t)
    f = numeric(ca.Function("f", [z, t], [zd, ca.jacobian(zd, z)]))

    def rhs(time, y):
        dz, A = f(y[:n2], time)
        return np.r_[dz.ravel(), (A @ y[n2:].reshape(n2, n2, order="F")).ravel(order="F")]

    sol = solve_ivp(rhs, (0.0, period), np.r_[orbit, np.eye(n2).ravel(order="F")], method="DOP853",
                    rtol=1e-12, atol=1e-14, dense_output=True)
    end = sol.y[:, -1]
    return end[:n2], end[n2:].reshape(n2, n2, order="F")


def dop853_tip_amplitude(model, Om, orbit, period):
    """max |sum of q_i| over the period from DOP853's dense output at 4097 times (not the 256 samples floquet takes)."""
    fr = RotatingFrame(model, "prescribed")
    z, t = ca.SX.sym("z", 2 * fr.n), ca.SX.sym("t")
    f = numeric(ca.Function("f", [z, t], [fr.ode(z, 0.0, Om, t)]))
    sol = solve_ivp(lambda time, y: f(y, time)[0].ravel(), (0.0, period), orbit, method="DOP853",
                    rtol=1e-12, atol=1e-14, dense_output=True)
    q = [i for i, name in enumerate(fr.coordinate_names) if name.startswith("q")]
    return float(np.abs(sol.sol(np.linspace(0.0, period, 4097))[q].sum(axis=0)).max())


def test_floquet_orbit_and_monodromy_match_an_explicit_runge_kutta(paper_base):
    """At 20 rad/s the returned orbit closes and the monodromy matrix is reproduced by scipy's DOP853
    (explicit Runge-Kutta of order 8, an independent integrator) on the exact rotating-frame ODE."""
    Om = 20.0
    r = floquet(paper_base, Om)
    end, M = dop853_period(paper_base, Om, r.orbit, r.period)
    assert np.abs(end - r.orbit).max() < 1e-9 * np.abs(r.orbit).max()
    np.testing.assert_allclose(r.monodromy, M, rtol=0, atol=1e-7 * np.abs(M).max())
    np.testing.assert_allclose(np.sort(np.abs(r.multipliers)), np.sort(np.abs(np.linalg.eigvals(M))), rtol=0, atol=1e-7)


def test_continued_from_another_speed_floquet_finds_the_orbit_it_finds_from_rest(paper_base):
    """Where the start from rest finds the steady rotation (10 rad/s), continuation from 20 rad/s finds the
    same orbit and multipliers; the result carries its speed, hub and coordinates."""
    direct = floquet(paper_base, 10.0)
    followed = floquet(paper_base, 10.0, start=floquet(paper_base, 20.0))
    np.testing.assert_allclose(followed.orbit, direct.orbit, rtol=0, atol=1e-9 * np.abs(direct.orbit).max())
    np.testing.assert_allclose(np.sort_complex(followed.multipliers), np.sort_complex(direct.multipliers), rtol=0, atol=1e-7)
    assert (followed.hub_speed, followed.hub, followed.coordinate_names) == (10.0, "prescribed", ("r", "s", "phi", "q1"))
    assert followed.tip_amplitude == pytest.approx(direct.tip_amplitude, rel=1e-6)
    np.testing.assert_allclose(followed.modal_amplitudes, direct.modal_amplitudes, rtol=1e-6)


@pytest.mark.slow
@pytest.mark.xdist_group("floquet_7_5")
def test_at_7_5_rad_s_the_branch_from_10_rad_s_is_the_steady_rotation_and_it_is_stable(paper_base, bent_at_7_5):
    """Two periodic orbits at 7.5 rad/s: the start from rest finds one with the arm bent by 1.25 times its
    length at t = 0 (q1 = -1.25; 1.29 over the period; unstable: 16.52), the branch of steady rotation
    followed from 10 rad/s crosses t = 0 with the arm undeflected and the base displaced against it
    (r = -0.575 l, the supercritical side of the soft direction's 6.72 rad/s critical speed), and the
    base's 2 Omega motion bends the arm by 0.134 l over the period; stable. DOP853 closes that orbit and
    gives its multipliers and the amplitude (from its dense output, not floquet's 256 samples)."""
    rest = bent_at_7_5
    assert rest.tip_deflection == pytest.approx(-1.251, abs=1e-3) and rest.max_multiplier > 16
    assert rest.tip_amplitude == pytest.approx(1.290, abs=1e-3)
    r = floquet(paper_base, 7.5, start=floquet(paper_base, 10.0))
    assert abs(r.tip_deflection) < 1e-9 and r.orbit[0] == pytest.approx(-0.5752, abs=1e-4)
    assert r.stable and abs(r.max_multiplier - 1.0) < 1e-7
    end, M = dop853_period(paper_base, 7.5, r.orbit, r.period)
    assert np.abs(end - r.orbit).max() < 1e-9 * np.abs(r.orbit).max()
    assert np.abs(np.abs(np.linalg.eigvals(M)) - 1.0).max() < 1e-6
    exact = dop853_tip_amplitude(paper_base, 7.5, r.orbit, r.period)
    assert exact == pytest.approx(0.1336, abs=1e-4) and exact * (1 - 1e-4) <= r.tip_amplitude <= exact * (1 + 1e-9)
    assert r.modal_amplitudes.tolist() == [pytest.approx(r.tip_amplitude, rel=1e-12)]           # one mode


@pytest.mark.slow
def test_the_steady_rotation_is_the_symmetric_orbit_from_the_rigid_arms_jeffcott_response(paper_base):
    """An independent route to the orbit at 10 and 7.5 rad/s: the rotating-frame equations are reversible
    under (t, r, s, phi, q) -> (-t, r, -s, -phi, -q), so an orbit with s = q = r' = 0 at t = 0 and at half the
    period closes after one period. Shooting for those three conditions (scipy DOP853, finite-difference
    Newton) from the rigid arm's Jeffcott response on the anisotropic springs, nothing of floquet's start or
    continuation, finds the orbit floquet_sweep keeps there (the one followed from 10 rad/s at 7.5)."""
    fr = RotatingFrame(paper_base, "prescribed")
    z, t, Om = ca.SX.sym("z", 8), ca.SX.sym("t"), ca.SX.sym("Om")
    f = numeric(ca.Function("f", [t, z, Om], [fr.ode(z, 0.0, Om, t)]))
    p = paper_base.params
    e, M = (p.hub_radius + p.length / 2) / p.length, p.arm_mass + p.hub_mass

    def half(u, w):                               # (s, q, r') at T / 2 from z(0) = (r, 0, 0, 0, 0, s', 0, q')
        z0 = np.array([u[0], 0, 0, 0, 0, u[1], 0, u[2]])
        sol = solve_ivp(lambda tt, y: f(tt, y, w)[0].ravel(), (0, math.pi / w / 2), z0, method="DOP853",
                        rtol=1e-11, atol=1e-13)
        return sol.y[[1, 3, 4], -1], z0

    ten = floquet(paper_base, 10.0)
    for w, orbit in ((10.0, ten), (7.5, floquet(paper_base, 7.5, start=ten))):
        A, B = (p.arm_mass * e * w**2 / (K - M * w**2) for K in (p.K_X, p.K_Y))
        u = np.array([A, w * (B - A), 0.0])                  # X = A l cos(2 w t)..., the arm rigid
        for _ in range(12):
            F, z0 = half(u, w)
            if np.abs(F).max() < 1e-10:
                break
            J = np.column_stack([(half(u + h, w)[0] - F) / 1e-6 for h in 1e-6 * np.eye(3)])
            u = u - np.linalg.solve(J, F)
        assert np.abs(F).max() < 1e-10
        np.testing.assert_allclose(z0, orbit.orbit, rtol=0, atol=1e-7 * np.abs(orbit.orbit).max())


@pytest.mark.slow
@pytest.mark.xdist_group("floquet_two_modes")
def test_on_three_modes_the_branch_is_followed_where_the_start_from_rest_fails(two_modes_at_20):
    """Three modes, 20 rad/s (the start from rest ends with its residual stuck at 4e-5: docs/guide/linear.md):
    followed from 18 rad/s, the orbit is the one-mode model's steady rotation to 2e-4 of its base offset,
    crossing t = 0 with the arm undeflected; the monodromy matrix of the undamped arm has determinant 1 (Liouville: the flow
    preserves volume) and its multipliers lie on the unit circle. Over the period the arm bends by 0.038 l,
    the two-mode model's to 1 % (the third mode adds 0.0003 l), where one mode gives 0.028 l: the second
    mode carries a quarter of the motion."""
    m3 = ArmModel(ArmParameters.paper(**PAPER_BASE), (1, 2, 3))
    r = floquet(m3, 20.0, start=floquet(m3, 18.0))
    one = floquet(ArmModel(ArmParameters.paper(**PAPER_BASE), (1,)), 20.0)
    assert r.orbit[0] == pytest.approx(one.orbit[0], rel=2e-4) and abs(r.tip_deflection) < 1e-9
    two = two_modes_at_20
    assert r.tip_amplitude == pytest.approx(two.tip_amplitude, rel=1e-2) and r.modal_amplitudes[2] < 0.01 * r.tip_amplitude
    assert r.tip_amplitude > 1.3 * one.tip_amplitude
    assert abs(np.linalg.det(r.monodromy) - 1.0) < 1e-6
    assert np.abs(np.abs(r.multipliers) - 1.0).max() < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("speeds", [[10.0, 7.5], [7.5, 10.0]])
def test_a_sweep_keeps_the_steady_rotation_where_several_orbits_exist(paper_base, speeds):
    """At 7.5 rad/s the start from rest finds the bent orbit; the sweep also follows the branch from the
    neighbouring speed (before it or after it) and keeps the orbit on which the arm bends least (0.134 l over
    the period, against 1.29): stable."""
    from armocp.linear import floquet_sweep
    swept = floquet_sweep(paper_base, speeds)
    at = speeds.index(7.5)
    assert swept.found_by[at] == ("previous" if at == 1 else "next") and swept.found_by[1 - at] == "rest"
    assert swept.unstable_ranges == [] and swept.orbits.shape == (2, 8)
    assert swept.tip_amplitude[at] == pytest.approx(0.1336, abs=1e-4) and swept.tip_amplitude[1 - at] < 0.05


def test_without_continuation_a_sweep_finds_each_speed_from_rest(paper_base):
    """Without continuation each speed is found from rest, as before (7.5 rad/s: 16.52): here in the order where
    continuation would follow 7.5 rad/s back from the speed after it (the other order takes the same two shootings
    from rest; its continuation from the speed before: test_a_sweep_keeps_the_steady_rotation_where_several_orbits_exist)."""
    from armocp.linear import floquet_sweep
    alone = floquet_sweep(paper_base, [7.5, 10.0], continuation=False)
    assert alone.found_by.tolist() == ["rest", "rest"] and alone.max_multiplier[0] == pytest.approx(16.51989356, rel=1e-8)


def test_a_sweep_follows_back_only_an_orbit_that_did_not_come_from_the_speed_before(paper_base, monkeypatch):
    """20 then 10 rad/s: 20 from rest, 10 followed from it and shot from rest as the last speed (the same
    orbit: the first is kept). No way back: 10 rad/s's orbit came from 20's, and following it back would
    find 20's again. Three shootings, where the way back made four; the orbits those of each speed from rest."""
    import importlib
    module = importlib.import_module("armocp.linear.floquet_analysis")
    calls = []
    real = module.floquet
    monkeypatch.setattr(module, "floquet", lambda *a, **k: calls.append(k.get("start")) or real(*a, **k))
    swept = module.floquet_sweep(paper_base, [20.0, 10.0])
    assert swept.found_by.tolist() == ["rest", "previous"] and len(calls) == 3
    assert calls[0] is None and calls[1] is not None and calls[2] is None
    direct = real(paper_base, 10.0)
    np.testing.assert_allclose(swept.orbits[1], direct.orbit, rtol=0, atol=1e-9 * np.abs(direct.orbit).max())
    assert swept.unstable_ranges == [] and swept.tip_amplitude[1] == pytest.approx(direct.tip_amplitude, rel=1e-6)


@pytest.mark.xdist_group("floquet_two_modes")
def test_floquet_start_must_be_a_result_on_the_same_model_and_hub(paper_base, two_modes_at_20):
    with pytest.raises(ValueError, match="start=ndarray: expected a FloquetResult"):
        floquet(paper_base, 5.0, start=np.zeros(8))
    with pytest.raises(ValueError, match="same model and hub"):
        floquet(paper_base, 5.0, start=two_modes_at_20)
    from armocp.linear import floquet_sweep
    with pytest.raises(ValueError, match="continuation='yes' is not a bool"):
        floquet_sweep(paper_base, [5.0], continuation="yes")


def test_floquet_prescribed_hub_keeps_the_exact_double_multiplier_one(paper_base):
    """phi'' = 0: the monodromy matrix is block-triangular with the Jordan block [[1, T], [0, 1]] of (phi, phi').
    Its multipliers are the exact pair 1 (eigvals of the whole matrix would split it by the square root of
    the round-off) and the eigenvalues of the rest, which below the critical speeds of the undamped base
    lie on the unit circle to the integration's accuracy."""
    r = floquet(paper_base, 20.0)
    fr = RotatingFrame(paper_base, "prescribed")
    i, j = fr.i_phi, fr.n + fr.i_phi
    expected = np.zeros((2, 2 * fr.n))
    expected[0, i], expected[0, j], expected[1, j] = 1.0, r.period, 1.0
    np.testing.assert_allclose(r.monodromy[[i, j]], expected, rtol=0, atol=1e-12)
    assert np.count_nonzero(r.multipliers == 1.0) == 2
    rest = [k for k in range(2 * fr.n) if k not in (i, j)]
    np.testing.assert_allclose(np.sort_complex(r.multipliers[r.multipliers != 1.0]),
                               np.sort_complex(np.linalg.eigvals(r.monodromy[np.ix_(rest, rest)])), rtol=1e-12)
    assert np.abs(np.abs(r.multipliers) - 1.0).max() < 1e-8


def test_floquet_compiled_and_interpreted_right_hand_sides_agree(monkeypatch):
    """With a C compiler the variational equations are compiled and solved by functional iteration at
    1/100 of the tolerances; without one (ARMOCP_JIT=0) they are interpreted and solved by Newton. The
    two routes find the same orbit and multipliers (1 rad/s on the paper's base)."""
    fast = floquet(ArmModel(ArmParameters.paper(**PAPER_BASE), (1,)), 1.0)
    monkeypatch.setenv("ARMOCP_JIT", "0")
    slow_model = ArmModel(ArmParameters.paper(**PAPER_BASE), (1,))
    slow = floquet(slow_model, 1.0)
    assert not _shooting(RotatingFrame(slow_model, "prescribed"), "adams", 1e-10, 1e-12).compiled
    np.testing.assert_allclose(fast.orbit, slow.orbit, rtol=0, atol=1e-9 * np.abs(slow.orbit).max())
    np.testing.assert_allclose(np.sort_complex(fast.multipliers), np.sort_complex(slow.multipliers), rtol=0, atol=1e-7)
    assert abs(fast.max_multiplier - 1.0) < 1e-7 and abs(slow.max_multiplier - 1.0) < 1e-7


@pytest.mark.slow
def test_at_low_speed_shooting_starts_on_the_quasi_static_motion(paper_base):
    """At 0.3 rad/s (base forcing 0.6 rad/s, the frozen system's slowest frequency 5.4 rad/s) the base
    follows the frozen equilibrium: starting from it with its rate puts the first shot 100 times
    closer to the orbit than the frozen equilibrium at rest, and one Newton step finds the orbit.
    Near the base's frequencies (7.5 rad/s) the motion is not quasi-static: no such start."""
    Om = 0.3
    fr = RotatingFrame(paper_base, "prescribed")
    h0 = _frozen_equilibrium(fr, Om)
    start = _quasi_static_start(fr, Om, h0)
    shots = _shooting(fr, "adams", 1e-10, 1e-12)
    c = float(np.abs(h0).max())
    at_rest = np.abs(shots.residual(np.r_[h0, np.zeros(fr.n)], Om, c)).max()
    assert np.abs(shots.residual(start, Om, c)).max() < 1e-2 * at_rest
    r = floquet(paper_base, Om)
    assert r.newton_iterations == 1 and abs(r.max_multiplier - 1.0) < 1e-7
    assert _quasi_static_start(fr, 7.5, _frozen_equilibrium(fr, 7.5)) is None


def test_floquet_bad_method(paper_base):
    with pytest.raises(ValueError, match="method='rk4'"):
        floquet(paper_base, 5.0, method="rk4")


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("speed", [math.nan, math.inf, "fast"])
def test_bad_speed(speed):
    with pytest.raises(ValueError, match="hub_speed"):
        linearize(ArmModel(ArmParameters.paper(), (1,)), speed)


def test_anisotropic_base_points_to_floquet():
    m = ArmModel(ArmParameters.paper(S1=100.0, S2=1e6), (1,))
    for fn in (lambda: linearize(m, 1.0), lambda: campbell(m, [1.0])):
        with pytest.raises(ValueError, match="floquet"):
            fn()


def test_non_equilibrium_operating_point_rejected():
    m = ArmModel(ArmParameters.paper(S1=100.0, S2=100.0), (1,))
    with pytest.raises(ValueError, match="not an equilibrium"):
        linearize(m, 2.0, operating_point=[0.0, 0.0, 0.0, 0.0])   # base not displaced
    h = equilibrium(m, 2.0)
    assert linearize(m, 2.0, operating_point=h).nstates == 8


def test_bad_hub():
    with pytest.raises(ValueError, match="hub="):
        linearize(ArmModel(ArmParameters.paper(), (1,)), 0.0, hub="clamped")


@pytest.mark.parametrize("Om", [5.0, 8.0, 20.0])
def test_isotropic_base_whirl_frequencies(Om):
    """Flapwise arm (rigid in the plane), isotropic base: rotating-frame base frequencies |sqrt(K/m) +- Omega|."""
    p = ArmParameters.paper(S1=100.0, S2=100.0, setting_angle=math.pi / 2)
    m = ArmModel(p, (1,))
    lam = control.poles(linearize(m, Om))
    wb = math.sqrt(p.K_X / (p.arm_mass + p.hub_mass))
    w = np.sort(np.abs(lam.imag[lam.imag > 1e-9]))
    base = np.sort([abs(wb - Om), wb + Om])
    assert np.min(np.abs(w[:, None] - base[None, :]), axis=0).max() < 1e-9 * (wb + Om)
    assert np.abs(lam.real).max() < 1e-9      # stable below and above the critical speed (band 6.72-7.6 excluded)


def test_anisotropic_base_stable_below_and_unstable_between_its_critical_speeds():
    """Soft anisotropic base (critical speeds sqrt(K/m) = 6.7 and 13.4 rad/s): steady rotation is stable
    well below the first and unstable midway between them (growth > 0.1 /s); the sweep reports it."""
    from armocp.linear import floquet_sweep
    p = ArmParameters.paper(S1=100.0, S2=400.0)
    m = ArmModel(p, (1,))
    mt = p.arm_mass + p.hub_mass
    lo, hi = math.sqrt(p.K_X / mt), math.sqrt(p.K_Y / mt)
    res = floquet_sweep(m, [0.5 * lo, 0.5 * (lo + hi)])
    assert res.growth[0] < 1e-6 and res.growth[1] > 0.1
    assert res.unstable_ranges == [(0.5 * (lo + hi), 0.5 * (lo + hi))]


def test_python_control_operations_work():
    sys = linearize(ArmModel(ArmParameters.paper(damping_ratio=0.01), (1, 2)), 0.0, hub="free")
    tip = sys[sys.output_labels.index("tip_deflection"), 0]
    w = np.logspace(0, 3, 50)
    resp = control.frequency_response(tip, w)
    assert np.all(np.isfinite(np.abs(resp.frdata)))
    with np.errstate(invalid="ignore", divide="ignore"):      # the hub's rigid-body poles have wn = 0
        wn, zeta, _ = control.damp(sys, doprint=False)
    arm = (wn > 1) & (wn < 100)
    assert np.all(zeta[arm] > 0.005)      # damping is set on the clamped modes; the free-hub modes carry it
    assert np.all(np.isfinite(control.zeros(tip)))


def test_anisotropic_base_at_rest_is_lti():
    """At rest the rotating and inertial frames coincide, so any base linearises; poles = ODE Jacobian."""
    m = ArmModel(ArmParameters.paper(S1=100.0, S2=1e6), (1,))
    a = control.poles(linearize(m, 0.0, hub="free"))
    b = np.linalg.eigvals(linearize_trajectory(m, np.zeros(m.n_states))[0])
    np.testing.assert_allclose(np.sort(a.imag), np.sort(b.imag), rtol=1e-9, atol=1e-6)
