"""Parameter sweeps: run a function over a grid of cases, in-process, in a process pool or on Dask.

:func:`sweep` calls ``function(**case)`` for every case of a grid and gathers the scalar results
into a :class:`SweepResult`, one row per case in grid order, whatever order the cases finish in.
A case that raises does not stop the sweep: its row records the error and nan results.

Where the cases run (``executor=``):

* ``None`` (default): a :class:`concurrent.futures.ProcessPoolExecutor` made for this sweep, with
  ``max_workers`` processes (default: the CPUs this process may use, at most one per case),
  started with the ``"spawn"`` method and shut down at the end. Spawn, not fork: the parent may
  hold threads (CasADi, BLAS, a progress bar, a Dask client) and forking a threaded process is
  unsafe (Python 3.12+ warns about it, 3.14 no longer forks by default); spawn behaves the same
  on Linux, macOS and Windows. Each worker imports armocp afresh (what that costs: docs/guide/problems.md),
  so the function must be importable: defined at module level in a module, not a lambda, a local
  function or a function typed into an interactive session. To reuse workers over several
  sweeps, or to choose another start method, pass your own pool.
* ``"serial"``: in this process, in grid order (for debugging, doctests and tiny sweeps).
* any :class:`concurrent.futures.Executor` (``ThreadPoolExecutor``, ``ProcessPoolExecutor``, ...):
  used as given and left running.
* a Dask ``distributed.Client``: the cases are submitted to its cluster (functions travel by
  cloudpickle; the workers must be able to import the modules they refer to).

The results are the same, bit for bit, whichever executor runs them, as long as ``function`` is
deterministic: each case is one independent call.
"""

from __future__ import annotations

import concurrent.futures as cf
import inspect
import itertools
import math
import multiprocessing
import numbers
import os
import pickle
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, TypeAlias

import numpy as np
from tqdm.std import tqdm

from ..errors import InvalidArgument, InvalidType
from .result import ERROR, Scalar
from .result import SweepResult as SweepResult

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["SweepResult", "sweep"]

#: Start method of the default process pool (see the module docstring).
START_METHOD = "spawn"

Errors = Literal["record", "raise"]

#: What one case sends back: (results, "") or ({}, "Type: message").
Outcome: TypeAlias = tuple[dict[str, Scalar], str]


