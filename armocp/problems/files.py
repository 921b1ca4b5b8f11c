"""Finding problem files: the folder of bundled problems and the file a name means.

A problem is given as a path to a TOML file or as the name of a bundled problem (``rest_to_rest``);
:func:`find_problem` says which file that is, :func:`bundled_problems_dir` where the bundled ones
are (a checkout's ``problems/``, the copy installed as ``armocp.bundled_problems``, or
``$ARMOCP_PROBLEMS``). Reading and validating the file is :mod:`armocp.problems.parse`'s job.
"""

from __future__ import annotations

import os
from pathlib import Path

from .._validate import suggestion as _suggest
from ..errors import ProblemError

__all__ = ["bundled_problems_dir", "find_problem"]

#: the file a folder of bundled problems has (how bundled_problems_dir recognises one)
_MARKER = "paper_case.toml"


def bundled_problems_dir() -> Path:
    """The folder of bundled problem files.

    Looked for in this order: ``$ARMOCP_PROBLEMS`` if set, ``./problems`` or a parent's
    ``problems/`` (a checkout, e.g. from ``notebooks/``), the copy installed with the package
    (``armocp/bundled_problems`` in a wheel), and ``problems/`` beside the package source (a
    checkout or an editable install). A folder counts when it holds ``paper_case.toml``.

    Returns
    -------
    Path

    Raises
    ------
    ProblemError
        Naming the places looked in, when none has the bundled files.
    """
    tried = []
    env = os.environ.get("ARMOCP_PROBLEMS")
    candidates = [Path(env)] if env else []
    here = Path.cwd().resolve()
    candidates += [d / "problems" for d in (here, *list(here.parents)[:2])]
    package = Path(__file__).resolve().parent.parent       # armocp/
    candidates += [package / "bundled_problems", package.parent / "problems"]
    for c in candidates:
        tried.append(str(c))
        if (c / _MARKER).is_file():
            return c
    raise ProblemError("the bundled problem files were not found (looked in " + ", ".join(tried) +
                       "); reinstall armocp, run from a checkout or set ARMOCP_PROBLEMS to a problems/ folder")


def find_problem(name: str | os.PathLike[str]) -> Path:
    """The problem file that ``name`` means: a path to a file, or the name of a bundled problem.

    A file that exists wins. Otherwise a bare name without a folder (``rest_to_rest`` or
    ``rest_to_rest.toml``) is looked up in :func:`bundled_problems_dir`, also when a directory of that
    name is in the way (an earlier run's output, say).

    Parameters
    ----------
    name : str or path
        A file, or a bundled problem's name.

    Returns
    -------
    Path

    Raises
    ------
    ProblemError
        ``name`` is a directory that is not also a bundled problem's bare name, or neither a file nor a
        bundled problem (the bundled names are listed).
    """
    path = Path(name)
    bare = len(path.parts) == 1 and path.suffix in ("", ".toml")
    if path.is_file():
        return path
    if path.is_dir():                  # a directory is never a problem file: a bare name is still a bundled one
        folder = _bundled_or_none() if bare else None
        if folder is not None and (folder / f"{path.stem}.toml").is_file():
            return folder / f"{path.stem}.toml"
        raise ProblemError(f"{path}: is a directory, not a problem file; give a .toml file")
    if bare:
        folder = _bundled_or_none()
        if folder is not None:
            found = folder / f"{path.stem}.toml"
            if found.is_file():
                return found
            names = sorted(f.stem for f in folder.glob("*.toml"))
            raise ProblemError(f"{path}: no such problem file, nor a bundled problem of that name"
                               f"{_suggest(path.stem, names)}; bundled: {', '.join(names)}{_unused_env()}")
    raise ProblemError(f"{path}: no such problem file{_unused_env()}")


def _unused_env() -> str:
    """A note for a failed look-up when ARMOCP_PROBLEMS names a folder that is not used (the look-up falls back)."""
    env = os.environ.get("ARMOCP_PROBLEMS")
    if not env or (Path(env) / _MARKER).is_file():
        return ""
    return f" (ARMOCP_PROBLEMS={env} is not used: {'no ' + _MARKER + ' there' if Path(env).is_dir() else 'no such folder'})"


def _bundled_or_none() -> Path | None:
    try:
        return bundled_problems_dir()
    except ProblemError:
        return None
