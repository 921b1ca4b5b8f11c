"""A validated problem: what :func:`armocp.problems.load_problem` returns and a task runs."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..inputs import TorqueInput
from ..model import ArmModel
from ..parameters import ArmParameters

__all__ = ["Problem"]


@dataclasses.dataclass(frozen=True)
class Problem:
    """A validated problem: everything needed to run it.

    ``options`` holds the task's own validated options (for the OCP tasks a
    :class:`~armocp.ocp.Collocation` under ``"method"`` and :class:`~armocp.ocp.SolverOptions`
    under ``"solver"``; for a sweep the validated case problems under ``"cases"``).

    Built by :func:`parse_problem` and :func:`load_problem`, which validate every value; the
    constructor itself checks nothing.

    Attributes
    ----------
    name : str
        ``[problem] name`` (default: the file's stem).
    description : str
        ``[problem] description``.
    task : str
        ``"simulate"``, ``"rest_to_rest"``, ``"minimum_time"``, ``"campbell"``, ``"floquet"`` or ``"sweep"``.
    params : ArmParameters
        From ``[parameters]``.
    modes : tuple of int
        ``[model] modes``.
    formulation : str
        ``[model] formulation``: ``"derived"`` or ``"paper"``.
    nodes : int or None
        ``[model] nodes`` (None: the model's default).
    basis : str
        ``[model] basis`` (``"auto"``, ``"clamped_free"`` or ``"payload"``; see :class:`ArmModel`).
    torque : TorqueInput or None
        The ``[torque]`` of a simulate task [N m] (None for the other tasks).
    manoeuvre_end : float
        End of the simulate task's manoeuvre [s] (0 for the other tasks and a zero constant torque; inf for a
        constant torque that is not zero, which has no "after the manoeuvre").
    t_final : float
        ``[simulate] t_final`` [s] (0 for the other tasks).
    rtol, atol : float
        ``[simulate]`` integrator tolerances.
    method : str
        ``[simulate]`` integrator (see :data:`armocp.simulation.METHODS`).
    samples_per_second : float
        ``[simulate]`` output rate [1/s].
    initial : dict of str to float
        ``[simulate] initial``: state name -> initial value (in the state's unit).
    outputs : dict of str to bool
        ``[output]``: which of ``plots``, ``csv``, ``npz`` to write.
    source : str
        Where the problem came from (the file, or e.g. ``"s.toml (sweep case 0: ocp.duration = 4.0)"``),
        as error messages name it.
    options : dict
        The task's own validated options (see above).
    jacobian : str
        ``[simulate]`` Newton Jacobian of the integrator (see :data:`armocp.simulation.JACOBIANS`).
    """

    name: str
    description: str
    task: str
    params: ArmParameters
    modes: tuple[int, ...]
    formulation: str
    nodes: int | None
    basis: str
    torque: TorqueInput | None
    manoeuvre_end: float
    t_final: float
    rtol: float
    atol: float
    method: str
    samples_per_second: float
    initial: dict[str, float]
    outputs: dict[str, bool]
    source: str
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    jacobian: str = "auto"
    #: the model built while validating, kept for the run (not pickled: a process-pool worker builds its own)
    _built: dict[str, ArmModel] = dataclasses.field(default_factory=dict, init=False, repr=False, compare=False)

    def model(self) -> ArmModel:
        """The problem's model (built once, when the problem was validated).

        Returns
        -------
        ArmModel
        """
        if "model" not in self._built:
            self._built["model"] = ArmModel(self.params, self.modes, self.formulation, nodes=self.nodes, basis=self.basis)
        return self._built["model"]

    def t_eval(self) -> np.ndarray:
        """The output times of a simulate task [s], ``samples_per_second`` apart (at least 201).

        Returns
        -------
        ndarray, shape (n,)
        """
        n = max(201, int(round(self.samples_per_second * self.t_final)) + 1)
        return np.linspace(0.0, self.t_final, n)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_built"] = {}                  # CasADi expressions do not pickle; the model is rebuilt on demand
        return state
