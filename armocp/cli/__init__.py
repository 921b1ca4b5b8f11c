"""The ``armocp`` command line: :func:`main` is its entry point, :func:`build_parser` its argument parser.

:mod:`.parser` declares the commands and options, :mod:`.commands` runs them (through :mod:`armocp.tasks`),
:mod:`.printing` prints each task's summary, :mod:`.app` turns errors into exit codes.
"""

from .app import main as main
from .parser import build_parser as build_parser

__all__ = ["main", "build_parser"]
