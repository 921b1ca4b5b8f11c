import math

import casadi as ca
import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cantilever_root
from armocp.numpy_rhs import NumpyRHS

RIGID = dict(S1=math.inf, S2=math.inf)


def linear_mk(model, held=("theta",)):
    """Mass and stiffness matrices at rest, with the named coordinates held fixed."""
    g = ca.SX.sym("g", model.n_dof)
    K = -np.array(ca.Function("K", [g], [ca.jacobian(model.forces(g, np.zeros(model.n_dof)), g)])(np.zeros(model.n_dof)))
    M = np.array(model.mass_matrix(np.zeros(model.n_dof)))
    free = [i for i, n in enumerate(model.coordinate_names) if n not in held]
    return M[np.ix_(free, free)], K[np.ix_(free, free)]


def frequencies(M, K):
    from scipy.linalg import eigh
    return np.sqrt(np.abs(eigh(K, M, eigvals_only=True)))


@pytest.mark.parametrize("modes", [(1,), (3,), (1, 2, 3), (1, 2, 3, 4, 5), (2, 5, 8), tuple(range(1, 11))])
@pytest.mark.parametrize("psi", [0.0, 0.7, math.pi / 2])
def test_clamped_hub_rigid_base_gives_cantilever_frequencies(modes, psi):
    p = ArmParameters.paper(setting_angle=psi, **RIGID)
    model = ArmModel(p, modes)
    w = frequencies(*linear_mk(model))
    expected = np.sort([p.beta * cantilever_root(n) ** 2 for n in modes])
    np.testing.assert_allclose(w, expected, rtol=1e-8)


STATES = np.random.default_rng(7).normal(size=(4, 16))


@pytest.mark.parametrize("modes", [(1,), (3,), (1, 2, 3)])
@pytest.mark.parametrize("kw", [dict(), dict(setting_angle=0.9), dict(setting_angle=math.pi / 2, **RIGID),
                                dict(S1=100.0, damping_ratio=0.03, hub_radius=0.5), dict(hub_radius=0.0, **RIGID)],
                         ids=["paper", "psi0.9", "flap-rigid", "soft-damped", "C0-rigid"])
@pytest.mark.parametrize("k", range(2))
def test_automatic_lagrange_equals_hand_written_projection(modes, kw, k):
    """Two independent routes to the same equations: CasADi AD of the Lagrangian vs. J^T A by hand."""
    model = ArmModel(ArmParameters.paper(**kw), modes, equations="euler_lagrange")
    rhs = NumpyRHS(model)
    x = 0.03 * STATES[k, : model.n_states] / np.repeat(np.r_[[1.0] * (model.n_dof - model.n_modes),
                                                            [cantilever_root(m) for m in modes]], 2)[: model.n_states]
    x[model.i_theta] = 1.3                              # a general hub angle
    T = 2.5
    M_ad = np.array(model.mass_matrix(x[: model.n_dof]))
    M_np, f_np = rhs.mass_and_force(x, T)
    f_ad = np.array(model.forces(x[: model.n_dof], x[model.n_dof:])).ravel() + model.input_matrix * T
    scale_M = np.abs(M_np).max()
    assert np.abs(M_ad - M_np).max() <= 1e-13 * scale_M
    assert np.abs(f_ad - f_np).max() <= 1e-11 * (np.abs(f_np).max() + T)


def test_mass_matrix_symmetric_positive_definite():
    model = ArmModel(ArmParameters.paper(setting_angle=0.4), (1, 2, 3))
    g = np.r_[0.001, -0.002, 0.8, 0.02, -0.003, 0.001]
    M = np.array(model.mass_matrix(g))
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("modes", [(1,), (1, 2, 3), (5,)])
def test_quadrature_nodes_are_converged(modes):
    """The default number of span nodes resolves the equations: doubling it changes nothing."""
    p = ArmParameters.paper(setting_angle=0.3)
    a, b = ArmModel(p, modes), None
    b = ArmModel(p, modes, nodes=2 * a.nodes)
    x = np.zeros(a.n_states)
    x[a.i_q] = 0.05 / np.array([cantilever_root(m) for m in modes])      # slopes ~ 0.05
    x[a.n_dof + a.i_theta] = 1.0
    x[a.n_dof + a.i_q.start:] = 0.3
    ya, yb = np.array(a.ode(x, 1.0)).ravel(), np.array(b.ode(x, 1.0)).ravel()
    assert np.abs(ya - yb).max() <= 1e-11 * np.abs(yb).max()


def test_fewer_nodes_than_resolve_the_modes_warn():
    """Six modes on eight span nodes (47 resolve them): the highest frequencies are the quadrature's, and it says so."""
    with pytest.warns(RuntimeWarning, match="nodes=8 is fewer than the 47 that resolve mode 6"):
        ArmModel(ArmParameters.paper(), (1, 2, 3, 4, 5, 6), nodes=8)


def test_rigid_base_drops_base_coordinates():
    m = ArmModel(ArmParameters.paper(**RIGID), (1, 2))
    assert m.state_names == ("theta", "q1", "q2", "theta_dot", "q1_dot", "q2_dot")
    assert m.n_states == 6


def test_energy_function_is_kinetic_plus_potential():
    m = ArmModel(ArmParameters.paper(), (1,))
    x = m.state(q1=0.01, theta_dot=0.4, X=1e-6)
    ke, pe = (float(v) for v in m.energy_parts(x))
    p = m.params
    # potential: bending + base spring, by hand
    from armocp.modes import paper_betas
    b = paper_betas(1)
    pe_hand = 0.5 * p.flexural_rigidity / p.length * (b["beta2"] * 0.01**2 + b["beta9"] * 0.01**4) + 0.5 * p.K_X * (3e-6) ** 2
    assert pe == pytest.approx(pe_hand, rel=1e-12)
    assert float(m.energy(x)) == pytest.approx(ke + pe, rel=1e-15)


