"""Forward simulation of an :class:`ArmModel` with CasADi's SUNDIALS integrators."""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _validate
from .errors import IntegrationError, InvalidArgument, InvalidType
from .inputs import CallableTorque, TorqueInput, as_torque
from .model import ArmModel

__all__ = ["simulate", "Trajectory", "IntegrationError", "METHODS"]

Method = Literal["cvodes", "cvodes_adams", "idas", "idas_implicit"]
#: integrator choices: CVODES BDF (stiff, default), CVODES Adams (non-stiff), IDAS on the ODE,
#: IDAS on the implicit form M(g) a = f + B T with the accelerations as algebraic states.
METHODS: tuple[str, ...] = ("cvodes", "cvodes_adams", "idas", "idas_implicit")


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A simulated time history.

    Attributes
    ----------
    t : ndarray, shape (n,) -- time [s]
    x : ndarray, shape (n_states, n) -- state (g, g'), names in ``state_names``
    u : ndarray, shape (n,) -- hub torque [N m]
    outputs : dict of name -> ndarray, shape (n,) -- tip_deflection [m], hub_angle [rad],
        hub_speed [rad/s], base_X, base_Y [m], root_moment [N m]
    energy : ndarray, shape (n,) -- total mechanical energy [J]
    work : ndarray, shape (n,) -- integral of (T theta' - damping power) from t[0] [J]
    max_slope : float -- largest |w'| over the span at the output times (small-slope check)
    stats : dict -- integrator statistics (steps, function evaluations, wall time)
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    u: NDArray[np.float64]
    outputs: dict[str, NDArray[np.float64]]
    energy: NDArray[np.float64]
    work: NDArray[np.float64]
    max_slope: float
    state_names: tuple[str, ...]
    stats: dict[str, Any]
    status: str = "success"
    message: str = ""

    @property
    def success(self) -> bool:
        return self.status == "success"

    @property
    def tip_deflection(self) -> NDArray[np.float64]:
        """Tip deflection l sum q_i [m], shape (n,)."""
        return self.outputs["tip_deflection"]

    @property
    def hub_angle(self) -> NDArray[np.float64]:
        return self.outputs["hub_angle"]

    @property
    def hub_speed(self) -> NDArray[np.float64]:
        return self.outputs["hub_speed"]

    def state(self, name: str) -> NDArray[np.float64]:
        """One state's time history, by name (see ``state_names``)."""
        if name not in self.state_names:
            raise KeyError(f"unknown state {name!r}; available: {', '.join(self.state_names)}")
        return self.x[self.state_names.index(name)]

    def sample(self, name: str, t: ArrayLike) -> NDArray[np.float64]:
        """Linear interpolation of an output, a state, ``u`` or ``energy`` at times t [s]."""
        series = {"u": self.u, "energy": self.energy, "work": self.work, **self.outputs}
        y = series[name] if name in series else self.state(name)
        return np.interp(np.asarray(t, dtype=float), self.t, y)

    # --------------------------------------------------------------- persistence
    def save(self, path: str | Path) -> Path:
        """Write to ``.npz`` (everything) or ``.csv`` (time series, a header naming each column and its unit).

        The CSV header reads ``t [s],X [-],Y [-],theta [rad],q1 [-],X_dot [1/s],...,torque [N m],
        tip_deflection [m],hub_angle [rad],hub_speed [rad/s],base_X [m],base_Y [m],root_moment [N m],
        energy [J],work [J]``: X, Y are the base displacement over the arm length (X/l, Y/l), q_i the
        tip deflection of mode i over the arm length, their rates in 1/s.

        Parameters
        ----------
        path : path
            Ends in ``.npz`` or ``.csv``.

        Returns
        -------
        Path
        """
        path = Path(path)
        if path.suffix == ".npz":
            np.savez(path, t=self.t, x=self.x, u=self.u, energy=self.energy, work=self.work,
                     max_slope=self.max_slope, state_names=np.array(self.state_names),
                     output_names=np.array(list(self.outputs)),
                     outputs=np.array([self.outputs[k] for k in self.outputs]).reshape(len(self.outputs), -1),
                     meta=json.dumps({"stats": jsonable(self.stats), "status": self.status,
                                      "message": self.message}))
        elif path.suffix == ".csv":
            def state_unit(name: str) -> str:        # coordinates X/l, Y/l, theta, q_i = tip_i / l, and their rates
                base = name.removesuffix("_dot")
                unit = "rad" if base == "theta" else ""
                return (f"{unit}/s" if unit else "1/s") if name.endswith("_dot") else (unit or "-")
            output_units = {"tip_deflection": "m", "hub_angle": "rad", "hub_speed": "rad/s", "base_X": "m",
                            "base_Y": "m", "root_moment": "N m"}
            columns = {"t [s]": self.t, **{f"{n} [{state_unit(n)}]": self.x[i] for i, n in enumerate(self.state_names)},
                       "torque [N m]": self.u,
                       **{(f"{n} [{output_units[n]}]" if n in output_units else n): y for n, y in self.outputs.items()},
                       "energy [J]": self.energy, "work [J]": self.work}
            np.savetxt(path, np.column_stack(list(columns.values())), delimiter=",", header=",".join(columns),
                       comments="", fmt="%.17g")
        else:
            raise InvalidArgument(f"{path}: unsupported suffix {path.suffix!r}; use .npz or .csv")
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a trajectory written by :meth:`save` (.npz or .csv).

        A CSV header may name its columns with units (``t [s],X [-],...``, as :meth:`save` writes)
        or without (``t,X,...``, as earlier versions of armocp wrote).

        Parameters
        ----------
        path : path
            Ends in ``.npz`` or ``.csv``.

        Returns
        -------
        Trajectory
        """
        path = Path(path)
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as d:
                meta = json.loads(str(d["meta"]))
                names = tuple(str(s) for s in d["state_names"])
                outputs = {str(k): d["outputs"][i] for i, k in enumerate(d["output_names"])}
                return cls(t=d["t"], x=d["x"], u=d["u"], outputs=outputs, energy=d["energy"],
                           work=d["work"], max_slope=float(d["max_slope"]), state_names=names,
                           stats=meta["stats"], status=meta["status"], message=meta["message"])
        if path.suffix == ".csv":
            with open(path) as fh:
                # "name [unit]" or a bare "name"
                header = [cell.split(" [", 1)[0].strip() for cell in fh.readline().strip().split(",")]
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
            col = {n: data[:, i] for i, n in enumerate(header)}
            i_torque = header.index("torque")
            names = tuple(header[1:i_torque])
            out_names = header[i_torque + 1:-2]
            return cls(t=col["t"], x=np.array([col[n] for n in names]), u=col["torque"],
                       outputs={n: col[n] for n in out_names}, energy=col["energy"], work=col["work"],
                       max_slope=float("nan"), state_names=names, stats={})
        raise InvalidArgument(f"{path}: unsupported suffix {path.suffix!r}; use .npz or .csv")


def jsonable(obj: Any) -> Any:
    """obj with numpy scalars and arrays turned into Python numbers and lists; non-finite floats -> None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _build_integrator(model: ArmModel, torque: TorqueInput, grid: NDArray[np.float64], method: str,
                      opts: dict[str, Any]) -> ca.Function:
    """Integrator over ``grid`` (one piece between breakpoints), with the work as a quadrature."""
    sym = ca.MX if isinstance(torque, CallableTorque) else ca.SX
    x = sym.sym("x", model.n_states)
    t = sym.sym("t")
    T = torque.expression_on(t, float(grid[0]), float(grid[-1]))
    dae: dict[str, Any] = {"x": x, "t": t, "quad": model.power(x, T)}
    solver = "cvodes" if method.startswith("cvodes") else "idas"
    if method == "idas_implicit":
        n = model.n_dof
        a = sym.sym("a", n)
        M = model.mass_matrix(x[:n])
        f = model.forces(x[:n], x[n:])
        dae.update(z=a, ode=ca.vertcat(x[n:], a), alg=ca.mtimes(M, a) - f - model.input_matrix * T)
        # z0 = M^-1 (f + B T) is supplied as the guess; the accelerations are left out of the
        # error test (index-1 DAE). calc_ic=False fails in IDASolve here, so IDAS polishes z0.
        opts = {**opts, "calc_ic": True, "suppress_algebraic": True}
    else:
        dae["ode"] = model.ode(x, T)
    if method == "cvodes_adams":
        opts = {**opts, "linear_multistep_method": "adams"}
    return ca.integrator("sim", solver, dae, float(grid[0]), list(grid[1:]), opts)


def _integrate_piece(model: ArmModel, torque: TorqueInput, grid: NDArray[np.float64], method: str,
                     opts: dict[str, Any], x0: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], dict]:
    """States (n_states, len(grid) - 1) and work increments at grid[1:], and the integrator statistics."""
    integrator = _build_integrator(model, torque, grid, method, opts)
    args: dict[str, Any] = {"x0": x0}
    if method == "idas_implicit":
        args["z0"] = _consistent_acceleration(model, x0, float(torque(grid[0])))
    res = integrator(**args)
    return np.array(res["xf"]), np.array(res["qf"]).ravel(), integrator.stats()


def simulate(model: ArmModel, torque: object, t_final: float, *, t_eval: ArrayLike | None = None,
             x0: ArrayLike | None = None, t0: float = 0.0, rtol: float = 1e-8, atol: float = 1e-10,
             method: Method = "cvodes", max_steps: int = 200_000) -> Trajectory:
    """Integrate the model from t0 to t_final under a hub torque.

    Parameters
    ----------
    model : ArmModel
    torque : TorqueInput, callable T(t) [N m], or a number
        E.g. :func:`armocp.cycloidal_torque`. Breakpoints of the torque are put on the time grid and
        the integrator restarts there, so jumps are integrated across exactly.
    t_final : float
        End time [s].
    t_eval : array, optional
        Output times [s] in [t0, t_final] (default: 100 per second, at least 201 points).
    x0 : array, shape (n_states,), optional
        Initial state (default: at rest, all zero). Build one with ``model.state(q1=...)``.
    rtol, atol : float
        Integrator tolerances.
    method : {"cvodes", "cvodes_adams", "idas", "idas_implicit"}
    max_steps : int
        Integrator step limit per output interval.

    Returns
    -------
    Trajectory

    Raises
    ------
    IntegrationError
        The integrator failed; carries ``t_reached`` and the ``partial`` trajectory up to it.
    """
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
    if t_eval is None:
        t_eval = np.linspace(t0, t_final, max(201, int(round(100 * (t_final - t0))) + 1))
    t_eval = np.asarray(t_eval, dtype=float).ravel()
    if t_eval.size == 0 or not np.all(np.isfinite(t_eval)) or np.any(np.diff(t_eval) <= 0):
        raise InvalidArgument("t_eval must be a non-empty, finite, strictly increasing array")
    if t_eval[0] < t0 - 1e-12 or t_eval[-1] > t_final + 1e-12:
        raise InvalidArgument(f"t_eval must lie in [t0, t_final] = [{t0:g}, {t_final:g}]")
    x0 = np.zeros(model.n_states) if x0 is None else np.asarray(x0, dtype=float).ravel()
    if x0.shape != (model.n_states,) or not np.all(np.isfinite(x0)):
        raise InvalidArgument(f"x0 must be finite with shape ({model.n_states},) ordered as {model.state_names}")

    bps = torque.breakpoints[(torque.breakpoints > t0) & (torque.breakpoints < t_final)]
    grid = np.union1d(t_eval, [t0, t_final])
    # a breakpoint closer than 1e-10 s to an output time would make a degenerate interval
    gap = np.min(np.abs(grid[None, :] - bps[:, None]), axis=1) if bps.size else bps
    grid = np.union1d(grid, bps[gap > 1e-10])
    opts = {"reltol": rtol, "abstol": atol, "max_num_steps": max_steps}

    start = time.perf_counter()
    bounds = np.unique(np.r_[0, np.searchsorted(grid, bps), grid.size - 1])   # breakpoints are on the grid
    xs, work = [x0[:, None]], [np.zeros(1)]
    stats: dict[str, Any] = {}
    x, w = x0, 0.0
    for a, b in zip(bounds[:-1], bounds[1:]):
        idx = np.arange(a, b + 1)
        try:
            xk, qk, st = _integrate_piece(model, torque, grid[idx], method, opts, x)
        except RuntimeError as err:
            _raise_partial(model, torque, grid, int(idx[0]), np.hstack(xs), np.concatenate(work), method,
                           opts, str(err), t_eval)
        xs.append(xk)
        work.append(w + qk)
        x, w = xk[:, -1], w + qk[-1]
        for key, value in st.items():
            if isinstance(value, (int, float)) and key in _SUMMED:
                stats[key] = stats.get(key, 0) + value
    stats.update(wall_time=time.perf_counter() - start, method=method, rtol=rtol, atol=atol,
                 pieces=len(bounds) - 1, restarts_at=[float(b) for b in bps])
    return _trajectory(model, torque, grid, np.hstack(xs), np.concatenate(work), t_eval, stats)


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
    energy = np.array(model.energy.map(t.size)(x)).ravel()
    q = x[model.i_q]
    max_slope = float(model.slope(q).max()) if t.size else float("nan")
    outputs = {name: y[i] for i, name in enumerate(model.output_names)}
    return Trajectory(t=t, x=x, u=np.asarray(torque(t), dtype=float).reshape(t.shape), outputs=outputs,
                      energy=energy, work=work, max_slope=max_slope, state_names=model.state_names,
                      stats=stats, status=status, message=message)


def _raise_partial(model: ArmModel, torque: TorqueInput, grid: NDArray[np.float64], k0: int,
                   xs: NDArray[np.float64], work: NDArray[np.float64], method: str, opts: dict[str, Any],
                   message: str, t_eval: NDArray[np.float64]) -> None:
    """Re-run the failed piece interval by interval to find where the integrator stops; raise with the partial result."""
    x, w = xs[:, -1], float(work[-1])
    xs_list, work_list = [xs], [work]
    reason = message.strip().splitlines()[-1] if message.strip() else "integrator failure"
    k = k0
    while k < grid.size - 1:
        try:
            xk, qk, _ = _integrate_piece(model, torque, grid[k:k + 2], method, opts, x)
        except RuntimeError:
            break
        x, w = xk[:, -1], w + float(qk[-1])
        xs_list.append(xk)
        work_list.append(np.array([w]))
        k += 1
    t_reached = float(grid[k])
    partial = _trajectory(model, torque, grid[:k + 1], np.hstack(xs_list), np.concatenate(work_list),
                          t_eval[t_eval <= t_reached + 1e-12], {"method": method},
                          status="integrator_failure", message=reason)
    raise IntegrationError(
        f"{method} integrator stopped at t = {t_reached:.6g} s of {grid[-1]:.6g} s: {reason}. "
        "Try a larger max_steps, looser rtol/atol, or method='cvodes' for stiff cases; "
        "the trajectory up to that time is in .partial", t_reached, partial)
