"""How the default weights of ``design_tracking_controller`` were chosen: a random search on the linear loop.

Design model: modes 1-3 of Table 1 (S1 = S2 = 1e6) and the optimal torque on it (22.5 deg in 5 s). Each
candidate set of weights is designed (``design_tracking_controller`` at 5 ms, the default sensors and noise)
and scored on the zero-order-hold linearisations (free hub, at rest) of four true plants, modes 1-5: Table 1,
EI x 0.8, EI x 1.2, and EI x 0.8 with the base half as stiff. A candidate is kept only if the loop is stable on
all four with the controller's gain scaled by 0.7, 1 and 1.4 (3 dB either way) and, unless
``--no-decay-bound``, if every closed-loop pole below 40 rad/s decays at 1/s or faster. Its score is the worst,
over the three plants with model error, of

    (largest |tip| over [6, 8] s under the feedforward alone) / (the same with feedback + 3 x the tip's RMS
    due to sensor noise, from the discrete Lyapunov equation)

simulated on the linear plants (the loop implementation agrees with this linear loop to 4.5e-9 m on the tip;
the nonlinear figures are in docs/guide/closed_loop.md). The search perturbs the best set so far (log-normal steps,
``numpy.random.default_rng(seed)``). The acceptance case's plant is one of the four, so these weights are
tuned for this family of model errors, not for any other.

The defaults of ``design_tracking_controller`` came from several chained runs of this search (each started
from the best of the one before, seeds 5-12, a few hundred candidates each; the first from Bryson's rule with
tip 2 mm, hub 1 mrad, 10 N m, which is not robustly stable and scores 0), ``DAMPING_FIRST`` from runs with
``--no-decay-bound``; a single run from ``START`` need not reach them.

Run: ``python benchmarks/closed_loop_tuning.py [iterations] [seed] [--no-decay-bound]`` (about 0.5 s per candidate).
"""

from __future__ import annotations

import math
import sys

import control
import numpy as np
import scipy.linalg

import armocp
from armocp.closed_loop import design_tracking_controller
from armocp.closed_loop.controller import _decoupled_states
from armocp.linear import linearize
from armocp.ocp import RestToRest, solve_rest_to_rest

TS, T_END, T_FINAL = 0.005, 5.0, 8.0
START = dict(tip_error=2e-3, angle_error=1e-3, tip_rate_error=None, torque_weight=10.0, rolloff=20.0,
             state_noise=1e-4, torque_noise=0.1, decay_rate=0.0)


