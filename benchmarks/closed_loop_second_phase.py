"""What limits the adaptive loop with the default sensors: the noise the hub loop lets through, not the fit.

The acceptance case of benchmarks/closed_loop_adaptive_table.py (design on modes 1-3 of Table 1 with m_t = 0.1 m_b,
its optimal torque and the default controller; true plant modes 1-5, payload 1.5 m_t, EI x 0.8; |T| <= 10 N m;
re-plan at 1.5 s; the default sensors: 1e-6 rad encoder, 1e-3 N m strain gauge). It prints

1. the adaptive loop without sensor noise: what the identification, the re-plan and the feedback leave
   when no noise reaches the loop;
2. on the zero-order-hold linearisations (free hub, at rest; true plant 5 modes, the second phase's controller
   designed on the true payload and EI with 3 modes, what the fit finds to 0.1 %): the tip's noise RMS under
   the loop, from the discrete Lyapunov equation, from each sensor alone, for the default weights and for
   ``QUIET``; and the Kalman gain's largest entry as the filter's process noise is scaled down (the filter is
   in its cheap-measurement limit: scaling the process noise down by 1e4 leaves the gain as it is);
3. the adaptive loop with the noise on and ``second_options=QUIET``, seeds 0-4: residual, ratio to the torque
   alone, final hub-angle error.

``QUIET`` came from ``--search``: a random search (log-normal steps, ``numpy.random.default_rng(1)``, 240
candidates) from the default weights for the smallest largest-|tip| over [6, 8] s of the linear loop around the
torque designed on the true arm plus three times the tip's noise RMS, kept only if the loop is stable with the
gain x 0.7, 1 and 1.4. It holds the hub loosely (decay_rate 0): with the search's bound "every pole below
40 rad/s decays at 1/s or faster" added (``--search 240 2 1.0``) the noise RMS stays at 1.3-1.5 um.

Run: ``python benchmarks/closed_loop_second_phase.py`` (about 3 min on a 2-core machine);
``python benchmarks/closed_loop_second_phase.py --search [iterations] [seed] [decay bound, 1/s]``.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import scipy.linalg
from closed_loop_tuning import Scorer, discrete_plant  # benchmarks/closed_loop_tuning.py: the same ZOH plants, T_s = 5 ms

import armocp
from armocp.closed_loop import closed_loop_metrics, design_tracking_controller, simulate_adaptive_loop, simulate_closed_loop
from armocp.errors import AnalysisError
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND, TS, T_FINAL = math.radians(22.5), 5.0, 10.0, 0.005, 8.0
DEFAULTS = dict(tip_error=1e-4, angle_error=0.08, tip_rate_error=7.5e-3, torque_weight=0.125, rolloff=160.0,
                torque_noise=0.75, state_noise=0.04, decay_rate=1.35)
QUIET = dict(tip_error=2.45e-05, angle_error=0.0676, tip_rate_error=0.00998, torque_weight=0.016, rolloff=69.3,
             torque_noise=188.0, state_noise=0.0338, decay_rate=0.0)


class LinearLoop:
    """The second phase on the linear plants: the controller designed on the true arm's 3 modes."""

    def __init__(self, heavy: armocp.ArmParameters) -> None:
        self.design = armocp.ArmModel(heavy, (1, 2, 3))
        torque = solve_rest_to_rest(RestToRest(self.design, ANGLE, DURATION)).torque
        self.t = np.arange(int(round(T_FINAL / TS)) + 1) * TS
        self.uff = torque(self.t)
        self.plant = discrete_plant(heavy, (1, 2, 3, 4, 5))
        self.ref = self._open_loop(*discrete_plant(heavy, (1, 2, 3)))[1]
        self.window = self.t >= DURATION + 1.0 - 1e-9

    _open_loop = Scorer._open_loop                      # use self.t, self.uff and self.ref
    _tip = Scorer._tip

    def _closed(self, ctrl, gain: float = 1.0):
        return Scorer._closed(self, ctrl, *self.plant, gain)

    def evaluate(self, weights: dict, decay_bound: float = 0.0) -> tuple[float, dict[str, float]] | None:
        """(largest |tip| over [6, 8] s without noise, tip noise RMS per sensor), None if not robustly stable."""
        ctrl = design_tracking_controller(self.design, sample_time=TS, **weights)
        for g in (0.7, 1.0, 1.4):
            z = np.linalg.eigvals(self._closed(ctrl, g)[0])
            if np.abs(z).max() >= 1 - 1e-9:
                return None
            s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / TS
            if decay_bound and g == 1.0 and (-s.real[np.abs(s) < 40.0]).min() < decay_bound:
                return None
        A, B, C = self.plant
        Acl, Bv, cs, rows = self._closed(ctrl)
        n = A.shape[0]
        rms = {}
        for i, name in enumerate(ctrl.sensors):
            var = np.zeros(len(ctrl.sensors))
            var[i] = ctrl.noise_std[i] ** 2
            S = scipy.linalg.solve_discrete_lyapunov(Acl, Bv @ np.diag(var) @ Bv.T)
            rms[name] = math.sqrt(float(C[2] @ S[:n, :n] @ C[2]))
        tip = self._tip(cs, rows, A, B, C, BOUND)
        return float(np.abs(tip[self.window]).max()), rms


