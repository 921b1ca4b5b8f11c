"""Keep what CasADi and SUNDIALS print from C++ off the user's terminal, and hand it to the caller.

CasADi's solvers write their warnings and error traces through Python's ``sys.stderr`` (CasADi's
own messages) and the process's file descriptor 2 (SUNDIALS, C libraries), e.g. an integrator
failure is printed twice before the exception reaches Python. :func:`captured_stderr` swaps
``sys.stderr`` for a buffer and points descriptor 2 at a temporary file for the duration of a
call, so armocp can put the cause into the exception it raises and show nothing else. It also keeps
a Ctrl-C that CasADi swallowed inside the call a KeyboardInterrupt.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Iterator

__all__ = ["captured_stderr", "captured_output", "Captured"]

_lock = threading.RLock()


def _flush_c_streams() -> None:
    """fflush(NULL): what C code buffered in stdio (e.g. a solver's banner) goes out before descriptors move back."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no C library to call
        pass


class Captured:
    """What was written to descriptor 2 inside :func:`captured_stderr` (``text``, set on exit)."""

    def __init__(self) -> None:
        self.text = ""

    def lines(self) -> list[str]:
        """The non-empty lines, stripped.

        Returns
        -------
        list of str
        """
        return [ln.strip() for ln in self.text.splitlines() if ln.strip()]


@contextlib.contextmanager
def _interrupts_kept() -> Iterator[None]:
    """Raise KeyboardInterrupt at the end of the block if Ctrl-C (SIGINT) came during it.

    CasADi checks for signals inside its C++ loops (a SUNDIALS right-hand side, an NLP solver's
    callback), takes the KeyboardInterrupt that Python's handler raises there as an evaluation failure
    and clears it: an interrupted integration came back as ``CV_RHSFUNC_FAIL``, an integrator failure
    (and a sweep went on to its next case). The handler installed here passes the signal on and notes
    a KeyboardInterrupt that the previous handler raised. Only in the main thread, where Python runs
    signal handlers, and only over a Python handler: where SIGINT is ignored (a command started in the
    background by a non-interactive shell) a Ctrl-C stays ignored.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if not callable(previous):      # SIG_IGN (a job started in the background by a shell), SIG_DFL, or a
        yield                       # handler not installed from Python: no Python handler for CasADi to
        return                      # swallow, and an ignored Ctrl-C stays ignored
    seen = []

    def note(signum: int, frame: object) -> None:
        try:
            previous(signum, frame)
        except KeyboardInterrupt:                   # what CasADi would swallow
            seen.append(signum)
            raise

    try:
        signal.signal(signal.SIGINT, note)
    except (ValueError, OSError):                  # pragma: no cover - no signal handling here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if seen:
        raise KeyboardInterrupt


@contextlib.contextmanager
def captured_stderr() -> Iterator[Captured]:
    """Redirect file descriptor 2 to a temporary file inside the block; the text is in the yielded object.

    Nested or concurrent uses are serialised by a lock (descriptor 2 belongs to the process). Where
    descriptor 2 cannot be redirected (no such descriptor, e.g. some embedded interpreters), the
    block runs unchanged and nothing is captured.

    Yields
    ------
    Captured
        Its ``text`` is set when the block ends.
    """
    out = Captured()
    with _lock:
        try:
            sys.stderr.flush()
            saved = os.dup(2)
        except (OSError, ValueError, AttributeError):
            yield out
            return
        python_stderr, buffer = sys.stderr, io.StringIO()
        with tempfile.TemporaryFile(mode="w+b") as tmp:
            os.dup2(tmp.fileno(), 2)
            sys.stderr = buffer
            try:
                with _interrupts_kept():
                    yield out
            finally:
                sys.stderr = python_stderr
                _flush_c_streams()
                os.dup2(saved, 2)
                os.close(saved)
                tmp.seek(0)
                out.text = buffer.getvalue() + tmp.read().decode("utf-8", errors="replace")


@contextlib.contextmanager
def captured_output() -> Iterator[Captured]:
    """As :func:`captured_stderr`, for descriptors 1 and 2 both (solvers that print banners to stdout).

    Yields
    ------
    Captured
        Its ``text`` (stdout, then stderr) is set when the block ends.
    """
    out = Captured()
    with _lock, captured_stderr() as err:
        try:
            sys.stdout.flush()
            saved = os.dup(1)
        except (OSError, ValueError, AttributeError):
            yield out
            return
        with tempfile.TemporaryFile(mode="w+b") as tmp:
            os.dup2(tmp.fileno(), 1)
            try:
                yield out
            finally:
                _flush_c_streams()
                os.dup2(saved, 1)
                os.close(saved)
                tmp.seek(0)
                out.text = tmp.read().decode("utf-8", errors="replace")
    out.text += err.text
