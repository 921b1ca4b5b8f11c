"""Compile an export with the machine's C compiler: a shared library to load (ctypes, ``casadi.external``) or test."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

from .._compiled import compiler
from ..errors import InvalidArgument, InvalidType
from .record import ExportedC

__all__ = ["compile_library", "COMPILE_FLAGS"]

#: how :func:`compile_library` compiles: C99, optimised, no fused multiply-adds (a fused multiply-add rounds once
#: where numpy rounds twice), warnings on
COMPILE_FLAGS: tuple[str, ...] = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-Wall", "-pedantic")


def _suffix() -> str:
    return ".dll" if sys.platform == "win32" else ".dylib" if sys.platform == "darwin" else ".so"


def compile_library(export: ExportedC, output: str | os.PathLike[str] | None = None) -> tuple[Path, str]:
    """Compile an export's C file into a shared library with the machine's C compiler.

    The compiler is armocp's (``CC``, else the first of ``cc``, ``gcc``, ``clang`` on the PATH; ``ARMOCP_JIT=0``
    turns compiling off), with :data:`COMPILE_FLAGS` and ``-shared``, linked with the maths library.

    Parameters
    ----------
    export : ExportedC
        What :func:`~armocp.export.export_torque` or :func:`~armocp.export.export_controller` returned.
    output : path, optional
        The library to write; default ``lib<name>.so`` (``.dylib``, ``.dll``) beside the source.

    Returns
    -------
    (Path, str)
        The library and what the compiler printed (its warnings; "" when it printed nothing).

    Raises
    ------
    InvalidType
        ``export`` is not an ExportedC.
    InvalidArgument
        No C compiler here (or compiling turned off), or the compiler failed (its message in the error).
    """
    if not isinstance(export, ExportedC):
        raise InvalidType(f"export must be ExportedC, got {type(export).__name__}")
    cc = compiler()
    if cc is None:
        raise InvalidArgument("no C compiler: none of CC, cc, gcc, clang is on the PATH, or ARMOCP_JIT=0 turned "
                              "compiling off; allowed: a machine with a C compiler")
    out = Path(output) if output is not None else export.directory / f"lib{export.name}{_suffix()}"
    command = [*shlex.split(cc), *COMPILE_FLAGS, "-shared", "-I", str(export.directory), "-o", str(out),
               str(export.source), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise InvalidArgument(f"compiling {export.source} failed ({' '.join(command)}): "
                              f"{(done.stderr or done.stdout).strip()[-2000:]}")
    return out, (done.stderr + done.stdout).strip()
