"""A tip payload (mass and rotary inertia): the frequency equation, the payload basis, the model's
frequencies against it as the modes grow, the two routes, energy, and bad input."""

import json
import math

import numpy as np
import pytest
import scipy.linalg as sl
from scipy.optimize import brentq

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
from armocp.errors import InvalidArgument, InvalidType
from armocp.modes import gauss_legendre, mode_shape
from armocp.numpy_rhs import NumpyRHS
from armocp.payload_modes import payload_frequency_determinant, payload_mode_shape, payload_root
from armocp.problems import ProblemError, parse_problem

RIGID = ArmParameters.paper(S1=math.inf, S2=math.inf)
MB, L = RIGID.arm_mass, RIGID.length


def loaded(mu, j, params=RIGID):
    return params.replace(tip_mass=mu * params.arm_mass, tip_inertia=j * params.arm_mass * params.length**2)


def clamped_frequencies(params, n_modes, basis):
    """p_n^2 = omega_n / beta of the model with the hub held fixed, at rest (rigid base)."""
    m = ArmModel(params, tuple(range(1, n_modes + 1)), basis=basis)
    M, _, K = m.linear_matrices()
    keep = np.arange(m.i_theta + 1, m.n_dof)
    w2 = sl.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(w2) / params.beta


def boundary_determinant(p, mu, j):
    """The 4 x 4 determinant of the clamped-free beam's boundary conditions with the payload, built
    numerically from Y = a cos + b sin + c cosh + d sinh (no closed form), scaled by e^-2p."""
    def rows(x):
        # d^k/dxi^k (k = 0..3) of cos, sin, cosh, sinh of p xi, at xi = x
        c, s, ch, sh = math.cos(p * x), math.sin(p * x), math.cosh(p * x), math.sinh(p * x)
        table = [(c, s, ch, sh), (-s, c, sh, ch), (-c, -s, ch, sh), (s, -c, sh, ch)]
        return np.array([[p**k * v for v in table[k]] for k in range(4)])
    r0, r1 = rows(0.0), rows(1.0)
    A = np.vstack([r0[0], r0[1], r1[2] - j * p**4 * r1[1], r1[3] + mu * p**4 * r1[0]])
    A[:, 2:] *= math.exp(-p)
    return np.linalg.det(A) / p**3


CASES = [(0.5, 0.0), (1.0, 0.0), (2.0, 0.0), (1.0, 0.1), (0.0, 0.2), (2.0, 0.3)]


@pytest.mark.parametrize("mu,j", CASES)
def test_frequency_equation_roots_are_those_of_the_boundary_conditions(mu, j):
    """The closed-form equation and the boundary-value determinant built numerically share their roots."""
    for n in (1, 2, 3, 4, 5):
        p = payload_root(n, mu, j)
        q = brentq(boundary_determinant, p - 1e-3, p + 1e-3, args=(mu, j), xtol=1e-14)
        assert abs(p - q) < 1e-9 * p
        assert abs(payload_frequency_determinant(p, mu, j)) < 1e-13 * (1 + mu * p) * (1 + j * p**3)


def test_first_root_with_a_tip_mass_matches_the_tabulated_values():
    """p_1 of a cantilever with a tip mass of 0.5, 1 and 2 beam masses: 1.4200, 1.2479, 1.0762, as tabulated
    for this classical problem (e.g. Blevins, Formulas for natural frequency and mode shape, 1979)."""
    for mu, p1 in ((0.5, 1.4200), (1.0, 1.2479), (2.0, 1.0762)):
        assert payload_root(1, mu, 0.0) == pytest.approx(p1, abs=6e-5)


@pytest.mark.parametrize("mu", [1e6, 1e10, 1e14, 1e20])
def test_a_heavy_payload_has_the_spring_mass_and_clamped_pinned_limits(mu):
    """Under a tip mass mu beam masses the first root tends to (3 / mu)^(1/4) (the tip mass on the beam's static
    stiffness 3 EI / L^3) and the second to the clamped-pinned root 3.926602 (the tip barely moves)."""
    assert payload_root(1, mu, 0.0) == pytest.approx((3.0 / mu) ** 0.25, rel=1e-6 * max(1.0, 1e8 / mu))
    assert payload_root(2, mu, 0.0) == pytest.approx(3.9266023120, rel=1e-4)


