"""armocp.parametric: the model with its parameters as inputs, against ArmModel at the same values."""

from __future__ import annotations

import math

import numpy as np
import pytest

import armocp
from armocp.errors import InvalidArgument
from armocp.parametric import PARAMETRIC_NAMES, ParametricArm

# (name, the model's extra parameters, two values)
CASES = [
    ("rigidity", {}, (0.8, 1.3)),
    ("mass_per_length", {}, (0.7, 1.4)),
    ("tip_mass", {}, (0.0, 9.0)),
    ("tip_inertia", {"tip_mass": 2.0}, (0.0, 0.4)),
    ("damping_ratio", {"damping_ratio": 0.01}, (0.0, 0.05)),
    ("base_stiffness", {}, (0.3, 2.5)),
    ("base_stiffness_x", {}, (1e6, 5e7)),
    ("base_stiffness_y", {}, (2e6, 8e7)),
]


def _compare(fam: ParametricArm, values: list[float], rtol: float) -> None:
    model = fam.model_at(values)
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = 0.01 * rng.normal(size=fam.n_states)
        T = 10.0 * rng.normal()
        pairs = [(fam.ode(x, T, values), model.ode(x, T)), (fam.outputs(x, values), model.outputs(x)),
                 (fam.energy(x, values), model.energy(x))]
        for a, b in pairs:
            a, b = np.array(a).ravel(), np.array(b).ravel()
            assert np.max(np.abs(a - b)) <= rtol * np.max(np.abs(b))
    for a, b in zip(fam.linear(values), model.linear_matrices()):
        a, b = np.array(a), np.asarray(b)
        assert np.max(np.abs(a - b)) <= rtol * max(np.max(np.abs(b)), 1e-300)


def test_every_name_is_covered() -> None:
    assert {c[0] for c in CASES} == set(PARAMETRIC_NAMES)


@pytest.mark.parametrize("name, extra, values", CASES, ids=[c[0] for c in CASES])
def test_equals_the_model_at_each_value(name: str, extra: dict, values: tuple[float, float]) -> None:
    """ode, outputs, energy and the linearisation at rest equal ArmModel's (same mode shapes) to rounding."""
    model = armocp.ArmModel(armocp.ArmParameters.paper(**extra), modes=(1, 2, 3), basis="clamped_free")
    fam = ParametricArm(model, (name,))
    assert fam.names == (name,) and fam.nominal.shape == (1,)
    for v in values:
        _compare(fam, [v], 1e-12)


def test_several_at_once_in_the_payload_basis_and_on_one_mode() -> None:
    """Several parameters together, in a payload's own modes (the payload fixed), and on the one-mode model's
    monomial form (another expression of the same span integrals: to 1e-11)."""
    p = armocp.ArmParameters.paper(tip_mass=3.0, tip_inertia=0.2, damping_ratio=0.02)
    fam = ParametricArm(armocp.ArmModel(p, modes=(1, 2, 3)), ("rigidity", "damping_ratio", "base_stiffness"))
    assert fam.model.basis == "payload"
    _compare(fam, [1.15, 0.04, 0.6], 1e-12)
    one = ParametricArm(armocp.ArmModel(armocp.ArmParameters.paper(), modes=(1,)), ("tip_mass", "rigidity"))
    _compare(one, [5.0, 0.85], 1e-11)
    assert np.array_equal(one.values({"rigidity": 0.9}), [0.0, 0.9])


