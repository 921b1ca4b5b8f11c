"""Energy invariants of the derived equations: constant with no torque, dE/dt = T theta' with it."""

import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate


@pytest.mark.parametrize("case,method,rtol,atol", [
    ("paper", "cvodes_adams", 1e-10, 1e-14),
    ("rigid", "cvodes_adams", 1e-12, 1e-16),
])
def test_energy_constant_without_torque(case, method, rtol, atol):
    """20 s of free vibration from a 3 cm tip deflection: relative energy drift < 1e-8.

    BDF (method='cvodes') is dissipative on this undamped oscillator: its drift grows linearly
    (1.3e-8 at rtol 1e-10, atol 1e-14: docs/guide/simulation.md, "Integrators"); Adams, the default, meets
    the bar (flexible base at rtol 1e-10, rigid base at rtol 1e-12).
    """
    kw = {} if case == "paper" else dict(S1=math.inf, S2=math.inf)
    m = ArmModel(ArmParameters.paper(**kw), (1,))
    tr = simulate(m, 0.0, 20.0, x0=m.state(q1=0.01), rtol=rtol, atol=atol, method=method)
    drift = np.abs(tr.energy / tr.energy[0] - 1.0).max()
    assert drift < 1e-8
    assert tr.energy[0] > 0.01 and np.abs(tr.work).max() == 0.0


def test_the_default_integrator_is_adams_and_keeps_the_energy_that_bdf_loses():
    """simulate's default is Adams: the free vibration above, paper base, rtol 1e-10, with no method
    given meets the 1e-8 drift bar (3.4e-10 measured); BDF at the same tolerances misses it (1.3e-8),
    more than ten times Adams's drift."""
    m = ArmModel(ArmParameters.paper(), (1,))
    drift = {}
    for method in (None, "cvodes"):
        kw = {} if method is None else {"method": method}
        tr = simulate(m, 0.0, 20.0, x0=m.state(q1=0.01), rtol=1e-10, atol=1e-14, **kw)
        drift[method] = np.abs(tr.energy / tr.energy[0] - 1.0).max()
        assert tr.stats["method"] == (method or "cvodes_adams")
    assert drift[None] < 1e-8 < drift["cvodes"] and drift["cvodes"] > 10 * drift[None]


@pytest.mark.parametrize("modes,damping", [((1,), 0.0), ((1, 2), 0.0), ((1,), 0.02)])
def test_energy_gain_equals_torque_work(modes, damping):
    """E(t) - E(0) = int (T theta' - damping power) dt along the paper's manoeuvre (1e-7 relative)."""
    m = ArmModel(ArmParameters.paper(damping_ratio=damping), modes)
    T = cycloidal_torque(m, math.radians(22.5), 5.0)
    # rtol 1e-10: the Simpson check below needs the dense output to ~1e-11 J of a 0.55 J peak (at 1e-9
    # Adams's longer steps leave 3e-11 J in the Simpson sum, 3e-6 of the final 1e-5 J)
    tr = simulate(m, T, 7.0, rtol=1e-10, atol=1e-13, t_eval=np.linspace(0, 7, 7001))
    gained = tr.energy - tr.energy[0]
    scale = np.abs(gained).max()
    assert np.abs(gained - tr.work).max() <= 1e-7 * scale
    # an independent check of the integrator's work (the last state it integrates): Simpson on the dense output
    from scipy.integrate import simpson
    power = tr.u * tr.hub_speed
    if damping == 0.0:
        assert simpson(power, x=tr.t) == pytest.approx(tr.work[-1], rel=1e-6)
    else:
        assert tr.work[-1] < simpson(power, x=tr.t)          # damping dissipates


def test_damping_makes_energy_decay():
    m = ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf, damping_ratio=0.05), (1,))
    tr = simulate(m, 0.0, 5.0, x0=m.state(q1=0.01), rtol=1e-10, atol=1e-13)
    assert np.all(np.diff(tr.energy) <= 1e-14 * tr.energy[0])
    assert tr.energy[-1] < 0.5 * tr.energy[0]
