"""Path constraints, boundary states and their verification (armocp.ocp.constraints, RestToRest, verify)."""

import dataclasses
import math

import numpy as np
import pytest

from armocp import ArmModel, ArmParameters, cycloidal_torque
from armocp.errors import InvalidArgument, InvalidType
from armocp.ocp import CONSTRAINT_TOLERANCE, OUTPUTS, PathConstraint, RestToRest, richer_model, verify
from armocp.ocp.verification import verify_richer

ANGLE, DURATION = math.radians(22.5), 5.0


@pytest.fixture(scope="module")
def model():
    return ArmModel(ArmParameters.paper(), modes=(1, 2))


@pytest.fixture(scope="module")
def rigid():
    return ArmModel(ArmParameters.paper(S1=math.inf, S2=math.inf), modes=(1,))


def test_a_dict_of_bounds_reads_as_symmetric_or_as_lower_upper(model):
    p = RestToRest(model, ANGLE, DURATION, constraints={"tip_deflection": 0.01, "hub_speed": (-0.05, 0.12),
                                                         "base_displacement": 1e-4})
    got = {c.name: (c.lower, c.upper) for c in p.constraints}
    assert got == {"tip_deflection": (-0.01, 0.01), "hub_speed": (-0.05, 0.12), "base_displacement": (-math.inf, 1e-4)}
    assert [c.unit for c in p.constraints] == ["m", "rad/s", "m"]
    assert p.constraints[0].bounds_text == "|tip_deflection| <= 0.01 m"


def test_torque_bounds_written_as_constraints_become_the_torque_bound(model):
    p = RestToRest(model, ANGLE, DURATION, torque_bound=80.0, constraints={"torque": 50.0, "torque_rate": (-30, 30)})
    assert (p.torque_bound, p.rate_bound, p.constraints) == (50.0, 30.0, ())


@pytest.mark.parametrize("constraints, match", [
    ({"tip_deflection": -0.01}, r"constraints\['tip_deflection'\]=-0.01 is out of range"),
    ({"tip_deflection": math.nan}, r"constraints\['tip_deflection'\]=nan is not finite"),
    ({"hub_speed": (0.1, -0.1)}, r"hub_speed: lower=0.1 > upper=-0.1"),
    ({"hub_speed": (-0.1, math.nan)}, r"constraints\['hub_speed'\] upper bound=nan is not a number"),
    ({"hub_speed": (-math.inf, math.inf)}, r"no finite bound"),
    ({"tip": 0.01}, r"output='tip' is not an output; allowed: tip_deflection, hub_speed"),
    ({"base_displacement": (-1.0, 1.0)}, r"base_displacement: lower=-1, upper=1; allowed: an upper bound > 0 only"),
    ({"torque": (-10.0, 20.0)}, r"constraints\['torque'\]=\(-10, 20\); allowed: a symmetric bound"),
    ({"hub_speed": (1, 2, 3)}, r"allowed: a bound b > 0"),
])
def test_a_bad_bound_is_one_clear_error(model, constraints, match):
    with pytest.raises(InvalidArgument, match=match):
        RestToRest(model, ANGLE, DURATION, constraints=constraints)


def test_a_constraint_on_the_base_of_a_rigid_base_says_the_model_lacks_it(rigid):
    with pytest.raises(InvalidArgument, match=r"'base_X' bounds the base, but the model's base is rigid"):
        RestToRest(rigid, ANGLE, DURATION, constraints={"base_X": 1e-3})


def test_an_expression_of_another_models_symbols_is_refused(model):
    other = ArmModel(ArmParameters.paper(), modes=(1, 2))
    expr = other.symbols()["x"][0] * 2
    with pytest.raises(InvalidArgument, match=r"'mine' is not an expression of this model's symbols"):
        RestToRest(model, ANGLE, DURATION, constraints=[PathConstraint(expr, upper=1.0, name="mine")])
    with pytest.raises(InvalidType, match="output must be an output name or a CasADi"):
        PathConstraint(3.0, upper=1.0)
    with pytest.raises(InvalidArgument, match=r"'x' is given twice"):
        s = model.symbols()
        RestToRest(model, ANGLE, DURATION, constraints=[PathConstraint(s["x"][0], upper=1.0, name="x"),
                                                       PathConstraint(s["x"][1], upper=1.0, name="x")])


