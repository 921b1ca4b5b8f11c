"""Forward simulation of an :class:`ArmModel` with CasADi's SUNDIALS integrators."""

from __future__ import annotations

import functools
import time
from typing import Any, Literal

import casadi as ca
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from . import _validate
from ._compiled import library
from ._newton import JACOBIANS, Jacobian, resolve, rest_jacobian_ode, value_ode
from ._quiet import captured_stderr
from .errors import IntegrationError, InvalidArgument, InvalidType
from .inputs import CallableTorque, TorqueInput, as_torque
from .model import ArmModel
from .trajectory import Trajectory

__all__ = ["simulate", "Trajectory", "IntegrationError", "METHODS", "JACOBIANS"]

Method = Literal["cvodes", "cvodes_adams", "idas", "idas_implicit"]
#: integrator choices: CVODES BDF ("cvodes"), CVODES Adams-Moulton ("cvodes_adams", the default: on this
#: undamped, oscillatory arm it takes fewer steps than BDF and does not dissipate energy;
#: docs/guide/simulation.md, "Integrators" measures both), IDAS on the ODE, IDAS on the implicit form
#: M(g) a = f + B T with the accelerations as algebraic states.
METHODS: tuple[str, ...] = ("cvodes", "cvodes_adams", "idas", "idas_implicit")


def _dae(model: ArmModel, torque: TorqueInput, method: str, jumps: bool,
         jacobian: str = "exact") -> tuple[dict[str, Any], dict[str, Any], bool]:
    """The DAE of the whole run and the solver options it needs.

    The torque enters through the piecewise-constant input u = (piece index, piece parameters), so
    one integrator covers every piece; the work T theta' - damping power is a quadrature under IDAS's
    implicit form and the last state otherwise (in the error test, like every state). With
    ``jumps`` (the torque itself jumps somewhere) a zero-crossing function that never crosses is
    added: with it CasADi re-initialises the solver wherever u changes, a restart at each piece.
    With ``jacobian="rest"`` the ODE's value is unchanged and its derivative is that of the arm at
    rest (:func:`armocp._newton.rest_jacobian_ode`). What evaluates the right-hand side, compiled
    where a library is kept (:func:`armocp._compiled.library`: the same values), is
    :func:`_evaluator`'s choice; the last item returned says whether it is compiled.
    """
    callback = isinstance(torque, CallableTorque) or isinstance(getattr(torque, "base", None), CallableTorque)
    needs_mx = model.symbolic is ca.MX or callback or jacobian == "rest"
    sym = ca.MX if needs_mx else ca.SX
    t, u = sym.sym("t"), sym.sym("u", 1 + torque.n_piece_parameters)
    T = torque.piece_expression(t, u[1:]) + 0 * t
    opts: dict[str, Any] = {}
    if method == "idas_implicit":
        n = model.n_dof
        x, a = sym.sym("x", model.n_states), sym.sym("a", n)
        M = model.mass_matrix(x[:n])
        f = model.forces(x[:n], x[n:])
        dae: dict[str, Any] = {"x": x, "t": t, "u": u, "z": a, "ode": ca.vertcat(x[n:], a),
                               "alg": ca.mtimes(M, a) - f - model.input_matrix * T, "quad": model.power(x, T)}
        # z0 = M^-1 (f + B T) is supplied as the guess; the accelerations are left out of the
        # error test (index-1 DAE). calc_ic=False fails in IDASolve here, so IDAS polishes z0.
        opts.update(calc_ic=True, suppress_algebraic=True)
    else:
        # the work as the last state, not a quadrature: CVODES's quadratures and CasADi's separate
        # call for them cost about 4 us per right-hand side, 40 % of a one-mode run
        xw = sym.sym("x", model.n_states + 1)
        x = xw[:model.n_states]
        ode = rest_jacobian_ode(model, x, T) if jacobian == "rest" else model.ode(x, T)
        dae = {"x": xw, "t": t, "u": u, "ode": ca.vertcat(ode, model.power(x, T))}
    if method == "cvodes_adams":
        opts["linear_multistep_method"] = "adams"
    compiled = False
    if method != "idas_implicit":
        rhs, dae["ode"], compiled = _evaluator(model, t, dae["x"], u, T, dae["ode"], scalar=sym is ca.SX,
                                               rest=jacobian == "rest", callback=callback)
        if rhs is not None:
            x, t, u = ca.MX.sym("x", dae["x"].shape[0]), ca.MX.sym("t"), ca.MX.sym("u", u.shape[0])
            dae = {"x": x, "t": t, "u": u, "ode": rhs(t, x, u)}
    if jumps:
        dae["zero"] = 1 + 0 * t
    return dae, opts, compiled


