"""A recording of an arm: the torque applied and what the sensors read, from a CSV or NPZ file or from arrays.

The format (one row per sample, times increasing):

* **CSV**: a header row naming each column with its unit in brackets, the columns of armocp's own
  ``trajectory.csv`` (:meth:`armocp.Trajectory.save`): ``t [s]`` and ``torque [N m]`` (both required) and any
  of the outputs ``hub_angle [rad]``, ``hub_speed [rad/s]``, ``tip_deflection [m]``, ``root_moment [N m]``,
  ``base_X [m]``, ``base_Y [m]`` (at least one). The state columns of a ``trajectory.csv`` (``theta [rad]``,
  ``q1 [-]``, ``X_dot [1/s]``, ...) and its ``energy [J]`` and ``work [J]`` are read and left aside (a rig does
  not measure them), so a ``trajectory.csv`` reads as it is. Lines starting with ``#`` are comments. A torque
  cell may be empty where the torque was not logged at that sample (see below); an output cell may not.
* **NPZ**: arrays ``t`` [s] and ``torque`` [N m] (shape (n,)), optionally ``torque_t`` [s] (the times of the
  torque samples when they are not the rows' times), one array per output named as above (shape (n,)), and
  optionally ``noise_<output>`` (a scalar: that sensor's noise standard deviation in the output's unit).

**The torque is held** (zero-order hold) from each torque sample to the next: what the motor applied over
[tau_j, tau_j+1). It must start at or before the first output sample and be **sampled at least as finely as the
outputs**: the longest gap between consecutive torque samples (and from the last torque sample to the last
output sample) must not exceed the outputs' sample interval h (the median spacing of ``t``) by more than
1e-6 h. A torque logged at every fourth row, or on its own coarser grid, is refused: holding it over four
samples would be a torque the arm did not feel.

Bad recordings are refused with :class:`~armocp.errors.InvalidArgument` naming the file, the column and the row
or time: times not increasing (unsorted or repeated), NaN or inf, a column that is no output of the model, a
missing ``t`` or ``torque``, a torque sampled more coarsely than the outputs, a noise level that is not > 0.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _validate
from ..errors import InvalidArgument

__all__ = ["Recording", "read_recording", "OUTPUT_UNITS", "TORQUE_HOLD_TOLERANCE"]

#: the outputs a recording may hold and their units (the model's outputs, :attr:`armocp.ArmModel.output_names`)
OUTPUT_UNITS: Mapping[str, str] = {"hub_angle": "rad", "hub_speed": "rad/s", "tip_deflection": "m",
                                   "root_moment": "N m", "base_X": "m", "base_Y": "m"}
#: by how much (a fraction of the outputs' sample interval) a gap between torque samples may exceed that interval
TORQUE_HOLD_TOLERANCE = 1e-6
#: the columns of a trajectory.csv that are not measurements: the states, the energy and the work
_LEFT_ASIDE = re.compile(r"^((X|Y|theta|q\d+)(_dot)?|energy|work)$")
_COLUMN = re.compile(r"^\s*([^\[\]]+?)\s*(\[([^\]]*)\])?\s*$")


@dataclasses.dataclass(frozen=True)
class Recording:
    """The torque applied to an arm and what its sensors read, sampled.

    Build one with :func:`read_recording` (a file) or :meth:`from_arrays` (arrays, checked the same way).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [s], increasing.
    torque : ndarray, shape (m,)
        Motor torque [N m] at ``torque_t``, held until the next torque sample.
    torque_t : ndarray, shape (m,)
        Times of the torque samples [s] (the rows' times unless the file gave its own), increasing.
    outputs : dict of str to ndarray, shape (n,)
        Measured outputs at ``t``, by name (:data:`OUTPUT_UNITS` gives their units).
    noise : dict of str to float or None
        Each output's noise standard deviation in its unit, None: estimated by the fit from its residuals.
    source : str
        Where the recording came from (a file, or ``"<arrays>"``).
    ignored : tuple of str
        Columns of the file that were read and left aside (a trajectory.csv's states, energy, work).
    """

    t: NDArray[np.float64]
    torque: NDArray[np.float64]
    torque_t: NDArray[np.float64]
    outputs: dict[str, NDArray[np.float64]]
    noise: dict[str, float | None]
    source: str = "<arrays>"
    ignored: tuple[str, ...] = ()

    @property
    def sample_time(self) -> float:
        """The outputs' sample interval h [s]: the median spacing of :attr:`t`."""
        return float(np.median(np.diff(self.t)))

    @property
    def names(self) -> tuple[str, ...]:
        """The recorded outputs, in :data:`OUTPUT_UNITS` order."""
        return tuple(k for k in OUTPUT_UNITS if k in self.outputs)

    @property
    def n_samples(self) -> int:
        """The number of output samples (rows)."""
        return int(self.t.size)

    def torque_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """The held torque [N m] at times ``t`` [s] (the latest torque sample at or before each time).

        Parameters
        ----------
        t : array
            Times [s], at or after the first torque sample.

        Returns
        -------
        ndarray
            Shape of ``t``.
        """
        t = np.asarray(t, dtype=float)
        i = np.searchsorted(self.torque_t, t + 1e-12 * max(1.0, float(np.abs(self.torque_t).max())), side="right") - 1
        return self.torque[np.clip(i, 0, None)]

    @classmethod
    def from_arrays(cls, t: ArrayLike, torque: ArrayLike, outputs: Mapping[str, ArrayLike], *,
                    noise: Mapping[str, float | None] | None = None, torque_t: ArrayLike | None = None,
                    source: str = "<arrays>") -> Recording:
        """A recording from arrays, checked as :func:`read_recording` checks a file.

        Parameters
        ----------
        t : array, shape (n,)
            Sample times [s], increasing.
        torque : array, shape (n,) or (m,)
            Motor torque [N m] at ``t`` (or at ``torque_t``); NaN where it was not logged (then it is held from
            the sample before, within the rules of the module).
        outputs : mapping of str to array, shape (n,)
            Measured outputs by name (:data:`OUTPUT_UNITS`), at least one.
        noise : mapping of str to float or None, optional
            Noise standard deviation of an output, > 0, in its unit; missing or None: estimated by the fit.
        torque_t : array, shape (m,), optional
            Times of the torque samples [s], increasing; default ``t``.
        source : str
            Named in the error messages.

        Returns
        -------
        Recording

        Raises
        ------
        InvalidArgument
            See the module.
        """
        return _check(source, t, torque, torque_t, dict(outputs), dict(noise or {}), ())


def read_recording(path: str | os.PathLike[str], *, noise: Mapping[str, float | None] | None = None) -> Recording:
    """Read a recording from a CSV or NPZ file (the format: :mod:`armocp.identification.recording`).

    Parameters
    ----------
    path : path
        A ``.csv`` or ``.npz`` file.
    noise : mapping of str to float or None, optional
        Noise standard deviation of an output, > 0, in its unit (over an NPZ's ``noise_<output>``); missing or
        None: the file's, else estimated by the fit from its residuals.

    Returns
    -------
    Recording

    Raises
    ------
    InvalidArgument
        The file cannot be read, has another suffix, or is a bad recording (the message names the file, the
        column and the row or time).

    Examples
    --------
    >>> rec = read_recording("results/rest_to_rest/trajectory.csv")      # doctest: +SKIP
    >>> rec.names                                                           # doctest: +SKIP
    ('hub_angle', 'hub_speed', 'tip_deflection', 'root_moment', 'base_X', 'base_Y')
    """
    path = Path(path)
    source = str(path)
    if path.suffix.lower() not in (".csv", ".npz"):
        raise InvalidArgument(f"recording={source!r} has suffix {path.suffix!r}; allowed: .csv, .npz")
    if not path.is_file():
        raise InvalidArgument(f"recording={source!r} is not a file")
    if path.suffix.lower() == ".npz":
        return _read_npz(path, dict(noise or {}))
    return _read_csv(path, dict(noise or {}))


def _read_csv(path: Path, noise: dict[str, float | None]) -> Recording:
    source = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(line for line in fh if not line.lstrip().startswith("#")) if r]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InvalidArgument(f"{source}: cannot read: {err}") from None
    if not rows:
        raise InvalidArgument(f"{source}: no header row; allowed: a header naming the columns, e.g. "
                              "'t [s],torque [N m],hub_angle [rad]'")
    names, units = [], []
    for j, cell in enumerate(rows[0]):
        m = _COLUMN.match(cell)
        if m is None or not m.group(1):
            raise InvalidArgument(f"{source}: column {j + 1} header {cell!r} is not 'name [unit]'")
        names.append(m.group(1))
        units.append(m.group(3))
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise InvalidArgument(f"{source}: column {name!r} appears twice")
        seen.add(name)
    data = np.full((len(rows) - 1, len(names)), np.nan)
    for i, row in enumerate(rows[1:]):
        if len(row) != len(names):
            raise InvalidArgument(f"{source}: row {i + 2} has {len(row)} cells, the header {len(names)}")
        for j, cell in enumerate(row):
            if cell.strip() == "":
                continue
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise InvalidArgument(f"{source}: row {i + 2}, column {names[j]!r}: {cell!r} is not a number") from None
    columns = {}
    ignored = []
    expected = {"t": "s", "torque": "N m", **OUTPUT_UNITS}
    for j, (name, unit) in enumerate(zip(names, units)):
        if name in expected:
            if unit is not None and unit != expected[name]:
                raise InvalidArgument(f"{source}: column {name!r} is in [{unit}]; allowed: [{expected[name]}] (SI)")
            columns[name] = data[:, j]
        elif _LEFT_ASIDE.match(name):
            ignored.append(name)
        else:
            raise InvalidArgument(_unknown(source, name))
    for key in ("t", "torque"):
        if key not in columns:
            raise InvalidArgument(f"{source}: no column {key!r}; allowed: a recording needs 't [s]' and "
                                  "'torque [N m]' (the torque applied) and at least one output")
    outputs = {k: v for k, v in columns.items() if k in OUTPUT_UNITS}
    return _check(source, columns["t"], columns["torque"], None, outputs, noise, tuple(ignored))


def _read_npz(path: Path, noise: dict[str, float | None]) -> Recording:
    source = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k]) for k in z.files}
    except (OSError, ValueError) as err:
        raise InvalidArgument(f"{source}: cannot read: {err}") from None
    for key in ("t", "torque"):
        if key not in arrays:
            raise InvalidArgument(f"{source}: no array {key!r}; allowed: a recording needs 't' [s] and 'torque' "
                                  "[N m] (the torque applied) and at least one output")
    outputs, file_noise = {}, {}
    for key, value in arrays.items():
        if key in ("t", "torque", "torque_t"):
            continue
        if key in OUTPUT_UNITS:
            outputs[key] = value
        elif key.startswith("noise_") and key[6:] in OUTPUT_UNITS:
            if value.size != 1:
                raise InvalidArgument(f"{source}: {key} has shape {value.shape}; allowed: a scalar noise standard "
                                      f"deviation [{OUTPUT_UNITS[key[6:]]}]")
            file_noise[key[6:]] = float(value.ravel()[0])
        else:
            raise InvalidArgument(_unknown(source, key, npz=True))
    return _check(source, arrays["t"], arrays["torque"], arrays.get("torque_t"), outputs,
                  {**file_noise, **{k: v for k, v in noise.items() if v is not None}, **{
                      k: None for k, v in noise.items() if v is None and k not in file_noise}}, ())


