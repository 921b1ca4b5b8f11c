"""Floquet analysis of steady rotation on an anisotropic base."""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from .._compiled import compiled
from .._quiet import captured_stderr
from ..errors import AnalysisError, InvalidArgument
from ..model import ArmModel
from .frame import Hub, RotatingFrame, _check_hub, _check_speed, _frame, _solve_equilibrium


def monodromy(rhs: ca.Function, n: int, period: float, *, rtol: float = 1e-12, atol: float = 1e-14) -> NDArray:
    """Monodromy matrix of the linear periodic system z' = A(t) z, with A given by ``rhs(z, t) -> A(t) z``.

    Integrates the n x n fundamental matrix over one period with CVODES (all columns at once).

    Parameters
    ----------
    rhs : casadi.Function
        ``rhs(z, t) -> A(t) z`` for z of shape (n,) and time t [s]; callable on CasADi SX symbols.
    n : int
        Dimension of the state z.
    period : float
        Period T [s] of A(t): the integration runs from t = 0 to t = T.
    rtol, atol : float
        CVODES relative and absolute tolerances.

    Returns
    -------
    ndarray, shape (n, n)
        The monodromy matrix Z(T), with Z' = A(t) Z and Z(0) = I.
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
    """Floquet multipliers (eigenvalues of the monodromy matrix) and exponents of a periodic system.

    Parameters
    ----------
    period : float
        Period T [s] of the system (pi / Omega for steady rotation on an anisotropic base).
    monodromy : ndarray, shape (2n, 2n)
        Monodromy matrix: the fundamental matrix of z = (h, h') over one period.
    multipliers : ndarray of complex, shape (2n,)
        Floquet multipliers mu (|mu| > 1: unstable).
    orbit : ndarray, shape (2n,), or None
        z(0) = (h, h') on the periodic orbit (set by :func:`floquet`; None otherwise).
    newton_iterations : int
        Shooting steps (Newton and Broyden) that found the orbit.
    """

    period: float                          # [s]
    monodromy: NDArray[np.float64]         # (2n, 2n)
    multipliers: NDArray[np.complex128]    # (2n,)
    orbit: NDArray[np.float64] | None = None   # z(0) = (h, h') on the periodic orbit, (2n,) (floquet only)
    newton_iterations: int = 0             # shooting steps (Newton and Broyden) that found the orbit

    @property
    def exponents(self) -> NDArray[np.complex128]:
        """Floquet exponents log(mu) / period [1/s]."""
        return np.log(self.multipliers.astype(complex)) / self.period

    @property
    def max_multiplier(self) -> float:
        """Largest modulus of the multipliers, max |mu| [-]."""
        return float(np.abs(self.multipliers).max())

    @property
    def stable(self) -> bool:
        """Whether no multiplier lies outside the unit circle, up to round-off: max |mu| <= 1 + 1e-7.

        On a transition curve (a multiplier pair at +1) |mu| - 1 is of the size of the square root of the
        integration error, 1e-9 to 2e-6 at rtol 1e-10 to 1e-12: such a marginal speed can read unstable here
        and stable in :func:`floquet_sweep` (growth above ``tol`` = 1e-5 /s). docs/linear.md, 8 rad/s.
        """
        return self.max_multiplier <= 1.0 + 1e-7


def _frozen_equilibrium(fr: RotatingFrame, Om: float) -> NDArray:
    """Equilibrium of the rotating-frame equations frozen at t = 0 (a starting guess for shooting)."""
    try:
        return _solve_equilibrium(fr, Om, np.zeros(fr.n))
    except AnalysisError:
        return np.zeros(fr.n)


#: the quasi-static start is used when the base forcing 2 Omega is this many times slower than the frozen system
_QUASI_STATIC_SEPARATION = 3.0


def _quasi_static_start(fr: RotatingFrame, Om: float, h0: NDArray) -> NDArray | None:
    """z(0) = (h, h') of the quasi-static motion, or None where the forcing is not slow.

    At a low speed the base, forced at 2 Omega, follows the equilibrium of the equations frozen at
    each instant (the springs turned to that instant's angle): h(t) ~ h_eq(t). When 2 Omega is
    below a third of every frequency of the frozen linearisation at t = 0 (all of them oscillatory),
    this returns h_eq(0) and its rate (a central difference over +-1e-3 / Omega): a start on the
    periodic orbit up to O((2 Omega / omega)^2), where the frozen equilibrium at rest (h' = 0) is a
    start that sets the base ringing at every shot. None otherwise (near and above the base's
    frequencies the motion is not quasi-static).
    """
    n = fr.n
    keep = [i for i in range(n) if i != fr.i_phi]

    def build() -> ca.Function:
        h, z, Om_s, t = ca.SX.sym("h", n), ca.SX.sym("z", 2 * n), ca.SX.sym("Omega"), ca.SX.sym("t")
        zd = fr.ode(z, 0.0, Om_s, t)
        A = ca.Function("A", [z, Om_s, t], [ca.jacobian(zd, z)])(ca.vertcat(h, ca.SX.zeros(n)), Om_s, t)
        acc = fr.ode(ca.vertcat(h, ca.SX.zeros(n)), 0.0, Om_s, t)[n:][keep]
        return ca.Function("floquet_frozen", [h, Om_s, t], [acc, ca.jacobian(acc, h)[:, keep], A])

    f = fr.model.cached(f"linear.floquet_frozen.{fr.hub}", build)

    def equilibrium(t: float) -> NDArray | None:
        h = h0.copy()
        for _ in range(30):
            r, J, _A = (np.array(v) for v in f(h, Om, t))
            try:
                step = np.linalg.solve(J, r.ravel())
            except np.linalg.LinAlgError:
                return None
            h[keep] -= step
            if np.abs(step).max() <= 1e-14 * max(_ORBIT_SCALE, float(np.abs(h).max())):
                return h
        return None

    A = np.array(f(h0, Om, 0.0)[2])
    lam = np.linalg.eigvals(A)
    lam = lam[np.abs(lam) > 1e-9 * max(1.0, float(np.abs(lam).max()))]      # phi's double zero aside
    if lam.size == 0 or np.any(np.abs(lam.real) > 1e-6 * np.abs(lam)) or 2 * Om * _QUASI_STATIC_SEPARATION > np.abs(lam).min():
        return None
    d = 1e-3 / Om
    h, hp, hm = equilibrium(0.0), equilibrium(d), equilibrium(-d)
    if h is None or hp is None or hm is None:
        return None
    return np.r_[h, (hp - hm) / (2 * d)]


Method = Literal["adams", "bdf"]

#: tolerances (relative, absolute) of the state shots whose residuals Newton drives to zero
_STATE_TOL = (1e-13, 1e-15)
#: tolerances of the Newton Jacobians (a step's direction, not the answer): far from the orbit, near it
_JACOBIAN_TOL = ((1e-4, 1e-6), (1e-6, 1e-8))
#: a periodic orbit: max |z(T) - z(0)| <= _ORBIT_TOL * max(_ORBIT_SCALE, max |z(0)|)
_ORBIT_TOL, _ORBIT_SCALE = 1e-10, 1e-3


#: how much tighter functional iteration's tolerances are than the Newton route's (measured: its monodromy is more accurate)
_FUNCTIONAL_TIGHTER = 100.0


def _compiled_dae(name: str, dae: dict) -> tuple[dict, bool]:
    """The DAE with its right-hand side compiled (an MX call of the compiled function), if a compiler works."""
    f, ok = compiled(f"{name}_rhs", [dae["t"], dae["x"], dae["p"]], [dae["ode"]])
    if not ok:
        return dae, False
    t, x, p = (ca.MX.sym(k, dae[k].sparsity()) for k in ("t", "x", "p"))
    return {"x": x, "p": p, "t": t, "ode": f(t, x, p)}, True


class _ShotFailed(Exception):
    """A shooting integration stopped (CVODES failure): the trial point is rejected."""


class _Shooting:
    """The integrators of Newton shooting over one period, for every hub speed of one rotating frame.

    Time is scaled by the period, tau = t / T with T = pi / Omega, and the state by a length c,
    z = c y (the size of the orbit, so that the tolerances are relative to it: at low speed the orbit
    is small, r ~ Omega^2); Omega and c are the integrators' parameters, so one set serves all speeds
    (built once per model, hub, method and tolerances):

    * ``state``: the state alone, z(0) -> z(T), at rtol 1e-13 (cheap: the orbit is smooth), for the
      shooting residuals;
    * ``jacobians``: the state and the variational equations Z' = A(t) Z, Z(0) = I at rtol 1e-4 far
      from the orbit and 1e-6 near it, for the directions of Newton steps;
    * ``monodromy``: the same at the requested tolerance, once, on the converged orbit.
    """

    def __init__(self, fr: RotatingFrame, method: Method, rtol: float, atol: float) -> None:
        n2 = 2 * fr.n
        y, tau, Om, c = ca.SX.sym("y", n2), ca.SX.sym("tau"), ca.SX.sym("Omega"), ca.SX.sym("c")
        T = ca.pi / Om
        z = ca.SX.sym("z", n2)
        zd = fr.ode(z, 0.0, Om, T * tau)
        f = ca.Function("floquet_rhs", [z, Om, tau], [zd, ca.jacobian(zd, z)])
        zd_y, A_y = f(c * y, Om, tau)
        Z = ca.SX.sym("Z", n2, n2)
        p = ca.vertcat(Om, c)
        yd = T * zd_y / c
        variational = {"x": ca.vertcat(y, ca.vec(Z)), "p": p, "t": tau, "ode": ca.vertcat(yd, ca.vec(T * ca.mtimes(A_y, Z)))}
        self.n = n2
        self.method = method
        self.compiled = False
        if method == "adams":
            variational, self.compiled = _compiled_dae("floquet_variational", variational)
        # the state shots stay interpreted, with Newton iterations: compiled they took as long (measured)
        self.state = self._integrator("floquet_state", {"x": y, "p": p, "t": tau, "ode": yd}, *_STATE_TOL, 10**6, False)
        # compiled, the variational equations are solved by functional iteration, which needs no
        # Jacobian (CasADi's of a compiled function is interpreted), at 100 times tighter tolerances:
        # a monodromy matrix more accurate than Newton's at rtol (docs/linear.md, Speed: Floquet analysis)
        tighten = _FUNCTIONAL_TIGHTER if self.compiled else 1.0
        self.jacobians = tuple(self._integrator(f"floquet_jacobian_{k}", variational, max(rtol, tol[0]) / tighten,
                                                max(atol, tol[1]) / tighten, 10**7, self.compiled)
                               for k, tol in enumerate(_JACOBIAN_TOL))
        self.monodromy = self._integrator("floquet_monodromy", variational, rtol / tighten, atol / tighten, 10**7,
                                          self.compiled)

    def _integrator(self, name: str, dae: dict, rtol: float, atol: float, max_steps: int, functional: bool) -> ca.Function:
        options = {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps, "linear_multistep_method": self.method}
        if functional:
            options["nonlinear_solver_iteration"] = "functional"
        return ca.integrator(name, "cvodes", dae, 0.0, 1.0, options)

    def _call(self, F: ca.Function, y0: NDArray, Om: float, c: float) -> NDArray:
        try:
            return np.array(F(x0=y0, p=[Om, c])["xf"]).ravel()
        except RuntimeError as e:                 # CVODES stopped (too much work, step size underflow)
            raise _ShotFailed(str(e).strip().splitlines()[-1]) from None

    def residual(self, x: NDArray, Om: float, c: float) -> NDArray:
        """z(T) - z(0) from the state shot, z(0) = x, state scale c."""
        return c * self._call(self.state, x / c, Om, c) - x

    def fundamental(self, F: ca.Function, x: NDArray, Om: float, c: float) -> tuple[NDArray, NDArray]:
        """(z(T) - z(0), Z(T)) from the variational integrator F."""
        out = self._call(F, np.r_[x / c, np.eye(self.n).ravel(order="F")], Om, c)
        return c * out[:self.n] - x, out[self.n:].reshape((self.n, self.n), order="F")


def _shooting(fr: RotatingFrame, method: Method, rtol: float, atol: float) -> _Shooting:
    return fr.model.cached(f"linear.floquet_shooting.{fr.hub}.{method}.{rtol!r}.{atol!r}",
                           lambda: _Shooting(fr, method, rtol, atol))


def _periodic_orbit(shots: _Shooting, Om: float, x: NDArray, free: list[int], max_newton: int) -> tuple[NDArray, int]:
    """Newton shooting for z(0) of the periodic orbit from the guess x; (z(0), steps taken).

    A Newton step (its Jacobian integrated from the variational equations) is halved, up to 20
    times, until the largest residual decreases. While full steps divide the residual by ten or more
    (Newton's local convergence), the Jacobian is updated by rank one (Broyden) from the step and the
    change of the residual instead of being integrated again; a Broyden step must at least halve the
    residual, or the Jacobian is integrated again for it. (Broyden steps used farther from the orbit
    led to no orbit with three modes, where Newton finds one.) ``max_newton`` bounds the Jacobians
    integrated.
    """
    n2 = x.size
    c = max(_ORBIT_SCALE, float(np.abs(x).max()))       # the state scale of the integrations
    r = shots.residual(x, Om, c)
    G = None                         # d residual / d z(0)[free], (n2, n_free)
    jacobians = steps = 0
    while np.abs(r).max() > _ORBIT_TOL * max(_ORBIT_SCALE, np.abs(x).max()):
        size = np.abs(r).max()
        step = np.zeros(n2)
        if G is not None:                        # a quasi-Newton step: full, and it must halve the residual
            step[free] = np.linalg.lstsq(G, -r, rcond=None)[0]
            try:
                r_new = shots.residual(x + step, Om, c)
            except _ShotFailed:
                r_new = np.full(n2, np.inf)
            if not np.abs(r_new).max() <= 0.5 * size:
                G = None
                continue
            full = True
        else:
            if jacobians == max_newton:
                raise AnalysisError(f"no periodic steady rotation found at hub_speed={Om:g} rad/s (shooting did not "
                                    f"converge; residual {size:.2e})")
            near = size <= 1e-2 * max(_ORBIT_SCALE, np.abs(x).max())
            G = (shots.fundamental(shots.jacobians[1 if near else 0], x, Om, c)[1] - np.eye(n2))[:, free]
            jacobians += 1
            step[free] = np.linalg.lstsq(G, -r, rcond=None)[0]
            full = True
            for _ in range(20):
                try:
                    r_new = shots.residual(x + step, Om, c)
                except _ShotFailed:
                    r_new = np.full(n2, np.inf)
                if np.abs(r_new).max() < size:
                    break
                step *= 0.5
                full = False
            if not np.all(np.isfinite(r_new)):
                raise _ShotFailed("every trial step of a Newton iteration failed to integrate")
        if full and np.abs(r_new).max() <= 0.1 * size:      # converging fast: update the Jacobian by rank one
            s = step[free]
            G = G + np.outer(r_new - r - G @ s, s) / (s @ s)
        else:
            G = None
        x, r = x + step, r_new
        steps += 1
    return x, steps


def floquet(model: ArmModel, hub_speed: float, hub: Hub = "prescribed", *, rtol: float = 1e-10,
            atol: float = 1e-12, max_newton: int = 20, method: Method = "adams") -> FloquetResult:
    """Floquet analysis of steady rotation on an anisotropic base (S1 != S2).

    In the rotating frame the base springs vary with 2 theta, so the equations are periodic with
    period pi / Omega (half a revolution; the multipliers over a revolution are the squares). The
    steady rotation is a periodic orbit (the base oscillates at 2 Omega), found by Newton shooting;
    the monodromy matrix is the fundamental matrix of the variational equations over one period
    along that orbit. |multiplier| > 1: unstable. For an isotropic base the multipliers equal
    exp(lambda T) of :func:`linearize`. With a prescribed hub, phi and phi' (phi'' = 0) contribute
    the exact double multiplier 1, and the others are the eigenvalues of the rest of the monodromy
    matrix (it is block-triangular; the eigenvalues of the whole would split the Jordan block of 1 by
    the square root of the round-off, |mu| - 1 ~ 1e-8 to 2e-7).

    Newton starts from the frozen-time (t = 0) equilibrium (at low speed, where the base follows
    it quasi-statically, with its rate of change) and halves a step until the largest residual
    decreases; the orbit is accepted when the residual max |z(T) - z(0)| is below 1e-10
    max(1e-3, max |z(0)|), as before. What changed is what each step costs: the residuals come
    from integrating the state alone (rtol 1e-13 relative to the orbit's size), the Jacobians from
    the variational equations at rtol 1e-4 far from the orbit and 1e-6 near it (a step's direction
    needs no more), with Broyden updates between them while full steps halve the residual, and the
    variational equations are integrated at ``rtol`` once, on the converged orbit, for the monodromy
    matrix. The integrators (time scaled by the period; the speed and the orbit's size parameters)
    are built on the first call and kept with the model for every speed. Where a C compiler works
    and the system is small (one mode), the variational equations are compiled and integrated with
    functional iteration at rtol / 100 (more accurate than the interpreted route at rtol, and about
    four times faster; ``ARMOCP_JIT=0`` turns it off; docs/linear.md, "Speed: Floquet analysis").

    Parameters
    ----------
    model : ArmModel
        The model, normally with an anisotropic base (S1 != S2).
    hub_speed : float
        Steady hub speed Omega > 0 [rad/s].
    hub : {"prescribed", "free"}
        Ideal drive (phi' = 0) or torque-free hub (phi(T) = 0: a mean speed of Omega).
    rtol, atol : float
        CVODES tolerances of the monodromy integration.
    max_newton : int
        Jacobians integrated (Newton iterations) before giving up.
    method : {"adams", "bdf"}
        CVODES's linear multistep method. Over one period the rotating-frame equations are
        oscillatory, not stiff (the base's 670-735 rad/s modes are undamped and must be resolved
        either way), and Adams (orders up to 12) takes 3-4x fewer steps than BDF (up to 5) for a
        monodromy matrix about ten times more accurate at the same rtol (docs/linear.md).

    Returns
    -------
    FloquetResult
        The period [s], the monodromy matrix (2n, 2n) of z = (h, h'), its eigenvalues, the orbit's
        z(0) and the number of shooting steps (Newton and Broyden).

    Raises
    ------
    InvalidArgument
        ``hub_speed`` is not a finite number > 0, ``hub`` is neither "prescribed" nor "free",
        ``method`` is neither "adams" nor "bdf", ``max_newton`` is not an integer >= 0, or ``rtol`` or
        ``atol`` is not > 0.
    AnalysisError
        No periodic steady rotation found (shooting did not converge, or an integration failed).
    """
    Om = _check_speed(hub_speed)
    if Om <= 0:
        raise InvalidArgument(f"hub_speed={Om!r}: Floquet analysis needs a positive speed (period pi / Omega)")
    if method not in ("adams", "bdf"):
        raise InvalidArgument(f"method={method!r}: allowed 'adams' or 'bdf'")
    max_newton = _validate.integer("max_newton", max_newton, low=0)
    rtol, atol = _validate.positive("rtol", rtol), _validate.positive("atol", atol)
    fr = _frame(model, _check_hub(hub))
    shots = _shooting(fr, method, rtol, atol)
    n = fr.n
    # phi(0) = 0 (phi is cyclic); a prescribed hub also has phi' = 0; on a free hub phi(T) = 0 asks
    # for a mean hub speed of Omega.
    x = np.zeros(2 * n)
    x[:n] = _frozen_equilibrium(fr, Om)
    fixed = {fr.i_phi} | ({n + fr.i_phi} if fr.hub == "prescribed" else set())
    free = [i for i in range(2 * n) if i not in fixed]
    start = _quasi_static_start(fr, Om, x[:n])
    with captured_stderr():                       # CVODES's warnings about failing trial steps
        try:
            try:
                x, iterations = _periodic_orbit(shots, Om, x if start is None else start, free, max_newton)
            except (AnalysisError, _ShotFailed):
                if start is None:
                    raise
                x, iterations = _periodic_orbit(shots, Om, x, free, max_newton)    # the frozen start after all
            Mo = shots.fundamental(shots.monodromy, x, Om, max(_ORBIT_SCALE, float(np.abs(x).max())))[1]
        except _ShotFailed as e:
            raise AnalysisError(f"no periodic steady rotation found at hub_speed={Om:g} rad/s (an integration over one "
                                f"period failed: {e})") from None
    if fr.hub == "prescribed":
        # phi'' = 0: the rows of phi and phi' are exactly (phi + T phi', phi'), a Jordan block of multiplier 1
        # whose eigenvalues eigvals would split by the square root of the round-off; the others are the
        # eigenvalues of the remaining block (M is block-triangular)
        k = [i for i in range(2 * n) if i not in fixed]
        multipliers = np.r_[np.linalg.eigvals(Mo[np.ix_(k, k)]), 1.0, 1.0].astype(complex)
    else:
        multipliers = np.linalg.eigvals(Mo)
    return FloquetResult(period=math.pi / Om, monodromy=Mo, multipliers=multipliers, orbit=x,
                         newton_iterations=iterations)


@dataclasses.dataclass(frozen=True)
class FloquetSweep:
    """Largest Floquet multiplier over hub speeds, and the unstable speed ranges.

    Parameters
    ----------
    hub_speeds : ndarray, shape (n_speeds,)
        Hub speeds Omega [rad/s].
    max_multiplier : ndarray, shape (n_speeds,)
        Largest |mu| [-] at each speed; nan where no periodic steady rotation was found.
    growth : ndarray, shape (n_speeds,)
        log(max |mu|) / period [1/s], the period being pi / Omega; nan where ``max_multiplier`` is.
    unstable_ranges : list of (float, float)
        (first, last) grid speeds [rad/s] of each run of speeds whose growth exceeds the sweep's ``tol``.
    hub : str
        ``"prescribed"`` or ``"free"``, as passed to :func:`floquet_sweep`.
    """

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

    Parameters
    ----------
    model : ArmModel
        The model, normally with an anisotropic base (S1 != S2).
    hub_speeds : array, shape (n_speeds,)
        Hub speeds Omega > 0 [rad/s].
    hub : {"prescribed", "free"}
        Ideal drive or torque-free hub (see :func:`floquet`).
    tol : float
        Growth rate [1/s] above which a speed counts as unstable.
    rtol, atol : float
        CVODES tolerances of each monodromy integration.

    Returns
    -------
    FloquetSweep
        max |mu| and the growth rate at each speed, and the unstable speed ranges.

    Raises
    ------
    InvalidArgument
        ``hub_speeds`` is empty, not finite or not all > 0, or ``hub`` is neither "prescribed" nor "free".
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