def discrete_plant(params: armocp.ArmParameters, modes: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """(A, B, C) of the ZOH plant with outputs hub_angle, root_moment, tip_deflection; decoupled states dropped."""
    s = linearize(armocp.ArmModel(params, modes), 0.0, hub="free")
    labels = list(s.output_labels)
    C = np.vstack([s.C[labels.index(n)] for n in ("hub_angle", "root_moment", "tip_deflection")])
    keep = ~_decoupled_states(s.A, s.B, C)
    d = control.c2d(control.ss(s.A[np.ix_(keep, keep)], s.B[keep], C[:, keep], np.zeros((3, 1))), TS)
    return np.asarray(d.A), np.asarray(d.B)[:, 0], np.asarray(d.C)


class Scorer:
    """The linear plants, the feedforward and the reference, built once."""

    def __init__(self) -> None:
        p = armocp.ArmParameters.paper()
        self.design = armocp.ArmModel(p, (1, 2, 3))
        sol = solve_rest_to_rest(RestToRest(self.design, math.radians(22.5), T_END))
        self.t = np.arange(int(round(T_FINAL / TS)) + 1) * TS
        self.uff = sol.torque(self.t)
        self.plants = {"nominal": discrete_plant(p, (1, 2, 3, 4, 5)),
                       "EI x 0.8": discrete_plant(p.with_rigidity_error(0.8), (1, 2, 3, 4, 5)),
                       "EI x 1.2": discrete_plant(p.with_rigidity_error(1.2), (1, 2, 3, 4, 5)),
                       "EI x 0.8, K x 0.5": discrete_plant(
                           p.with_rigidity_error(0.8).replace(S1=0.5 * p.S1 / 0.8, S2=0.5 * p.S2 / 0.8), (1, 2, 3, 4, 5))}
        self.ref = self._open_loop(*discrete_plant(p, (1, 2, 3)))[1]
        self.window = self.t >= T_END + 1.0 - 1e-9
        self.ff = {k: np.abs(self._open_loop(*v)[0][self.window]).max() for k, v in self.plants.items()}

    def _open_loop(self, A, B, C):
        x, tip, y = np.zeros(A.shape[0]), np.zeros(self.t.size), np.zeros((self.t.size, 2))
        for k in range(self.t.size):
            out = C @ x
            tip[k], y[k] = out[2], out[:2]
            x = A @ x + B * self.uff[k]
        return tip, y

    def _closed(self, ctrl, A, B, C, gain=1.0):
        cs = ctrl.controller_system()
        rows = [("hub_angle", "root_moment").index(s) for s in ctrl.sensors]
        Cp = C[rows]
        return (np.block([[A + gain * np.outer(B, cs.D @ Cp), gain * np.outer(B, cs.C)], [cs.B @ Cp, cs.A]]),
                np.vstack([np.outer(B, cs.D), cs.B]), cs, rows)

    def _tip(self, cs, rows, A, B, C, bound: float = 10.0) -> np.ndarray:
        """The tip under the feedforward plus the controller ``cs`` (torque saturated at ``bound``), no noise."""
        x, z, tip = np.zeros(A.shape[0]), np.zeros(cs.A.shape[0]), np.zeros(self.t.size)
        for k in range(self.t.size):
            out = C @ x
            tip[k] = out[2]
            dy = (out[:2] - self.ref[k])[rows]
            u = float((cs.C @ z + cs.D @ dy)[0])
            z = cs.A @ z + cs.B @ dy
            x = A @ x + B * min(max(self.uff[k] + u, -bound), bound)
        return tip

    def score(self, weights: dict, decay_bound: bool = True) -> tuple[float, dict]:
        """The worst ratio over the plants with model error (0 if not robustly stable), and each plant's."""
        ctrl = design_tracking_controller(self.design, sample_time=TS, **weights)
        for A, B, C in self.plants.values():
            for g in (0.7, 1.0, 1.4):
                z = np.linalg.eigvals(self._closed(ctrl, A, B, C, g)[0])
                if np.abs(z).max() >= 1 - 1e-9:
                    return 0.0, {}
                s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / TS
                if decay_bound and g == 1.0 and (-s.real[np.abs(s) < 40.0]).min() < 1.0:
                    return 0.0, {}
        ratios = {}
        for name, (A, B, C) in self.plants.items():
            Acl, Bv, cs, rows = self._closed(ctrl, A, B, C)
            S = scipy.linalg.solve_discrete_lyapunov(Acl, Bv @ np.diag(np.square(ctrl.noise_std)) @ Bv.T)
            n = A.shape[0]
            noise = math.sqrt(float(C[2] @ S[:n, :n] @ C[2]))
            tip = self._tip(cs, rows, A, B, C)
            ratios[name] = self.ff[name] / (np.abs(tip[self.window]).max() + 3 * noise)
        return min(v for k, v in ratios.items() if k != "nominal"), ratios


def main(iterations: int = 200, seed: int = 0, decay_bound: bool = True) -> None:
    scorer = Scorer()
    rng = np.random.default_rng(seed)
    best = dict(START)
    best_score, _ = scorer.score(best, decay_bound)
    print(f"start {best_score:.2f}")
    for i in range(iterations):
        step = 0.35 if i < iterations // 2 else 0.15
        trial = {}
        for k, v in best.items():
            if k == "decay_rate":
                trial[k] = max(0.0, v + rng.normal(0.0, 0.4))
            elif v is None:
                trial[k] = None if rng.random() < 0.5 else 10 ** rng.uniform(-2.5, -1.0)
            else:
                trial[k] = v * 10 ** rng.normal(0.0, step)
        try:
            score, ratios = scorer.score(trial, decay_bound)
        except (ValueError, np.linalg.LinAlgError, control.ControlArgument):
            continue
        if score > best_score:
            best, best_score = trial, score
            print(f"{score:.2f}", {k: None if v is None else float(f"{v:.4g}") for k, v in trial.items()},
                  {k: round(float(v), 1) for k, v in ratios.items()}, flush=True)
    print("best", best_score, best)


if __name__ == "__main__":
    numbers = [int(a) for a in sys.argv[1:] if not a.startswith("--")][:2]
    main(*numbers, decay_bound="--no-decay-bound" not in sys.argv[1:])
