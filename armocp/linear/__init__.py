"""Linear analysis around steady rotation: python-control state-space models, Campbell diagrams,
stability maps, Southwell coefficients and Floquet analysis of the anisotropic base.

All matrices come from the model's CasADi functions by automatic differentiation.

Rotating frame. With the hub turning at a steady speed Omega, write theta = Omega t + phi and the
base displacement in hub-fixed axes, (X, Y)/l = R(theta) (r, s). Then

    g''_inertial = S(h) h'' + c(h, h'),   S = [[R, R J (r, s)], [0, 1], [0, I]],
    c = R (2 theta' J (r', s') - theta'^2 (r, s)),

and the model's M g'' = f + B T becomes (S^T M S) h'' = S^T (f + B T - M c), an exact change of
variables for any formulation. For a rigid or isotropic base (S1 = S2) the result does not depend
on t: steady rotation is a relative equilibrium and the linearisation is time-invariant. For
S1 != S2 it is periodic in theta and :func:`floquet` applies.

Hub. ``hub="prescribed"``: an ideal drive holds theta' = Omega; the input is the hub angular
acceleration phi'' [rad/s^2] (zero in steady rotation), and phi is not a state.
``hub="free"``: the hub spins without torque at Omega; phi, phi' are states, the input is T [N m].
"""

from .campbell_diagram import CampbellResult as CampbellResult
from .campbell_diagram import campbell as campbell
from .campbell_diagram import southwell as southwell
from .floquet_analysis import FloquetResult as FloquetResult
from .floquet_analysis import FloquetSweep as FloquetSweep
from .floquet_analysis import floquet as floquet
from .floquet_analysis import floquet_sweep as floquet_sweep
from .floquet_analysis import monodromy as monodromy
from .frame import RotatingFrame as RotatingFrame
from .frame import equilibrium as equilibrium
from .lti import linearize as linearize
from .lti import linearize_trajectory as linearize_trajectory
from .lti import state_matrices as state_matrices
from .stability import StabilityMap as StabilityMap
from .stability import stability_map as stability_map

__all__ = ["RotatingFrame", "equilibrium", "linearize", "state_matrices", "linearize_trajectory", "CampbellResult", "campbell",
           "southwell", "StabilityMap", "stability_map", "FloquetResult", "FloquetSweep", "floquet",
           "floquet_sweep", "monodromy"]
