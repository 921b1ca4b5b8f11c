"""Floquet analysis of steady rotation on an anisotropic base."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from .._quiet import captured_stderr
from ..errors import AnalysisError, InvalidArgument
from ..model import ArmModel
from .frame import Hub, RotatingFrame, _check_hub, _check_speed, _frame
from .shooting import _ORBIT_SCALE, Method, _frozen_equilibrium, _periodic_orbit, _quasi_static_start, _shooting, _ShotFailed

__all__ = ["monodromy", "FloquetResult", "floquet", "FloquetSweep", "floquet_sweep"]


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
        Shooting steps (Newton and Broyden) that found the orbit (every step of a continuation).
    hub_speed : float or None
        Omega [rad/s] of the steady rotation (set by :func:`floquet`).
    hub : str or None
        ``"prescribed"`` or ``"free"`` (set by :func:`floquet`).
    coordinate_names : tuple of str
        Names of the coordinates h in ``orbit`` = (h, h'), e.g. ("r", "s", "phi", "q1") (set by :func:`floquet`).
    tip_amplitude : float
        Largest |tip deflection| / l over the period on the orbit, sampled at 256 times (set by :func:`floquet`;
        nan otherwise) [-]: how far the arm bends in steady rotation on an anisotropic base, where the base's
        2 Omega motion shakes it (0.028 at 20 rad/s and 0.134 at 7.5 rad/s on the paper's arm with S1 = 100,
        S2 = 1e6, one mode; docs/guide/linear.md).
    modal_amplitudes : ndarray, shape (n_modes,), or None
        Largest |q_i| over the period for each mode (each q_i the tip deflection of mode i over l) [-].
    """

    period: float                          # [s]
    monodromy: NDArray[np.float64]         # (2n, 2n)
    multipliers: NDArray[np.complex128]    # (2n,)
    orbit: NDArray[np.float64] | None = None   # z(0) = (h, h') on the periodic orbit, (2n,) (floquet only)
    newton_iterations: int = 0             # shooting steps (Newton and Broyden) that found the orbit
    hub_speed: float | None = None         # [rad/s] (floquet only)
    hub: str | None = None                 # "prescribed" | "free" (floquet only)
    coordinate_names: tuple[str, ...] = ()  # of h in orbit = (h, h') (floquet only)
    tip_amplitude: float = math.nan         # max |tip| / l over the period (floquet only)
    modal_amplitudes: NDArray[np.float64] | None = None   # max |q_i| over the period, (n_modes,) (floquet only)

    @property
    def tip_deflection(self) -> float:
        """The arm's tip deflection on the orbit at t = 0 only, over the arm's length: the sum of the modal
        coordinates q_i (each the tip deflection of mode i over l) [-]; nan without an orbit.

        Not a measure of how the arm moves: the steady rotation crosses t = 0 with the arm undeflected (its
        orbit is symmetric there; 1e-12 on the paper's anisotropic base) and bends over the period
        (:attr:`tip_amplitude`). An orbit bent at t = 0 by the arm's own length (-1.25 at 7.5 rad/s from rest
        there; docs/guide/linear.md) is one the model is not made for.
        """
        names = self.coordinate_names
        if self.orbit is None or not names:
            return math.nan
        return float(sum(self.orbit[i] for i, name in enumerate(names) if name.startswith("q")))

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
        and stable in :func:`floquet_sweep` (growth above ``tol`` = 1e-5 /s). docs/guide/linear.md, 8 rad/s.
        """
        return self.max_multiplier <= 1.0 + 1e-7


#: continuation in hub speed: the Jacobians allowed per step, the halvings of a Newton step within one, and the
#: smallest step (a fraction of the whole change)
_CONTINUATION_NEWTON, _CONTINUATION_HALVINGS, _CONTINUATION_MIN_STEP = 6, 4, 1.0 / 16


def _start_of(start: object, fr: RotatingFrame) -> tuple[float, NDArray]:
    """(speed, orbit) of a ``start`` for :func:`floquet`, checked against the frame it is used in."""
    if not isinstance(start, FloquetResult) or start.orbit is None or start.hub_speed is None:
        raise InvalidArgument(f"start={type(start).__name__}: expected a FloquetResult returned by floquet "
                              "(its orbit and hub_speed)")
    if start.hub != fr.hub or start.orbit.shape != (2 * fr.n,):
        raise InvalidArgument(f"start: an orbit of {start.orbit.size} states on a {start.hub!r} hub, where this model "
                              f"and hub={fr.hub!r} have {2 * fr.n}: pass a result of floquet on the same model and hub")
    return float(start.hub_speed), np.asarray(start.orbit, dtype=float)


def _continued(shots, Om0: float, x0: NDArray, Om: float, free: list[int], max_newton: int) -> tuple[NDArray, int]:
    """The orbit at Om followed from the orbit x0 at Om0 by natural continuation in the hub speed.

    The first step tries the whole change; a step whose shooting fails is halved (down to 1/16 of the
    whole change), one that succeeds is doubled for the next, and from the second step on the start is
    extrapolated through the last two orbits (a secant predictor). Each step allows min(max_newton, 6)
    Jacobians, and fails where a Newton step does not decrease the residual within 4 halvings (a start
    too far from the orbit: the speed step is halved instead). Returns (orbit, shooting steps in all);
    AnalysisError where the branch cannot be followed to Om.
    """
    done, x, previous = Om0, x0, None
    step, steps, budget = Om - Om0, 0, min(max_newton, _CONTINUATION_NEWTON)
    while True:
        target = Om if abs(Om - done) <= abs(step) else done + step
        guess = x if previous is None else x + (x - previous[1]) * (target - done) / (done - previous[0])
        try:
            y, k = _periodic_orbit(shots, target, guess, free, budget, _CONTINUATION_HALVINGS)
        except (AnalysisError, _ShotFailed):
            step *= 0.5
            if abs(step) < _CONTINUATION_MIN_STEP * abs(Om - Om0):
                raise AnalysisError(f"no periodic steady rotation found at hub_speed={Om:g} rad/s by continuation from "
                                    f"{Om0:g} rad/s: the branch was followed to {done:g} rad/s, and shooting failed "
                                    f"at every step beyond it down to {abs(2 * step):.3g} rad/s") from None
            continue
        previous, done, x, steps = (done, x), target, y, steps + k
        if target == Om:
            return x, steps
        step *= 2.0


def floquet(model: ArmModel, hub_speed: float, hub: Hub = "prescribed", *, rtol: float = 1e-10,
            atol: float = 1e-12, max_newton: int = 20, method: Method = "adams",
            start: FloquetResult | None = None) -> FloquetResult:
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

    Several periodic orbits can exist at one speed, and which one shooting finds depends on its start.
    Without ``start``, Newton starts from the frozen-time (t = 0) equilibrium (at low speed, where the base follows
    it quasi-statically, with its rate of change); with ``start`` (the result of this function at another speed,
    on the same model and hub) the orbit is followed from that speed to this one by natural continuation in the
    hub speed (steps halved where shooting fails, secant predictor), which keeps to one branch of steady
    rotation and finds orbits that the start from rest misses (three modes: 10 and 20 rad/s on the paper's
    anisotropic base; docs/guide/linear.md). :func:`floquet_sweep` continues from speed to speed.

    Newton halves a step until the largest residual decreases; the orbit is accepted when the residual max
    |z(T) - z(0)| is below 1e-10 max(1e-3, max |z(0)|), as before. What changed is what each step costs: the
    residuals come from integrating the state alone (rtol 1e-13 relative to the orbit's size), the Jacobians
    from the variational equations at rtol 1e-4 far from the orbit and 1e-6 near it (a step's direction
    needs no more), with Broyden updates between them while full steps halve the residual, and the
    variational equations are integrated at ``rtol`` once, on the converged orbit, for the monodromy matrix.
    The integrators (time scaled by the period; the speed and the orbit's size parameters) are built on the
    first call and kept with the model for every speed. Where a C compiler works and the system is small
    (one mode), the variational equations are compiled and integrated with functional iteration at rtol /
    100 (more accurate than the interpreted route at rtol, and about four times faster; ``ARMOCP_JIT=0``
    turns it off; docs/guide/linear.md, "How `floquet` computes").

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
        monodromy matrix about ten times more accurate at the same rtol (docs/guide/linear.md).
    start : FloquetResult, optional
        An orbit at another speed to continue from (a result of this function on the same model and hub).

    Returns
    -------
    FloquetResult
        The period [s], the monodromy matrix (2n, 2n) of z = (h, h'), its eigenvalues, the orbit's
        z(0) and the number of shooting steps (Newton and Broyden).

    Raises
    ------
    InvalidArgument
        ``hub_speed`` is not a finite number > 0, ``hub`` is neither "prescribed" nor "free",
        ``method`` is neither "adams" nor "bdf", ``max_newton`` is not an integer >= 0, ``rtol`` or
        ``atol`` is not > 0, or ``start`` is not a result of this function on a model and hub of the same size.
    AnalysisError
        No periodic steady rotation found (shooting did not converge, the branch could not be followed
        from ``start``, or an integration failed).
    """
    Om = _check_speed(hub_speed)
    if Om <= 0:
        raise InvalidArgument(f"hub_speed={Om!r}: Floquet analysis needs a positive speed (period pi / Omega)")
    if method not in ("adams", "bdf"):
        raise InvalidArgument(f"method={method!r}: allowed 'adams' or 'bdf'")
    max_newton = _validate.integer("max_newton", max_newton, low=0)
    rtol, atol = _validate.positive("rtol", rtol), _validate.positive("atol", atol)
    fr = _frame(model, _check_hub(hub))
    origin = None if start is None else _start_of(start, fr)
    shots = _shooting(fr, method, rtol, atol)
    n = fr.n
    # phi(0) = 0 (phi is cyclic); a prescribed hub also has phi' = 0; on a free hub phi(T) = 0 asks
    # for a mean hub speed of Omega.
    x = np.zeros(2 * n)
    x[:n] = _frozen_equilibrium(fr, Om)
    fixed = {fr.i_phi} | ({n + fr.i_phi} if fr.hub == "prescribed" else set())
    free = [i for i in range(2 * n) if i not in fixed]
    with captured_stderr():                       # CVODES's warnings about failing trial steps
        try:
            if origin is not None:
                x, iterations = _continued(shots, origin[0], origin[1], Om, free, max_newton)
            else:
                x, iterations = _from_rest(shots, fr, Om, x, free, max_newton)
            scale = max(_ORBIT_SCALE, float(np.abs(x).max()))
            Mo = shots.fundamental(shots.monodromy, x, Om, scale)[1]
            path = shots.path(x, Om, scale)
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
    q = [i for i, name in enumerate(fr.coordinate_names) if name.startswith("q")]
    amplitudes = np.abs(path[q]).max(axis=1)
    return FloquetResult(period=math.pi / Om, monodromy=Mo, multipliers=multipliers, orbit=x,
                         newton_iterations=iterations, hub_speed=Om, hub=fr.hub, coordinate_names=fr.coordinate_names,
                         tip_amplitude=float(np.abs(path[q].sum(axis=0)).max()) if q else 0.0,
                         modal_amplitudes=amplitudes)