# --------------------------------------------------------------------------- one case (runs in the worker)
def _scalar(value: object) -> Scalar:
    """A Python float/int/str/bool for a scalar (numpy scalars and 0-d arrays included), else TypeError."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str):
        return str(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    raise InvalidType(f"{value!r} ({type(value).__name__}) is not a float, int, str or bool")


def _normalise(value: object, parameters: Iterable[str]) -> dict[str, Scalar]:
    """The results of one call as {name: scalar}: a mapping of scalars, or one scalar -> {"value": ...}."""
    if not isinstance(value, Mapping):
        try:
            return {"value": _scalar(value)}
        except TypeError:
            raise InvalidType(f"function returned {type(value).__name__} {value!r:.80}; return a mapping of scalar results "
                            "(name -> float, int, str or bool) or a single number") from None
    taken = set(parameters) | {ERROR}
    out = {}
    for key, item in value.items():
        if not isinstance(key, str) or not key:
            raise InvalidType(f"function returned a result named {key!r}; result names must be non-empty strings")
        if key in taken:
            raise InvalidArgument(f"function returned a result named {key!r}, which is "
                             f"{'reserved' if key == ERROR else 'the name of a parameter'}; rename the result")
        try:
            out[key] = _scalar(item)
        except TypeError as exc:
            raise InvalidType(f"result {key!r}: {exc}; return one scalar per name "
                            "(e.g. float(x), or one name per element of an array)") from None
    return out


def _error_text(exc: BaseException) -> str:
    cls = type(exc)
    # builtins and armocp's own errors by their short name (e.g. "InvalidType"), anything else qualified
    short = cls.__module__ == "builtins" or cls.__module__.split(".")[0] == "armocp"
    name = cls.__qualname__ if short else f"{cls.__module__}.{cls.__qualname__}"
    return f"{name}: {exc}"


def _run_case(function: Callable[..., Any], case: dict[str, Any], record: bool) -> tuple[dict[str, Scalar], str]:
    """Call function(**case); return (results, "") or, when ``record``, ({}, "Type: message") if it raised."""
    if not record:
        return _normalise(function(**case), case), ""
    try:
        return _normalise(function(**case), case), ""
    except Exception as exc:
        return {}, _error_text(exc)


# --------------------------------------------------------------------------- validation
def _cases(grid: object) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """(parameter names, cases) of a grid: the Cartesian product of a mapping, or explicit cases."""
    if isinstance(grid, Mapping):
        if not grid:
            raise InvalidArgument("grid is empty; give {name: [values, ...], ...} or a list of cases [{name: value, ...}, ...]")
        names = tuple(grid)
        _check_names(names, "grid")
        values = []
        for name, vals in grid.items():
            if isinstance(vals, (str, bytes)):
                raise InvalidType(f"grid[{name!r}] = {vals!r} is a string, not a sequence of values; write [{vals!r}]")
            if isinstance(vals, np.ndarray):
                if vals.ndim != 1:
                    raise InvalidType(f"grid[{name!r}] is an array of shape {vals.shape}; give a 1-d sequence of values")
                vals = list(vals)
            elif not isinstance(vals, Sequence):
                hint = (" (a set has no order; use sorted(...))" if isinstance(vals, (set, frozenset))
                        else f"; to run one value write [{vals!r}]" if not isinstance(vals, Iterable) else "; use list(...)")
                raise InvalidType(f"grid[{name!r}] = {vals!r:.60} ({type(vals).__name__}) is not a sequence of values{hint}")
            if len(vals) == 0:
                raise InvalidArgument(f"grid[{name!r}] has no values, so the grid has no cases")
            values.append(vals)
        return names, [dict(zip(names, combo)) for combo in itertools.product(*values)]
    if isinstance(grid, (str, bytes)) or not isinstance(grid, Sequence):
        raise InvalidType(f"grid must be a mapping {{name: [values, ...]}} or a sequence of cases [{{name: value}}, ...]; "
                        f"got {type(grid).__name__}")
    if len(grid) == 0:
        raise InvalidArgument("grid is an empty sequence of cases; give at least one case {name: value, ...}")
    cases = []
    for i, case in enumerate(grid):
        if not isinstance(case, Mapping):
            raise InvalidType(f"grid[{i}] is {type(case).__name__} {case!r:.60}; each case must be a mapping {{name: value}}")
        cases.append(dict(case))
    names = tuple(cases[0])
    _check_names(names, "grid[0]")
    for i, case in enumerate(cases[1:], start=1):
        if set(case) != set(names):
            missing, extra = sorted(set(names) - set(case)), sorted(set(case) - set(names))
            raise InvalidArgument(f"grid[{i}] has the parameters {sorted(case)}, grid[0] has {sorted(names)} "
                             f"(missing {missing}, extra {extra}); every case needs the same parameters")
    return names, [{n: case[n] for n in names} for case in cases]


def _check_names(names: Sequence[object], where: str) -> None:
    for name in names:
        if not isinstance(name, str) or not name:
            raise InvalidType(f"{where} has the parameter name {name!r}; parameter names must be non-empty strings")
        if name == ERROR:
            raise InvalidArgument(f"{where} has a parameter named {ERROR!r}, which is reserved for the error column; rename it")


def _check_signature(function: Callable[..., Any], names: tuple[str, ...]) -> None:
    """TypeError now, rather than in every case, when the function cannot take these keyword arguments."""
    try:
        sig = inspect.signature(function)
    except (TypeError, ValueError):         # builtins and some C callables have no signature
        return
    try:
        sig.bind(**dict.fromkeys(names))
    except TypeError as exc:
        raise InvalidType(f"function {_name(function)}{sig} cannot be called with the grid's parameters "
                        f"{list(names)}: {exc}") from None


def _name(function: object) -> str:
    return getattr(function, "__qualname__", None) or repr(function)


def _check_picklable(function: Callable[..., Any], cases: list[dict[str, Any]], where: str) -> None:
    """A process pool sends the function and each case to another process by pickle; say so if it cannot."""
    advice = ("define it with def at module level in an importable module (not a lambda, a nested function or a "
              "notebook cell), or use executor='serial', a ThreadPoolExecutor or a dask Client")
    main = sys.modules.get("__main__")
    if getattr(function, "__module__", None) == "__main__" and not hasattr(main, "__file__"):
        raise InvalidType(f"function {_name(function)} is defined in an interactive session, which the worker processes "
                        f"of {where} cannot import; {advice}")
    try:
        pickle.dumps(function)
    except Exception as exc:
        raise InvalidType(f"function {_name(function)} cannot be pickled for {where} ({_error_text(exc)}); {advice}") from None
    for i, case in enumerate(cases):
        for key, value in case.items():
            try:
                pickle.dumps(value)
            except Exception as exc:
                raise InvalidType(f"parameter {key!r} of case {i} ({value!r:.60}) cannot be pickled for {where} "
                                f"({_error_text(exc)}); pass something picklable (e.g. the numbers a model is "
                                "built from) or use executor='serial' or a ThreadPoolExecutor") from None


def _available_cpus() -> int:
    if hasattr(os, "process_cpu_count"):    # Python 3.13+
        return os.process_cpu_count() or 1
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def _dask_client_type() -> type | None:
    """distributed.Client if distributed has been imported (it is an optional dependency), else None."""
    mod = sys.modules.get("distributed")
    return getattr(mod, "Client", None)


# --------------------------------------------------------------------------- sweep
def sweep(function: Callable[..., Any], grid: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]], *,
          executor: cf.Executor | Client | Literal["serial"] | None = None, max_workers: int | None = None,
          progress: bool = True, errors: Errors = "record") -> SweepResult:
    """Call ``function(**case)`` for every case of ``grid`` and tabulate the scalar results.

    Parameters
    ----------
    function : callable
        Called with each case as keyword arguments; returns a mapping of scalar results
        ``{name: float | int | str | bool}`` (numpy scalars are accepted) or a single number,
        stored in the column ``"value"``. For a process pool it must be picklable by reference:
        a module-level function of an importable module.
    grid : mapping or sequence of mappings
        ``{name: [values, ...], ...}``: the Cartesian product of the values, in the order of
        nested for-loops over the keys (the last key varies fastest). Or explicit cases
        ``[{name: value, ...}, ...]``, all with the same names, run in the order given.
    executor : None, "serial", concurrent.futures.Executor or distributed.Client
        Where the cases run; see the module docstring. ``None`` is a fresh process pool
        (start method ``"spawn"``), shut down at the end.
    max_workers : int, optional
        Processes of the default pool (``executor=None`` only); default: the available CPUs,
        at most one per case.
    progress : bool
        Show a tqdm progress bar on stderr (nothing is written when False).
    errors : {"record", "raise"}
        ``"record"``: a case whose function raises an ``Exception`` (or returns something that is not
        a mapping of scalars) gets its error in the ``"error"`` column and nan results, and the sweep
        goes on. ``"raise"``: the first failure to come back (in grid order when serial) is re-raised,
        with a note naming the case, and the cases not yet started are cancelled. Failures of the
        executor itself (a worker process that died, a result that cannot be unpickled) are always
        raised.

    Returns
    -------
    SweepResult
        One row per case, in grid order; ``n_failed`` counts the cases that raised.

    Raises
    ------
    InvalidType
        ``function`` not callable or not able to take the grid's parameters, a grid of the wrong
        shape, an executor of an unknown kind, or (for a process pool) a function or case that
        cannot be pickled.
    InvalidArgument
        An empty grid, cases with different parameters, a reserved parameter name (``"error"``), or
        bad ``errors``, ``max_workers`` or ``executor`` values.

    Examples
    --------
    Tip deflection P l^3 / (3 EI) of a cantilever (EI = 1), in this process:

    >>> def tip(length, load):
    ...     if length <= 0:
    ...         raise InvalidArgument(f"length={length} must be > 0")
    ...     return {"deflection": load * length**3 / 3.0, "long": length > 1.5}
    >>> res = sweep(tip, {"length": [1.0, 2.0], "load": [0.5, 1.0]}, executor="serial", progress=False)
    >>> res.columns
    ('length', 'load', 'error', 'deflection', 'long')
    >>> res.column("deflection")
    array([0.16666667, 0.33333333, 1.33333333, 2.66666667])
    >>> res.rows[1]
    (1.0, 1.0, '', 0.3333333333333333, False)
    >>> res.message
    '4 cases, 0 failed'

    A case that raises leaves its error in its row:

    >>> bad = sweep(tip, [{"length": 2.0, "load": 1.0}, {"length": 0.0, "load": 1.0}], executor="serial", progress=False)
    >>> bad.rows[1]
    (0.0, 1.0, 'InvalidArgument: length=0.0 must be > 0', nan, nan)
    >>> bad.n_failed, bad.column("deflection")
    (1, array([2.66666667,        nan]))

    A module-level function runs the same way in parallel, e.g. ``sweep(tip, grid)`` (a process
    pool) or ``sweep(tip, grid, executor=distributed.Client(...))``.
    """
    if not callable(function):
        raise InvalidType(f"function must be callable; got {type(function).__name__} {function!r:.60}")
    names, cases = _cases(grid)
    _check_signature(function, names)
    if errors not in ("record", "raise"):
        raise InvalidArgument(f"errors={errors!r}; allowed: 'record' (an error column and nan results) or 'raise'")
    if max_workers is not None:
        if isinstance(max_workers, bool) or not isinstance(max_workers, numbers.Integral) or max_workers < 1:
            raise InvalidArgument(f"max_workers={max_workers!r}; allowed: a positive integer, or None for the available CPUs")
        if executor is not None:
            raise InvalidArgument(f"max_workers={max_workers} applies to the default process pool (executor=None) only; "
                             f"size the executor you pass ({type(executor).__name__}) yourself")
    kind, label = _resolve_executor(executor, max_workers, function, cases)
    record = errors == "record"
    t0 = time.perf_counter()
    bar = tqdm(total=len(cases), desc="sweep", unit="case", file=sys.stderr, disable=not progress, dynamic_ncols=True)
    try:
        if kind == "serial":
            outcomes = _run_serial(function, cases, record, bar)
        elif kind == "default":
            workers = min(int(max_workers or _available_cpus()), len(cases))
            ctx = multiprocessing.get_context(START_METHOD)
            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                outcomes = _run_pool(pool, function, cases, record, bar, label)
        elif kind == "executor":
            outcomes = _run_pool(executor, function, cases, record, bar, label)
        else:
            pool = executor.get_executor(pure=False)       # dask: concurrent.futures-style futures
            try:
                outcomes = _run_pool(pool, function, cases, record, bar, label)
            finally:
                pool.shutdown(wait=False)
    finally:
        bar.close()
    return _table(names, cases, outcomes, time.perf_counter() - t0, label)


def _resolve_executor(executor: object, max_workers: int | None, function: Callable[..., Any],
                      cases: list[dict[str, Any]]) -> tuple[str, str]:
    """(kind, label) of an executor argument: kind is "serial", "default", "executor" or "dask"."""
    if isinstance(executor, str):
        if executor != "serial":
            raise InvalidArgument(f"executor={executor!r}; the only string allowed is 'serial' (in this process)")
        return "serial", "serial"
    if executor is None:
        workers = min(int(max_workers or _available_cpus()), len(cases))
        _check_picklable(function, cases, "the process pool")
        return "default", f"ProcessPoolExecutor({START_METHOD}, {workers} worker{'s' * (workers != 1)})"
    if isinstance(executor, cf.Executor):
        label = type(executor).__name__
        if isinstance(executor, cf.ProcessPoolExecutor):
            _check_picklable(function, cases, f"a {label}")
        return "executor", label
    client_type = _dask_client_type()
    if client_type is not None and isinstance(executor, client_type):
        if getattr(executor, "asynchronous", False):
            raise InvalidArgument("executor is an asynchronous dask Client; sweep needs a synchronous one (asynchronous=False)")
        return "dask", "distributed.Client"
    raise InvalidType(f"executor must be None (a process pool), 'serial', a concurrent.futures.Executor or a "
                    f"dask distributed.Client; got {type(executor).__module__}.{type(executor).__qualname__}")


def _note(exc: BaseException, i: int, case: dict[str, Any], n: int, label: str) -> None:
    exc.add_note(f"in sweep case {i} of {n} ({label}): {case!r:.200}")


def _run_serial(function: Callable[..., Any], cases: list[dict[str, Any]], record: bool, bar: tqdm) -> list[Outcome]:
    out = []
    for i, case in enumerate(cases):
        try:
            out.append(_run_case(function, case, record))
        except Exception as exc:
            _note(exc, i, case, len(cases), "serial")
            raise
        bar.update()
    return out


def _run_pool(pool: Any, function: Callable[..., Any], cases: list[dict[str, Any]], record: bool, bar: tqdm,
              label: str) -> list[Outcome]:
    """Submit every case, collect as they complete, return the outcomes in grid order."""
    futures: dict[cf.Future, int] = {}
    try:
        for i, case in enumerate(cases):
            futures[pool.submit(_run_case, function, case, record)] = i
        out: list[Outcome | None] = [None] * len(cases)
        for fut in cf.as_completed(futures):
            i = futures[fut]
            try:
                out[i] = fut.result()
            except Exception as exc:
                _note(exc, i, cases[i], len(cases), label)
                if isinstance(exc, cf.process.BrokenProcessPool):
                    exc.add_note("a worker process died: it ran out of memory or crashed, or, with the 'spawn' start "
                                 "method, the main script starts the sweep without `if __name__ == \"__main__\":`")
                raise
            bar.update()
        return out  # type: ignore[return-value]
    finally:
        for fut in futures:
            fut.cancel()


def _table(names: tuple[str, ...], cases: list[dict[str, Any]], outcomes: list[Outcome], elapsed: float,
           label: str) -> SweepResult:
    outputs = tuple(dict.fromkeys(key for results, _ in outcomes for key in results))
    rows = []
    for case, (results, error) in zip(cases, outcomes):
        params = tuple(_table_value(case[n]) for n in names)
        rows.append((*params, error, *(results.get(key, math.nan) for key in outputs)))
    return SweepResult(parameters=names, outputs=outputs, rows=tuple(rows), n_failed=sum(e != "" for _, e in outcomes),
                       cases=tuple(cases), elapsed=elapsed, executor=label)


def _table_value(value: object) -> Scalar:
    try:
        return _scalar(value)
    except TypeError:
        return repr(value)

