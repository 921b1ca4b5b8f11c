"""armocp.tasks.outcome.goal_missed: the one rule behind the CLI's exit code 1 and a sweep's n_unsolved."""

import pytest

from armocp.tasks.outcome import goal_missed

STABLE = {"stable": True, "message": "stable", "modes": [1, 2, 3]}


def loop(**parts):
    return {"closed_loop": {"controller_status": "stable", "loop": STABLE, "loop_spillover_plant": STABLE, **parts}}


@pytest.mark.parametrize("summary", [
    {}, {"ocp": {"status": "solved"}}, loop(), {**loop(), "ocp": {"status": "solved"}}, None, [1, 2],
    loop(adaptive={"status": "success", "second_loop_spillover_plant": STABLE}), loop(adaptive=None),
    {"identification": {"status": "success"}}, {"ocp": {"status": "solved"}, "mpc": {"status": "done"}},
])
def test_a_summary_that_reached_its_goal_has_no_reason(summary):
    assert goal_missed(summary) == ""


@pytest.mark.parametrize("summary,reason", [
    ({"ocp": {"status": "infeasible", "message": "needs 2 s"}}, "the OCP ended 'infeasible': needs 2 s"),
    ({"ocp": {"status": "time_limit"}}, "the OCP ended 'time_limit'"),
    (loop(controller_status="unstable", controller_message="a pole at |z| = 1.01"),
     "the controller is unstable on its design model: a pole at |z| = 1.01"),
    (loop(loop={"stable": False, "message": "UNSTABLE: q2"}), "the closed loop is unstable on the true plant: UNSTABLE: q2"),
    (loop(loop_spillover_plant={"stable": False, "message": "m7", "modes": list(range(1, 12))}),
     "the closed loop is unstable on the plant with every mode it can move (modes 1-11): m7"),
    (loop(adaptive={"second_loop_spillover_plant": {"stable": False, "message": "m6", "modes": [1, 2, 3, 4]}}),
     "the adaptive loop's second phase is unstable on the plant with every mode it can move (modes 1-4): m6"),
    ({"identification": {"status": "not_identifiable", "message": "EI and the payload together"}},
     "the identification ended 'not_identifiable': EI and the payload together"),
    ({"ocp": {"status": "solved"}, "mpc": {"status": "integrator_failure", "message": "CVODES"}},
     "the predictive loop ended 'integrator_failure': CVODES"),
    # the first reason wins: an unsolved OCP before an unstable loop
    ({**loop(loop={"stable": False, "message": "x"}), "ocp": {"status": "failed", "message": "y"}},
     "the OCP ended 'failed': y"),
])
def test_a_summary_that_missed_its_goal_says_which_and_why(summary, reason):
    assert goal_missed(summary) == reason
