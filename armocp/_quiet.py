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
from typing import Any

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


class _Redirect:
    """Descriptor 2 and ``sys.stderr`` pointed at one temporary file and buffer while any block needs them."""

    def __init__(self) -> None:
        self.depth = 0
        self.saved = -1
        self.tmp: Any = None
        self.python_stderr: Any = None
        self.buffer = io.StringIO()

    def enter(self) -> tuple[int, int] | None:
        """Start (or join) the redirection; where each stream stands now, or None if it cannot be redirected."""
        if self.depth == 0:
            try:
                sys.stderr.flush()
                saved = os.dup(2)
            except (OSError, ValueError, AttributeError):
                return None
            self.saved, self.tmp = saved, tempfile.TemporaryFile(mode="w+b")
            os.dup2(self.tmp.fileno(), 2)
            self.python_stderr, self.buffer = sys.stderr, io.StringIO()
            sys.stderr = self.buffer
        self.depth += 1
        return os.fstat(self.tmp.fileno()).st_size, len(self.buffer.getvalue())

    def leave(self, start: tuple[int, int]) -> str:
        """What was written since ``start``; the streams go back when no block needs them any more."""
        _flush_c_streams()
        fd = self.tmp.fileno()
        size = os.fstat(fd).st_size
        # pread: descriptor 2 shares the file's offset, which another block's writes still use
        text = self.buffer.getvalue()[start[1]:] + os.pread(fd, size - start[0], start[0]).decode(
            "utf-8", errors="replace")
        self.depth -= 1
        if self.depth == 0:
            sys.stderr = self.python_stderr
            os.dup2(self.saved, 2)
            os.close(self.saved)
            self.tmp.close()
            self.tmp = self.python_stderr = None
        return text


_redirect = _Redirect()


@contextlib.contextmanager
def captured_stderr() -> Iterator[Captured]:
    """Redirect file descriptor 2 to a temporary file inside the block; the text is in the yielded object.

    Descriptor 2 belongs to the process: blocks that overlap in time (nested, or in other threads,
    e.g. simulations run side by side) share one redirection, and each gets what was written while
    it ran (in other threads' overlapping blocks too). Where descriptor 2 cannot be redirected (no
    such descriptor, e.g. some embedded interpreters), the block runs unchanged and nothing is captured.

    Yields
    ------
    Captured
        Its ``text`` is set when the block ends.
    """
    out = Captured()
    with _lock:
        start = _redirect.enter()
    if start is None:
        yield out
        return
    try:
        with _interrupts_kept():
            yield out
    finally:
        with _lock:
            out.text = _redirect.leave(start)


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