def _unknown(source: str, name: str, *, npz: bool = False) -> str:
    allowed = ", ".join(f"{k} [{u}]" for k, u in OUTPUT_UNITS.items())
    extra = " and noise_<output>" if npz else " (a trajectory.csv's states, energy and work are left aside)"
    return (f"{source}: column {name!r} is no output of the model{_validate.suggestion(name, list(OUTPUT_UNITS))}; "
            f"allowed: t [s], torque [N m], {allowed}{extra}")


def _vector(source: str, name: str, value: Any) -> NDArray[np.float64]:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidArgument(f"{source}: {name} is not an array of numbers") from None
    if v.ndim != 1:
        raise InvalidArgument(f"{source}: {name} has shape {v.shape}; allowed: one value per sample, shape (n,)")
    return v


def _first_bad(source: str, name: str, v: NDArray[np.float64], t: NDArray[np.float64] | None) -> None:
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        i = int(bad[0])
        where = f"row {i + 1}" + (f" (t = {t[i]:.9g} s)" if t is not None and np.isfinite(t[i]) else "")
        raise InvalidArgument(f"{source}: {name} is {float(v[i])!r} at {where} ({bad.size} such values); allowed: "
                              "finite numbers")


def _increasing(source: str, name: str, t: NDArray[np.float64]) -> None:
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        i = int(bad[0])
        what = "repeated" if step[i] == 0 else "out of order"
        raise InvalidArgument(f"{source}: {name} is {what} at row {i + 2}: t = {t[i + 1]:.9g} s after {t[i]:.9g} s; "
                              "allowed: strictly increasing times")