def _from_rest(shots, fr: RotatingFrame, Om: float, x: NDArray, free: list[int], max_newton: int) -> tuple[NDArray, int]:
    """Shooting from the quasi-static start where there is one, else (or if it fails) from the frozen equilibrium x."""
    start = _quasi_static_start(fr, Om, x[:fr.n])
    try:
        return _periodic_orbit(shots, Om, x if start is None else start, free, max_newton)
    except (AnalysisError, _ShotFailed):
        if start is None:
            raise
        return _periodic_orbit(shots, Om, x, free, max_newton)    # the frozen start after all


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
    orbits : ndarray, shape (n_speeds, 2n), or None
        z(0) = (h, h') of the orbit at each speed (:attr:`FloquetResult.orbit`); nan rows where none was found.
    found_by : ndarray of str, shape (n_speeds,), or None
        How each speed's orbit was found: ``"rest"`` (shooting from rest), ``"previous"`` (followed from the
        previous speed's orbit), ``"next"`` (followed back from the next speed's), ``""`` where none was.
    tip_deflection : ndarray, shape (n_speeds,), or None
        :attr:`FloquetResult.tip_deflection` of each orbit [-] (tip deflection at t = 0 only, over the arm's length).
    tip_amplitude : ndarray, shape (n_speeds,), or None
        :attr:`FloquetResult.tip_amplitude` of each orbit [-] (largest |tip deflection| / l over the period).
    """

    hub_speeds: NDArray[np.float64]
    max_multiplier: NDArray[np.float64]
    growth: NDArray[np.float64]            # log(max |mu|) / period [1/s]
    unstable_ranges: list[tuple[float, float]]
    hub: str
    orbits: NDArray[np.float64] | None = None          # (n_speeds, 2n)
    found_by: NDArray[np.str_] | None = None           # (n_speeds,) "rest" | "previous" | "next" | ""
    tip_deflection: NDArray[np.float64] | None = None  # (n_speeds,) [-]
    tip_amplitude: NDArray[np.float64] | None = None   # (n_speeds,) [-]

    @property
    def no_orbit(self) -> NDArray[np.float64]:
        """Speeds where no periodic steady rotation was found."""
        return self.hub_speeds[np.isnan(self.max_multiplier)]


def floquet_sweep(model: ArmModel, hub_speeds: ArrayLike, hub: Hub = "prescribed", *, tol: float = 1e-5,
                  rtol: float = 1e-10, atol: float = 1e-12, continuation: bool = True,
                  progress: bool = False) -> FloquetSweep:
    """:func:`floquet` at each speed; speeds whose growth rate exceeds ``tol`` [1/s] are unstable.

    Several periodic orbits can exist at one speed: on the paper's anisotropic base at 7.5 rad/s (one mode)
    shooting from rest finds one with the arm bent by 1.25 times its length (unstable, 16.5), where the
    steady rotation, followed from 10 rad/s, bends the arm by 0.134 of its length over the period and is
    stable (docs/guide/linear.md). With ``continuation`` (the default) the sweep takes the speeds in the order
    given and follows each speed's orbit from the previous speed's (``floquet(..., start=previous)``),
    shooting from rest at the first speed, at the last and wherever that fails; then it goes back over the
    speeds following each from the next speed's where that orbit did not come from this speed's (it was
    found from rest, or replaced on the way back: one followed from this speed's own leads back to it), and
    keeps at each speed the orbit with the least arm motion (the largest |q_i| over the period; of one orbit
    found twice, the first): the steady rotation, which a branch found from rest on the wrong orbit loses on
    the way back. One to two shootings per speed; ``found_by`` says which one each orbit came from,
    ``tip_amplitude`` how far the arm bends on it. Without continuation each speed is found from rest alone.
    ``unstable_ranges`` lists (first, last) grid speeds of each run of unstable speeds. Where no periodic
    orbit is found the multiplier is nan; ``no_orbit`` lists those speeds.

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
    continuation : bool
        Also follow the orbits from speed to speed, both ways, and keep the steady rotation (True), or find
        each speed's orbit from rest alone (False: as before 22 December 2026).
    progress : bool
        A progress bar over the speeds on stderr.

    Returns
    -------
    FloquetSweep
        max |mu| and the growth rate at each speed, the unstable speed ranges, and the orbits.

    Raises
    ------
    InvalidArgument
        ``hub_speeds`` is empty, not finite or not all > 0, ``hub`` is neither "prescribed" nor "free", or
        ``continuation`` is not a bool.
    """
    from tqdm.std import tqdm

    speeds = np.asarray(hub_speeds, dtype=float).ravel()
    if speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise InvalidArgument("hub_speeds must be finite and > 0 [rad/s]")
    hub, continuation = _check_hub(hub), _validate.flag("continuation", continuation)
    kept: list[FloquetResult | None] = [None] * speeds.size
    found_by = np.full(speeds.size, "", dtype="<U8")

    def keep(i: int, start: FloquetResult | None, how: str) -> None:
        try:
            r = floquet(model, float(speeds[i]), hub, rtol=rtol, atol=atol, start=start)
        except AnalysisError:
            return                   # no orbit this way (a forced resonance, a lost branch)
        old = kept[i]
        if old is None or (not _same_orbit(r, old) and _arm_motion(r) < _arm_motion(old)):
            kept[i], found_by[i] = r, how

    bar = tqdm(total=speeds.size * (2 if continuation else 1) - (1 if continuation else 0), desc="floquet",
               unit="speed", disable=not progress, leave=False)
    last = speeds.size - 1
    for i in range(speeds.size):
        if continuation and i > 0 and kept[i - 1] is not None:
            keep(i, kept[i - 1], "previous")
        if kept[i] is None or i == last:                     # the last speed anchors the way back
            keep(i, None, "rest")
        bar.update(1)
    for i in range(speeds.size - 2, -1, -1) if continuation else ():
        # an orbit followed from this speed's own leads back to it: follow only one found otherwise
        if kept[i + 1] is not None and found_by[i + 1] != "previous":
            keep(i, kept[i + 1], "next")
        bar.update(1)
    bar.close()
    mu = np.array([np.nan if r is None else r.max_multiplier for r in kept])
    tip = np.array([np.nan if r is None else r.tip_deflection for r in kept])
    amplitude = np.array([np.nan if r is None else r.tip_amplitude for r in kept])
    orbits = np.full((speeds.size, 2 * _frame(model, hub).n), np.nan)
    for i, r in enumerate(kept):
        if r is not None:
            orbits[i] = r.orbit
    growth = np.log(mu) * speeds / math.pi
    bad = growth > tol
    ranges, first = [], None
    for i, b in enumerate(bad):
        if b and first is None:
            first = i
        if first is not None and (not b or i == bad.size - 1):
            end = i if b else i - 1
            ranges.append((float(speeds[first]), float(speeds[end])))
            first = None
    return FloquetSweep(hub_speeds=speeds, max_multiplier=mu, growth=growth, unstable_ranges=ranges, hub=hub,
                        orbits=orbits, found_by=found_by, tip_deflection=tip, tip_amplitude=amplitude)


def _same_orbit(a: FloquetResult, b: FloquetResult) -> bool:
    """Whether two results are one orbit: z(0) within 1e-6 of its size (shooting closes it to 1e-10)."""
    return bool(np.abs(a.orbit - b.orbit).max() <= 1e-6 * max(_ORBIT_SCALE, float(np.abs(b.orbit).max())))


def _arm_motion(r: FloquetResult) -> float:
    """How much the arm moves on the orbit: the largest |q_i| over the period and the modes [-]."""
    return float(r.modal_amplitudes.max()) if r.modal_amplitudes is not None and r.modal_amplitudes.size else 0.0
