"""The sensitivity integrator of the fit (armocp.identification.sensitivity): its multistep method, Adams-Moulton,
against BDF on a recording whose held torque restarts the integrator at every 5 ms sample, as a loop's does."""

from __future__ import annotations

import numpy as np
import pytest

import armocp
from armocp.identification import sensitivity
from armocp.identification.sensitivity import Sensitivities

NAMES = ("rigidity", "tip_mass", "damping_ratio")
OUTPUTS = ("hub_angle", "root_moment")


def _runs(monkeypatch: pytest.MonkeyPatch) -> dict[tuple[str, float], tuple[np.ndarray, np.ndarray, int]]:
    """(method, rtol) -> the outputs, their derivatives and the right-hand side's evaluations of one integration."""
    nominal = armocp.ArmParameters.paper().replace(tip_mass=2.0, damping_ratio=0.01)    # the paper's compliant base
    model = armocp.ArmModel(nominal, (1, 2))
    t = np.arange(101) * 0.005
    level = 5.0 * np.sin(6.0 * t[:-1]) + 2.0 * np.cos(31.0 * t[:-1])         # a new torque level every sample
    out = {}
    for rtol, atol in ((1e-8, 1e-10), (1e-12, 1e-14)):
        sens = Sensitivities(model, NAMES, OUTPUTS, rtol, atol)
        for method in ("adams", "bdf"):
            monkeypatch.setattr(sensitivity, "MULTISTEP", method)
            sens._integrators.clear()                # the integrator is built with the method at its first use
            Y, dY = sens.evaluate(np.array([0.9, 3.0, 0.02]), t, level, np.ones(t.size, dtype=bool),
                                  np.zeros(model.n_states))
            out[method, rtol] = Y, dY, sens._integrators[(float(t[-1]), t.size)].stats()["n_call_daeF"]
    return out


def test_adams_takes_fewer_evaluations_than_bdf_and_lands_nearer_the_trajectory(monkeypatch):
    """At the fit's tolerances (rtol 1e-8, atol 1e-10) the default method (Adams) evaluates the augmented right-hand
    side fewer times than BDF, restarted at every sample, and its outputs and sensitivities lie nearer a reference at
    rtol 1e-12 (BDF's and Adams' there agree to 1e-9 of their scale) than BDF's do, and within the tolerance's
    reach."""
    assert sensitivity.MULTISTEP == "adams"
    runs = _runs(monkeypatch)
    (Ya, dYa, na), (Yb, dYb, nb) = runs["adams", 1e-8], runs["bdf", 1e-8]
    (Yr, dYr, _), (Yr2, dYr2, _) = runs["bdf", 1e-12], runs["adams", 1e-12]
    size, dsize = np.max(np.abs(Yr), axis=1, keepdims=True), np.max(np.abs(dYr), axis=1, keepdims=True)

    def err(Y, dY):
        return np.max(np.abs(Y - Yr) / size), np.max(np.abs(dY - dYr) / dsize)

    assert max(err(Yr2, dYr2)) < 1e-9                       # the two references agree
    ea, eb = err(Ya, dYa), err(Yb, dYb)
    assert na < 0.9 * nb, (na, nb)
    assert ea[0] < eb[0] and ea[1] < eb[1], (ea, eb)
    assert ea[0] < 1e-6 and ea[1] < 1e-5, ea