@pytest.mark.parametrize("kwargs, match", [
    (dict(initial_state=np.zeros(3)), r"initial_state has 3 entries; allowed: 10, the model's states"),
    (dict(initial_state=[0.0] * 9 + [math.nan]), r"initial_state has an entry that is not finite"),
    (dict(final_state=np.zeros(10)), r"final_state has theta=0 rad, but angle=0.39269\d+ rad"),
    (dict(initial_torque=(1.0,)), r"initial_torque=\(1.0,\); allowed: \(T\(0\)"),
    (dict(initial_torque=(100.0, 0.0), torque_bound=50.0), r"initial_torque=\(100, 0\) is outside \|T\| <= 50"),
    (dict(initial_torque=(1.0, 0.0), zero_end_torque=False), r"with zero_end_torque=False"),
])
def test_a_bad_boundary_state_is_one_clear_error(model, kwargs, match):
    with pytest.raises(InvalidArgument, match=match):
        RestToRest(model, ANGLE, DURATION, **kwargs)


def test_no_manoeuvre_is_refused_and_a_start_that_moves_is_one(model):
    with pytest.raises(InvalidArgument, match="is not a manoeuvre"):
        RestToRest(model, 0.0, DURATION)
    x0 = model.state(q1=1e-3)                       # a vibrating arm brought to rest where it is
    p = RestToRest(model, 0.0, DURATION, initial_state=x0)
    assert not p.from_rest and p.to_rest and p.rotation == 0.0
    np.testing.assert_array_equal(p.x0, x0)


def test_the_rotation_and_the_scales_follow_the_start(model):
    x0 = model.state(theta=0.1, theta_dot=0.05)
    p = RestToRest(model, ANGLE, 2.5, initial_state=x0)
    assert p.rotation == pytest.approx(ANGLE - 0.1)
    assert p.x_final[model.i_theta] == ANGLE and not np.any(np.delete(p.x_final, model.i_theta))
    assert p.tip_scale > 0 and p.energy_scale == pytest.approx(0.5 * model.params.rigid_inertia
                                                               * ((ANGLE - 0.1) / 2.5) ** 2)


@pytest.fixture(scope="module")
def verified(model):
    """The cycloid verified with a constraint on each output, one of them a user's expression."""
    s = model.symbols()
    power = PathConstraint(s["x"][model.n_dof + model.i_theta] * s["T"], upper=0.2, name="power", unit="W")
    q1 = PathConstraint(s["x"][model.state_names.index("q1")], -1.0, 1.0, name="q1")
    cons = {k: 1e3 for k in OUTPUTS}
    p = RestToRest(model, ANGLE, DURATION, constraints=[*RestToRest(model, ANGLE, DURATION,
                                                                    constraints=cons).constraints, power, q1])
    torque = cycloidal_torque(model, ANGLE, DURATION)
    return p, torque, verify(p, torque, coast=1.0)


def test_the_verification_measures_each_output_where_it_peaks(verified):
    p, torque, ver = verified
    traj = ver.trajectory
    inside = traj.t <= DURATION
    by_name = {c.name: c for c in ver.constraints}
    assert [c.name for c in ver.constraints] == [c.name for c in p.constraints]
    for name in ("tip_deflection", "hub_speed", "root_moment", "base_X", "base_Y"):
        y = traj.outputs[name][inside]
        assert by_name[name].largest == pytest.approx(y.max(), rel=1e-12)
        assert by_name[name].t_largest == traj.t[inside][np.argmax(y)]
    # hub acceleration from the equations of motion, against the hub speed differentiated numerically
    t, w = traj.t[inside], traj.hub_speed[inside]
    fd = np.gradient(w, t)
    acc = by_name["hub_acceleration"]
    assert acc.largest == pytest.approx(fd[5:-5].max(), rel=2e-3)
    assert acc.smallest == pytest.approx(fd[5:-5].min(), rel=2e-3)
    # the user's expression T theta' against the trajectory's own product
    pw = by_name["power"]
    assert pw.largest == pytest.approx((traj.u * traj.hub_speed)[inside].max(), rel=1e-9)
    assert all(c.satisfied and c.violation == 0 and math.isnan(c.t_violation)
               for c in ver.constraints if c.name != "power")