def test_paper_formulation_one_mode_only():
    with pytest.raises(ValueError, match="one mode"):
        ArmModel(ArmParameters.paper(), (1, 2), formulation="paper")
    with pytest.raises(ValueError, match="formulation="):
        ArmModel(ArmParameters.paper(), (1,), formulation="exact")


def test_outputs_are_si():
    m = ArmModel(ArmParameters.paper(), (1, 3))
    x = m.state(q1=0.01, q3=-0.002, theta=0.3, theta_dot=0.2, X=1e-5, Y=-2e-5)
    y = dict(zip(m.output_names, np.array(m.outputs(x)).ravel()))
    assert y["tip_deflection"] == pytest.approx(3.0 * (0.01 - 0.002), rel=1e-14)
    assert y["base_X"] == pytest.approx(3e-5) and y["base_Y"] == pytest.approx(-6e-5)
    assert y["hub_angle"] == 0.3 and y["hub_speed"] == 0.2
    from armocp import mode_shape
    moment = 756.0 / 3.0 * (0.01 * mode_shape(1)(0.0, 2) - 0.002 * mode_shape(3)(0.0, 2))
    assert y["root_moment"] == pytest.approx(moment, rel=1e-13)


def test_unknown_state_name():
    m = ArmModel(ArmParameters.paper(), (1,))
    with pytest.raises(ValueError, match="unknown state 'q2'"):
        m.state(q2=1.0)


@pytest.mark.parametrize("form", ["dae", "implicit_dae"])
def test_public_dae_forms_run_in_casadi_integrator(form):
    """Both DAE forms, handed straight to casadi.integrator, give the same constant-torque response."""
    m = ArmModel(ArmParameters.paper(), (1,))
    dae = getattr(m, form)()
    solver = "cvodes" if form == "dae" else "idas"
    opts = {"reltol": 1e-12, "abstol": 1e-14}
    if form == "implicit_dae":
        opts.update(calc_ic=True, suppress_algebraic=True)      # as the docstring advises
    F = ca.integrator("F", solver, dae, 0.0, [0.5, 1.0], opts)
    x0 = m.state(q1=0.002)
    args = {"x0": x0, "p": 1.5}
    if form == "implicit_dae":
        args["z0"] = np.array(m.ode(x0, 1.5)).ravel()[m.n_dof:]
    xf = np.array(F(**args)["xf"])[:, -1]
    from armocp import simulate
    ref = simulate(m, 1.5, 1.0, x0=x0, rtol=1e-12, atol=1e-14, t_eval=[0.0, 1.0], method="cvodes_adams").x[:, -1]
    slow = [m.state_names.index(n) for n in ("theta", "q1", "theta_dot", "q1_dot")]
    np.testing.assert_allclose(xf[slow], ref[slow], rtol=1e-7, atol=1e-12)
    # the base is a fast (~700 rad/s) undamped mode: ~110 periods of phase error at rtol 1e-12
    np.testing.assert_allclose(xf, ref, rtol=1e-4, atol=1e-12)


def test_bad_paper_fixes():
    with pytest.raises(ValueError, match="unknown"):
        ArmModel(ArmParameters.paper(), (1,), "paper", paper_fixes=["beta8"])
    with pytest.raises(ValueError, match="formulation='paper' only"):
        ArmModel(ArmParameters.paper(), (1,), paper_fixes=["beta5_inner_limit"])


@pytest.mark.parametrize("modes", [(1,), (1, 2), (1, 2, 3)])
@pytest.mark.parametrize("base", ["paper", "rigid"])
@pytest.mark.parametrize("equations", ["euler_lagrange", "projection"])
def test_the_node_form_in_matrix_operations_is_the_monomial_form(modes, base, equations):
    """Two writings of one Lagrangian: scalar monomials (SX) and dense node sums (MX, numerical solve)."""
    import casadi as ca
    p = ArmParameters.paper(setting_angle=0.6, damping_ratio=0.02)
    if base == "rigid":
        p = p.replace(S1=math.inf, S2=math.inf)
    a = ArmModel(p, modes, span_integrals="monomial")
    b = ArmModel(p, modes, span_integrals="nodes", equations=equations)
    assert a.symbolic is ca.SX and b.symbolic is ca.MX and b.equations == equations
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = rng.normal(size=a.n_states) * np.r_[np.full(a.n_dof, 0.01), np.full(a.n_dof, 0.3)]
        Ma, Mb = np.array(a.mass_matrix(x[:a.n_dof])), np.array(b.mass_matrix(x[:a.n_dof]))
        np.testing.assert_allclose(Mb, Ma, rtol=0, atol=1e-13 * np.abs(Ma).max())
        fa, fb = np.array(a.forces(x[:a.n_dof], x[a.n_dof:])), np.array(b.forces(x[:a.n_dof], x[a.n_dof:]))
        np.testing.assert_allclose(fb, fa, rtol=0, atol=1e-11 * np.abs(fa).max())
        ya, yb = np.array(a.ode(x, 1.3)).ravel(), np.array(b.ode(x, 1.3)).ravel()
        np.testing.assert_allclose(yb, ya, rtol=0, atol=1e-10 * np.abs(ya).max())
        assert float(b.energy(x)) == pytest.approx(float(a.energy(x)), rel=1e-13)