def _evaluator(model: ArmModel, t: Any, x: Any, u: Any, T: Any, ode: Any, *, scalar: bool, rest: bool,
               callback: bool) -> tuple[ca.Function | None, Any, bool]:
    """What evaluates the right-hand side ``ode`` = x'(t, x, u) in the integrator.

    Returns (function, expression, compiled): the integrator calls the function f(t, x, u) if there is
    one, else it evaluates the expression. The function is the kept library of the whole right-hand
    side with its Jacobian, torque included (scalar equations, or the node form under the rest
    Jacobian; never under a Python torque), or, on scalar equations until the library is there, the
    same function interpreted with the library's own Jacobian: the integrator's differentiation of
    the expression may order some sums otherwise, and the run would not be the same to the last bit
    before and after. The work is the last state, so it is in the library with the arm's states
    (x' and the work's rate in one call, its Jacobian with theirs). Without a
    function, under the rest Jacobian, the expression takes its value from the model's own ode
    library, shared by every torque (under a Python torque, or until this torque's library is kept:
    a torque shaper's, used once or twice).
    """
    if scalar or (rest and not callback):
        rhs = ca.Function("armocp_rhs", [t, x, u], [ode], ["t", "x", "u"], ["ode"])
        compiled = library(rhs)
        if compiled is not None:
            return compiled, ode, True
        if scalar:
            return ca.Function("armocp_rhs", [t, x, u], [ode], ["t", "x", "u"], ["ode"],
                               {"custom_jacobian": rhs.jacobian(), "jac_penalty": 0, "enable_forward": False,
                                "enable_reverse": False, "enable_fd": False}), ode, False
    if rest:
        value, compiled = value_ode(model)
        if compiled:
            n = model.n_states                          # the node form's ode in value, then the work
            return None, ca.vertcat(rest_jacobian_ode(model, x[:n], T, value), ode[n]), True
    return None, ode, False


def _jumps(torque: TorqueInput, times: NDArray[np.float64]) -> NDArray[np.float64]:
    """The times among ``times`` where the torque's value jumps (not only its slope)."""
    if times.size == 0:
        return times
    eps = 1e-8 * np.maximum(1.0, np.abs(times))
    at = np.asarray(torque(times), dtype=float)
    d1 = np.abs(at - np.asarray(torque(times - eps), dtype=float))
    d2 = np.abs(at - np.asarray(torque(times - 0.01 * eps), dtype=float))
    scale = max(1.0, float(np.abs(at).max()))
    return times[(d1 > 1e-12 * scale) & (d2 > 0.5 * d1)]          # a slope gives d2 = d1 / 100


class _Run:
    """One simulation's integrator over its whole time grid (built once; re-used on sub-grids only to
    locate a failure)."""

    def __init__(self, model: ArmModel, torque: TorqueInput, grid: NDArray[np.float64], method: str,
                 opts: dict[str, Any], jacobian: str = "exact") -> None:
        self.model, self.torque, self.grid, self.method = model, torque, grid, method
        t0, tf = grid[0], grid[-1]
        pt = torque.piece_times
        self.piece_times = pt[(pt > t0) & (pt < tf)]
        self.restarts = _jumps(torque, self.piece_times)
        dae, extra, self.compiled = _dae(model, torque, method, self.restarts.size > 0, jacobian)
        self.jacobian = jacobian
        self.dae, self.opts = dae, {**opts, **extra}
        mid = 0.5 * (grid[1:] + grid[:-1])
        piece = np.searchsorted(self.piece_times, mid, side="right")
        U = np.zeros((1 + torque.n_piece_parameters, mid.size))
        U[0] = piece
        if torque.n_piece_parameters:
            edges = np.r_[t0, self.piece_times, tf]
            for k in np.unique(piece):
                U[1:, piece == k] = torque.piece_parameters(float(edges[k]), float(edges[k + 1]))[:, None]
        self.U = U

    def integrate(self, a: int, b: int, x0: NDArray[np.float64]) -> tuple[NDArray, NDArray, dict[str, Any]]:
        """States at grid[a + 1 .. b], the work gained since grid[a], the integrator statistics."""
        grid = self.grid
        with captured_stderr():              # CasADi's own messages: the caller reports the failure
            F = ca.integrator("simulate", "idas" if self.method.startswith("idas") else "cvodes", self.dae,
                              float(grid[a]), [float(v) for v in grid[a + 1:b + 1]], self.opts)
        n = self.model.n_states
        if self.method == "idas_implicit":
            res = F(x0=x0, u=self.U[:, a:b], z0=_consistent_acceleration(self.model, x0, float(self.torque(grid[a]))))
            return np.array(res["xf"]).reshape(n, -1), np.array(res["qf"]).ravel(), F.stats()
        xf = np.array(F(x0=np.r_[x0, 0.0], u=self.U[:, a:b])["xf"]).reshape(n + 1, -1)
        return xf[:n], xf[n], F.stats()


