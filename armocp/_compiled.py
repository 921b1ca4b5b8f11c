"""CasADi functions compiled to machine code where a C compiler exists, CasADi's virtual machine where none does.

CasADi evaluates an expression graph by interpreting it (its virtual machine); the same graph
generated as C and compiled (CasADi's ``jit`` with its ``shell`` compiler plugin) runs several times
faster, at a one-off cost of about half a second of compiling per function. :func:`compiled`
returns the compiled function when a compiler is found and works and the function is small enough
for compiling to pay (:data:`MAX_INSTRUCTIONS`), and the interpreted one otherwise, with a warning if
compiling failed, so a machine without a compiler gets the same results, only slower. Used for the
one-mode Floquet variational equations (armocp.linear.floquet). The environment variable
``ARMOCP_JIT=0`` turns compiling off; ``CC`` names the compiler (default: the first of ``cc``,
``gcc``, ``clang`` on the PATH). The generated C files and libraries go to a temporary directory
of the process, removed when it exits.

Only the function itself is compiled, not its derivatives (CasADi derives them as interpreted
functions when a caller asks): a derivative of a large function compiles for tens of seconds.

:func:`library` is the other way, for a function used again and again (a simulation's
right-hand side and its Jacobian, tens of thousands of calls per run): compiled in the background
from its third use in a process, or when a process exits that used it once after an earlier process
did (a torque replayed once per run), for this machine's processor where the compiler can (:data:`NATIVE`),
and kept in a cache directory (``ARMOCP_CACHE_DIR``, default ``~/.cache/armocp``) under a name made
from the function itself and the processor, so every later process that builds the same function
loads it at once. A kept library that does not load (damaged, truncated) is removed and compiled
again in the background, and a RuntimeWarning says so once. Same switches (``ARMOCP_JIT``, ``CC``);
same values.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import multiprocessing.util
import os
import shlex
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
from pathlib import Path

import casadi as ca

from ._quiet import captured_stderr

__all__ = ["compiled", "compiler", "library", "cache_directory", "wait", "forked", "ENV", "CACHE_ENV",
           "MAX_INSTRUCTIONS"]

#: the environment variable that turns compiling off ("0", "off", "false" or "no")
ENV = "ARMOCP_JIT"

_broken: set[str] = set()       # compilers that failed once in this process: not tried again


def compiler() -> str | None:
    """The C compiler that :func:`compiled` uses, or None (none found, or turned off by ``ARMOCP_JIT``).

    Returns
    -------
    str or None
        A command on the PATH (``CC`` if set, else ``cc``, ``gcc`` or ``clang``).
    """
    if os.environ.get(ENV, "1").strip().lower() in ("0", "off", "false", "no"):
        return None
    names = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for name in names:
        path = shutil.which(name.split()[0])
        if path and name not in _broken:
            return name
    return None


def _remove(path: str, owner: int) -> None:
    if os.getpid() == owner:                 # a forked child inherits the registration, not the directory
        shutil.rmtree(path, ignore_errors=True)


@functools.cache
def _directory() -> str:
    """This process's directory for generated C and libraries, removed when the process that made it exits.

    ``atexit`` covers the main process; ``multiprocessing.util.Finalize`` covers worker processes (a
    process pool's, which leave by ``os._exit`` and skip ``atexit``). A forked child that inherits
    the parent's directory compiles into it and leaves its removal to the parent.
    """
    path = tempfile.mkdtemp(prefix="armocp_jit_")
    atexit.register(_remove, path, os.getpid())
    multiprocessing.util.Finalize(None, _remove, args=(path, os.getpid()), exitpriority=0)
    return path


#: above this many instructions a function stays interpreted: gcc -O2 takes 0.4 s for 3 000 (the
#: one-mode Floquet variational equations), 4.5 s for 13 000 (two modes), 100 s for 200 000 (three)
MAX_INSTRUCTIONS = 5_000


def compiled(name: str, inputs: list, outputs: list, input_names: list[str] | None = None,
             output_names: list[str] | None = None) -> tuple[ca.Function, bool]:
    """``casadi.Function(name, inputs, outputs, ...)``, compiled if a C compiler works here and it is small.

    A function of more than :data:`MAX_INSTRUCTIONS` instructions is returned interpreted: compiling
    it would cost more than it saves in one call.

    Parameters
    ----------
    name : str
        The function's name (also the stem of its C file).
    inputs, outputs : list of SX
        Its symbolic inputs and output expressions.
    input_names, output_names : list of str, optional
        Names of the inputs and outputs.

    Returns
    -------
    (casadi.Function, bool)
        The function and whether it is compiled (False: no compiler, turned off, too large, or
        compiling failed, in which case a RuntimeWarning says why).
    """
    names = [] if input_names is None else [input_names, output_names]
    interpreted = ca.Function(name, inputs, outputs, *names)
    cc = compiler()
    if cc is None or interpreted.n_instructions() > MAX_INSTRUCTIONS:
        return interpreted, False
    directory = _directory()
    options = {"jit": True, "compiler": "shell", "jit_name": name, "jit_cleanup": False,     # removed at exit
               "jit_options": {"compiler": cc, "flags": ["-O2"], "directory": directory + os.sep, "verbose": False,
                               "cleanup": False},
               "der_options": {"jit": False}}
    try:
        with captured_stderr(descriptor=True) as err:       # CasADi runs the compiler, which writes to descriptor 2
            f = ca.Function(name, inputs, outputs, *names, options)
    except RuntimeError as e:
        _broken.add(cc)
        lines = [line for line in (str(e) + "\n" + err.text).splitlines() if line.strip() and "WARNING(" not in line]
        detail = lines[-1:] or [""]
        warnings.warn(f"compiling {name!r} with {cc!r} failed ({detail[0][:200]}); armocp uses CasADi's virtual "
                      f"machine instead (slower, same results); set {ENV}=0 to skip compiling", RuntimeWarning,
                      stacklevel=2)
        return interpreted, False
    return f, True


# --- libraries kept between processes -------------------------------------------------------------
# A function used again and again (a simulation's right-hand side: tens of thousands of calls per run)
# pays for compiling once per machine, not once per process: its library is kept in a cache directory
# under a name made from the function itself, so any later process that builds the same function finds
# it. Compiling runs in the background, one function at a time and at a lower priority, and starts
# only on a function's third use in a process (REUSE), so a sweep over many different models never
# waits for a compiler, and lends it at most one core; a function used once in each of two processes
# (the main job's baselines, replayed once per run) is compiled when the second exits.

#: the environment variable naming the cache directory (default: $XDG_CACHE_HOME/armocp or ~/.cache/armocp)
CACHE_ENV = "ARMOCP_CACHE_DIR"
#: compiler flags of the kept libraries (no contraction into fused multiply-adds: the same rounding as
#: CasADi's virtual machine)
FLAGS = ("-O3", "-ffp-contract=off", "-shared", "-fPIC")
#: added where the compiler accepts them: code for this machine's processor (its wider vector units)
#: and, in the shared library, calls that the compiler may specialise (inline and clone for the
#: fixed sizes of each dense product), together twice as fast on the node form's right-hand side;
#: the same sums in the same order, so the same values. The library's name includes what the
#: compiler makes of -march=native (:func:`_target`), so a cache directory shared by different
#: machines keeps a library per processor and none runs where it cannot
NATIVE = ("-march=native", "-fno-semantic-interposition")
#: a function is compiled on this use in a process
REUSE = 3
#: functions compiled at most when a process exits (those an earlier process used too: the first ones)
EXIT_COMPILES = 16
#: libraries kept at most (~70 kB each); beyond, the least recently used are removed
MAX_LIBRARIES = 400
#: [s] a C source in the cache older than this belongs to a compile that was killed (a compile job waits at most
#: ten minutes for the ones before it, then takes seconds to a minute): it is removed, and the function compiled
#: again when it is next used often enough
STALE_SOURCE = 3600.0
#: CasADi's generated dense product z += x y (non-transposed), and the same sums as column updates
#: (axpy: the same order of additions for every entry of z, so the same rounding) that the compiler
#: vectorises; left as generated if CasADi's text differs
DENSE_PRODUCT = ("""    for (i=0; i<ncol_y; ++i) {
      for (j=0; j<nrow_x; ++j) {
        for (k=0; k<ncol_x; ++k) {
          z[j + i*nrow_x] += x[j + k*nrow_x] * y[k + i*ncol_x];
        }
      }
    }""", """    for (i=0; i<ncol_y; ++i) {
      for (k=0; k<ncol_x; ++k) {
        for (j=0; j<nrow_x; ++j) {
          z[j + i*nrow_x] += x[j + k*nrow_x] * y[k + i*ncol_x];
        }
      }
    }""")
_FORMAT = "2"                        # bump when the library layout changes

_uses: dict[str, int] = {}
_pending: dict[str, tuple[Path, Path, int]] = {}  # key -> (library, failure marker, pid of the process that started it)
_failed: set[str] = set()
_loaded: dict[str, ca.Function] = {}            # library path -> its function, loaded once per process
_rebuilt: set[str] = set()                     # keys whose damaged library was removed and compiled again here
_lock = threading.RLock()
_queue: dict[str, tuple] = {}                   # key -> what _start needs: compiled when the process exits


@functools.cache
def _target(cc: str) -> str:
    """What ``cc -march=native`` compiles for here (the compiler's expanded options, without paths).

    Empty where the compiler does not say (then :data:`NATIVE` is not used: :func:`_flags`).
    """
    try:
        run = subprocess.run([*shlex.split(cc), NATIVE[0], "-###", "-x", "c", "-c", os.devnull], capture_output=True,
                             text=True, timeout=20, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError, ValueError):
        return ""
    lines = [line for line in run.stderr.splitlines() if "-march=" in line or "-target-cpu" in line]
    if run.returncode != 0:
        return ""
    return " ".join(token for line in lines for token in line.split() if "/" not in token)


@functools.cache
def _flags(cc: str) -> tuple[str, ...]:
    """The compiler flags of a library: :data:`FLAGS`, and :data:`NATIVE` if a small library compiles with them."""
    if not _target(cc):
        return FLAGS
    with tempfile.TemporaryDirectory(prefix="armocp_probe_") as d:
        source = Path(d) / "probe.c"
        source.write_text("int armocp_probe(void) { return 0; }\n")
        try:
            run = subprocess.run([*shlex.split(cc), *FLAGS, *NATIVE, "-o", str(Path(d) / "probe.so"), str(source)],
                                 capture_output=True, timeout=60, stdin=subprocess.DEVNULL)
        except (OSError, subprocess.SubprocessError):
            return FLAGS
    return FLAGS + NATIVE if run.returncode == 0 else FLAGS


def cache_directory() -> Path:
    """The directory of kept libraries (``ARMOCP_CACHE_DIR``, else the user's cache directory).

    Returns
    -------
    pathlib.Path
    """
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "armocp"


def library(f: ca.Function, *, jacobian: bool = True) -> ca.Function | None:
    """``f`` (and its Jacobian) from a compiled library, or None while there is none.

    The first uses in a process only count; the :data:`REUSE`-th, or the first one after it at which
    no other compile of this process is running, starts compiling in the background (``nice``; the C
    source of ``f`` and, with ``jacobian``, of ``f.jacobian()``, so that CasADi finds the Jacobian in
    the same library); a later use returns the library's function once it is there. A function that
    an earlier process used too (its marker ``<name>.used`` in the cache directory) is compiled when
    this process exits, after this process's other compiles, one at a time. A
    library another process made is used at once; one that does not load is removed and compiled
    again from this use (one RuntimeWarning says so; None until it is there). None, always, for a
    scalar (SX) function of more than :data:`MAX_INSTRUCTIONS` instructions, without a working
    compiler (see :func:`compiler`) or a shell, and after compiling failed or the library compiled
    again did not load either (with one RuntimeWarning).

    Parameters
    ----------
    f : casadi.Function
        An SX function, or an MX function of dense matrix operations (its dense products are
        generated as column updates, which the compiler vectorises: :data:`DENSE_PRODUCT`).
    jacobian : bool
        Compile the Jacobian too (else a caller must not differentiate the result).

    Returns
    -------
    casadi.Function or None
        The compiled function (same inputs, outputs and values), or None: use ``f``.
    """
    found = _key(f, jacobian)                         # outside the lock: serialising and hashing take milliseconds
    if found is None:
        return None
    with _lock:                                       # simulations in threads (report.replay) share the bookkeeping
        return _library(f, jacobian, *found)


def _key(f: ca.Function, jacobian: bool) -> tuple[str, str] | None:
    """(the compiler, the library's key), or None where no library is made for ``f``."""
    cc = compiler()
    if cc is None or shutil.which("sh") is None:
        return None
    if f.is_a("SXFunction") and f.n_instructions() > MAX_INSTRUCTIONS:
        return None
    key = hashlib.sha256("\0".join((_FORMAT, ca.__version__, cc, *FLAGS, *NATIVE, _target(cc), str(jacobian),
                                    f.serialize())).encode()).hexdigest()[:20]
    return cc, key


def _library(f: ca.Function, jacobian: bool, cc: str, key: str) -> ca.Function | None:
    name = f"{f.name()}_{key}"
    path = cache_directory() / f"{name}.so"
    if key in _failed or str(path.parent) in _failed:
        return None
    if path.exists():
        _pending.pop(key, None)
        loaded = _load(name, path, key)
        if loaded is not None or key in _failed:
            return loaded
        _uses[key] = REUSE - 1            # a damaged library, removed: compiled again from this use on
    pending = _pending.get(key)
    if pending is not None:
        _, marker, owner = pending
        if owner == os.getpid() and marker.exists():              # the compiler failed
            detail = marker.read_text(errors="replace").strip().splitlines()
            marker.unlink(missing_ok=True)
            del _pending[key]
            _fail(key, detail[-1] if detail else f"{cc} failed")
        return None                                               # failed, or still compiling (here or in a parent)
    if key not in _uses and _used_before(path):     # used by an earlier process too: compiled when this one exits
        _queue.setdefault(key, (f, name, path, cc, jacobian))
    _uses[key] = _uses.get(key, 0) + 1
    if _uses[key] >= REUSE and not _compiling():     # one compile at a time, so at most one core is lent
        _queue.pop(key, None)
        _start(f, name, path, cc, key, jacobian)
    return None


def _used_before(path: Path) -> bool:
    """Whether an earlier process used the function of ``path`` (its marker ``.used``); marks it used if not.

    False, too, if compiling it when a process exited failed (its marker ``.failed``): such a function is
    compiled only from its :data:`REUSE`-th use in a process, where a failure is reported.
    """
    used, failed = path.with_suffix(".used"), path.with_suffix(".failed")
    try:
        if used.exists():
            return not failed.exists()
        if running_compiles(path.parent, f"{path.stem}_*.c"):   # being compiled (by another process)
            return False
        path.parent.mkdir(parents=True, exist_ok=True)
        used.touch()
    except OSError:                                   # no cache directory: compiling will say so
        pass
    return False


def _compiling() -> bool:
    """Whether a compile this process started is still running."""
    return any(owner == os.getpid() and not marker.exists() and not path.exists()
               for path, marker, owner in _pending.values())


def _start(f: ca.Function, name: str, path: Path, cc: str, key: str, jacobian: bool) -> None:
    """Write the C source of f (renamed ``name``) and its Jacobian, and compile it in the background."""
    stem = _source(f, name, path, key, jacobian)
    if stem is None:
        return
    marker = Path(str(stem) + ".failed")
    try:
        _launch(cc, [(stem, path, marker)])
    except (OSError, subprocess.SubprocessError) as e:
        _fail(key, str(e))
        return
    _pending[key] = (path, marker, os.getpid())


def _source(f: ca.Function, name: str, path: Path, key: str, jacobian: bool) -> Path | None:
    """Write the C source of f (renamed ``name``) and, with ``jacobian``, its Jacobian; the stem of its files."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:                              # no cache here: not tried again for any function
        _fail(str(path.parent), f"cannot use the cache directory {str(path.parent)!r}: {e.strerror or e}")
        return None
    _prune(path.parent)
    path.with_suffix(".used").unlink(missing_ok=True)   # the library (or its failure) takes over
    try:
        stem = path.parent / f"{path.stem}_{os.getpid()}"
        ins = f.sx_in() if f.is_a("SXFunction") else f.mx_in()
        g = ca.Function(name, ins, f.call(ins), f.name_in(), f.name_out())
        gen = ca.CodeGenerator(f"{stem.name}.c", {"with_header": False})
        gen.add(g)
        if jacobian:
            gen.add(g.jacobian())
        source = gen.dump().replace(*DENSE_PRODUCT)
        Path(str(stem) + ".c").write_text(source)
    except (OSError, RuntimeError) as e:
        _fail(key, str(e).splitlines()[-1] if str(e) else type(e).__name__)
        return None
    return stem


def _launch(cc: str, jobs: list[tuple[Path, Path, Path]], after: list[tuple[Path, Path]] = ()) -> None:
    """Compile each (stem, library, failure marker) of ``jobs`` in turn, in one detached background job.

    The job first waits (up to ten minutes) until each (library, failure marker) of ``after`` exists:
    the compiles this process started before, so that one compile runs at a time.
    """
    # a detached job (the shell returns at once; nothing of it is left for this process to reap): a
    # library appears under its final name only when complete (mv is atomic in one directory), or the
    # compiler's messages under the failure marker (the rest is removed first: when either appears,
    # nothing else of that compile is left)
    q = shlex.quote
    nice = ["nice", "-n", "10"] if shutil.which("nice") else []          # behind the computation that asked
    command = " ".join(q(a) for a in (*nice, *shlex.split(cc), *_flags(cc)))
    lines = [f"n=0; while [ ! -e {q(str(dst))} ] && [ ! -e {q(str(bad))} ] && [ $n -lt 600 ]; do sleep 1; "
             "n=$((n+1)); done" for dst, bad in after]
    for stem, dst, bad in jobs:                     # (a cache directory removed meanwhile: nothing left to do)
        out, src, log = q(str(stem) + ".tmp"), q(str(stem) + ".c"), q(str(bad) + ".log")
        lines.append(f"[ -e {src} ] && if {command} -o {out} {src} 2>{log}; then rm -f {src} {log}; "
                     f"mv -f {out} {q(str(dst))}; else rm -f {out} {src}; mv -f {log} {q(str(bad))}; fi")
    script = "( " + "\n".join(lines) + " ) </dev/null >/dev/null 2>&1 &"
    subprocess.run(["sh", "-c", script], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, check=True, timeout=30)


def _compile_queued(owner: int) -> None:
    """At exit: compile the functions used here that an earlier process used too, one after another.

    In the background, after the compiles this process started; the failure of one leaves the marker
    ``.failed`` beside where its library would be, so that no later exit tries it again.
    """
    if os.getpid() != owner or not _queue:
        return
    cc = compiler()
    jobs = []
    for key, (f, name, path, _, jacobian) in list(_queue.items()):
        if path.exists() or key in _failed or key in _pending:
            continue
        if len(jobs) == EXIT_COMPILES:                 # the exit waits ~30 ms for each source it writes
            break
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")               # nobody is left to read a warning
            stem = _source(f, name, path, key, jacobian)
        if stem is not None:
            jobs.append((stem, path, path.with_suffix(".failed")))
    _queue.clear()
    if cc is None or not jobs:
        return
    after = [(dst, bad) for dst, bad, pid in _pending.values() if pid == owner]
    try:
        _launch(cc, jobs, after)
    except (OSError, subprocess.SubprocessError):
        pass


atexit.register(_compile_queued, os.getpid())


def forked() -> None:
    """Call first in a child process forked from one that used libraries (before it builds a simulation).

    The functions the parent queued for its exit stay the parent's to compile; those the child queues are compiled
    when the child leaves through :mod:`multiprocessing` (its exit runs multiprocessing's finalizers, not the
    parent's ``atexit`` handlers). The bookkeeping's lock is a new one: another thread of the parent may have held
    the old one when the process forked.
    """
    global _lock
    _lock = threading.RLock()
    _queue.clear()
    multiprocessing.util.Finalize(None, _compile_queued, args=(os.getpid(),), exitpriority=1)


def running_compiles(directory: Path, pattern: str = "*.c") -> list[Path]:
    """The C sources in ``directory`` of compiles still running (a source is there while its compile runs).

    A source older than :data:`STALE_SOURCE` is a compile that was killed: it is removed (with its compiler log),
    so that it neither stands for a compile forever nor keeps its function from being compiled again.

    Parameters
    ----------
    directory : Path
        The cache directory (:func:`cache_directory`).
    pattern : str
        Which sources (a glob pattern).

    Returns
    -------
    list of Path
    """
    running = []
    now = time.time()
    for src in directory.glob(pattern):
        try:
            if now - src.stat().st_mtime <= STALE_SOURCE:
                running.append(src)
                continue
            src.unlink(missing_ok=True)
            (directory / f"{src.stem}.failed.log").unlink(missing_ok=True)
        except OSError:                               # gone meanwhile (its compile ended), or not ours to remove
            pass
    return running


def _prune(directory: Path) -> None:
    """Remove the least recently used libraries beyond :data:`MAX_LIBRARIES` - 1 (room for one more), and markers."""
    try:
        for pattern in ("*.so", "*.used", "*.failed"):
            kept = sorted(directory.glob(pattern), key=lambda p: p.stat().st_mtime)
            for old in kept[:max(0, len(kept) - MAX_LIBRARIES + 1)]:
                old.unlink(missing_ok=True)
    except OSError:                                   # another process pruning too: its business
        pass


def _load(name: str, path: Path, key: str) -> ca.Function | None:
    """The kept library's function, or None if the file does not load (then it is removed, with one warning).

    A library that does not load (damaged, truncated, written by another compiler) is removed and
    compiled again (:func:`library` starts it at once); one RuntimeWarning says so. If the library
    compiled again in this process does not load either, the function stays interpreted for the rest
    of the process (:func:`_fail`, one more warning) instead of being compiled over and over.
    """
    if str(path) in _loaded:
        return _loaded[str(path)]
    try:
        os.utime(path)                                # used now: the last to be pruned
    except OSError:
        pass
    try:
        with captured_stderr():
            _loaded[str(path)] = f = ca.external(name, str(path))
        path.with_suffix(".used").unlink(missing_ok=True)      # a marker left by a process that raced its compile
        return f
    except RuntimeError as e:
        reason = _load_error(path, str(e))
    path.unlink(missing_ok=True)
    if key in _rebuilt:
        _fail(key, f"the library compiled again, {path}, does not load either: {reason}")
        return None
    _rebuilt.add(key)
    warnings.warn(f"the kept library {path} does not load ({reason}): removed and compiled again in the "
                  "background; until it is there armocp uses CasADi's virtual machine for it (slower, same results)",
                  RuntimeWarning, stacklevel=4)
    return None


def _load_error(path: Path, message: str) -> str:
    """What the dynamic loader said about ``path`` in CasADi's message (it lists every directory it tried)."""
    for line in message.splitlines():
        head, _, said = line.strip().partition(f"Error code: {path}: ")
        if not head and said:
            return said.strip()
    lines = [line.strip() for line in message.splitlines() if line.strip()]
    return lines[-1][:200] if lines else "not a library CasADi can load"


def _fail(key: str, detail: str) -> None:
    _failed.add(key)
    warnings.warn(f"compiling a simulation's right-hand side failed ({detail[:200]}); armocp uses CasADi's "
                  f"virtual machine for it instead (slower, same results); set {ENV}=0 to skip compiling",
                  RuntimeWarning, stacklevel=4)


def wait(timeout: float | None = None) -> bool:
    """Wait for this process's background compiles.

    Parameters
    ----------
    timeout : float, optional
        Seconds to wait at most (default: as long as it takes).

    Returns
    -------
    bool
        True if none is still running.
    """
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        if not _compiling():
            return True
        if deadline is not None and time.monotonic() > deadline:
            return False
        time.sleep(0.02)

