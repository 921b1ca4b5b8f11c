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
"""

from __future__ import annotations

import atexit
import functools
import multiprocessing.util
import os
import shutil
import tempfile
import warnings

import casadi as ca

from ._quiet import captured_stderr

__all__ = ["compiled", "compiler", "ENV", "MAX_INSTRUCTIONS"]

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
        with captured_stderr() as err:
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
