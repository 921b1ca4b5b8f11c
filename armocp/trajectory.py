"""A simulated time history: :class:`Trajectory`, its file formats, and :func:`jsonable`."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidArgument

__all__ = ["Trajectory", "jsonable"]


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A simulated time history.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time [s].
    x : ndarray, shape (n_states, n)
        State (g, g'), names in ``state_names``.
    u : ndarray, shape (n,)
        Hub torque [N m].
    outputs : dict of str to ndarray, shape (n,)
        tip_deflection [m], hub_angle [rad], hub_speed [rad/s], base_X, base_Y [m], root_moment [N m].
    energy : ndarray, shape (n,)
        Total mechanical energy [J].
    work : ndarray, shape (n,)
        Integral of (T theta' - damping power) from t[0] [J].
    max_slope : float
        Largest |w'| over the span at the output times (small-slope check); nan when loaded from CSV.
    state_names : tuple of str
        Name of each row of ``x``.
    stats : dict
        Integrator statistics (steps, function evaluations, wall time).
    status : str
        ``"success"``, or ``"integrator_failure"`` for the partial trajectory of an
        :class:`IntegrationError`.
    message : str
        Why the integration stopped ("" on success).
    success : bool
        ``status == "success"``.
    tip_deflection, hub_angle, hub_speed : ndarray, shape (n,)
        The outputs of those names [m], [rad], [rad/s].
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
        """``status == "success"``."""
        return self.status == "success"

    @property
    def tip_deflection(self) -> NDArray[np.float64]:
        """Tip deflection l sum q_i [m], shape (n,)."""
        return self.outputs["tip_deflection"]

    @property
    def hub_angle(self) -> NDArray[np.float64]:
        """Hub angle theta [rad], shape (n,)."""
        return self.outputs["hub_angle"]

    @property
    def hub_speed(self) -> NDArray[np.float64]:
        """Hub speed theta' [rad/s], shape (n,)."""
        return self.outputs["hub_speed"]

    def state(self, name: str) -> NDArray[np.float64]:
        """One state's time history, by name (see ``state_names``).

        Parameters
        ----------
        name : str
            A state name, e.g. ``"q1"``, ``"theta_dot"``.

        Returns
        -------
        ndarray, shape (n,)
            In the state's unit (X, Y, q_i dimensionless, theta [rad], rates per second).

        Raises
        ------
        KeyError
            ``name`` is not a state.
        """
        if name not in self.state_names:
            raise KeyError(f"unknown state {name!r}; available: {', '.join(self.state_names)}")
        return self.x[self.state_names.index(name)]

    def sample(self, name: str, t: ArrayLike) -> NDArray[np.float64]:
        """Linear interpolation of an output, a state, ``u`` or ``energy`` at times t [s].

        Parameters
        ----------
        name : str
            An output name, a state name, ``"u"``, ``"energy"`` or ``"work"``.
        t : array_like
            Times [s] (held at the end values outside the trajectory).

        Returns
        -------
        ndarray
            Of t's shape, in the series' unit.

        Raises
        ------
        KeyError
            ``name`` is none of these.
        """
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

        Raises
        ------
        InvalidArgument
            Another suffix.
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
            From a CSV without ``max_slope`` (nan) and ``stats`` (empty).

        Raises
        ------
        InvalidArgument
            Another suffix.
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
    """``obj`` ready for ``json.dump``: numpy scalars and arrays as Python numbers and lists.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars, numbers, strings.

    Returns
    -------
    object
        The same structure with dict keys as strings, tuples and arrays as lists and non-finite
        floats as None (JSON has no nan or inf).
    """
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
