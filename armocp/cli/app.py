"""The ``armocp`` command line: run problem files, list the bundled ones, quick studies.

The package parses arguments (:mod:`.parser`), runs the commands (:mod:`.commands`, which call
:mod:`armocp.tasks`) and prints the summaries (:mod:`.printing`); nothing else. Exit codes: 0 done; 1 a
summary that missed its goal (:func:`armocp.tasks.outcome.goal_missed`: an OCP that did not solve, an unstable closed loop),
a sweep with failed or unsolved cases (outputs written), or a bug (with its traceback); 2 an error in what was asked
(any :class:`~armocp.errors.ArmocpError`: one line on stderr); 130 Ctrl-C; 141 the reader went away (``| head``).

The output directory is checked before the numerical modules (CasADi, SciPy, python-control) are imported, so a refused
``--out`` is reported at once.
"""

from __future__ import annotations

import os
import sys
import traceback

from ..errors import ArmocpError
from .commands import _sweep_hint
from .parser import build_parser

__all__ = ["main", "EXIT_NOT_SOLVED", "EXIT_BUG", "EXIT_USAGE", "EXIT_INTERRUPTED", "EXIT_BROKEN_PIPE"]

EXIT_NOT_SOLVED = 1
EXIT_BUG = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141          # what a shell reports for a command killed by SIGPIPE (128 + 13)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``armocp`` command.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 done; 1 an OCP or sweep case not solved (outputs written), or a bug
        (traceback printed); 2 an :class:`~armocp.errors.ArmocpError` (one line on stderr);
        130 interrupted; 141 stdout closed by its reader.
    """
    # one BLAS thread: armocp's matrices are small (a 19 x 19 exponential is 200 times slower on several threads
    # here), and a sweep's processes are the parallelism; set the variables to choose otherwise
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except ArmocpError as err:
        print(f"armocp: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("armocp: interrupted", file=sys.stderr)
        _sweep_hint(args)
        return EXIT_INTERRUPTED
    except BrokenPipeError:                          # the reader went away (armocp list | head): not a bug
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())        # so that flushing stdout at exit does not fail again
        return EXIT_BROKEN_PIPE
    except Exception:                                # a bug: show where, do not dress it up as bad input
        traceback.print_exc()
        print("armocp: this is a bug in armocp (not in what you asked for); please report it with the traceback above",
              file=sys.stderr)
        _sweep_hint(args)
        return EXIT_BUG
    # did not reach its goal (OCP, closed loop unstable, sweep cases): outputs written, exit code for scripts
    if isinstance(result, dict):
        from ..tasks.outcome import goal_missed
        if goal_missed(result) or result.get("n_failed", 0) > 0 or result.get("n_unsolved", 0) > 0:
            return EXIT_NOT_SOLVED
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