def test_no_payload_gives_the_cantilever():
    for n in (1, 3, 8, 15):
        assert payload_root(n, 0.0, 0.0) == mode_shape(n).p
        assert payload_mode_shape(n, 0.0, 0.0) is mode_shape(n)
        tiny = payload_mode_shape(n, 1e-300, 0.0)
        xi = np.linspace(0.0, 1.0, 9)
        for k in range(4):
            assert np.allclose(tiny(xi, k), mode_shape(n)(xi, k), rtol=0, atol=1e-12 * (1 + mode_shape(n).p ** k))


@pytest.mark.parametrize("mu,j", CASES)
def test_payload_modes_satisfy_their_boundary_conditions(mu, j):
    """Clamped root, Phi''(1) = j p^4 Phi'(1), Phi'''(1) = -mu p^4 Phi(1), int Phi^2 = 1/4, up to mode 20."""
    xi, w = gauss_legendre(120)
    for n in (1, 2, 3, 8, 14, 20):
        m = payload_mode_shape(n, mu, j)
        p = m.p
        assert float(w @ m(xi) ** 2) == pytest.approx(0.25, rel=1e-13) and float(m(1.0)) >= 0.0
        assert abs(float(m(0.0))) < 1e-13 and abs(float(m(0.0, 1))) < 1e-12 * p
        assert abs(float(m(1.0, 2) - j * p**4 * m(1.0, 1))) < 1e-11 * p**2 * (1 + j * p**2)
        assert abs(float(m(1.0, 3) + mu * p**4 * m(1.0, 0))) < 1e-11 * p**3 * (1 + mu * p)


@pytest.mark.parametrize("mu", [0.5, 1.0, 2.0])
def test_clamped_free_modes_converge_to_the_tip_mass_frequencies(mu):
    """Rayleigh-Ritz on the cantilever's modes: from above, monotonically, within 1e-3 at 10 modes."""
    exact = np.array([payload_root(n, mu, 0.0) ** 2 for n in (1, 2, 3)])
    errors = []
    for n_modes in (4, 6, 8, 10):
        f = clamped_frequencies(loaded(mu, 0.0), n_modes, "clamped_free")[:3]
        assert np.all(f >= exact * (1 - 1e-12))
        errors.append(np.max(f / exact - 1.0))
    assert all(a > b for a, b in zip(errors, errors[1:]))
    assert errors[-1] < 1e-3 < errors[1]


@pytest.mark.parametrize("mu,j", CASES)
def test_payload_basis_gives_the_exact_frequencies(mu, j):
    exact = np.array([payload_root(n, mu, j) ** 2 for n in (1, 2, 3)])
    f = clamped_frequencies(loaded(mu, j), 3, "payload")
    assert np.allclose(f, exact, rtol=1e-10, atol=0)


def test_rotary_inertia_is_slow_in_the_cantilever_basis_and_auto_picks_the_payload_basis():
    """J_t = 0.1 m_b l^2 with m_t = m_b: 12 cantilever modes still miss the 2nd and 3rd frequency by > 5 %."""
    p = loaded(1.0, 0.1)
    exact = np.array([payload_root(n, 1.0, 0.1) ** 2 for n in (1, 2, 3)])
    f = clamped_frequencies(p, 12, "clamped_free")[:3]
    assert np.all(f / exact - 1.0 > np.array([1e-4, 0.05, 0.05]))
    assert ArmModel(p, (1,)).basis == "payload"
    assert ArmModel(RIGID, (1,)).basis == "clamped_free"


def test_free_hub_frequencies_agree_in_the_two_bases():
    """With the hub free neither basis is exact; the payload basis converges fast and the cantilever's
    slowly towards the same first frequency (j = 0: 6 digits at 6 payload modes)."""
    def free(params, n, basis):
        m = ArmModel(params, tuple(range(1, n + 1)), basis=basis)
        M, _, K = m.linear_matrices()
        return np.sqrt(np.clip(sl.eigh(K, M, eigvals_only=True), 0, None))[1:4]
    p = loaded(1.0, 0.0)
    ref = free(p, 12, "payload")
    assert free(p, 6, "payload")[0] == pytest.approx(ref[0], rel=1e-6)
    assert free(p, 14, "clamped_free")[0] == pytest.approx(ref[0], rel=5e-5)
    assert free(p, 3, "clamped_free")[0] > free(p, 6, "clamped_free")[0] > ref[0]