def test_a_violation_is_measured_against_the_tolerance(verified, model):
    p, torque, ver = verified
    pw = next(c for c in ver.constraints if c.name == "power")
    assert pw.largest > 0.2 and pw.violation == pytest.approx(pw.largest - 0.2) and not pw.satisfied
    assert pw.extreme == pw.largest and pw.t_extreme == pw.t_largest and not ver.constraints_met
    # a bound just under the peak, within the tolerance, is met
    s = model.symbols()
    at = pw.largest / (1 + 0.5 * CONSTRAINT_TOLERANCE)
    near = PathConstraint(s["x"][model.n_dof + model.i_theta] * s["T"], upper=at, name="power")
    chk = verify(dataclasses.replace(p, constraints=(near,)), torque, coast=1.0).constraints[0]
    assert chk.violation > 0 and chk.satisfied


def test_the_richer_model_reads_an_expression_by_state_name(verified, model):
    p, torque, ver = verified
    from armocp.ocp import OcpResult, Status
    res = OcpResult(status=Status.SOLVED, message="", cost=0.0, torque=torque, t=np.array([0.0, DURATION]),
                    x=np.zeros((model.n_states, 2)), stats={}, verification=ver)
    rich = verify_richer(p, res, richer_modes=1, coast=1.0).richer
    q1 = next(c for c in rich.constraints if c.name == "q1")
    traj = rich.trajectory
    inside = traj.t <= DURATION
    assert richer_model(model, 1).n_states == model.n_states + 2
    assert q1.largest == pytest.approx(traj.state("q1")[inside].max(), rel=1e-12)


def test_a_start_mid_manoeuvre_is_where_the_verification_starts(model):
    x0 = model.state(theta=0.2, theta_dot=0.1, q1=1e-4)
    p = RestToRest(model, ANGLE, 2.0, initial_state=x0)
    ver = verify(p, 0.0, coast=1.0)
    np.testing.assert_allclose(ver.trajectory.x[:, 0], x0)
    # coasting at 0.1 rad/s for 2 s from 0.2 rad: the angle error is what is left of the rotation
    assert ver.final_angle_error == pytest.approx(abs(0.2 + 0.1 * 2.0 - ANGLE), abs=2e-3)


def test_on_another_model_the_start_is_read_by_state_name(model):
    x0 = model.state(theta=0.2, q2=1e-4, q1_dot=0.01)
    p = RestToRest(model, ANGLE, 2.0, initial_state=x0, constraints={"tip_deflection": 0.01})
    rich = richer_model(model, 2)
    q = p.on_model(rich)
    assert q.duration == 2.0 and q.model is rich and q.constraints == p.constraints
    for name in rich.state_names:
        want = x0[model.state_names.index(name)] if name in model.state_names else 0.0
        assert q.x0[rich.state_names.index(name)] == want


class _Overshooting:
    """A stand-in method whose torque overshoots the current hub-speed bound by ``over`` of it (``fixed``: of the
    first bound, whatever the bound)."""

    def __init__(self, model, over, fixed=False):
        self.model, self.over, self.fixed, self.calls, self.first = model, over, fixed, [], None
        unit = RestToRest(model, ANGLE, DURATION)
        self.peak_per_rad = max(verify(unit, cycloidal_torque(model, ANGLE, DURATION), coast=0.5).trajectory.hub_speed
                                ) / ANGLE

    def __call__(self, pr, guess):
        from armocp.ocp import OcpResult, Status
        bound = pr.constraints[0].upper
        self.first = self.first or bound
        self.calls.append(bound)
        target = (1 + self.over) * (self.first if self.fixed else bound)
        torque = cycloidal_torque(self.model, target / self.peak_per_rad, DURATION)
        ver = verify(pr, torque, coast=0.5)
        return OcpResult(status=Status.SOLVED, message="optimal solution found", cost=0.0, torque=torque,
                         t=np.array([0.0, DURATION]), x=np.zeros((self.model.n_states, 2)), stats={}, verification=ver)