def search(loop: LinearLoop, iterations: int, seed: int, decay_bound: float) -> None:
    def value(w):
        try:
            r = loop.evaluate(w, decay_bound)
        except AnalysisError:                       # a Riccati equation without a finite solution
            return None
        return None if r is None else r[0] + 3 * math.hypot(*r[1].values())

    rng = np.random.default_rng(seed)
    best = dict(DEFAULTS)
    best_value = value(best)
    print(f"start {best_value}")
    for i in range(iterations):
        step = 0.5 if i < iterations // 2 else 0.2
        trial = {k: max(0.0, v + rng.normal(0.0, 0.4)) if k == "decay_rate" else
                 v * float(np.exp(rng.normal(0.0, step * (3 if k.endswith("noise") else 1)))) for k, v in best.items()}
        v = value(trial)
        if v is not None and (best_value is None or v < best_value):
            best, best_value = trial, v
            print(f"{i:4d} {v:.3e} {({k: float(f'{x:.3g}') for k, x in best.items()})}", flush=True)


def main() -> None:
    p = armocp.ArmParameters.paper()
    payload = p.replace(tip_mass=0.1 * p.arm_mass)
    heavy = payload.replace(tip_mass=1.5 * payload.tip_mass).with_rigidity_error(0.8)
    if "--search" in sys.argv:
        args = sys.argv[sys.argv.index("--search") + 1:]
        search(LinearLoop(heavy), int(args[0]) if args else 240, int(args[1]) if len(args) > 1 else 1,
               float(args[2]) if len(args) > 2 else 0.0)
        return
    design = armocp.ArmModel(payload, (1, 2, 3))
    truth = armocp.ArmModel(heavy, (1, 2, 3, 4, 5))
    sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION))
    ctrl = design_tracking_controller(design)
    ff = closed_loop_metrics(simulate_closed_loop(truth, sol.torque, T_FINAL, sample_time=TS, noise=False),
                             DURATION, ANGLE).residual_tip
    print(f"optimal torque alone: {ff:.3e} m")

    def adaptive(seed: int, noise: bool, second: dict | None) -> None:
        a = simulate_adaptive_loop(truth, sol.torque, DURATION, ANGLE, T_FINAL, controller=ctrl, replan_at=1.5,
                                   torque_bound=BOUND, seed=seed, noise=noise, second_options=second)
        m = closed_loop_metrics(a.run, DURATION, ANGLE)
        print(f"  seed {seed}: {m.residual_tip:.3e} m, {ff / m.residual_tip:6.1f}x, peak T {m.peak_torque:.4f} N m, "
              f"final angle error {m.final_angle_error:+.1e} rad, {a.status}", flush=True)

    print("1. adaptive loop, default weights, no sensor noise")
    adaptive(0, False, None)
    print("2. linear second phase (true plant 5 modes, controller on the true arm's 3 modes), default sensors")
    loop = LinearLoop(heavy)
    for name, w in (("default weights", DEFAULTS), ("QUIET", QUIET)):
        det, rms = loop.evaluate(w)
        print(f"  {name:15s}: tip without noise {det:.3e} m; tip noise RMS {math.hypot(*rms.values()):.2e} m "
              f"({', '.join(f'{k} alone {v:.2e}' for k, v in rms.items())})")
    for scale in (1.0, 1e-2, 1e-4, 1e-5):
        c = design_tracking_controller(loop.design, torque_noise=0.75 * scale, state_noise=0.04 * scale)
        print(f"  Kalman gain with process noise x {scale:g}: largest |entry| from the encoder "
              f"{np.abs(c.estimator_gain[:, 0]).max():.4g}, from the strain gauge {np.abs(c.estimator_gain[:, 1]).max():.4g}")
    print("3. adaptive loop, sensor noise on, second_options=QUIET")
    for seed in range(5):
        adaptive(seed, True, QUIET)


if __name__ == "__main__":
    main()
