"""The term-by-term expansion of the equations of motion (armocp.terms)."""

import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters
from armocp.terms import equation_terms


def test_terms_reproduce_the_equations():
    """The monomial expansion is complete to cubic order: it rebuilds the residual at a small state."""
    m = ArmModel(ArmParameters.paper(setting_angle=0.3), (1,))
    theta = 0.7
    terms = equation_terms(m, [theta])
    rng = np.random.default_rng(3)
    eps = 1e-3
    vals = dict(zip(["X", "Y", "q1"], eps * rng.normal(size=3)))
    for n in m.coordinate_names:
        vals[f"{n}_dot"], vals[f"{n}_ddot"] = eps * rng.normal(), eps * rng.normal()
    vals["T"] = eps
    g = np.array([vals["X"], vals["Y"], theta, vals["q1"]])
    gd = np.array([vals[f"{n}_dot"] for n in m.coordinate_names])
    gdd = np.array([vals[f"{n}_ddot"] for n in m.coordinate_names])
    scale = m.params.arm_mass * m.params.length**2
    r = (np.array(m.mass_matrix(g)) @ gdd - np.array(m.forces(g, gd)).ravel() - m.input_matrix * vals["T"]) / scale
    for i, eq in enumerate(m.coordinate_names):
        total = 0.0
        for mono, coeff in terms[eq].items():
            factors = [f.split("^") for f in mono.split("*")]
            total += coeff[0] * math.prod(vals[f[0]] ** (int(f[1]) if len(f) > 1 else 1) for f in factors)
        assert total == pytest.approx(r[i], rel=1e-6, abs=1e-14)     # remainder is O(eps^5)
