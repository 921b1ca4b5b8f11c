"""The ``armocp`` command line: :func:`main` is its entry point, :func:`build_parser` its argument parser.

:mod:`.parser` declares the commands and options, :mod:`.commands` runs them (through :mod:`armocp.tasks`),
:mod:`.printing` prints each task's summary, :mod:`.app` turns errors into exit codes (``EXIT_*``).
"""

from .app import EXIT_BROKEN_PIPE as EXIT_BROKEN_PIPE
from .app import EXIT_BUG as EXIT_BUG
from .app import EXIT_INTERRUPTED as EXIT_INTERRUPTED
from .app import EXIT_NOT_SOLVED as EXIT_NOT_SOLVED
from .app import EXIT_USAGE as EXIT_USAGE
from .app import main as main
from .parser import build_parser as build_parser

__all__ = ["main", "build_parser", "EXIT_NOT_SOLVED", "EXIT_BUG", "EXIT_USAGE", "EXIT_INTERRUPTED", "EXIT_BROKEN_PIPE"]
