"""What the OCP tasks run beside the solve: the baselines' replays in a forked child or in threads, the plots on a
figure drawn again."""

import functools
import math
import multiprocessing
import threading

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque
from armocp.ocp.verification import replay_coasting
from armocp.shaping import shaped_torque
from armocp.tasks import ocp as ocp_tasks

fork_only = pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="no fork here")
#: these tests fork whatever replay_route would choose: Python 3.12+ warns where pytest's process has other threads
forks_anyway = pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")


@pytest.fixture(scope="module")
def calls():
    """Replays of a short manoeuvre on one mode (the paper's torque and its ZV shaper) and on two."""
    m = ArmModel(ArmParameters.paper(), (1,))
    paper = cycloidal_torque(m, math.radians(22.5), 1.0)
    zv = shaped_torque(m, paper, "zv")
    return [functools.partial(replay_coasting, model, T, te, coast=1.0)
            for model in (m, ArmModel(ArmParameters.paper(), (1, 2))) for T, te in ((paper, 1.0), (zv, zv.duration))]


def _arrays(traj):
    return [traj.t, traj.x, traj.u, traj.energy, traj.work, *traj.outputs.values(), np.array(traj.max_slope)]


@fork_only
@forks_anyway
def test_the_process_route_gives_the_thread_routes_replays_bit_for_bit(calls):
    # fork first: a fork while this process's replay threads run CasADi may copy a lock one of them holds (CasADi's
    # SX construction lock), and the child's threads then wait on it for ever
    child = ocp_tasks._ProcessReplays(calls, 2)
    threads = ocp_tasks._Replays(calls, 2)
    try:
        first = child.results(2)                    # received as they come, then the rest
        by_process, by_threads = child.results(len(calls)), threads.results(len(calls))
    finally:
        child.close()
        threads.close()
    assert first == by_process[:2]
    for a, b in zip(by_process, by_threads):
        assert list(a.outputs) == list(b.outputs) and a.stats["coast"] == b.stats["coast"]
        for x, y in zip(_arrays(a), _arrays(b)):
            assert x.shape == y.shape and np.array_equal(x, y)
    assert not child._child.is_alive() and child._child.exitcode == 0


@fork_only
@forks_anyway
def test_a_replay_that_fails_in_the_child_raises_its_own_error_here_and_close_stops_a_running_child(calls):
    ran_here = []

    def bad():
        ran_here.append(multiprocessing.current_process().name)
        raise ValueError("replay 1 failed")

    replays = ocp_tasks._ProcessReplays([calls[0], bad, calls[1]], 1)
    try:
        assert replays.results(1)[0].t[-1] == 2.0
        with pytest.raises(ValueError, match="replay 1 failed"):
            replays.results(3)
    finally:
        replays.close()
    assert ran_here == ["MainProcess"]           # the child's failure is run again here, where it raises

    gate = threading.Event()
    slow = ocp_tasks._ProcessReplays([lambda: gate.wait(60)], 1)    # never set in the child: it would wait 60 s
    slow.close()
    assert slow._child.exitcode is not None and slow._child.exitcode != 0


def test_the_replays_go_to_threads_when_this_process_has_another_thread_or_spawns(monkeypatch):
    gate = threading.Event()
    other = threading.Thread(target=gate.wait, args=(60,))
    other.start()
    try:
        assert ocp_tasks.replay_route() == "threads"
    finally:
        gate.set()
        other.join()
    monkeypatch.setattr(ocp_tasks, "_threads", lambda: 1)
    monkeypatch.setattr(multiprocessing, "get_start_method", lambda allow_none=False: "spawn")
    assert ocp_tasks.replay_route() == "threads"
    monkeypatch.setattr(multiprocessing, "get_start_method", lambda allow_none=False: None)
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["fork", "spawn", "forkserver"])
    assert ocp_tasks.replay_route() == "process"


def test_a_figure_drawn_again_is_written_as_a_new_one_byte_for_byte(tmp_path, calls):
    """The tasks' plots (plotting.write_trajectory_plot) draw on the panels of the figure before, emptied: the same
    file as plot_trajectory's on a new figure, after a figure of other data and another number of curves."""
    from armocp.plotting import plot_trajectory, write_trajectory_plot

    a, b = calls[0](), calls[1]()
    write_trajectory_plot(a, tmp_path / "first.png", title="one")
    write_trajectory_plot([b, a], tmp_path / "again.png", title="two", labels=["b", "a"])
    plot_trajectory([b, a], tmp_path / "new.png", title="two", labels=["b", "a"])
    assert (tmp_path / "again.png").read_bytes() == (tmp_path / "new.png").read_bytes()
    assert (tmp_path / "first.png").read_bytes() != (tmp_path / "again.png").read_bytes()
