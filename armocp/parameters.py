"""Physical parameters of the hub-arm-base system (SI units, validated)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from . import _validate
from .errors import InvalidArgument

__all__ = ["ArmParameters", "LIMITS", "UNITS"]


def _check(name: str, value: Any, *, low: float, high: float = math.inf,
           low_open: bool = False, allow_inf: bool = False) -> float:
    """``value`` as a float in the allowed range (see :func:`armocp._validate.real`)."""
    return _validate.real(name, value, low=low, high=high, low_open=low_open, allow_inf=allow_inf)


#: The allowed range of every field of :class:`ArmParameters` (keywords of :func:`armocp._validate.real`): the one
#: place the rules are written (problem files derive their ``_deg`` ranges from it).
LIMITS: Mapping[str, Mapping[str, Any]] = MappingProxyType({
    "length": MappingProxyType(dict(low=0.0, low_open=True)),
    "flexural_rigidity": MappingProxyType(dict(low=0.0, low_open=True)),
    "mass_per_length": MappingProxyType(dict(low=0.0, low_open=True)),
    "hub_radius": MappingProxyType(dict(low=0.0)),
    "hub_mass": MappingProxyType(dict(low=0.0)),
    "setting_angle": MappingProxyType(dict(low=0.0, high=math.pi / 2)),
    "S1": MappingProxyType(dict(low=0.0, low_open=True, allow_inf=True)),
    "S2": MappingProxyType(dict(low=0.0, low_open=True, allow_inf=True)),
    "damping_ratio": MappingProxyType(dict(low=0.0, high=0.999999)),
    "tip_mass": MappingProxyType(dict(low=0.0)),
    "tip_inertia": MappingProxyType(dict(low=0.0)),
})

#: The unit of every field of :class:`ArmParameters` ("1": dimensionless), as summaries print them.
UNITS: Mapping[str, str] = MappingProxyType({
    "length": "m", "flexural_rigidity": "N m^2", "mass_per_length": "kg/m", "hub_radius": "m", "hub_mass": "kg",
    "setting_angle": "rad", "S1": "1", "S2": "1", "damping_ratio": "1", "tip_mass": "kg", "tip_inertia": "kg m^2",
})


@dataclasses.dataclass(frozen=True)
class ArmParameters:
    """Parameters of a flexible arm clamped to a rotating hub on a compliant base.

    Parameters
    ----------
    length : float
        Arm length l [m], > 0.
    flexural_rigidity : float
        EI [N m^2], > 0.
    mass_per_length : float
        rho*A [kg/m], > 0.
    hub_radius : float
        R_H [m], >= 0.
    hub_mass : float
        m_H [kg], >= 0 (a uniform disc: polar inertia m_H R_H^2 / 2).
    setting_angle : float
        Psi [rad] in [0, pi/2]; 0 is in-plane (lead-lag), pi/2 is flapwise.
    S1, S2 : float
        Dimensionless base stiffness K_X l^3/EI, K_Y l^3/EI, > 0; ``math.inf`` is a rigid base.
        A rigid base needs both to be infinite.
    damping_ratio : float
        Modal damping ratio zeta of every arm mode, in [0, 1) (default 0: undamped).
    tip_mass : float
        Payload mass m_t [kg] at the tip (xi = 1), >= 0 (default 0: no payload).
    tip_inertia : float
        Payload moment of inertia J_t [kg m^2] about its centre at the tip, >= 0, the same about
        every axis through it (default 0). It turns with the hub and with the slope of the tip.

    Raises
    ------
    InvalidArgument
        A field outside its range (:data:`LIMITS`), or a base rigid in one direction only.

    Examples
    --------
    >>> p = ArmParameters.paper(setting_angle=math.pi / 4)
    >>> round(p.beta, 6)
    1.525144
    """

    length: float
    flexural_rigidity: float
    mass_per_length: float
    hub_radius: float
    hub_mass: float
    setting_angle: float = 0.0
    S1: float = math.inf
    S2: float = math.inf
    damping_ratio: float = 0.0
    tip_mass: float = 0.0
    tip_inertia: float = 0.0

    def __post_init__(self) -> None:
        for name, kw in LIMITS.items():
            object.__setattr__(self, name, _check(name, getattr(self, name), **kw))
        if math.isinf(self.S1) != math.isinf(self.S2):
            raise InvalidArgument(
                f"S1={self.S1!r}, S2={self.S2!r}: a rigid base needs both S1 and S2 = inf; "
                "a base rigid in one direction only is not modelled (use a large finite value, e.g. 1e9)"
            )

    # ----------------------------------------------------------------- constructors
    @classmethod
    def paper(cls, **overrides: float) -> ArmParameters:
        """Table 1 of Hamdan & El-Sinawi with Psi = 0 and S1 = S2 = 1e6; keyword overrides allowed.

        Table 1: l = 3 m, EI = 756 N m^2, rho*A = 4.0125 kg/m, R_H = 0.2 m, m_H = 50 kg.

        Parameters
        ----------
        **overrides : float
            Fields to set to other values, by name (``setting_angle=...``, ``S1=...``: any field of
            :class:`ArmParameters`, in its unit).

        Returns
        -------
        ArmParameters

        Raises
        ------
        InvalidArgument
            An override that is not a field, or a value outside its range.
        """
        values = dict(length=3.0, flexural_rigidity=756.0, mass_per_length=4.0125,
                      hub_radius=0.2, hub_mass=50.0, setting_angle=0.0, S1=1e6, S2=1e6,
                      damping_ratio=0.0, tip_mass=0.0, tip_inertia=0.0)
        unknown = sorted(set(overrides) - set(values))
        if unknown:
            raise InvalidArgument(f"unknown ArmParameters field(s) {unknown}; allowed: {sorted(values)}")
        values.update(overrides)
        return cls(**values)

    @classmethod
    def from_stiffness(cls, *, length: float, flexural_rigidity: float, mass_per_length: float,
                       hub_radius: float, hub_mass: float, K_X: float, K_Y: float,
                       setting_angle: float = 0.0, damping_ratio: float = 0.0, tip_mass: float = 0.0,
                       tip_inertia: float = 0.0) -> ArmParameters:
        """Build from dimensional base stiffness K_X, K_Y [N/m] (``math.inf`` for a rigid base).

        Parameters
        ----------
        length : float
            Arm length l [m], > 0.
        flexural_rigidity : float
            EI [N m^2], > 0.
        mass_per_length : float
            rho*A [kg/m], > 0.
        hub_radius : float
            R_H [m], >= 0.
        hub_mass : float
            m_H [kg], >= 0.
        K_X, K_Y : float
            Base stiffness [N/m], > 0; both ``math.inf`` for a rigid base.
        setting_angle : float
            Psi [rad] in [0, pi/2].
        damping_ratio : float
            Modal damping ratio in [0, 1).
        tip_mass : float
            Payload mass m_t [kg], >= 0.
        tip_inertia : float
            Payload moment of inertia J_t [kg m^2] about its centre, >= 0.

        Returns
        -------
        ArmParameters
            With S1 = K_X l^3 / EI, S2 = K_Y l^3 / EI.

        Raises
        ------
        InvalidArgument
            A value outside its range.
        """
        K_X = _check("K_X", K_X, low=0.0, low_open=True, allow_inf=True)
        K_Y = _check("K_Y", K_Y, low=0.0, low_open=True, allow_inf=True)
        ei = _check("flexural_rigidity", flexural_rigidity, low=0.0, low_open=True)
        ln = _check("length", length, low=0.0, low_open=True)
        return cls(length=ln, flexural_rigidity=ei, mass_per_length=mass_per_length,
                   hub_radius=hub_radius, hub_mass=hub_mass, setting_angle=setting_angle,
                   S1=K_X * ln**3 / ei, S2=K_Y * ln**3 / ei, damping_ratio=damping_ratio, tip_mass=tip_mass,
                   tip_inertia=tip_inertia)

    def replace(self, **changes: float) -> ArmParameters:
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes : float
            New values of fields, by name, in their units.

        Returns
        -------
        ArmParameters

        Raises
        ------
        InvalidArgument
            A new value outside its range.
        TypeError
            A name that is not a field (from :func:`dataclasses.replace`).
        """
        return dataclasses.replace(self, **changes)

    def with_rigidity_error(self, factor: float) -> ArmParameters:
        """EI x ``factor`` at the same *physical* base stiffness K (S = K l^3 / EI scales by 1 / factor).

        The model-error case of a robustness study: the arm is stiffer or softer than designed for,
        the base is not.

        Parameters
        ----------
        factor : float
            EI of the copy over EI of this one, > 0.

        Returns
        -------
        ArmParameters

        Raises
        ------
        InvalidArgument
            ``factor`` is not a finite number > 0.

        Examples
        --------
        >>> p = ArmParameters.paper().with_rigidity_error(1.1)
        >>> round(p.flexural_rigidity, 6), round(p.K_X / ArmParameters.paper().K_X, 12)
        (831.6, 1.0)
        """
        factor = _check("factor", factor, low=0.0, low_open=True)
        return self.replace(flexural_rigidity=self.flexural_rigidity * factor, S1=self.S1 / factor,
                            S2=self.S2 / factor)

    # ----------------------------------------------------------------- derived groups
    @property
    def arm_mass(self) -> float:
        """m_b = rho*A*l [kg]."""
        return self.mass_per_length * self.length

    @property
    def beta(self) -> float:
        """Frequency parameter beta = sqrt(EI / (m_b l^3)) [rad/s]."""
        return math.sqrt(self.flexural_rigidity / (self.arm_mass * self.length**3))

    @property
    def C(self) -> float:
        """Hub radius ratio R_H / l."""
        return self.hub_radius / self.length

    @property
    def mu(self) -> float:
        """Hub-to-arm mass ratio m_H / m_b."""
        return self.hub_mass / self.arm_mass

    @property
    def K_X(self) -> float:
        """Base stiffness K_X = S1 EI / l^3 [N/m]."""
        return self.S1 * self.flexural_rigidity / self.length**3

    @property
    def K_Y(self) -> float:
        """Base stiffness K_Y = S2 EI / l^3 [N/m]."""
        return self.S2 * self.flexural_rigidity / self.length**3

    @property
    def rigid_base(self) -> bool:
        """True when S1 = S2 = inf (the model then has no base coordinates)."""
        return math.isinf(self.S1)

    @property
    def has_payload(self) -> bool:
        """True when a tip mass or a tip inertia is set."""
        return self.tip_mass > 0.0 or self.tip_inertia > 0.0

    @property
    def rigid_inertia(self) -> float:
        """Polar inertia of hub, straight arm and payload about the hub axis [kg m^2].

        m_b l^2 (1/3 + C + C^2) + m_H R_H^2 / 2 = m_b l^2 C_0 with the paper's C_0, plus
        m_t (R_H + l)^2 + J_t for a payload.
        """
        C = self.C
        return (self.arm_mass * self.length**2 * (1.0 / 3.0 + C + C**2) + 0.5 * self.hub_mass * self.hub_radius**2
                + self.tip_mass * (self.hub_radius + self.length) ** 2 + self.tip_inertia)
