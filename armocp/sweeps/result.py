"""The table a sweep returns: :class:`SweepResult` (one row per case, CSV round trip, bitwise equality)."""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidArgument

__all__ = ["SweepResult", "Scalar", "ERROR"]

#: A table cell: what a result (and a scalar parameter) is stored as.
Scalar: TypeAlias = float | int | str | bool
#: Name of the column that holds "" for a case that succeeded and "Type: message" for one that raised.
ERROR = "error"


# --------------------------------------------------------------------------- result
@dataclasses.dataclass(frozen=True, eq=False)
class SweepResult:
    """The table of a sweep: one row per case, in grid order.

    ``result == other`` compares the tables exactly: the names, and every cell's type and value
    bit for bit (nan equals nan, 0.0 does not equal -0.0, 1 does not equal 1.0).
    ``pandas.DataFrame(result.rows, columns=result.columns)`` gives a data frame.

    Attributes
    ----------
    parameters : tuple of str
        Names of the case parameters (grid order of the keys).
    outputs : tuple of str
        Names of the results, in the order they first appear (grid order of the cases); a result
        a case did not return is nan in its row.
    rows : tuple of tuple, shape (n_cases, len(columns))
        The cells, in the order of :attr:`columns`: parameters, ``"error"``, outputs. Results are
        Python ``float``, ``int``, ``str`` or ``bool``; a parameter that is not such a scalar
        (a tuple of modes, a model) appears as its ``repr``. The error cell is ``""`` for a case
        that succeeded, else ``"ExceptionType: message"``, and the results of that row are nan.
    n_failed : int
        Number of cases that raised.
    cases : tuple of dict
        The keyword arguments each case was called with, unchanged (not compared by ``==``).
    elapsed : float
        Wall time of the sweep [s] (not compared by ``==``).
    executor : str
        What ran the cases, e.g. ``"serial"`` or ``"ProcessPoolExecutor(spawn, 4 workers)"``
        (not compared by ``==``).

    Raises
    ------
    InvalidArgument
        A row whose number of cells is not the number of columns.
    """

    parameters: tuple[str, ...]
    outputs: tuple[str, ...]
    rows: tuple[tuple[Scalar, ...], ...]
    n_failed: int
    cases: tuple[dict[str, Any], ...] = dataclasses.field(default=(), compare=False, repr=False)
    elapsed: float = dataclasses.field(default=math.nan, compare=False)
    executor: str = dataclasses.field(default="", compare=False)

    def __post_init__(self) -> None:
        width = len(self.columns)
        for i, row in enumerate(self.rows):
            if len(row) != width:
                raise InvalidArgument(f"row {i} has {len(row)} cells; the columns {self.columns} need {width}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SweepResult):
            return NotImplemented
        return ((self.parameters, self.outputs, self.n_failed) == (other.parameters, other.outputs, other.n_failed)
                and _exact(self.rows) == _exact(other.rows))

    __hash__ = None  # type: ignore[assignment]  # cases may hold unhashable values

    # ----------------------------------------------------------------- views
    @property
    def columns(self) -> tuple[str, ...]:
        """Column names: the parameters, ``"error"``, then the outputs."""
        return (*self.parameters, ERROR, *self.outputs)

    @property
    def n_cases(self) -> int:
        """Number of cases (rows)."""
        return len(self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def success(self) -> bool:
        """True when no case raised."""
        return self.n_failed == 0

    @property
    def failed(self) -> NDArray[np.bool_]:
        """shape (n_cases,): True for the cases that raised."""
        return self.column(ERROR) != ""

    @property
    def message(self) -> str:
        """One line: how many cases ran and failed, and the first failure."""
        text = f"{self.n_cases} case{'s' * (self.n_cases != 1)}, {self.n_failed} failed"
        if self.n_failed:
            k = self.columns.index(ERROR)
            i = next(i for i, row in enumerate(self.rows) if row[k] != "")
            params = dict(zip(self.parameters, self.rows[i]))
            text += f" (first: case {i} {params}: {self.rows[i][k]})"
        return text

    def column(self, name: str) -> NDArray[Any]:
        """The cells of one column as an array of shape (n_cases,).

        float64 for numbers (ints and floats, nan where a case failed), int64 when every cell is an
        int, bool when every cell is a bool, str when every cell is a string (the ``"error"``
        column), object otherwise (e.g. strings with nan where a case failed).

        Parameters
        ----------
        name : str
            A column name (see :attr:`columns`).

        Returns
        -------
        ndarray, shape (n_cases,)

        Raises
        ------
        InvalidArgument
            No column of that name.
        """
        if name not in self.columns:
            raise InvalidArgument(f"no column {name!r}; the columns are {list(self.columns)}")
        k = self.columns.index(name)
        cells = [row[k] for row in self.rows]
        if cells and all(isinstance(c, bool) for c in cells):
            return np.array(cells, dtype=bool)
        if cells and all(isinstance(c, str) for c in cells):
            return np.array(cells, dtype=str)
        if all(isinstance(c, int) and not isinstance(c, bool) for c in cells):
            try:
                return np.array(cells, dtype=np.int64)
            except OverflowError:
                return np.array(cells, dtype=object)
        if all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in cells):
            return np.array(cells, dtype=np.float64)
        return np.array(cells, dtype=object)

    # ----------------------------------------------------------------- CSV
    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the table as CSV: a header (:attr:`columns`) and one line per case; returns the path.

        Floats are written as ``repr`` (the shortest text that reads back to the same double, plus
        ``nan``, ``inf``, ``-inf``), so :meth:`from_csv` gives back the same numbers bit for bit.
        The file is replaced atomically (written next to it, then renamed).

        Parameters
        ----------
        path : path
            The CSV file to write (its directory must exist).

        Returns
        -------
        Path
            ``path``.
        """
        path = Path(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
                writer = csv.writer(fh, lineterminator="\n")
                writer.writerow(self.columns)
                writer.writerows([_format_cell(c) for c in row] for row in self.rows)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> SweepResult:
        """Read a table written by :meth:`to_csv`.

        The ``"error"`` column separates the parameters from the outputs. A cell that reads as an
        integer becomes an int, as a float a float, ``True``/``False`` a bool, anything else stays
        a string (so a string result that looks like a number comes back as a number).

        Parameters
        ----------
        path : path
            A CSV file written by :meth:`to_csv`.

        Returns
        -------
        SweepResult
            Its ``cases`` are the rows' parameter cells; ``elapsed`` is nan.

        Raises
        ------
        InvalidArgument
            An empty file, a header without exactly one ``"error"`` column, or a line with another
            number of cells than the header.
        """
        with open(path, newline="", encoding="utf-8") as fh:
            table = list(csv.reader(fh))
        if not table:
            raise InvalidArgument(f"{path}: empty file; expected a header line written by SweepResult.to_csv")
        header = tuple(table[0])
        if header.count(ERROR) != 1:
            raise InvalidArgument(f"{path}: the header {list(header)} needs exactly one {ERROR!r} column "
                             "(between the parameters and the outputs), as SweepResult.to_csv writes")
        k = header.index(ERROR)
        rows = []
        for line, cells in enumerate(table[1:], start=2):
            if len(cells) != len(header):
                raise InvalidArgument(f"{path}, line {line}: {len(cells)} cells for {len(header)} columns")
            rows.append(tuple(c if j == k else _parse_cell(c) for j, c in enumerate(cells)))
        return cls(parameters=header[:k], outputs=header[k + 1:], rows=tuple(rows),
                   n_failed=sum(row[k] != "" for row in rows),
                   cases=tuple(dict(zip(header[:k], row)) for row in rows), executor=f"read from {path}")


def _exact(rows: tuple[tuple[Scalar, ...], ...]) -> list[tuple[tuple[type, Scalar], ...]]:
    """Rows as (type, value) cells with floats as hex: == on these is bitwise, nan == nan."""
    return [tuple((type(c), c.hex() if isinstance(c, float) else c) for c in row) for row in rows]


def _format_cell(value: Scalar) -> str:
    return repr(value) if isinstance(value, float) else str(value)


_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(r"[+-]?(?:(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)", re.IGNORECASE)


def _parse_cell(text: str) -> Scalar:
    if _INT.fullmatch(text):
        return int(text)
    if _FLOAT.fullmatch(text):
        return float(text)
    if text in ("True", "False"):
        return text == "True"
    return text
