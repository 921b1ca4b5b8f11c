"""Which model the NLP carries: how a compliant base enters the transcription, and what the mesh must resolve."""

from __future__ import annotations

import math

import numpy as np

from ...model import ArmModel
from ..problem import RestToRest


def _rigid_twin(model: ArmModel) -> ArmModel:
    """The same arm on a rigid base (cached on the model)."""
    if model.rigid_base:
        return model
    return model.cached("ocp.rigid_twin", lambda: ArmModel(
        model.params.replace(S1=math.inf, S2=math.inf), model.modes, model.formulation, nodes=model.nodes,
        basis=model.basis, span_integrals=model.span_integrals, equations=model.equations))


#: how a compliant base may enter the NLP (see _nlp_model)
BASES = ("auto", "flexible", "rigid")

#: a base mode with omega h above this is not resolved by the mesh (see _nlp_model)
UNRESOLVED_OMEGA_H = 10.0
#: the base's end conditions are imposed only where the scheme carries the base mode over the manoeuvre:
#: N |R(i omega h) - exp(i omega h)| at most this (see :func:`_base_carried`; measured: kept up to 3.6 they converge in
#: 5-14 iterations and leave less than the free end, at 22.9 in 33, at 36.9 and above they creep or stall)
BASE_TRANSITION_ERROR = 10.0


def _base_carried(omega_h: float, intervals: int, degree: int, scheme: str) -> tuple[bool, float]:
    """Whether the mesh carries the base mode over the manoeuvre, and the error of its transition over it.

    One interval of the scheme maps a mode y' = i omega y by R(i omega h) (its stability function), the exact
    flow by exp(i omega h); over the N intervals the discrete mode's state departs from the real one by at most
    N |R - exp(i omega h)| of its amplitude (a bound: with |R| <= 1 the departure itself never exceeds 2). Up to
    BASE_TRANSITION_ERROR (10) an end condition on the base converges and brings the real base nearer rest than a
    free end (measured, one mode, S = 1e5, Radau-5, 22.5 deg in 5 s: 300 intervals, bound 0.15, 5.7e-11 m at the
    tip kept against 2.5e-9 m free, 5 iterations against 3; 200 intervals, bound 3.6, 6.0e-10 against 1.1e-9 m,
    14 against 3). Far above it the scheme damps the mode (Radau-5 at omega h = 6.3 by 5 % a step, bound 36.9 over
    532 intervals) and the end condition constrains the scheme's own ringing of the last intervals, which the
    jerk there must cancel: IPOPT creeps (150 intervals, bound 22.9: 33 iterations; the eight-mode mesh: 16
    within 200 s; 110 intervals, bound 81.5: 500), so the end state is left free."""
    from .transcription import _lagrange_tables

    _, C, D, _ = _lagrange_tables(degree, scheme)
    z = 1j * omega_h
    # collocation of y' = z y / h on [0, 1] from y_0 = 1: sum_j C[j, r] y_j = z y_r, r = 1..d; R = sum_j D[j] y_j
    A = C[1:, 1:].T.astype(complex) - z * np.eye(degree)
    y = np.linalg.solve(A, -C[0, 1:].astype(complex))
    R = D[0] + D[1:] @ y
    error = intervals * abs(R - np.exp(z))
    return bool(error <= BASE_TRANSITION_ERROR), float(error)


def _nlp_model(model: ArmModel, duration: float, *, intervals: int, base: str = "auto", degree: int = 5,
               scheme: str = "radau") -> tuple[ArmModel, str, bool]:
    """The model the NLP is built on, a note on how the base is treated, and whether the base's end state is free.

    Base modes far above what the mesh resolves (omega h > 10; with S = 1e6 they sit near
    700 rad/s) cannot be carried by the mesh. By default ("auto") the transcription then uses the
    rigid base; the verification always re-simulates the full model, so what the base does is
    measured (with S = 1e6 it leaves ~1e-7 m at the tip: the compliance detunes the arm's mode).
    ``base="flexible"`` keeps the compliant base: the L-stable Radau scheme damps the unresolved
    base modes, so what the mesh carries is the base's quasi-static response, and an end
    condition on it would only repeat the arm's rest conditions in ill-conditioned form (IPOPT
    stalls in restoration, measured); the base's end state is then left free, and the residual
    falls to a few nm at 60 x Radau-5 (measured; the Legendre scheme, A- but not L-stable, converged
    too: 60 x Legendre-5, 2 iterations, 0.22 nm verified). With one direction resolved (e.g. S1 = 100,
    S2 = 1e6) the full model is used with its end conditions (IPOPT converges in 5-6 iterations).
    A base within UNRESOLVED_OMEGA_H is in the NLP ("auto" or "flexible"), and its end conditions are kept only
    where the scheme carries its mode over the manoeuvre (:func:`_base_carried`, ``degree`` and ``scheme`` the
    mesh's); the paper's base on a mesh resolving eight modes (532 x Radau-5, omega h = 6.3) is in the NLP with
    its end state free.
    """
    if model.rigid_base:
        return model, "rigid", False
    p = model.params
    omega = math.sqrt(min(p.K_X, p.K_Y) / (p.arm_mass + p.hub_mass))      # the softest direction decides
    wh = omega * duration / intervals
    resolved = wh <= UNRESOLVED_OMEGA_H
    if resolved and base in ("auto", "flexible"):
        carried, error = _base_carried(wh, intervals, degree, scheme)
        if carried:
            return model, f"flexible (softest base frequency {omega:.4g} rad/s, omega h = {wh:.3g})", False
        return model, (f"flexible (softest base frequency {omega:.4g} rad/s, omega h = {wh:.3g}); the scheme's "
                       f"transition of the base mode over the {intervals} intervals is off the real one's by at most "
                       f"{error:.3g} of its amplitude (> {BASE_TRANSITION_ERROR:g}: the scheme damps it), so the "
                       "base's end state is free"), True
    if base == "flexible":
        return model, (f"flexible in the transcription: base frequency {omega:.4g} rad/s, omega h = {wh:.3g} > "
                       f"{UNRESOLVED_OMEGA_H:g} is not resolved by the mesh, so the base's end state is free"), True
    note = (f"rigid in the transcription: base frequency {omega:.4g} rad/s, omega h = {wh:.3g} > "
            f"{UNRESOLVED_OMEGA_H:g} is not resolved by the mesh; the verification re-simulates the flexible base"
            if base == "auto" else "rigid in the transcription (requested); the verification re-simulates the flexible base")
    return _rigid_twin(model), note, False


def _highest_arm_frequency(model: ArmModel) -> float:
    """Largest free-hub arm frequency at rest, rigid base [rad/s] (what the mesh must resolve)."""
    from ...linear import campbell

    return model.cached("ocp.highest_arm_frequency",
                        lambda: float(np.nanmax(campbell(_rigid_twin(model), [0.0], hub="free").frequencies)))


def resolving_intervals(problem: RestToRest, omega_h: float = 8.0) -> int:
    """Intervals for which the arm's highest mode has omega h <= omega_h (IPOPT stalls on unresolved modes).

    Parameters
    ----------
    problem : RestToRest
        The problem (its model and duration).
    omega_h : float
        Largest omega h allowed for the arm's highest free-hub mode.

    Returns
    -------
    int
    """
    return max(2, math.ceil(_highest_arm_frequency(problem.model) * problem.duration / omega_h))
