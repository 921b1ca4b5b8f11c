"""Floquet analysis of steady rotation on an anisotropic base."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import AnalysisError, InvalidArgument
from ..model import ArmModel
from .frame import Hub, RotatingFrame, _check_hub, _check_speed, _frame, _solve_equilibrium


def monodromy(rhs: ca.Function, n: int, period: float, *, rtol: float = 1e-12, atol: float = 1e-14) -> NDArray:
    """Monodromy matrix of the linear periodic system z' = A(t) z, with A given by ``rhs(z, t) -> A(t) z``.

    Integrates the n x n fundamental matrix over one period with CVODES (all columns at once).
    """
    Z = ca.SX.sym("Z", n, n)
    t = ca.SX.sym("t")
    cols = [rhs(Z[:, j], t) for j in range(n)]
    ode = ca.vec(ca.horzcat(*cols))
    F = ca.integrator("monodromy", "cvodes", {"x": ca.vec(Z), "t": t, "ode": ode}, 0.0, period,
                      {"reltol": rtol, "abstol": atol, "max_num_steps": 10**6})
    return np.array(F(x0=np.eye(n).ravel(order="F"))["xf"]).reshape((n, n), order="F")


@dataclasses.dataclass(frozen=True)
class FloquetResult:
    """Floquet multipliers (eigenvalues of the monodromy matrix) and exponents of a periodic system."""

    period: float
    monodromy: NDArray[np.float64]
    multipliers: NDArray[np.complex128]

    @property
    def exponents(self) -> NDArray[np.complex128]:
        """Floquet exponents log(mu) / period [1/s]."""
        return np.log(self.multipliers.astype(complex)) / self.period

    @property
    def max_multiplier(self) -> float:
        return float(np.abs(self.multipliers).max())

    @property
    def stable(self) -> bool:
        return self.max_multiplier <= 1.0 + 1e-7


def _frozen_equilibrium(fr: RotatingFrame, Om: float) -> NDArray:
    """Equilibrium of the rotating-frame equations frozen at t = 0 (a starting guess for shooting)."""
    try:
        return _solve_equilibrium(fr, Om, np.zeros(fr.n))
    except AnalysisError:
        return np.zeros(fr.n)


def floquet(model: ArmModel, hub_speed: float, hub: Hub = "prescribed", *, rtol: float = 1e-10,
            atol: float = 1e-12, max_newton: int = 20) -> FloquetResult:
    """Floquet analysis of steady rotation on an anisotropic base (S1 != S2).

    In the rotating frame the base springs vary with 2 theta, so the equations are periodic with
    period pi / Omega (half a revolution; the multipliers over a revolution are the squares). The
    steady rotation is a periodic orbit (the base oscillates at 2 Omega), found by Newton shooting
    on the state and its variational equations integrated together by CVODES; the monodromy matrix
    is their fundamental matrix over one period along that orbit. |multiplier| > 1: unstable.
    For an isotropic base the multipliers equal exp(lambda T) of :func:`linearize`.
    """
    Om = _check_speed(hub_speed)
    if Om <= 0:
        raise InvalidArgument(f"hub_speed={Om!r}: Floquet analysis needs a positive speed (period pi / Omega)")
    fr = _frame(model, _check_hub(hub))
    period = math.pi / Om
    n2 = 2 * fr.n
    z = ca.SX.sym("z", n2)
    Z = ca.SX.sym("Z", n2, n2)
    t = ca.SX.sym("t")
    zd = fr.ode(z, 0.0, Om, t)
    A = ca.jacobian(zd, z)
    F = ca.integrator("floquet", "cvodes", {"x": ca.vertcat(z, ca.vec(Z)), "t": t,
                                            "ode": ca.vertcat(zd, ca.vec(ca.mtimes(A, Z)))},
                      0.0, period, {"reltol": rtol, "abstol": atol, "max_num_steps": 10**7})
    # Newton shooting for the periodic orbit, from the frozen-time (t = 0) equilibrium, with step
    # halving. phi(0) = 0 (phi is cyclic); a prescribed hub also has phi' = 0; on a free hub
    # phi(T) = 0 asks for a mean hub speed of Omega.
    n = fr.n
    x = np.zeros(n2)
    x[:n] = _frozen_equilibrium(fr, Om)
    fixed = {fr.i_phi} | ({n + fr.i_phi} if fr.hub == "prescribed" else set())
    free = [i for i in range(n2) if i not in fixed]
    eye = np.eye(n2).ravel(order="F")

    def shoot(x0):
        out = np.array(F(x0=np.r_[x0, eye])["xf"]).ravel()
        return out[:n2] - x0, out[n2:].reshape((n2, n2), order="F")

    r, Mo = shoot(x)
    for _ in range(max_newton):
        if np.abs(r).max() <= 1e-10 * max(1e-3, np.abs(x).max()):
            break
        step = np.zeros(n2)
        step[free] = np.linalg.lstsq((Mo - np.eye(n2))[:, free], -r, rcond=None)[0]
        for _ in range(20):
            r_new, Mo_new = shoot(x + step)
            if np.abs(r_new).max() < np.abs(r).max():
                break
            step *= 0.5
        x, r, Mo = x + step, r_new, Mo_new
    else:
        raise AnalysisError(f"no periodic steady rotation found at hub_speed={Om:g} rad/s (shooting did not converge; "
                         f"residual {np.abs(r).max():.2e})")
    return FloquetResult(period=period, monodromy=Mo, multipliers=np.linalg.eigvals(Mo))


@dataclasses.dataclass(frozen=True)
class FloquetSweep:
    """Largest Floquet multiplier over hub speeds, and the unstable speed ranges."""

    hub_speeds: NDArray[np.float64]
    max_multiplier: NDArray[np.float64]
    growth: NDArray[np.float64]            # log(max |mu|) / period [1/s]
    unstable_ranges: list[tuple[float, float]]
    hub: str

    @property
    def no_orbit(self) -> NDArray[np.float64]:
        """Speeds where no periodic steady rotation was found."""
        return self.hub_speeds[np.isnan(self.max_multiplier)]


def floquet_sweep(model: ArmModel, hub_speeds: ArrayLike, hub: Hub = "prescribed", *, tol: float = 1e-5,
                  rtol: float = 1e-10, atol: float = 1e-12) -> FloquetSweep:
    """:func:`floquet` at each speed; speeds whose growth rate exceeds ``tol`` [1/s] are unstable.

    ``unstable_ranges`` lists (first, last) grid speeds of each run of unstable speeds. Where no
    periodic steady rotation exists (shooting fails near a resonance of the 2 Omega base forcing)
    the multiplier is nan; ``no_orbit`` lists those speeds.
    """
    speeds = np.asarray(hub_speeds, dtype=float).ravel()
    if speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise InvalidArgument("hub_speeds must be finite and > 0 [rad/s]")
    mu = np.full(speeds.size, np.nan)
    for i, s in enumerate(speeds):
        try:
            mu[i] = floquet(model, float(s), hub, rtol=rtol, atol=atol).max_multiplier
        except AnalysisError:
            pass                     # no periodic steady state (a forced resonance): reported as nan
    growth = np.log(mu) * speeds / math.pi
    bad = growth > tol
    ranges, start = [], None
    for i, b in enumerate(bad):
        if b and start is None:
            start = i
        if start is not None and (not b or i == bad.size - 1):
            end = i if b else i - 1
            ranges.append((float(speeds[start]), float(speeds[end])))
            start = None
    return FloquetSweep(hub_speeds=speeds, max_multiplier=mu, growth=growth, unstable_ranges=ranges, hub=hub)