def quasi_static_tip(model):
    """Tip deflection [m] per unit hub acceleration [rad/s^2] of the linearisation at rest: q'' = 0, the base at
    rest, the hub accelerating at 1 rad/s^2: M[:, theta] + K g = b T solved for g (theta excluded) and T."""
    M, _, K = model.linear_matrices()
    i = model.i_theta
    rows = [k for k in range(model.n_dof) if k != i]
    g = np.linalg.solve(K[np.ix_(rows, rows)], -M[rows, i])
    q = g[[rows.index(k) for k in range(model.n_dof)[model.i_q]]]
    return -model.params.length * float(model.tip_values @ q)


def cantilever_tip(p):
    """Beam theory: a clamped Euler-Bernoulli cantilever under the inertial loads of a unit hub acceleration,
    bending at the setting angle psi to the plane of rotation: (m r cos psi l^4 / 8 + 11 m l^5 / 120 cos psi
    + m_t (r + l) cos psi l^3 / 3 + J_t cos psi l^2 / 2) / EI."""
    m, r, l_, EI = p.mass_per_length, p.hub_radius, p.length, p.flexural_rigidity
    return math.cos(p.setting_angle) * (m * r * l_**4 / 8 + 11 * m * l_**5 / 120 + p.tip_mass * (r + l_) * l_**3 / 3
                                        + p.tip_inertia * l_**2 / 2) / EI


@pytest.mark.parametrize("extra,rel", [(dict(), 5e-6), (dict(tip_mass=12.0375), 1e-7),
                                       (dict(tip_mass=12.0375, tip_inertia=10.83), 3e-7),
                                       (dict(tip_mass=1.8, setting_angle=0.785), 1e-6),
                                       (dict(tip_mass=1.8, S1=math.inf, S2=math.inf), 1e-6)])
def test_quasi_static_deflection_under_hub_acceleration_is_the_cantilevers(extra, rel):
    """A steady hub acceleration bends the arm like a static cantilever under its inertial loads: the
    linearisation (5 modes, the basis ``auto`` picks) agrees with beam theory, payload and rotary inertia
    included, as closely as 5 modes allow (bare arm 2.3e-6; one mode is 0.5 % off)."""
    p = ArmParameters.paper().replace(**extra)
    assert quasi_static_tip(ArmModel(p, (1, 2, 3, 4, 5))) == pytest.approx(cantilever_tip(p), rel=rel)
    assert abs(quasi_static_tip(ArmModel(p, (1,))) / cantilever_tip(p) - 1) > 10 * rel


def test_rigid_inertia_includes_the_payload():
    p = RIGID.replace(tip_mass=3.0, tip_inertia=0.4)
    assert p.rigid_inertia == pytest.approx(RIGID.rigid_inertia + 3.0 * (0.2 + 3.0) ** 2 + 0.4, rel=1e-15)
    m = ArmModel(p, (1, 2))
    M, _, _ = m.linear_matrices()
    assert M[m.i_theta, m.i_theta] == pytest.approx(p.rigid_inertia, rel=1e-12)


@pytest.mark.parametrize("basis", ["clamped_free", "payload"])
@pytest.mark.parametrize("extra", [dict(setting_angle=0.3), dict(setting_angle=1.2, S1=1e3, S2=2e3),
                                   dict(S1=math.inf, S2=math.inf, damping_ratio=0.03)])
def test_two_routes_and_two_span_forms_agree_with_a_payload(basis, extra):
    """AD of the energies (monomial SX and node MX forms) against the hand-written Newton-Euler numpy route."""
    p = ArmParameters.paper(tip_mass=6.0, tip_inertia=0.5, **extra)
    x_rng = np.random.default_rng(7)
    for modes in ((1,), (1, 2, 3)):
        forms = [ArmModel(p, modes, basis=basis, span_integrals=s) for s in ("monomial", "nodes")]
        x = 0.2 * x_rng.normal(size=forms[0].n_states)
        ref = NumpyRHS(forms[0], lambda t: 2.0)(0.0, x)
        for m in forms:
            got = np.asarray(m.ode(x, 2.0)).ravel()
            assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
        assert float(forms[0].energy(x)) == pytest.approx(float(forms[1].energy(x)), rel=1e-13)


def test_energy_constant_without_torque_with_a_payload():
    m = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf, tip_mass=6.0, tip_inertia=0.5), (1, 2))
    tr = simulate(m, 0.0, 10.0, x0=m.state(q1=0.01, theta_dot=0.5), rtol=1e-12, atol=1e-15, method="cvodes_adams")
    assert np.abs(tr.energy / tr.energy[0] - 1.0).max() < 1e-8


