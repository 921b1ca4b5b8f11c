"""armocp.tasks.common: plots drawn in a background thread beside a task's work (drawing)."""

import math
import threading
import time

import pytest

from armocp.tasks.common import drawing


def test_plots_are_drawn_in_one_thread_in_order_and_done_when_the_block_ends():
    seen = []
    with drawing(True) as draw:
        for k in range(3):
            draw.submit(lambda k=k: seen.append((k, threading.current_thread().name)))
    assert [k for k, _ in seen] == [0, 1, 2]
    assert len({name for _, name in seen}) == 1 and seen[0][1] != threading.main_thread().name
    with drawing(False) as draw:
        assert draw is None


def test_a_failed_plot_raises_at_the_end_of_the_block_and_a_failed_block_raises_its_own_error():
    def bad():
        raise ValueError("the plot failed")

    with pytest.raises(ValueError, match="the plot failed"):
        with drawing(True) as draw:
            draw.submit(bad)
    ran = []
    with pytest.raises(KeyError, match="the task failed"):
        with drawing(True) as draw:
            draw.submit(time.sleep, 0.3)             # the thread is busy (or has not started) when the block fails
            draw.submit(bad)                          # not started then: dropped, its error not raised
            draw.submit(ran.append, "late")
            raise KeyError("the task failed")
    assert ran == []


def test_a_figure_written_from_the_drawing_thread_is_the_one_written_from_the_main_thread(tmp_path):
    from armocp import ArmModel, ArmParameters, cycloidal_torque, simulate
    from armocp.plotting import plot_trajectory

    m = ArmModel(ArmParameters.paper(), (1,))
    tr = simulate(m, cycloidal_torque(m, math.radians(22.5), 1.0), 1.5)
    plot_trajectory([tr, tr], tmp_path / "main.png", title="t", labels=["a", "b"])
    with drawing(True) as draw:
        draw.submit(plot_trajectory, [tr, tr], tmp_path / "thread.png", title="t", labels=["a", "b"])
    assert (tmp_path / "thread.png").read_bytes() == (tmp_path / "main.png").read_bytes()
