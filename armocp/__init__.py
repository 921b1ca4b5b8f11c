"""armocp: optimal control of flexible rotating arms (CasADi model, simulation, analysis)."""

from .analysis import oscillation_frequency as oscillation_frequency
from .analysis import residual_amplitude as residual_amplitude
from .inputs import CallableTorque as CallableTorque
from .inputs import ConstantTorque as ConstantTorque
from .inputs import SinusoidalTorque as SinusoidalTorque
from .inputs import TabulatedTorque as TabulatedTorque
from .inputs import TorqueInput as TorqueInput
from .inputs import cycloidal_torque as cycloidal_torque
from .linear import campbell as campbell
from .linear import equilibrium as equilibrium
from .linear import floquet as floquet
from .linear import linearize as linearize
from .linear import southwell as southwell
from .linear import stability_map as stability_map
from .model import ArmModel as ArmModel
from .modes import cantilever_root as cantilever_root
from .modes import modal_integrals as modal_integrals
from .modes import mode_shape as mode_shape
from .modes import paper_betas as paper_betas
from .parameters import ArmParameters as ArmParameters
from .report import manoeuvre_summary as manoeuvre_summary
from .simulate import IntegrationError as IntegrationError
from .simulate import Trajectory as Trajectory
from .simulate import simulate as simulate
from .sweep import SweepResult as SweepResult
from .sweep import sweep as sweep
from .terms import compare_formulations as compare_formulations

__version__ = "0.1.0"
