import math

import numpy as np
import pytest
from conftest import read_table

from armocp.modes import (
    cantilever_gamma,
    cantilever_root,
    cumulative_matrix,
    gauss_legendre,
    modal_integrals,
    mode_shape,
    paper_betas,
    validate_modes,
)

REF = np.array([[float(r[k]) for k in ("n", "p_n", "p_n_squared", "gamma_n")] for r in read_table("cantilever_modes.csv")])


@pytest.mark.parametrize("row", REF, ids=[f"n={int(r[0])}" for r in REF])
def test_roots_and_gamma_match_reference(row):
    n, p, p2, gamma = row
    # the table gives p_n to 12 significant digits, gamma_n to 9: compare to 1e-9
    assert abs(cantilever_root(int(n)) - p) <= 1e-9 * p
    assert abs(cantilever_root(int(n)) ** 2 - p2) <= 1e-8 * p2
    assert abs(cantilever_gamma(int(n)) - gamma) <= 1e-9


@pytest.mark.parametrize("n", range(1, 21))
def test_root_solves_frequency_equation(n):
    p = cantilever_root(n)
    assert abs(np.cos(p) * np.cosh(p) + 1.0) <= 1e-15 * np.cosh(p) * 8
    assert abs(p - (n - 0.5) * np.pi) < 0.35


@pytest.mark.parametrize("n", range(1, 21))
def test_mode_boundary_conditions_and_normalisation(n):
    m = mode_shape(n)
    p = m.p
    assert m(1.0) == pytest.approx(1.0, abs=1e-13)
    assert abs(m(0.0)) < 1e-12 and abs(m(0.0, 1)) < 1e-12 * p
    assert abs(m(1.0, 2)) < 1e-9 * p**2 and abs(m(1.0, 3)) < 1e-9 * p**3
    xi = np.linspace(0, 1, 101)
    assert np.allclose(m(xi, 4), p**4 * m(xi), rtol=0, atol=1e-9 * p**4)
    assert np.all(np.isfinite(m(xi, 2))) and np.abs(m(xi)).max() < 3.0


def test_stable_form_matches_textbook_form_where_textbook_is_accurate():
    xi = np.linspace(0, 1, 51)
    for n in (1, 2, 3):
        m = mode_shape(n)
        p, g = m.p, m.gamma
        raw = np.cosh(p * xi) - np.cos(p * xi) - g * (np.sinh(p * xi) - np.sin(p * xi))
        raw1 = np.cosh(p) - np.cos(p) - g * (np.sinh(p) - np.sin(p))
        assert np.allclose(m(xi), raw / raw1, atol=1e-12)


def test_orthogonality_up_to_20_modes():
    I = modal_integrals(tuple(range(1, 21)))
    for A in (I.stiffness, I.mass):
        d = np.sqrt(np.diag(A))
        off = A / np.outer(d, d) - np.eye(20)
        assert np.abs(off).max() < 1e-9
    p4 = np.array([cantilever_root(n) ** 4 for n in range(1, 21)])
    assert np.allclose(np.diag(I.stiffness) / np.diag(I.mass), p4, rtol=1e-11)
    assert np.allclose(np.diag(I.mass), 0.25, rtol=1e-11)      # int Phi^2 = Phi(1)^2 / 4 for a cantilever


def test_paper_betas_converged_and_known_values():
    b = paper_betas(1)
    assert b["beta1"] == pytest.approx(0.25, rel=1e-12)
    assert b["beta2"] == pytest.approx(0.25 * cantilever_root(1) ** 4, rel=1e-12)
    # int Phi h(xi) = (1/2) int_0^1 ... is a closed form: 2/15 * ... checked against a finer quadrature
    xi, w = gauss_legendre(800)
    m = mode_shape(1)
    h = cumulative_matrix(800) @ m(xi, 1) ** 2
    assert b["beta4"] == pytest.approx(w @ h, rel=1e-12)
    assert b["beta8"] == pytest.approx(w @ h**2, rel=1e-12)
    assert b["beta5_derived"] == pytest.approx(w @ (m(xi) * h), rel=1e-12)


def test_cumulative_matrix_is_exact_for_polynomials():
    xi, _ = gauss_legendre(20)
    Q = cumulative_matrix(20)
    assert np.allclose(Q @ (5 * xi**4 - 3 * xi**2), xi**5 - xi**3, atol=1e-14)


@pytest.mark.parametrize("bad", [(), (0,), (1, 1), (1.0,), (-2,), "1", (True,), [1, "2"]])
def test_bad_modes(bad):
    with pytest.raises(ValueError, match="modes="):
        validate_modes(bad)


def test_the_highest_mode_number_is_bounded_and_the_root_does_not_overflow_below_it():
    """cosh p overflows from p ~ 710 (n ~ 227): the root is found without it, and mode numbers stop at MAX_MODE."""
    from armocp.errors import InvalidArgument
    from armocp.modes import MAX_MODE, validate_modes
    p = cantilever_root(MAX_MODE)
    assert abs(np.cos(p) + 1.0 / np.cosh(p)) < 1e-12 and abs(p - (MAX_MODE - 0.5) * np.pi) < 1e-6
    with pytest.raises(InvalidArgument, match=f"mode number 300 is above {MAX_MODE}; allowed: 1 to {MAX_MODE}"):
        validate_modes((1, 300))
    with pytest.raises(InvalidArgument, match="above"):
        cantilever_root(227)


def test_cantilever_roots_are_scipys_brentq_roots_bit_for_bit():
    """modes._brentq is scipy.optimize.brentq operation for operation (so that a model does not import
    scipy.optimize): the same roots for every mode a model takes, and for random cubics at random tolerances."""
    from scipy.optimize import brentq

    from armocp.modes import MAX_MODE, _brentq

    def f(p):
        return math.cos(p) + 2.0 * math.exp(-p) / (1.0 + math.exp(-2.0 * p))

    for n in range(1, MAX_MODE + 1):
        c = (n - 0.5) * math.pi
        a, b = (c - 0.35, c + 0.35) if n > 1 else (1.2, 2.2)
        assert cantilever_root(n) == brentq(f, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    rng = np.random.default_rng(5)
    for _ in range(300):
        k = rng.normal(size=4)

        def g(x, k=k):
            return ((k[0] * x + k[1]) * x + k[2]) * x + k[3]
        if np.sign(g(-3.0)) == np.sign(g(3.0)):
            continue
        xtol = 10.0 ** rng.uniform(-15, -3)
        assert _brentq(g, -3.0, 3.0, xtol, 4 * np.finfo(float).eps, 200) == \
            brentq(g, -3.0, 3.0, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=200)


def test_a_model_is_built_without_importing_scipy_optimize():
    """modes._brentq is there so that a model does not import scipy.optimize (and scipy.fft, scipy.special and
    scipy.sparse with it) in every process that builds one."""
    import subprocess
    import sys

    code = ("import sys, armocp; armocp.ArmModel(armocp.ArmParameters.paper(), (1, 2, 3)); "
            "print('scipy.optimize' in sys.modules)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["False"]
