"""armocp._quiet: what a capture takes (its own thread's stderr) and what it leaves to other threads."""

import io
import math
import os
import sys
import threading

import pytest

from armocp._quiet import captured_stderr


def _in_thread(body):
    """Run ``body(inside, release)`` in a thread: it sets ``inside`` once its block is open and keeps the block open
    until ``release`` is set; returns (thread, inside, release, result dict)."""
    inside, release, result = threading.Event(), threading.Event(), {}

    def run():
        try:
            result["value"] = body(inside, release)
        except BaseException as err:          # reported by the test, not lost in the thread
            result["error"] = err
            inside.set()
    thread = threading.Thread(target=run)
    thread.start()
    return thread, inside, release, result


def test_a_capture_in_one_thread_leaves_what_other_threads_write_to_stderr_alone(capsys):
    def body(inside, release):
        with captured_stderr() as cap:
            print("from the capturing thread", file=sys.stderr)
            inside.set()
            assert release.wait(10)
            print("from the capturing thread, last", file=sys.stderr)
        return cap

    thread, inside, release, result = _in_thread(body)
    assert inside.wait(10)
    print("from the main thread, while the other captures", file=sys.stderr, flush=True)
    sys.stderr.write("and a second line\n")
    release.set()
    thread.join(10)
    assert "error" not in result, result.get("error")
    assert result["value"].text == "from the capturing thread\nfrom the capturing thread, last\n"
    assert capsys.readouterr().err == "from the main thread, while the other captures\nand a second line\n"
    assert not hasattr(sys.stderr, "through")                   # the thread's stream is gone with the last block


def test_nested_captures_in_one_thread_each_get_what_was_written_while_they_ran(capsys):
    with captured_stderr() as outer:
        print("a", file=sys.stderr)
        with captured_stderr() as inner:
            print("b", file=sys.stderr)
        print("c", file=sys.stderr)
    assert (outer.text, inner.text) == ("a\nb\nc\n", "b\n")
    print("after", file=sys.stderr)
    assert capsys.readouterr().err == "after\n"


def test_while_descriptor_2_is_redirected_other_threads_still_write_to_where_it_pointed(capfd, monkeypatch):
    """A block with descriptor=True points descriptor 2 at a file; another thread's sys.stderr, a stream on
    descriptor 2 (as a terminal's is), still reaches what descriptor 2 was before (here capfd's file)."""
    on_fd_2 = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), encoding="utf-8", line_buffering=True)
    monkeypatch.setattr(sys, "stderr", on_fd_2)

    def body(inside, release):
        with captured_stderr(descriptor=True) as cap:
            os.write(2, b"C code in the capturing thread\n")
            print("Python in the capturing thread", file=sys.stderr)
            inside.set()
            assert release.wait(10)
        return cap

    thread, inside, release, result = _in_thread(body)
    assert inside.wait(10)
    print("the main thread's live log", file=sys.stderr)
    release.set()
    thread.join(10)
    assert "error" not in result, result.get("error")
    assert result["value"].text == "Python in the capturing thread\nC code in the capturing thread\n"
    assert sys.stderr is on_fd_2
    os.write(2, b"after\n")                                        # descriptor 2 is back
    assert capfd.readouterr().err == "the main thread's live log\nafter\n"


def test_a_failing_simulation_in_a_thread_keeps_casadi_quiet_and_leaves_the_main_threads_stderr(capfd):
    """CasADi prints a failing right-hand side's trace through sys.stderr, in the thread that integrates: the
    simulation's capture takes it (into the error) and nothing of the main thread's."""
    from armocp import ArmModel, ArmParameters, IntegrationError, simulate

    model = ArmModel(ArmParameters.paper(), (1,))

    def bad(t):
        return math.nan if t > 0.5 else 1.0

    def body(inside, release):
        inside.set()
        with pytest.raises(IntegrationError, match="the torque function returned nan"):
            simulate(model, bad, 1.0)

    thread, inside, release, result = _in_thread(body)
    assert inside.wait(10)
    printed = 0
    while thread.is_alive():
        print(f"main {printed}", file=sys.stderr)
        printed += 1
        thread.join(0.002)
    assert "error" not in result, result.get("error")
    err = capfd.readouterr().err
    assert "rhs failed" not in err and "CV_RHSFUNC_FAIL" not in err and "torque function" not in err
    assert err.splitlines() == [f"main {k}" for k in range(printed)]      # every line, none swallowed
