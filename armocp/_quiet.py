"""Keep what CasADi and SUNDIALS print off the user's terminal, and hand it to the caller.

CasADi's Python module prints its own messages and those of the solvers it wraps (SUNDIALS'
warnings and error traces, e.g. an integrator failure, printed twice before the exception reaches
Python) through Python's ``sys.stderr``. :func:`captured_stderr` collects what the calling thread
writes there for the duration of a call, so armocp can put the cause into the exception it raises
and show nothing else; what other threads write meanwhile goes where it went before (the block
takes nothing from them: a solve's live log beside simulations run in threads stays on the
terminal). With ``descriptor=True`` it also points the process's file descriptor 2 at a temporary
file, for C code that writes there itself (a compiler started by CasADi). It also keeps a Ctrl-C
that CasADi swallowed inside the call a KeyboardInterrupt.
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

_lock = threading.RLock()            # the bookkeeping of open blocks
_stdout_lock = threading.RLock()     # descriptor 1: one captured_output block at a time


def _flush_c_streams() -> None:
    """fflush(NULL): what C code buffered in stdio (e.g. a solver's banner) goes out before descriptors move back."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # pragma: no cover - no C library to call
        pass


class Captured:
    """What was written to stderr inside :func:`captured_stderr` (``text``, set on exit)."""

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


class _ThreadStderr(io.TextIOBase):
    """``sys.stderr`` while a block captures: a capturing thread's writes go to its open blocks, every other
    thread's to the stream it replaced (or, while descriptor 2 is redirected, to where descriptor 2 pointed)."""

    def __init__(self, through: Any) -> None:
        super().__init__()
        self.through = through            # the sys.stderr it replaced
        self.terminal: Any = None         # a stream on the saved descriptor 2 while it is redirected

    def _target(self) -> Any:
        if self.terminal is not None:
            return self.terminal
        return self.through if self.through is not None else _Discard()

    def write(self, s: str) -> int:
        blocks = _python.blocks.get(threading.get_ident())
        if blocks:
            for block in blocks:
                block.append(s)
            return len(s)
        target = self._target()
        n = target.write(s)
        if target is self.terminal:
            target.flush()
        return len(s) if n is None else n

    def flush(self) -> None:
        if not _python.blocks.get(threading.get_ident()):
            self._target().flush()

    def writable(self) -> bool:
        return True

    def isatty(self) -> bool:
        return False if _python.blocks.get(threading.get_ident()) else bool(self._target().isatty())

    def fileno(self) -> int:
        if _python.blocks.get(threading.get_ident()):
            raise io.UnsupportedOperation("fileno: stderr is captured in this thread")
        return self._target().fileno()

    @property
    def encoding(self) -> str:               # type: ignore[override]
        return getattr(self.through, "encoding", None) or "utf-8"

    @property
    def errors(self) -> str | None:          # type: ignore[override]
        return getattr(self.through, "errors", None)


class _Discard:
    """Where other threads' writes go when there was no ``sys.stderr`` (None, e.g. pythonw): nowhere, as before."""

    def write(self, s: str) -> int:
        return len(s)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def fileno(self) -> int:
        raise io.UnsupportedOperation("fileno: there is no stderr")


class _PythonCapture:
    """The blocks open in each thread (thread id -> their buffers, outermost first), and the ``sys.stderr`` that
    routes writes by thread while any is open."""

    def __init__(self) -> None:
        self.blocks: dict[int, list[list[str]]] = {}     # each block's own list (removed by identity, not value)
        self.open = 0
        self.stream: _ThreadStderr | None = None

    def enter(self) -> list[str]:
        buffer: list[str] = []
        if self.open == 0:
            current = sys.stderr
            if isinstance(current, _ThreadStderr):            # left installed by a redirection that restored it
                current = current.through
            try:
                current.flush()
            except (AttributeError, ValueError, OSError):
                pass
            self.stream = _ThreadStderr(current)
            sys.stderr = self.stream
        self.open += 1
        self.blocks.setdefault(threading.get_ident(), []).append(buffer)
        return buffer

    def leave(self, buffer: list[str]) -> str:
        ident = threading.get_ident()
        mine = self.blocks[ident]
        del mine[next(k for k, b in enumerate(mine) if b is buffer)]
        if not mine:
            del self.blocks[ident]
        self.open -= 1
        if self.open == 0 and self.stream is not None:
            if sys.stderr is self.stream:                   # else someone replaced it since: theirs to restore
                sys.stderr = self.stream.through
            self.stream = None
        return "".join(buffer)


class _Descriptor:
    """Descriptor 2 pointed at one temporary file while any block with ``descriptor=True`` needs it."""

    def __init__(self) -> None:
        self.depth = 0
        self.saved = -1
        self.tmp: Any = None

    def enter(self) -> int | None:
        """Start (or join) the redirection; where the file stands now, or None if it cannot be redirected."""
        if self.depth == 0:
            try:
                saved = os.dup(2)
            except (OSError, ValueError, AttributeError):
                return None
            self.saved, self.tmp = saved, tempfile.TemporaryFile(mode="w+b")
            os.dup2(self.tmp.fileno(), 2)
            stream = _python.stream
            if stream is not None and _on_descriptor_2(stream.through):   # other threads' writes: to the terminal
                stream.terminal = io.TextIOWrapper(io.FileIO(saved, "w", closefd=False), encoding=stream.encoding,
                                                   errors=stream.errors or "backslashreplace", line_buffering=True)
        self.depth += 1
        return os.fstat(self.tmp.fileno()).st_size

    def leave(self, start: int) -> str:
        """What was written since ``start``; descriptor 2 goes back when no block needs it any more."""
        _flush_c_streams()
        fd = self.tmp.fileno()
        size = os.fstat(fd).st_size
        # pread: descriptor 2 shares the file's offset, which another block's writes still use
        text = os.pread(fd, size - start, start).decode("utf-8", errors="replace")
        self.depth -= 1
        if self.depth == 0:
            stream = _python.stream
            if stream is not None and stream.terminal is not None:
                stream.terminal.flush()
                stream.terminal = None
            os.dup2(self.saved, 2)
            os.close(self.saved)
            self.tmp.close()
            self.tmp = None
        return text


def _on_descriptor_2(stream: Any) -> bool:
    try:
        return stream.fileno() == 2
    except (AttributeError, ValueError, OSError):
        return False


_python = _PythonCapture()
_descriptor = _Descriptor()


@contextlib.contextmanager
def captured_stderr(*, descriptor: bool = False) -> Iterator[Captured]:
    """Collect what this thread writes to ``sys.stderr`` inside the block; the text is in the yielded object.

    Blocks nest (each gets what was written while it ran) and run in several threads at once: a
    block gets only its own thread's writes, and other threads' writes go where they went before.

    Parameters
    ----------
    descriptor : bool
        Also point file descriptor 2 at a temporary file inside the block, for C code that writes
        there itself (e.g. a compiler that CasADi starts). Descriptor 2 belongs to the process:
        blocks that overlap in time share one redirection, and each gets what was written to the
        descriptor while it ran, by any thread (other threads' writes to ``sys.stderr`` still go to
        where descriptor 2 pointed). Where it cannot be redirected (no such descriptor, e.g. some
        embedded interpreters), only ``sys.stderr`` is captured.

    Yields
    ------
    Captured
        Its ``text`` is set when the block ends.
    """
    out = Captured()
    with _lock:
        buffer = _python.enter()
        start = _descriptor.enter() if descriptor else None
    try:
        with _interrupts_kept():
            yield out
    finally:
        with _lock:
            fd_text = _descriptor.leave(start) if start is not None else ""
            out.text = _python.leave(buffer) + fd_text


@contextlib.contextmanager
def captured_output() -> Iterator[Captured]:
    """As :func:`captured_stderr` with ``descriptor=True``, and descriptor 1 too (solvers that print banners to stdout).

    Yields
    ------
    Captured
        Its ``text`` (stdout, then stderr) is set when the block ends.
    """
    out = Captured()
    with _stdout_lock, captured_stderr(descriptor=True) as err:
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