def test_energy_gain_equals_torque_work_with_a_payload():
    m = ArmModel(ArmParameters.paper(tip_mass=6.0, tip_inertia=0.5, setting_angle=0.4), (1, 2))
    T = cycloidal_torque(m, math.radians(22.5), 5.0)
    tr = simulate(m, T, 7.0, rtol=1e-9, atol=1e-12)
    gained = tr.energy - tr.energy[0]
    assert np.abs(gained - tr.work).max() <= 1e-7 * np.abs(gained).max()
    assert float(np.interp(5.0, tr.t, tr.hub_angle)) == pytest.approx(math.radians(22.5), rel=2e-2)


@pytest.mark.parametrize("field,value", [("tip_mass", -1.0), ("tip_mass", math.nan), ("tip_inertia", -0.1),
                                         ("tip_inertia", math.inf), ("tip_mass", True), ("tip_mass", "1")])
def test_bad_payload_is_refused_with_its_name(field, value):
    with pytest.raises((InvalidArgument, InvalidType), match=field):
        ArmParameters.paper(**{field: value})


def test_payload_needs_the_derived_equations_and_a_known_basis():
    p = ArmParameters.paper(tip_mass=1.0)
    with pytest.raises(InvalidArgument, match="payload"):
        ArmModel(p, (1,), "paper")
    with pytest.raises(InvalidArgument, match="basis"):
        ArmModel(p, (1,), basis="free_free")
    with pytest.raises(InvalidArgument, match="basis='payload' needs formulation='derived'"):
        ArmModel(ArmParameters.paper(), (1,), "paper", basis="payload")
    with pytest.raises(InvalidArgument, match="mass_ratio"):
        payload_root(1, -0.5, 0.0)


def test_payload_in_problem_files_and_summary(tmp_path):
    doc = {"problem": {"task": "simulate"}, "parameters": {"tip_mass": 6.0, "tip_inertia": 0.5},
           "model": {"modes": [1, 2], "basis": "payload"}, "simulate": {"t_final": 6.0}}
    prob = parse_problem(doc, source="t.toml")
    assert prob.params.tip_mass == 6.0 and prob.model().basis == "payload"
    with pytest.raises(ProblemError, match="parameters.tip_mass"):
        parse_problem({**doc, "parameters": {"tip_mass": -2.0}}, source="t.toml")
    with pytest.raises(ProblemError, match="model.basis"):
        parse_problem({**doc, "model": {"modes": [1], "basis": "nope"}}, source="t.toml")
    from armocp.tasks import run
    run(prob, tmp_path / "out")
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["parameters"]["tip_mass"] == 6.0 and s["parameters"]["tip_inertia"] == 0.5
    assert s["parameter_units"]["tip_inertia"] == "kg m^2" and s["basis"] == "payload"


@pytest.mark.slow
def test_a_design_robust_over_the_payload_beats_the_nominal_one_off_nominal():
    """Two modes, payloads 0.5 and 1.5 m_b beside the nominal m_b: the robust torque (single shooting,
    summed terminal energies) leaves far less than the nominal design at the off-nominal payloads, and
    both bring the nominal arm to rest."""
    from armocp.ocp import RestToRest, solve_rest_to_rest, verify
    p0 = ArmParameters.paper()
    arm = lambda r: ArmModel(p0.replace(tip_mass=r * p0.arm_mass), (1, 2))          # noqa: E731
    angle = math.radians(22.5)
    nominal = solve_rest_to_rest(RestToRest(arm(1.0), angle, 5.0), richer_modes=0)
    robust = solve_rest_to_rest(RestToRest(arm(1.0), angle, 5.0, robust_models=(arm(0.5), arm(1.5)),
                                           robust_measure="sum"), richer_modes=0)
    assert nominal.success and robust.success
    assert robust.verification.residual_tip_amplitude < 1e-7 and nominal.verification.residual_tip_amplitude < 1e-7
    for r in (0.5, 1.5):
        off_nominal = verify(RestToRest(arm(r), angle, 5.0), nominal.torque).residual_tip_amplitude
        off_robust = verify(RestToRest(arm(r), angle, 5.0), robust.torque).residual_tip_amplitude
        assert off_nominal > 1e-5 and off_robust < 1e-3 * off_nominal