def simulate(model: ArmModel, torque: object, t_final: float, *, t_eval: ArrayLike | None = None,
             x0: ArrayLike | None = None, t0: float = 0.0, rtol: float = 1e-8, atol: float = 1e-10,
             method: Method = "cvodes_adams", max_steps: int = 200_000, jacobian: Jacobian = "auto") -> Trajectory:
    """Integrate the model from t0 to t_final under a hub torque.

    Parameters
    ----------
    model : ArmModel
        The model to integrate.
    torque : TorqueInput, callable T(t) [N m], or a number
        E.g. :func:`armocp.cycloidal_torque`. One integrator covers the whole run; the torque's
        breakpoints and piece times are on its time grid, so it stops exactly at each, and where the
        torque itself jumps it restarts there: jumps are integrated across exactly.
    t_final : float
        End time [s].
    t_eval : array, optional
        Output times [s] in [t0, t_final] (default: 100 per second, at least 201 points).
    x0 : array, shape (n_states,), optional
        Initial state (default: at rest, all zero). Build one with ``model.state(q1=...)``.
    t0 : float
        Initial time [s].
    rtol, atol : float
        Integrator tolerances.
    method : {"cvodes_adams", "cvodes", "idas", "idas_implicit"}
        The integrator (see :data:`METHODS`): Adams (default) or BDF in CVODES, IDAS.
    max_steps : int
        Integrator step limit per output interval.
    jacobian : {"auto", "exact", "rest"}
        The Jacobian of the Newton iterations inside the integrator (see :data:`JACOBIANS`); it
        changes how fast they converge, not what the error test accepts. "rest" (the default on the
        node form) is the arm's at rest, turned to the hub angle, and costs nothing; "exact" is the
        equations' own by automatic differentiation.

    Returns
    -------
    Trajectory
        Its ``stats`` hold the integrator's counters and times, and ``compiled``: whether a compiled
        library evaluated the equations (:func:`armocp._compiled.library`; the same trajectory either way).

    Raises
    ------
    IntegrationError
        The integrator failed; carries ``t_reached`` and the ``partial`` trajectory up to it.
    InvalidType
        ``model`` is not an ArmModel, or ``torque`` is neither a torque input, a number nor a callable.
    InvalidArgument
        A value outside what is allowed (times, tolerances, ``method``, ``t_eval``, ``x0``, ``max_steps``,
        ``jacobian``).
    """
    return _trajectory(model, *_states(model, torque, t_final, t_eval=t_eval, x0=x0, t0=t0, rtol=rtol, atol=atol,
                                       method=method, max_steps=max_steps, jacobian=jacobian))