def _check(source: str, t: Any, torque: Any, torque_t: Any, outputs: dict[str, Any], noise: dict[str, Any],
           ignored: tuple[str, ...]) -> Recording:
    t = _vector(source, "t", t)
    if t.size < 2:
        raise InvalidArgument(f"{source}: {t.size} samples; allowed: at least 2 (the fit asks for more per parameter)")
    _first_bad(source, "t", t, None)
    _increasing(source, "t", t)
    if not outputs:
        raise InvalidArgument(f"{source}: no output column; allowed: at least one of "
                              f"{', '.join(f'{k} [{u}]' for k, u in OUTPUT_UNITS.items())}")
    outs = {}
    for name in OUTPUT_UNITS:
        if name not in outputs:
            continue
        v = _vector(source, name, outputs[name])
        if v.size != t.size:
            raise InvalidArgument(f"{source}: {name} has {v.size} samples, t {t.size}; allowed: one per time")
        _first_bad(source, name, v, t)
        outs[name] = v
    for name in outputs:
        if name not in OUTPUT_UNITS:
            raise InvalidArgument(_unknown(source, name))
    u = _vector(source, "torque", torque)
    if torque_t is None:
        if u.size != t.size:
            raise InvalidArgument(f"{source}: torque has {u.size} samples, t {t.size}; allowed: one per time, or "
                                  "torque_t giving the torque's own times")
        logged = ~np.isnan(u)
        if not logged.any():
            raise InvalidArgument(f"{source}: torque is empty; allowed: the torque applied, at every sample")
        tau, u = t[logged], u[logged]
    else:
        tau = _vector(source, "torque_t", torque_t)
        if tau.size != u.size:
            raise InvalidArgument(f"{source}: torque has {u.size} samples, torque_t {tau.size}; allowed: the same")
        _first_bad(source, "torque_t", tau, None)
        _increasing(source, "torque_t", tau)
    _first_bad(source, "torque", u, tau)
    h = float(np.median(np.diff(t)))
    if tau[0] > t[0] + TORQUE_HOLD_TOLERANCE * h:
        raise InvalidArgument(f"{source}: the torque starts at t = {tau[0]:.9g} s, after the first sample "
                              f"t = {t[0]:.9g} s; allowed: a torque from the first sample on")
    gaps = np.diff(np.append(tau[tau <= t[-1]], t[-1]))
    coarse = np.flatnonzero(gaps > h * (1.0 + TORQUE_HOLD_TOLERANCE))
    if coarse.size:
        worst = int(coarse[0])
        raise InvalidArgument(f"{source}: the torque is sampled more coarsely than the outputs: {gaps[worst]:.6g} s "
                              f"without a torque sample after t = {tau[worst]:.9g} s, the outputs every {h:.6g} s; "
                              "allowed: a torque sample at least every output sample interval (it is held in "
                              "between)")
    sigma: dict[str, float | None] = {}
    for name in outs:
        value = noise.get(name)
        sigma[name] = None if value is None else _validate.positive(f"noise[{name!r}]", value,
                                                                    unit=OUTPUT_UNITS[name])
    for name in noise:
        if name not in outs:
            raise InvalidArgument(f"noise[{name!r}] names no output of {source}; allowed: {', '.join(outs)}")
    return Recording(t=t, torque=u.copy(), torque_t=tau.copy(), outputs=outs, noise=sigma, source=source,
                     ignored=ignored)
