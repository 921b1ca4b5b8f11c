import math

import numpy as np
import pytest
from conftest import read_table

from armocp import ArmParameters

FIELDS = ["length", "flexural_rigidity", "mass_per_length", "hub_radius", "hub_mass", "setting_angle",
          "S1", "S2", "damping_ratio"]


def table1():
    return {r["symbol"]: float(r["value"]) for r in read_table("paper_table1.csv")}


def test_paper_is_table1():
    t = table1()
    p = ArmParameters.paper()
    assert (p.length, p.flexural_rigidity, p.mass_per_length, p.hub_radius, p.hub_mass) == (
        t["l"], t["EI"], t["rho*A"], t["R_H"], t["m_H"])
    assert (p.setting_angle, p.S1, p.S2) == (0.0, 1e6, 1e6)


def test_derived_groups():
    p = ArmParameters.paper()
    mb = 4.0125 * 3.0
    assert p.arm_mass == pytest.approx(mb, rel=1e-15)
    assert p.beta == pytest.approx(math.sqrt(756.0 / (mb * 27.0)), rel=1e-15)
    assert p.C == pytest.approx(0.2 / 3.0, rel=1e-15)
    assert p.mu == pytest.approx(50.0 / mb, rel=1e-15)
    assert p.K_X == pytest.approx(1e6 * 756.0 / 27.0, rel=1e-15)
    C0 = p.C + 1 / 3 + p.C**2 * (1 + p.mu / 2)          # the paper's C_0
    assert p.rigid_inertia == pytest.approx(mb * 9.0 * C0, rel=1e-14)


def test_from_stiffness_round_trip():
    p = ArmParameters.paper(S1=100.0)
    q = ArmParameters.from_stiffness(length=3.0, flexural_rigidity=756.0, mass_per_length=4.0125,
                                     hub_radius=0.2, hub_mass=50.0, K_X=p.K_X, K_Y=p.K_Y)
    assert q.S1 == pytest.approx(100.0, rel=1e-14) and q.S2 == pytest.approx(1e6, rel=1e-14)
    r = ArmParameters.from_stiffness(length=3.0, flexural_rigidity=756.0, mass_per_length=4.0125,
                                     hub_radius=0.2, hub_mass=50.0, K_X=math.inf, K_Y=math.inf)
    assert r.rigid_base


def test_overrides_and_frozen():
    p = ArmParameters.paper(setting_angle=math.pi / 4, S1=math.inf, S2=math.inf)
    assert p.rigid_base and p.setting_angle == math.pi / 4
    with pytest.raises(AttributeError):
        p.length = 2.0
    with pytest.raises(ValueError, match="unknown ArmParameters field"):
        ArmParameters.paper(lenght=3.0)


BAD = [(f, v) for f in ["length", "flexural_rigidity", "mass_per_length"] for v in (0.0, -1.0, math.nan, math.inf)]
BAD += [(f, v) for f in ["hub_radius", "hub_mass"] for v in (-0.1, math.nan, math.inf)]
BAD += [("setting_angle", v) for v in (-0.01, math.pi / 2 + 1e-9, math.nan, math.inf)]
BAD += [(f, v) for f in ["S1", "S2"] for v in (0.0, -5.0, math.nan)]
BAD += [("damping_ratio", v) for v in (-0.1, 1.0, math.nan)]
BAD += [(f, "3") for f in FIELDS] + [("length", True)]


@pytest.mark.parametrize("field,value", BAD)
def test_bad_values_name_field_value_and_range(field, value):
    with pytest.raises(ValueError) as err:
        ArmParameters.paper(**{field: value})
    text = str(err.value)
    assert field in text and repr(float(value) if not isinstance(value, (str, bool)) else value) in text
    assert "allowed" in text


def test_half_rigid_base_rejected():
    with pytest.raises(ValueError, match="rigid base needs both"):
        ArmParameters.paper(S1=math.inf)


def test_damping_and_angle_limits_accepted():
    p = ArmParameters.paper(setting_angle=math.pi / 2, damping_ratio=0.05)
    assert p.setting_angle == math.pi / 2
    assert np.isfinite(p.beta)
