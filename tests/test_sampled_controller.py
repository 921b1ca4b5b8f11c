"""The SampledController interface: simulate_closed_loop runs any discrete controller that implements it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import armocp
from armocp.closed_loop import SampledController, pd_hub_controller, simulate_closed_loop
from armocp.errors import InvalidArgument

ANGLE, DURATION = math.radians(22.5), 5.0


class PDAsSampled(SampledController):
    """The built-in PD hub loop written against the interface, to compare the two routes."""

    configuration = "pd_sampled"
    sensors = ("hub_angle",)
    estimate_names = ("rate",)

    def __init__(self, pd):
        self.pd, self.sample_time, self.noise_std = pd, pd.sample_time, (pd.noise_std,)
        self.calls = []

    def reset(self, t, feedforward, reference, torque_bound):
        self.theta_ref, self.prev, self.rate = reference.measurements["hub_angle"], None, 0.0

    def command(self, k, measured):
        theta = measured["hub_angle"]
        self.rate = 0.0 if self.prev is None else (theta - self.prev) / self.sample_time
        self.prev = theta
        return self.pd.kp * (self.theta_ref[k] - theta) - self.pd.kd * self.rate

    def applied(self, k, torque):
        self.calls.append(torque)

    def estimate(self):
        return np.array([self.rate])

    def stats(self):
        return {"steps": len(self.calls)}


@pytest.fixture(scope="module")
def model1():
    return armocp.ArmModel(armocp.ArmParameters.paper(), (1,))


def test_a_controller_through_the_interface_gives_the_built_in_loops_run(model1):
    pd = pd_hub_controller(model1)
    ff = armocp.cycloidal_torque(model1, angle=ANGLE, duration=DURATION)
    built_in = simulate_closed_loop(model1, ff, 1.0, controller=pd, seed=3, torque_bound=5.0)
    mine = PDAsSampled(pd)
    run = simulate_closed_loop(model1, ff, 1.0, controller=mine, seed=3, torque_bound=5.0)
    assert run.configuration == "pd_sampled" and run.success
    np.testing.assert_array_equal(run.torque, built_in.torque)
    np.testing.assert_array_equal(run.x, built_in.x)
    assert run.saturated_samples == built_in.saturated_samples
    assert run.estimate.shape == (1, run.t.size)
    # the rate the controller estimated is the measured hub angle's difference quotient
    np.testing.assert_allclose(run.estimate[0, 1:], np.diff(run.measurements["hub_angle"]) / pd.sample_time)
    # applied() saw the saturated torque of every sample, and the stats reach the run
    np.testing.assert_array_equal(mine.calls, run.torque)
    assert run.stats["controller"] == {"steps": run.t.size}


class Broken(PDAsSampled):
    def command(self, k, measured):
        return math.nan if k == 3 else 0.0


def test_a_command_that_is_not_finite_stops_the_run_with_a_status(model1):
    run = simulate_closed_loop(model1, None, 0.1, controller=Broken(pd_hub_controller(model1)))
    assert run.status == "controller_failure" and "t = 0.015" in run.message
    assert run.t.size == 4 and run.torque[-1] == 0.0


def test_the_interface_refuses_a_controller_state_and_unknown_sensors(model1):
    c = PDAsSampled(pd_hub_controller(model1))
    with pytest.raises(InvalidArgument, match="controller_state is given with a SampledController"):
        simulate_closed_loop(model1, None, 0.1, controller=c, controller_state=(np.zeros(0), 0.0))
    c.sensors = ("tip",)
    with pytest.raises(InvalidArgument, match=r"sensors=\('tip',\)"):
        simulate_closed_loop(model1, None, 0.1, controller=c)