def test_a_verified_excess_is_solved_again_with_the_bound_tightened(model):
    from armocp.ocp.solve import _tightened
    p = RestToRest(model, ANGLE, DURATION, constraints={"hub_speed": 0.12})
    method = _Overshooting(model, over=4e-3)
    first = method(p, None)
    assert not first.verification.constraints_met
    res = _tightened(p, first, method, lambda r: r, time_left=lambda: 1e9)
    chk = res.verification.constraints[0]
    assert res.status == "solved" and chk.satisfied and chk.upper == 0.12      # measured against the user's bound
    assert len(method.calls) == 2 and method.calls[1] < 0.12
    excess = first.verification.constraints[0].largest - 0.12
    assert res.stats["tightened"] == [("hub_speed", -0.12, pytest.approx(0.12 - 1.5 * excess, rel=1e-12))]


def test_an_excess_that_stays_is_not_called_solved(model):
    from armocp.ocp.solve import TIGHTENINGS, _tightened
    p = RestToRest(model, ANGLE, DURATION, constraints={"hub_speed": 0.12})
    method = _Overshooting(model, over=1e-2, fixed=True)
    res = _tightened(p, method(p, None), method, lambda r: r, time_left=lambda: 1e9)
    assert res.status == "not_converged" and len(method.calls) == 1 + TIGHTENINGS
    assert "hub_speed reaches 0.121" in res.message and "bound 0.12 rad/s" in res.message


def test_a_start_by_a_torque_is_simulated_on_each_model(model):
    """RestToRest(start=(torque, t_s)): the state that torque reaches at t_s, on the design model and, through
    on_model, on the richer one (its extra modes where the torque left them, not at rest)."""
    from armocp import simulate
    from armocp.ocp import start_state
    torque = cycloidal_torque(model, ANGLE, 5.0)
    p = RestToRest(model, ANGLE, 2.5, start=(torque, 2.5))
    ref = simulate(model, torque, 2.5, rtol=1e-10, atol=1e-13).x[:, -1]
    np.testing.assert_allclose(p.x0, ref, rtol=1e-6, atol=2e-9)       # two integrations at rtol 1e-10
    assert p.initial_torque[0] == pytest.approx(float(torque(2.5)), abs=1e-12)
    h = 1e-5
    assert p.initial_torque[1] == pytest.approx(float(torque(2.5 + h) - torque(2.5 - h)) / (2 * h), rel=1e-6)
    rich = richer_model(model, 2)
    q = p.on_model(rich)
    x_rich, _, _ = start_state(rich, torque, 2.5)
    np.testing.assert_array_equal(q.x0, x_rich)
    assert abs(q.x0[rich.state_names.index("q3")]) > 0       # the added mode moves: not read as zero by name
    with pytest.raises(InvalidArgument, match=r"start=\(1.0,\); allowed: \(a TorqueInput"):
        RestToRest(model, ANGLE, 2.5, start=(1.0,))


@pytest.mark.parametrize("base", ["auto", "flexible"])
def test_a_final_state_moving_the_base_is_refused_where_the_nlp_cannot_impose_it(model, base):
    # 40 x Radau-5 on the paper's base: omega h ~ 50, so the NLP takes the base rigid ("auto") or with its end
    # state free ("flexible"); a final state with the base away from rest would be dropped, so it is refused
    from armocp.ocp import Collocation
    from armocp.ocp.collocation import solve_collocation
    from armocp.ocp.collocation.method import _check_base_end
    from armocp.ocp.collocation.nlp_model import _nlp_model

    end = np.zeros(model.n_states)
    end[model.i_theta] = ANGLE
    end[0] = 1e-6                                    # X at the end: 1 um
    problem = RestToRest(model, ANGLE, DURATION, final_state=end)
    with pytest.raises(InvalidArgument, match=r"final_state has the base away from rest \(X=1e-06\).*allowed: the "
                                              r"base at rest"):
        solve_collocation(problem, Collocation(40, 5), base=base)
    end[0] = 0.0                                     # at rest: nothing to drop
    at_rest = RestToRest(model, ANGLE, DURATION, final_state=end)
    nlp_model, note, free = _nlp_model(model, DURATION, intervals=40, base=base)
    assert nlp_model.rigid_base or free
    _check_base_end(at_rest, Collocation(40, 5), nlp_model, note, free, base)
