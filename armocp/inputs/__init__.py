"""Hub torque inputs: callables of time in N m that an integrator can also evaluate in CasADi.

Every input evaluates in numpy (``torque(t)``) and as a CasADi expression of time
(``torque.expression(t)``), and lists its ``breakpoints``: the times where it or its slope jumps.

For the integrator an input is also *piecewise parametric*: on each stretch between two of its
``piece_times`` it is ``piece_expression(t, c)`` with a parameter vector ``c =
piece_parameters(t0, t1)`` that is constant on the stretch (a polynomial piece's coefficients, a
sinusoid's on/off switch). :func:`armocp.simulate` builds one integrator for the whole run whose
piecewise-constant input is that vector: it stops exactly at every change (and, where the torque
itself jumps, restarts there), so jumps are integrated across exactly instead of being smeared by
the adaptive step, and the expression stays O(1) in the number of pieces.
"""

from __future__ import annotations

from .analytic import ConstantTorque, SinusoidalTorque, cycloidal_torque
from .base import TorqueInput
from .piecewise import PiecewisePolynomialTorque, PiecewiseQuadraticTorque, TabulatedTorque
from .user_function import CallableTorque, as_torque

__all__ = ["TorqueInput", "SinusoidalTorque", "PiecewisePolynomialTorque", "PiecewiseQuadraticTorque", "TabulatedTorque",
           "CallableTorque", "ConstantTorque", "cycloidal_torque", "as_torque"]