def test_the_payloads_own_modes_at_each_value() -> None:
    """basis='payload': at each value the payload's own modes (as ArmModel's basis 'auto' takes them), the mode
    tables the input b; equal to ArmModel there, damped too (the damping's clamped frequencies with EI and the mass
    per length off the model's as well), and its integrator equal to armocp.simulate."""
    p = armocp.ArmParameters.paper(damping_ratio=0.02, tip_mass=2.0, tip_inertia=0.1)
    fam = ParametricArm(armocp.ArmModel(p, modes=(1, 2, 3)), ("tip_mass", "tip_inertia", "damping_ratio", "rigidity",
                                                              "mass_per_length"), basis="payload")
    rng = np.random.default_rng(3)
    for values in ([0.0, 0.0, 0.0, 1.0, 1.0], [9.0, 0.3, 0.05, 0.8, 1.2]):
        model, b = fam.model_at(values), fam.basis_at(values)
        assert model.basis == ("payload" if values[0] else "clamped_free") and b.size == fam.n_b
        x = 0.01 * rng.normal(size=fam.n_states)
        for a, ref in [(fam.ode(x, 4.0, values, b), model.ode(x, 4.0)), (fam.outputs(x, values, b), model.outputs(x)),
                       (fam.energy(x, values, b), model.energy(x))]:
            a, ref = np.array(a).ravel(), np.array(ref).ravel()
            assert np.max(np.abs(a - ref)) <= 1e-12 * np.max(np.abs(ref))
        for a, ref in zip(fam.linear_matrices(values), model.linear_matrices()):
            assert np.max(np.abs(a - ref)) <= 1e-12 * np.max(np.abs(ref))
        assert np.array_equal(fam.tip_values(values), model.tip_values)
    torque = armocp.cycloidal_torque(model, angle=0.3, duration=1.0)
    end = fam.simulate(values, torque, 1.0, rtol=1e-10, atol=1e-13)[:, -1]
    ref = armocp.simulate(model, torque, 1.0, t_eval=np.array([0.0, 1.0]), rtol=1e-10, atol=1e-13).x[:, -1]
    assert np.max(np.abs(end - ref)) <= 1e-7 * np.max(np.abs(ref))


def test_energy_is_kept_without_torque_and_damping() -> None:
    """T = 0, no damping: the energy of a free vibration stays constant (at values off the model's), and the
    family's integrator agrees with armocp.simulate on the same model."""
    model = armocp.ArmModel(armocp.ArmParameters.paper(), modes=(1, 2))
    fam = ParametricArm(model, ("rigidity", "tip_mass"))
    values = [0.85, 6.0]
    x0 = model.state(q1=0.01, q2=-0.002, theta_dot=0.3)
    t = np.linspace(0.0, 2.0, 21)
    xs = fam.simulate(values, 0.0, 2.0, t_eval=t, x0=x0, rtol=1e-11, atol=1e-13)
    energy = np.array([float(fam.energy(xs[:, k], values)) for k in range(t.size)])
    assert np.max(np.abs(energy - energy[0])) <= 1e-7 * energy[0]
    ref = armocp.simulate(fam.model_at(values), 0.0, 2.0, t_eval=t, x0=x0, rtol=1e-11, atol=1e-13).x
    assert np.max(np.abs(xs - ref)) <= 1e-7 * np.max(np.abs(ref))


@pytest.mark.parametrize("names, extra, match", [
    (("stiffness",), {}, "'stiffness'"),
    (("rigidity", "rigidity"), {}, "repeats"),
    ((), {}, "no parameter"),
    ("rigidity", {}, "not a sequence"),
    (("base_stiffness",), {"S1": math.inf, "S2": math.inf}, "rigid"),
    (("base_stiffness", "base_stiffness_x"), {}, "not both"),
    (("tip_mass",), {"damping_ratio": 0.01}, "damping_ratio=0.01"),
])
def test_bad_names(names: object, extra: dict, match: str) -> None:
    model = armocp.ArmModel(armocp.ArmParameters.paper(**extra), modes=(1,))
    with pytest.raises(InvalidArgument, match=match):
        ParametricArm(model, names)


@pytest.mark.parametrize("values, match", [
    ([1.0], "1 entries; allowed: 2"),
    ([1.0, -1.0], "tip_mass"),
    ([0.0, 1.0], "rigidity"),
    ({"damping": 0.1}, "'damping'"),
    ("x", "not an array"),
])
def test_bad_values(values: object, match: str) -> None:
    fam = ParametricArm(armocp.ArmModel(armocp.ArmParameters.paper(), modes=(1,)), ("rigidity", "tip_mass"))
    with pytest.raises(InvalidArgument, match=match):
        fam.model_at(values)


def test_bad_basis() -> None:
    cantilever = armocp.ArmModel(armocp.ArmParameters.paper(tip_mass=2.0), modes=(1,), basis="clamped_free")
    with pytest.raises(InvalidArgument, match="basis='payload' on a model with basis='clamped_free'"):
        ParametricArm(cantilever, ("tip_mass",), basis="payload")
    with pytest.raises(InvalidArgument, match="basis"):
        ParametricArm(cantilever, ("tip_mass",), basis="auto")


def test_no_model_in_another_payloads_modes() -> None:
    model = armocp.ArmModel(armocp.ArmParameters.paper(tip_mass=2.0), modes=(1, 2))
    fam = ParametricArm(model, ("tip_mass",))
    assert fam.model_at([2.0]) is model
    with pytest.raises(InvalidArgument, match="basis='payload'"):
        fam.model_at([3.0])