def _states(model: ArmModel, torque: object, t_final: float, *, t_eval: ArrayLike | None, x0: ArrayLike | None,
            t0: float, rtol: float, atol: float, method: str, max_steps: int,
            jacobian: str) -> tuple[TorqueInput, NDArray, NDArray, NDArray, NDArray, dict[str, Any]]:
    """:func:`simulate` up to its outputs: (torque, grid, states on it, work on it, t_eval, stats), what
    :func:`_trajectory` makes the trajectory of (validated here, as :func:`simulate` documents)."""
    if not isinstance(model, ArmModel):
        raise InvalidType(f"model must be an ArmModel, got {type(model).__name__}")
    torque = as_torque(torque)
    t0 = _validate.real("t0", t0, unit="s")
    t_final = _validate.real("t_final", t_final, low=t0, low_open=True, unit="s")
    rtol = _validate.positive("rtol", rtol)
    atol = _validate.positive("atol", atol)
    if method not in METHODS:
        raise InvalidArgument(f"method={method!r}: allowed {', '.join(METHODS)}")
    max_steps = _validate.integer("max_steps", max_steps, low=1)
    jacobian = resolve(jacobian, model, method)
    if t_eval is None:
        t_eval = np.linspace(t0, t_final, max(201, int(round(100 * (t_final - t0))) + 1))
    try:
        if isinstance(t_eval, (str, bytes)):
            raise TypeError
        t_eval = np.asarray(t_eval, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InvalidArgument(f"t_eval={t_eval!r} is not an array of times; allowed: a non-empty, finite, strictly "
                              "increasing array [s]") from None
    if t_eval.size == 0 or not np.all(np.isfinite(t_eval)) or np.any(np.diff(t_eval) <= 0):
        raise InvalidArgument("t_eval must be a non-empty, finite, strictly increasing array")
    if t_eval[0] < t0 - 1e-12 or t_eval[-1] > t_final + 1e-12:
        raise InvalidArgument(f"t_eval must lie in [t0, t_final] = [{t0:g}, {t_final:g}]")
    try:
        x0 = np.zeros(model.n_states) if x0 is None else np.asarray(x0, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InvalidArgument(f"x0={x0!r} is not an array of numbers; allowed: finite numbers with shape "
                              f"({model.n_states},) ordered as {model.state_names}") from None
    if x0.shape != (model.n_states,) or not np.all(np.isfinite(x0)):
        raise InvalidArgument(f"x0 must be finite with shape ({model.n_states},) ordered as {model.state_names}")

    times = np.union1d(torque.breakpoints, torque.piece_times)
    bps = times[(times > t0) & (times < t_final)]
    grid = np.union1d(t_eval, [t0, t_final])
    # a breakpoint closer than 1e-10 s to an output time would make a degenerate interval
    gap = np.min(np.abs(grid[None, :] - bps[:, None]), axis=1) if bps.size else bps
    grid = np.union1d(grid, bps[gap > 1e-10])
    opts = {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps}

    start = time.perf_counter()
    run = _Run(model, torque, grid, method, opts, jacobian)
    with captured_stderr() as noise:
        try:
            xs, work, st = run.integrate(0, grid.size - 1, x0)
        except RuntimeError as err:
            failure = str(err)
        else:
            failure = ""
    if failure:
        _raise_partial(run, x0, failure, noise.lines(), t_eval)
    restarted = run.restarts.size > 0
    stats: dict[str, Any] = {key: st[key] for key in _SUMMED if key in st}
    if restarted:         # SUNDIALS' own counters restart with the solver; CasADi's call counts do not
        for key in ("nsteps", "nfevals", "nlinsetups", "netfails", "nniters", "nncfails"):
            stats.pop(key, None)
    stats.update(wall_time=time.perf_counter() - start, method=method, rtol=rtol, atol=atol, jacobian=jacobian,
                 rhs_evaluations=int(st.get("n_call_daeF", 0)), jacobian_evaluations=int(st.get("n_call_jacF", 0)),
                 integrators=1, pieces=int(run.piece_times.size + 1),
                 restarts_at=[float(b) for b in run.restarts], equations=model.symbolic.__name__,
                 compiled=run.compiled)
    return torque, grid, np.hstack([x0[:, None], xs]), np.r_[0.0, work], t_eval, stats


#: the coast of :func:`simulate_coasting` is propagated by the linearised arm where the nonlinear part of the
#: right-hand side along it is at most this fraction of the linear part. Measured against CVODES at rtol 1e-12 over
#: the coast, the paper's arm after the paper's torque: the largest tip error 0.3-0.9 x this fraction x the residual
#: (3 modes 2.6e-6, 4.2e-10 m of 540 um; 5 and 7 modes 5e-6, 4.4e-10 m of 532 um; one mode 1.2e-5, 1.3e-8 m of
#: 1.49 mm, which is integrated); tests/test_simulate.py
COAST_REMAINDER = 1e-5


def simulate_coasting(model: ArmModel, torque: object, t_end: float, t_eval: ArrayLike, *, rtol: float, atol: float,
                      x0: ArrayLike | None = None) -> Trajectory:
    """:func:`simulate` to ``t_eval[-1]``, the coast after ``t_end`` (the torque zero there) by the linearised arm.

    The manoeuvre, up to ``t_end``, is integrated as :func:`simulate` integrates it. After it the torque is zero and
    the arm vibrates freely about rest at its hub angle with the amplitudes the manoeuvre left: the linearisation at
    that rest (:meth:`ArmModel.linear_matrices` at the end's hub angle) propagates the state exactly (a matrix
    exponential of the output step), its error of the order of the amplitude over the arm's length. Where that does
    not hold (the torque not zero on the coast, a damped arm, the nonlinear part of the right-hand side above
    :data:`COAST_REMAINDER` of the linear part at the coast's samples checked, the coast's output times not uniform)
    the coast is integrated too: the same trajectory as ``simulate(model, torque, t_eval[-1], t_eval=t_eval, ...)``.

    Parameters
    ----------
    model : ArmModel
    torque : TorqueInput, callable T(t) [N m], or a number
    t_end : float
        End of the manoeuvre [s].
    t_eval : array, shape (n,)
        Output times [s], from 0, increasing, to the end of the coast.
    rtol, atol : float
        The integrator's tolerances (the manoeuvre's).
    x0 : array, shape (n_states,), optional
        The state at t = 0 (default: at rest).

    Returns
    -------
    Trajectory
        Its ``stats`` as :func:`simulate`'s for the manoeuvre, and ``coast``: "linear" or "integrated", with
        ``coast_remainder`` (the largest nonlinear part found, relative) where it was measured.
    """
    torque = as_torque(torque)
    t_eval = np.asarray(t_eval, dtype=float).ravel()
    t_final = float(t_eval[-1])
    coast_t = t_eval[t_eval > t_end]
    whole = functools.partial(simulate, model, torque, t_final, t_eval=t_eval, rtol=rtol, atol=atol, x0=x0)
    if coast_t.size < 3 or model.params.damping_ratio > 0.0 or not 0.0 < t_end < t_final:
        return _integrated(whole())
    steps = np.diff(coast_t)
    step = (coast_t[-1] - coast_t[0]) / (coast_t.size - 1)
    mid = 0.5 * (coast_t[1:] + coast_t[:-1])
    if (np.abs(steps - step).max() > 1e-9 * step or np.any(np.asarray(torque(coast_t), dtype=float) != 0.0)
            or np.any(np.asarray(torque(mid), dtype=float) != 0.0)):
        return _integrated(whole())
    head = np.union1d(t_eval[t_eval <= t_end], [t_end])
    # the manoeuvre's states only: its outputs are those of the whole run's first samples, made once below
    _, man_grid, man_x, man_work, _, man_stats = _states(model, torque, t_end, t_eval=head, rtol=rtol, atol=atol,
                                                         x0=x0, t0=0.0, method="cvodes_adams", max_steps=200_000,
                                                         jacobian="auto")
    keep = np.isin(man_grid, head)
    man_x, man_work = man_x[:, keep], man_work[keep]
    X, remainder = _linear_coast(model, man_x[:, -1], coast_t - t_end, step)
    if X is None:
        out = _integrated(whole())
        out.stats["coast_remainder"] = remainder
        return out
    grid = np.r_[man_grid[keep], coast_t]
    xs = np.hstack([man_x, X])
    work = np.r_[man_work, np.full(coast_t.size, man_work[-1])]         # undamped, no torque: no work
    stats = {**man_stats, "coast": "linear", "coast_remainder": remainder}
    return _trajectory(model, torque, grid, xs, work, t_eval, stats)


def _integrated(traj: Trajectory) -> Trajectory:
    traj.stats["coast"] = "integrated"
    return traj


def _linear_coast(model: ArmModel, x_end: NDArray[np.float64], tau: NDArray[np.float64],
                  step: float) -> tuple[NDArray[np.float64] | None, float]:
    """The free, undamped arm's states at times ``tau`` (> 0, uniform by ``step`` from tau[0]) after the state
    ``x_end``, by its linearisation about rest at x_end's hub angle, and the nonlinear part of the right-hand side
    along them relative to the linear part (at most 11 samples); None for the states where that exceeds
    :data:`COAST_REMAINDER`."""
    n = model.n_dof
    x_eq = np.zeros(model.n_states)
    x_eq[model.i_theta] = x_end[model.i_theta]
    M, D, K = model.linear_matrices(x_eq)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:] = -np.linalg.solve(M, np.hstack([K, D]))
    E = scipy.linalg.expm(A * step)
    X = np.empty((2 * n, tau.size))
    X[:, 0] = scipy.linalg.expm(A * tau[0]) @ (x_end - x_eq)
    for k in range(1, tau.size):
        X[:, k] = E @ X[:, k - 1]
    probe = np.unique(np.r_[np.linspace(0, tau.size - 1, 11).astype(int)])
    samples = np.column_stack([x_end - x_eq, X[:, probe]])
    f = np.array(model.ode.map(samples.shape[1])(samples + x_eq[:, None], np.zeros((1, samples.shape[1]))))
    linear = A @ samples
    scale = float(np.abs(linear).max())
    remainder = float(np.abs(f - linear).max()) / scale if scale > 0 else 0.0
    if not np.isfinite(remainder) or remainder > COAST_REMAINDER:
        return None, remainder
    return X + x_eq[:, None], remainder


_SUMMED = ("nsteps", "nfevals", "nlinsetups", "netfails", "nniters", "nncfails", "n_call_jacF",
           "t_wall_daeF", "t_wall_jacF")


def _consistent_acceleration(model: ArmModel, x: NDArray[np.float64], T: float) -> NDArray[np.float64]:
    """g'' = M^-1 (f + B T) at x: consistent algebraic initial values for the implicit DAE."""
    return np.array(model.ode(x, T)).ravel()[model.n_dof:]


def _trajectory(model: ArmModel, torque: TorqueInput, grid: NDArray[np.float64], xs: NDArray[np.float64],
                work: NDArray[np.float64], t_eval: NDArray[np.float64], stats: dict[str, Any],
                status: str = "success", message: str = "") -> Trajectory:
    keep = np.isin(grid, t_eval)
    t, x, work = grid[keep], xs[:, keep], work[keep]
    y = np.array(model.outputs.map(t.size)(x))
    energy_fn = library(model.energy, jacobian=False)                    # compiled, once it is kept
    energy = np.array((model.energy if energy_fn is None else energy_fn).map(t.size)(x)).ravel()
    q = x[model.i_q]
    max_slope = float(model.slope(q).max()) if t.size else float("nan")
    outputs = {name: y[i] for i, name in enumerate(model.output_names)}
    return Trajectory(t=t, x=x, u=np.asarray(torque(t), dtype=float).reshape(t.shape), outputs=outputs,
                      energy=energy, work=work, max_slope=max_slope, state_names=model.state_names,
                      stats=stats, status=status, message=message)


def _raise_partial(run: _Run, x0: NDArray[np.float64], message: str, noise: list[str],
                   t_eval: NDArray[np.float64]) -> None:
    """Integrate chunk by chunk, then interval by interval, to find where the integrator stops; raise
    an IntegrationError that says why, with the trajectory up to there."""
    grid, method = run.grid, run.method
    xs_list, work_list = [x0[:, None]], [np.zeros(1)]
    x, w, k = x0, 0.0, 0
    for step in (max(1, (grid.size - 1) // 16), 1):
        while k < grid.size - 1:
            b = min(k + step, grid.size - 1)
            try:
                with captured_stderr() as more:
                    xk, qk, _ = run.integrate(k, b, x)
            except RuntimeError:
                noise = noise + more.lines()
                break
            xs_list.append(xk)
            work_list.append(w + qk)
            x, w, k = xk[:, -1], w + float(qk[-1]), b
    t_reached = float(grid[k])
    cause = _cause(run.torque, message, noise)
    partial = _trajectory(run.model, run.torque, grid[:k + 1], np.hstack(xs_list), np.concatenate(work_list),
                          t_eval[t_eval <= t_reached + 1e-12], {"method": method},
                          status="integrator_failure", message=cause)
    hint = ("" if "torque function" in cause else
            " Try a larger max_steps, looser rtol/atol" + (", jacobian='exact'" if run.jacobian == "rest" else "")
            + (", or method='cvodes' (BDF) for stiff cases." if method != "cvodes" else "."))
    raise IntegrationError(f"{method} integrator stopped at t = {t_reached:.6g} s of {grid[-1]:.6g} s: {cause}.{hint} "
                           "The trajectory up to that time is in .partial", t_reached, partial, cause=cause)


def _cause(torque: TorqueInput, message: str, noise: list[str]) -> str:
    """What stopped the integrator, in words: the torque's own failure if it had one, else the solver's message."""
    for tq in (torque, getattr(torque, "base", None)):
        cb = getattr(tq, "_callback", None)
        if cb is not None and cb.failure:
            return cb.failure
    for line in noise:                                   # e.g. "rhs failed: the torque function returned nan ..."
        if "torque function" in line:
            return line.split(": ", 1)[-1]
    sundials = [ln for ln in noise if ln.startswith("At t")]   # CVODES's own diagnosis
    last = message.strip().splitlines()[-1] if message.strip() else "integrator failure"
    return f"{last} ({sundials[-1]})" if sundials else last
