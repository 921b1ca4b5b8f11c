"""Result directories on disk: checked before any work starts, written atomically.

A task writes its result into a temporary sibling of the output directory and
:func:`write_result_dir` renames it into place only when everything is written, so an error (or
Ctrl-C) never leaves half a result; an existing directory is replaced only with ``force``, and is
kept until the new one is complete. This module imports nothing heavy: the command line calls
:func:`check_output` before loading CasADi.
"""

from __future__ import annotations

import glob
import os
import shutil
import socket
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from ..errors import InvalidArgument

__all__ = ["check_output", "write_json", "write_result_dir"]

T = TypeVar("T")


#: what marks a directory as an armocp result that ``--force`` may replace: a result's, a sweep's
RESULT_MARKERS = ("summary.json", "sweep_status.json")


def _check_replaceable(out: Path) -> None:
    """Refuse to let ``--force`` delete what is not an armocp result: a symbolic link, the working directory or
    one of its ancestors, a directory that holds files but neither of :data:`RESULT_MARKERS`."""
    if out.is_symlink():
        raise InvalidArgument(f"{out} is a symbolic link; --force replaces only a result directory itself: give "
                              f"the directory it points to ({out.resolve()}) or another --out")
    here, target = Path.cwd().resolve(), out.resolve()
    if target == here or target in here.parents:
        raise InvalidArgument(f"--out {out} is the working directory or one of its parents; --force would delete it: "
                              f"give a directory of its own, e.g. --out results/run1")
    if any(target.iterdir()) and not any((target / m).is_file() for m in RESULT_MARKERS):
        raise InvalidArgument(f"{out} holds files but no {' or '.join(RESULT_MARKERS)}: it is not an armocp result, "
                              f"and --force replaces only those; remove it yourself or give another --out")


def check_output(out: str | os.PathLike[str], *, force: bool = False, resume: bool = False) -> Path:
    """Check that ``out`` may be written, before any work starts.

    Parameters
    ----------
    out : path
        The output directory.
    force : bool
        An existing directory may be replaced.
    resume : bool
        An existing directory is the one to continue (a sweep's ``--resume``).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    InvalidArgument
        ``out`` is empty, exists and is not a directory, exists and neither ``force`` nor ``resume`` is
        given, or cannot be created (its nearest existing ancestor is a file or not writable); with
        ``force``, an ``out`` that is a symbolic link, the working directory or one of its parents, or a
        directory with files but no ``summary.json`` or ``sweep_status.json`` (not a result).
    """
    if not str(out).strip():
        raise InvalidArgument("the output directory is empty (''); give a path, e.g. --out results/run1")
    out = Path(out)
    if force and resume:
        raise InvalidArgument("force=True and resume=True: choose one (--force starts again, --resume continues)")
    if out.exists() and not out.is_dir():
        raise InvalidArgument(f"{out} exists and is not a directory; give another output directory")
    if out.exists() and not (force or resume):
        raise InvalidArgument(f"{out} exists; use --force to overwrite it (or another --out)")
    if force and (out.exists() or out.is_symlink()):
        _check_replaceable(out)
    ancestor = out.absolute().parent
    while not ancestor.exists():                    # the nearest existing ancestor is where it will be created
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InvalidArgument(f"cannot create {out}: {ancestor} is a file, not a directory; give another output directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InvalidArgument(f"cannot create {out}: {ancestor} is not writable; give another output directory")
    return out


def write_result_dir(out: str | os.PathLike[str], fill: Callable[[Path], T], *, force: bool = False) -> T:
    """Write a result directory atomically: ``fill(tmp)`` on a fresh temporary sibling, then rename it to ``out``.

    Parameters
    ----------
    out : path
        The result directory to create (its parent is created if needed).
    fill : callable
        Called with the empty temporary directory; writes the files there and returns what the caller
        wants back (e.g. a summary dict).
    force : bool
        Replace an existing ``out``; the old one is kept until the new one is in place.

    Returns
    -------
    object
        What ``fill`` returned.

    Raises
    ------
    InvalidArgument
        From :func:`check_output`, or the directory cannot be created, before ``fill`` is called.

    Notes
    -----
    If ``fill`` raises (anything, ``KeyboardInterrupt`` included) the temporary directory is removed
    and ``out`` is as it was. A run killed outright (SIGTERM, SIGKILL) cannot remove it: the temporary
    is named after the host and process (``.<name>.<host>-<pid>.*``), and the next write of ``out``
    removes those of this host whose process is gone. The directory gets the permissions of an ordinary
    one (the umask's).
    """
    out = check_output(out, force=force)
    tag = f"{socket.gethostname()}-{os.getpid()}"   # whose temporary it is: a killed run's is removed next time
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale_temporaries(out)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.{tag}.", dir=out.parent))
    except OSError as err:                          # e.g. a directory of /proc: the system says no
        raise InvalidArgument(f"cannot create {out}: {err.strerror or err}; give another output directory") from None
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)                      # mkdtemp makes it 0700; the result is an ordinary directory
    try:
        value = fill(tmp)
        old = None
        if out.exists():                           # keep the old result until the new one is in place
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.{tag}.old.", dir=out.parent))
            os.replace(out, old / "result")
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return value


def _remove_stale_temporaries(out: Path) -> None:
    """Remove the temporary siblings of ``out`` that runs on this host left when they were killed (POSIX only:
    whether a process is alive is asked with signal 0, which elsewhere would not be a question)."""
    if os.name != "posix":                          # pragma: no cover
        return
    start = f".{out.name}.{socket.gethostname()}-"
    for path in out.parent.glob(glob.escape(start) + "*"):
        pid = path.name[len(start):].split(".", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:                  # the run that made it is gone
            shutil.rmtree(path, ignore_errors=True)
        except OSError:                             # alive (another user's), or not ours to ask about
            pass


def write_json(path: Path, obj: Any) -> None:
    """``obj`` as JSON (non-finite floats as null), replacing ``path`` atomically.

    Parameters
    ----------
    path : Path
        The file to write (its directory must exist).
    obj : object
        JSON-ready after :func:`armocp.trajectory.jsonable` (numpy arrays and scalars, tuples, paths).
    """
    import json

    from ..trajectory import jsonable  # here, not above: this module must import nothing heavy
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(jsonable(obj), indent=2) + "\n")
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
