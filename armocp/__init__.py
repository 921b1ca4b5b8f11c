"""armocp: optimal control of flexible rotating arms (CasADi model, simulation, analysis).

The public names below are imported on first use (PEP 562), so ``import armocp`` and the ``armocp``
command start without loading CasADi, SciPy and python-control until something needs them (the
command line checks its arguments and output directory first). Each name and the module it comes
from are listed once, in ``_EXPORTS``; the imports under ``TYPE_CHECKING`` say the same to
type checkers and editors.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__ as __version__

if TYPE_CHECKING:  # pragma: no cover
    from .closed_loop import ClosedLoopComparison as ClosedLoopComparison
    from .closed_loop import ClosedLoopMetrics as ClosedLoopMetrics
    from .closed_loop import ClosedLoopRun as ClosedLoopRun
    from .closed_loop import LoopAnalysis as LoopAnalysis
    from .closed_loop import PDController as PDController
    from .closed_loop import TrackingController as TrackingController
    from .closed_loop import closed_loop_metrics as closed_loop_metrics
    from .closed_loop import compare_closed_loop as compare_closed_loop
    from .closed_loop import design_tracking_controller as design_tracking_controller
    from .closed_loop import loop_analysis as loop_analysis
    from .closed_loop import pd_hub_controller as pd_hub_controller
    from .closed_loop import simulate_adaptive_loop as simulate_adaptive_loop
    from .closed_loop import simulate_closed_loop as simulate_closed_loop
    from .closed_loop import torque_pulse as torque_pulse
    from .identification import IdentificationResult as IdentificationResult
    from .identification import Recording as Recording
    from .identification import identify as identify
    from .identification import read_recording as read_recording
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
    from .signals import oscillation_frequency as oscillation_frequency
    from .signals import residual_amplitude as residual_amplitude
    from .simulation import IntegrationError as IntegrationError
    from .simulation import simulate as simulate
    from .sweep import SweepResult as SweepResult
    from .sweep import sweep as sweep
    from .terms import compare_formulations as compare_formulations
    from .trajectory import Trajectory as Trajectory

#: public name -> the submodule that defines it
_EXPORTS: dict[str, str] = {
    "IdentificationResult": "identification",
    "Recording": "identification",
    "identify": "identification",
    "read_recording": "identification",
    "ClosedLoopComparison": "closed_loop",
    "ClosedLoopMetrics": "closed_loop",
    "ClosedLoopRun": "closed_loop",
    "LoopAnalysis": "closed_loop",
    "PDController": "closed_loop",
    "TrackingController": "closed_loop",
    "closed_loop_metrics": "closed_loop",
    "compare_closed_loop": "closed_loop",
    "design_tracking_controller": "closed_loop",
    "loop_analysis": "closed_loop",
    "pd_hub_controller": "closed_loop",
    "simulate_adaptive_loop": "closed_loop",
    "simulate_closed_loop": "closed_loop",
    "torque_pulse": "closed_loop",
    "CallableTorque": "inputs",
    "ConstantTorque": "inputs",
    "SinusoidalTorque": "inputs",
    "TabulatedTorque": "inputs",
    "TorqueInput": "inputs",
    "cycloidal_torque": "inputs",
    "campbell": "linear",
    "equilibrium": "linear",
    "floquet": "linear",
    "linearize": "linear",
    "southwell": "linear",
    "stability_map": "linear",
    "ArmModel": "model",
    "cantilever_root": "modes",
    "modal_integrals": "modes",
    "mode_shape": "modes",
    "paper_betas": "modes",
    "ArmParameters": "parameters",
    "manoeuvre_summary": "report",
    "RESIDUAL_DEFINITION": "signals",
    "oscillation_frequency": "signals",
    "residual_amplitude": "signals",
    "IntegrationError": "simulation",
    "Trajectory": "trajectory",
    "simulate": "simulation",
    "SweepResult": "sweeps",
    "sweep": "sweeps",
    "compare_formulations": "terms",
}

#: the subpackages and modules reachable as attributes (``armocp.ocp`` after ``import armocp``)
_SUBMODULES = frozenset({"cli", "closed_loop", "errors", "identification", "inputs", "linear", "model", "modes",
                         "numpy_rhs", "ocp", "parameters", "plotting", "problems", "report", "shaping", "signals",
                         "simulation", "sweeps", "tasks", "terms", "trajectory"})

__all__ = [*_EXPORTS, "__version__"]



def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value              # later look-ups are ordinary attribute access
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'armocp' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS, *_SUBMODULES})

