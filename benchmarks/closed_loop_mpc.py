"""Model predictive control on the converged arm: the acceptance case of issue 34, item 1.

Design: Table 1 with the tip payload 1.204 kg (0.1 m_b), modes 1-5, its optimal torque (22.5 deg in 5 s), no
damping, no identification. True plant: modes 1-11, payload + 50 % (1.806 kg), EI x 0.8, modal damping 0.5 %
(problems/closed_loop_adaptive.toml's plant). |T| <= 10 N m, 5 ms sample, the default sensors and noise, seeds
0-4 (``--seeds``). Rows: the optimal torque alone, PD alone, FF + LQR/Kalman (default weights), the adaptive loop
(identify and re-plan at 1.5 s, ``fit_damping``, ``SECOND_PHASE_LIGHT``, as the bundled problem runs it), the
collocated loop if ``armocp.closed_loop`` exports one, and FF + MPC (``design_mpc`` with ``MPC_OPTIONS`` below).
Residual: ``armocp.closed_loop.RESIDUAL_AFTER_DEFINITION``; "FF/this": the feedforward's residual over the row's
(the bar: >= 100). For the MPC it also prints each bound's largest value on the plant, the per-step solve time
(wall and CPU) against the sample time, the QP solvers side by side (``--solvers``), and the undamped plant and
its damping ladder (``--damping``).

Run: ``python benchmarks/closed_loop_mpc.py [--seeds 0,1,2,3,4] [--rows ff,pd,lqg,adaptive,collocated,mpc]
[--solvers qpoases,osqp,daqp,qrqp] [--damping 0,0.001,0.002,0.005] [--ideas all|none|NAME,...|NAME;...]
[--idea-seeds 0,1,2,3,4]`` (each plant run takes 15-40 s on a 2-core machine; the wall time of each row is printed).
``--ideas`` prints, on the first seed of ``--seeds`` (or on each of ``--idea-seeds``, with the smallest and the mean
FF/this over them), each design idea's residual and its Kalman filter's error on the tip deflection's error (rms of
estimate minus truth, the estimate mapped by the design model's tip row) beside the true tip error's rms, over 0-5 s,
5-6 s and 6-8 s.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import armocp
from armocp import closed_loop as cl
from armocp.closed_loop.mpc import design_mpc
from armocp.closed_loop.sampled import SampledController
from armocp.ocp import RestToRest, solve_rest_to_rest

ANGLE, DURATION, BOUND, TS, T_FINAL = math.radians(22.5), 5.0, 10.0, 0.005, 8.0
#: the MPC of the previous table: the bound on |T|; a Kalman filter whose process noise per state (1e-6) is of the order
#: of the modal coordinates' own steps, not 1e-2 (design_mpc's default, where the filter sits in its high-gain limit)
#: and an input-disturbance torque (offset-free); after the manoeuvre's end the cost on the tip and its rate only (the
#: hub angle's Bryson value 10 rad); the filter's model with 0.5 % modal damping
PREVIOUS_MPC = dict(torque_bound=BOUND, state_noise=1e-6, disturbance_noise=1e-2, angle_error=10.0, tip_rate_error=0.05,
                    design_damping=0.005)
#: the MPC before the fade: PREVIOUS_MPC without the disturbance state (after the end it only carried the encoder's
#: noise into the torque), the filter's process noise 3e-6 per state and 0.15 N m on the torque, and the tip's Bryson
#: value 2.5e-4 m until 6.1 s (1.1 s after the end: the vibration is damped), 1e-3 m after it (a gentler loop carries
#: less of the sensors' noise onto the tip)
UNFADED_MPC = dict(PREVIOUS_MPC, disturbance_noise=0.0, state_noise=3e-6, torque_noise=0.15, tip_error=1e-3,
                   moving_tip_error=2.5e-4, t_end=6.1)
#: the first faded MPC: UNFADED_MPC with the tip rate's Bryson value 0.02 m/s and the torque's 0.1 N m (a loop that
#: damps more gently and turns less of the encoder's noise into torque), and the feedback faded to zero from 6.1 s over
#: 0.3 s (once the vibration is damped, no noise is put on the arm); chosen on seeds 0 and 3
FIRST_FADED = dict(UNFADED_MPC, tip_rate_error=0.02, torque_weight=0.1, fade_start=6.1, fade_duration=0.3)
#: the MPC of the table (problems/mpc.toml's): FIRST_FADED with the torque's Bryson value 0.09 N m and the fade over
#: 0.5 s (longer than the plant's first period, 0.44 s), chosen by the smallest FF/this over seeds 0-4 among the
#: --ideas rows "first faded MPC" to "+ tw 0.085, rest 1e-6 5.5 s" (--idea-seeds 0,1,2,3,4)
MPC_OPTIONS = dict(FIRST_FADED, torque_weight=0.09, fade_duration=0.5)
#: the filter and weights of UNFADED_MPC with one set of weights throughout (the tip's 2.5e-4 m)
ONE_WEIGHT = {k: v for k, v in UNFADED_MPC.items() if k not in ("tip_error", "moving_tip_error", "t_end")}
#: the design of the table before (design_mpc's defaults but a 2 % damped filter model), for the --ideas rows
PREVIOUS_OPTIONS = dict(torque_bound=BOUND, design_damping=0.02)
#: what each idea was measured as (--ideas): name -> (design_mpc's keywords, the loop's noise_std or None: noise off)
IDEAS = {
    "table before": (PREVIOUS_OPTIONS, {}),
    "+ filter noise 1e-6": ({**PREVIOUS_OPTIONS, "state_noise": 1e-6}, {}),
    "+ offset-free (d 1e-2)": ({**PREVIOUS_OPTIONS, "state_noise": 1e-6, "disturbance_noise": 1e-2}, {}),
    "+ no angle cost after": ({**PREVIOUS_OPTIONS, "state_noise": 1e-6, "disturbance_noise": 1e-2, "angle_error": 10.0},
                              {}),
    "previous MPC": (PREVIOUS_MPC, {}),
    "+ track angle moving": ({**PREVIOUS_MPC, "moving_angle_error": 2e-3, "moving_tip_error": 5e-3}, {}),
    "+ torque rate cost 20": ({**PREVIOUS_MPC, "torque_rate_weight": 20.0}, {}),
    "+ torque weight 0.05": ({**PREVIOUS_MPC, "torque_weight": 0.05}, {}),
    "+ filter noise 1e-7": ({**PREVIOUS_MPC, "state_noise": 1e-7}, {}),
    "+ no disturbance state": ({**PREVIOUS_MPC, "disturbance_noise": 0.0}, {}),
    "+ filter noise 3e-6": ({**PREVIOUS_MPC, "disturbance_noise": 0.0, "state_noise": 3e-6}, {}),
    "+ torque noise 0.15": (ONE_WEIGHT, {}),
    "+ tip 1e-3 m from 5 s": ({**ONE_WEIGHT, "tip_error": 1e-3, "moving_tip_error": 2.5e-4}, {}),
    "unfaded MPC": (UNFADED_MPC, {}),
    "+ tip 1e-3 m from 6 s": ({**UNFADED_MPC, "t_end": 6.0}, {}),
    "+ tip 2e-3 m from 6.1 s": ({**UNFADED_MPC, "tip_error": 2e-3}, {}),
    "+ filter noise 1e-5": ({**UNFADED_MPC, "state_noise": 1e-5}, {}),
    "+ offset-free d 1e-2": ({**UNFADED_MPC, "disturbance_noise": 1e-2}, {}),
    "+ tip-force d 1e-3 N": ({**UNFADED_MPC, "disturbance": "tip_force", "disturbance_noise": 1e-3}, {}),
    # a time-varying filter gain: from filter_switch on the Kalman recursion of other noise levels (design_mpc's
    # rest_* keywords), or a filter that relies less on the encoder
    "+ rest 1e-6 from 5 s": ({**UNFADED_MPC, "filter_switch": 5.0, "rest_state_noise": 1e-6}, {}),
    "+ rest 1.5e-6 from 5.5 s": ({**UNFADED_MPC, "filter_switch": 5.5, "rest_state_noise": 1.5e-6}, {}),
    "+ rest 3e-7 from 6.1 s": ({**UNFADED_MPC, "filter_switch": 6.1, "rest_state_noise": 3e-7}, {}),
    "+ 1e-5 to 3e-6 at 5 s": ({**UNFADED_MPC, "state_noise": 1e-5, "filter_switch": 5.0, "rest_state_noise": 3e-6},
                              {}),
    "+ encoder 1e-5 from 5 s": ({**UNFADED_MPC, "filter_switch": 5.0, "rest_noise_std": {"hub_angle": 1e-5}}, {}),
    "+ encoder 1e-5 in filter": ({**UNFADED_MPC, "filter_switch": 0.0, "rest_noise_std": {"hub_angle": 1e-5}}, {}),
    # a scenario MPC: the plan's cost the mean over the design model and variants (EI factor, payload factor)
    "+ scenarios EI/payload 2": ({**UNFADED_MPC, "scenarios": ((0.8, 1.5), (1.2, 0.5))}, {}),
    "+ scenarios EI/payload 4": ({**UNFADED_MPC, "scenarios": ((0.8, 1.5), (1.2, 0.5), (0.8, 0.5), (1.2, 1.5))}, {}),
    "+ scenarios half spread": ({**UNFADED_MPC, "scenarios": ((0.9, 1.25), (1.1, 0.75))}, {}),
    # a crude inner loop: FF + the collocated loop (its defaults) + this MPC, whose plan does not model the inner loop
    # (its filter sees the total torque); _InnerAndMpc
    "+ collocated inner loop": ({**UNFADED_MPC, "inner_collocated": True}, {}),
    "unfaded MPC, no noise": (UNFADED_MPC, None),
    "unfaded MPC, gauge 1e-4": (UNFADED_MPC, {"root_moment": 1e-4}),
    "unfaded MPC, encoder 1e-7": (UNFADED_MPC, {"hub_angle": 1e-7}),
    "one weight, no noise": (ONE_WEIGHT, None),
    # where the unfaded MPC's residual comes from: the sensors' noise taken out of the measurements from a time on
    # (_QuietAfter: the loop's own draws, subtracted)
    "+ noise off from 6 s": ({**UNFADED_MPC, "quiet_after": 6.0}, {}),
    "+ noise off from 5 s": ({**UNFADED_MPC, "quiet_after": 5.0}, {}),
    # the loop's output after the window opens: the feedback faded to zero
    "+ fade 6.1 s over 0.3 s": ({**UNFADED_MPC, "fade_start": 6.1, "fade_duration": 0.3}, {}),
    "+ t_end 6.3 and fade 5.9 s": ({**UNFADED_MPC, "t_end": 6.3, "fade_start": 5.9, "fade_duration": 0.3}, {}),
    # a gentler loop: the torque weighed more, the tip rate more
    "+ torque weight 0.1": ({**UNFADED_MPC, "torque_weight": 0.1}, {}),
    "+ tip rate 0.02 m/s": ({**UNFADED_MPC, "tip_rate_error": 0.02}, {}),
    # a frequency-shaped cost: the tip weighed only in the design model's modes below a frequency
    "+ tip band 130 rad/s": ({**UNFADED_MPC, "tip_band": 130.0}, {}),
    "+ tip band 70 rad/s": ({**UNFADED_MPC, "tip_band": 70.0}, {}),
    "first faded MPC": (FIRST_FADED, {}),
    "+ no fade": ({k: v for k, v in FIRST_FADED.items() if not k.startswith("fade")}, {}),
    "+ torque weight 0.09": ({**FIRST_FADED, "torque_weight": 0.09}, {}),
    "first faded, no noise": (FIRST_FADED, None),
    # chosen by the worst seed (--idea-seeds 0,1,2,3,4): the torque weight, the fade's start and length, the rest
    # weight, the rest filter, each a change of the first faded MPC
    "+ torque weight 0.085": ({**FIRST_FADED, "torque_weight": 0.085}, {}),
    "+ torque weight 0.08": ({**FIRST_FADED, "torque_weight": 0.08}, {}),
    "+ torque weight 0.07": ({**FIRST_FADED, "torque_weight": 0.07}, {}),
    "+ tw 0.09, fade 5.9 s/0.5 s": ({**FIRST_FADED, "torque_weight": 0.09, "fade_start": 5.9, "fade_duration": 0.5},
                                    {}),
    "+ tw 0.09, fade 6.0 s/0.6 s": ({**FIRST_FADED, "torque_weight": 0.09, "fade_start": 6.0, "fade_duration": 0.6},
                                    {}),
    "+ tw 0.09, fade 0.7 s": ({**FIRST_FADED, "torque_weight": 0.09, "fade_duration": 0.7}, {}),
    "+ tw 0.09, tip 2e-3 m after": ({**FIRST_FADED, "torque_weight": 0.09, "tip_error": 2e-3}, {}),
    "+ tw 0.085, fade 0.5 s": ({**FIRST_FADED, "torque_weight": 0.085, "fade_duration": 0.5}, {}),
    "+ tw 0.085, rest 1.5e-6 5.5 s": ({**FIRST_FADED, "torque_weight": 0.085, "filter_switch": 5.5,
                                      "rest_state_noise": 1.5e-6}, {}),
    "+ tw 0.085, rest 1e-6 5.5 s": ({**FIRST_FADED, "torque_weight": 0.085, "filter_switch": 5.5,
                                    "rest_state_noise": 1e-6}, {}),
    "this table's MPC": (MPC_OPTIONS, {}),
    "this MPC, no noise": (MPC_OPTIONS, None),
    # the filter's model more damped than the plant (a wider resonance for the first frequency's error)
    "+ filter damping 1 %": ({**MPC_OPTIONS, "design_damping": 0.01}, {}),
    "+ filter damping 2 %": ({**MPC_OPTIONS, "design_damping": 0.02}, {}),
    "+ filter damping 2 %, 1e-6": ({**MPC_OPTIONS, "design_damping": 0.02, "state_noise": 1e-6}, {}),
}


class _InnerAndMpc(SampledController):
    """The collocated loop and the MPC added (a prototype): T = T_ff + dT_mpc + dT_collocated; the MPC's filter is told
    the total torque applied, so its estimate stays the design model's; its plan does not know the inner loop."""

    configuration = "mpc_collocated"

    def __init__(self, mpc: SampledController, inner: SampledController) -> None:
        self.mpc, self.inner = mpc, inner
        self.model, self.sample_time = mpc.model, mpc.sample_time
        self.sensors, self.noise_std = mpc.sensors, mpc.noise_std
        self.estimate_names = mpc.estimate_names

    def reset(self, t, feedforward, reference, torque_bound) -> None:
        self._uff = np.asarray(feedforward, dtype=float)
        self.mpc.reset(t, feedforward, reference, torque_bound)
        self.inner.reset(t, feedforward, reference, torque_bound)

    def command(self, k, measured) -> float:
        return self.mpc.command(k, measured) + self.inner.command(k, measured) - float(self._uff[k])

    def applied(self, k, torque) -> None:
        self.mpc.applied(k, torque)
        self.inner.applied(k, torque)

    def estimate(self):
        return self.mpc.estimate()

    def stats(self):
        return self.mpc.stats()


class _QuietAfter(SampledController):
    """The MPC with the sensors' noise taken out of its measurements from ``after`` on (a measurement of where the
    residual comes from, not a controller): the loop's noise draws, regenerated from its seed, are subtracted."""

    configuration = "mpc"

    def __init__(self, mpc: SampledController, after: float, seed: int) -> None:
        self.mpc, self.after, self.seed = mpc, after, seed
        self.model, self.sample_time = mpc.model, mpc.sample_time
        self.sensors, self.noise_std = mpc.sensors, mpc.noise_std
        self.estimate_names = mpc.estimate_names

    def reset(self, t, feedforward, reference, torque_bound) -> None:
        from armocp.closed_loop.loop import NOISE_ORDER

        self._t = t
        draws = np.random.default_rng(self.seed).standard_normal((t.size, len(NOISE_ORDER)))
        sigma = dict(zip(self.sensors, self.noise_std))
        self._noise = {s: sigma[s] * draws[:, NOISE_ORDER.index(s)] for s in self.sensors}
        self.mpc.reset(t, feedforward, reference, torque_bound)

    def command(self, k, measured) -> float:
        if self._t[k] >= self.after:
            measured = {s: v - self._noise[s][k] for s, v in measured.items()}
        return self.mpc.command(k, measured)

    def applied(self, k, torque) -> None:
        self.mpc.applied(k, torque)

    def estimate(self):
        return self.mpc.estimate()

    def stats(self):
        return self.mpc.stats()


def _with_scenarios(kw: dict, design: armocp.ArmModel) -> dict:
    """IDEAS' ``scenarios`` as (EI factor, payload factor) pairs -> the design model's variants."""
    if "scenarios" not in kw:
        return kw
    p = design.params
    models = tuple(armocp.ArmModel(p.replace(tip_mass=b * p.tip_mass).with_rigidity_error(a), design.modes)
                   for a, b in kw["scenarios"])
    return {**kw, "scenarios": models}


def _plants(design_params: armocp.ArmParameters, zeta: float) -> armocp.ArmModel:
    heavy = design_params.replace(tip_mass=1.5 * design_params.tip_mass, damping_ratio=zeta).with_rigidity_error(0.8)
    return armocp.ArmModel(heavy, tuple(range(1, 12)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--rows", default="ff,pd,lqg,adaptive,collocated,mpc")
    ap.add_argument("--solvers", default="qpoases,osqp,daqp,qrqp")
    ap.add_argument("--damping", default="0,0.001,0.002,0.005")
    ap.add_argument("--ideas", default="all")
    ap.add_argument("--idea-seeds", default="", help="run each idea on these seeds (default: the first of --seeds) "
                    "and print its smallest and mean FF/this over them")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",") if s]
    rows = [r for r in args.rows.split(",") if r]
    solvers = [s for s in args.solvers.split(",") if s]
    damping = [float(z) for z in args.damping.split(",") if z]
    sep = ";" if ";" in args.ideas else ","                   # names with a comma: separate them by ";"
    ideas = list(IDEAS) if args.ideas == "all" else [i for i in args.ideas.split(sep) if i and i != "none"]
    unknown = [i for i in ideas if i not in IDEAS]
    if unknown:
        ap.error(f"--ideas names {unknown}; allowed: all, none or names from {list(IDEAS)}")

    p = armocp.ArmParameters.paper().replace(tip_mass=1.20375)
    design = armocp.ArmModel(p, (1, 2, 3, 4, 5))
    sol = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION))
    plant = _plants(p, 0.005)
    reference = cl.simulate_closed_loop(design, sol.torque, T_FINAL, sample_time=TS, noise=False)
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores); residual: {cl.RESIDUAL_AFTER_DEFINITION}")
    print(f"design modes 1-5, tip mass {p.tip_mass:.5g} kg, no damping; plant modes 1-11, tip mass "
          f"{plant.params.tip_mass:.5g} kg, EI x 0.8, damping 0.5 %; |T| <= {BOUND:g} N m, sample {TS * 1e3:g} ms")
    t0 = time.perf_counter()
    ff_run = cl.simulate_closed_loop(plant, sol.torque, T_FINAL, sample_time=TS, noise=False)
    ff = cl.closed_loop_metrics(ff_run, DURATION, ANGLE)
    print(f"feedforward alone: residual {ff.residual_tip:.3e} m, final angle error {ff.final_angle_error:.2e} rad "
          f"({time.perf_counter() - t0:.0f} s)")
    head = (f"{'configuration':24s} {'seed':>4s} {'residual [m]':>12s} {'FF/this':>8s} {'angle err [rad]':>15s} "
            f"{'peak T [N m]':>12s} {'sat':>4s} {'wall [s]':>8s}")
    print(head)

    def row(name: str, seed: int | str, m: cl.ClosedLoopMetrics, wall: float) -> None:
        print(f"{name:24s} {seed!s:>4s} {m.residual_tip:12.3e} {ff.residual_tip / m.residual_tip:8.1f} "
              f"{m.final_angle_error:15.2e} {m.peak_torque:12.4f} {m.saturated_samples:4d} {wall:8.1f}", flush=True)

    if "ff" in rows:
        row("feedforward", "-", ff, 0.0)
    lqg = cl.design_tracking_controller(design)
    pd = cl.pd_hub_controller(design)
    collocated = getattr(cl, "collocated_controller", None)
    if "collocated" in rows and collocated is None:
        print("(no collocated row: armocp.closed_loop exports no collocated loop)")
    mpc_stats = []
    for seed in seeds:
        if "pd" in rows:
            t0 = time.perf_counter()
            run = cl.simulate_closed_loop(plant, None, T_FINAL, controller=pd, torque_bound=BOUND, seed=seed)
            row("PD alone", seed, cl.closed_loop_metrics(run, DURATION, ANGLE), time.perf_counter() - t0)
        if "lqg" in rows:
            t0 = time.perf_counter()
            run = cl.simulate_closed_loop(plant, sol.torque, T_FINAL, controller=lqg, torque_bound=BOUND, seed=seed,
                                          reference=reference)
            row("FF + LQR/Kalman", seed, cl.closed_loop_metrics(run, DURATION, ANGLE), time.perf_counter() - t0)
        if "adaptive" in rows:
            t0 = time.perf_counter()
            a = cl.simulate_adaptive_loop(plant, sol.torque, DURATION, ANGLE, T_FINAL, controller=lqg, replan_at=1.5,
                                          torque_bound=BOUND, seed=seed, fit_damping=True,
                                          second_options=cl.SECOND_PHASE_LIGHT)
            row("adaptive (re-plan 1.5 s)", seed, cl.closed_loop_metrics(a.run, DURATION, ANGLE), time.perf_counter() - t0)
        if "collocated" in rows and collocated is not None:
            t0 = time.perf_counter()
            run = cl.simulate_closed_loop(plant, sol.torque, T_FINAL, controller=collocated(design), torque_bound=BOUND,
                                          seed=seed, reference=reference)
            row("FF + collocated", seed, cl.closed_loop_metrics(run, DURATION, ANGLE), time.perf_counter() - t0)
        if "mpc" in rows:
            t0 = time.perf_counter()
            run = cl.simulate_closed_loop(plant, sol.torque, T_FINAL, controller=design_mpc(design, **MPC_OPTIONS),
                                          torque_bound=BOUND, seed=seed, reference=reference)
            row("FF + MPC", seed, cl.closed_loop_metrics(run, DURATION, ANGLE), time.perf_counter() - t0)
            mpc_stats.append((seed, run))
    if mpc_stats:
        print("\nMPC on the plant: each bound's largest value, and the per-step time (the filter and the QP) against "
              f"the {TS * 1e3:g} ms sample")
        print(f"{'seed':>4s} {'max |T| [N m]':>13s} {'max |dT/dt| [N m/s]':>19s} {'max |tip| [m]':>13s} "
              f"{'max |hub speed|':>15s} {'median [ms]':>11s} {'max [ms]':>9s} {'CPU med/max [ms]':>17s} "
              f"{'failures':>8s} {'load':>5s}")
        speed = plant.state_names.index("theta_dot")
        for seed, run in mpc_stats:
            s = run.stats["controller"]
            print(f"{seed:4d} {np.abs(run.torque).max():13.4f} {np.abs(np.diff(run.torque)).max() / TS:19.2f} "
                  f"{np.abs(run.tip_deflection).max():13.4e} {np.abs(run.x[speed]).max():15.4f} "
                  f"{s['solve_time_median'] * 1e3:11.3f} {s['solve_time_max'] * 1e3:9.3f} "
                  f"{s['cpu_time_median'] * 1e3:8.3f}/{s['cpu_time_max'] * 1e3:<8.3f} {s['failures']:8d} "
                  f"{os.getloadavg()[0]:5.2f}")
    if solvers:
        print(f"\nQP solvers, the MPC on the plant, seed {seeds[0]}: per-step time (filter + QP), iterations "
              "(-1: the solver does not report them), the largest difference of the torque from the first solver's")
        print(f"{'solver':8s} {'median [ms]':>11s} {'max [ms]':>9s} {'CPU med [ms]':>12s} {'iters med/max':>13s} "
              f"{'failures':>8s} {'residual [m]':>12s} {'max |dT| vs first [N m]':>24s} {'load':>5s}")
        first = None
        for name in solvers:
            run = cl.simulate_closed_loop(plant, sol.torque, T_FINAL,
                                          controller=design_mpc(design, solver=name, **MPC_OPTIONS),
                                          torque_bound=BOUND, seed=seeds[0], reference=reference)
            s = run.stats["controller"]
            m = cl.closed_loop_metrics(run, DURATION, ANGLE)
            first = run.torque if first is None else first
            print(f"{name:8s} {s['solve_time_median'] * 1e3:11.3f} {s['solve_time_max'] * 1e3:9.3f} "
                  f"{s['cpu_time_median'] * 1e3:12.3f} {s['iterations_median']:6.0f}/{s['iterations_max']:<6.0f} "
                  f"{s['failures']:8d} {m.residual_tip:12.3e} {np.abs(run.torque - first).max():24.3e} "
                  f"{os.getloadavg()[0]:5.2f}", flush=True)
    if damping:
        import control

        loops = {"from t_end": design_mpc(design, **MPC_OPTIONS).controller_system(0),
                 "before t_end": design_mpc(design, **{k: v for k, v in MPC_OPTIONS.items() if k not in (
                     "tip_error", "moving_tip_error", "t_end", "fade_start", "fade_duration")}).controller_system(0)}
        print("\nThe MPC's loop after the manoeuvre's end with no bound active (controller_system), closed on the "
              "linearisation of the plant with modes 1-13 (base residualised): largest |z| and where it is, for the "
              "rest weights (the loop from t_end on, until the fade has ended; after it the controller's output is 0 and the "
              "plant runs open) and for the moving weights throughout (the loop before t_end)")
        print(f"{'damping':>8s} " + " ".join(f"{'max |z| ' + n:>20s} {'at [rad/s]':>10s} {'growth [1/s]':>12s}"
                                             for n in loops))
        for zeta in sorted({*damping, 1e-5, 3e-5, 1e-4, 3e-4}):
            pz = armocp.ArmModel(_plants(p, zeta).params, tuple(range(1, 14)))
            d = control.c2d(cl.design_linear_model(pz), TS, "zoh")
            cells = []
            for K in loops.values():
                rows = [("tip_deflection", "hub_angle", "root_moment").index(s) for s in K.input_labels]
                Ap, Bp, Cp = np.asarray(d.A), np.asarray(d.B), np.asarray(d.C)[rows]
                Acl = np.block([[Ap + Bp @ K.D @ Cp, Bp @ K.C], [K.B @ Cp, K.A]])
                ev = np.linalg.eigvals(Acl)
                i = int(np.argmax(np.abs(ev)))
                cells.append(f"{abs(ev[i]):20.7f} {abs(np.log(ev[i])) / TS:10.2f} {math.log(abs(ev[i])) / TS:12.2e}")
            print(f"{zeta:8.5f} " + " ".join(cells), flush=True)
        print(f"\nMPC on the plant with other modal damping (modes 1-11), seed {seeds[0]}: the tip over the run's last "
              "two seconds")
        print(f"{'damping':>8s} {'residual [m]':>12s} {'FF alone [m]':>12s} {'FF/this':>8s} {'max |tip| 7-8 s':>16s} "
              f"{'/ 6-7 s':>8s} {'mean tip 7-8 s':>14s}")
        for zeta in damping:
            pz = _plants(p, zeta)
            ffz = cl.closed_loop_metrics(cl.simulate_closed_loop(pz, sol.torque, T_FINAL, sample_time=TS, noise=False),
                                         DURATION, ANGLE)
            run = cl.simulate_closed_loop(pz, sol.torque, T_FINAL, controller=design_mpc(design, **MPC_OPTIONS),
                                          torque_bound=BOUND, seed=seeds[0], reference=reference)
            m = cl.closed_loop_metrics(run, DURATION, ANGLE)
            late = np.abs(run.tip_deflection[run.t >= 7.0]).max()
            mid = np.abs(run.tip_deflection[(run.t >= 6.0) & (run.t < 7.0)]).max()
            mean = run.tip_deflection[run.t >= 7.0].mean()        # the quasi-static part: the hub still moving
            print(f"{zeta:8.4f} {m.residual_tip:12.3e} {ffz.residual_tip:12.3e} {ffz.residual_tip / m.residual_tip:8.1f} "
                  f"{late:16.3e} {late / mid:8.2f} {mean:14.3e}", flush=True)

    idea_seeds = [int(s) for s in args.idea_seeds.split(",") if s] or seeds[:1]
    if ideas:
        print(f"\nDesign ideas on the plant, seeds {idea_seeds}: residual, and the Kalman filter's error on the tip "
              "error (rms of estimate - truth) beside the true tip error's rms [m]")
        print(f"{'idea':24s} {'seed':>4s} {'residual [m]':>12s} {'FF/this':>8s} {'angle err':>10s} {'est 0-5 s':>10s} "
              f"{'true 0-5':>9s} {'est 5-6 s':>10s} {'true 5-6':>9s} {'est 6-8 s':>10s} {'true 6-8':>9s} {'load':>5s}")
        for name in ideas:
            ratios = [_idea_row(name, seed, design, plant, sol, reference, ff) for seed in idea_seeds]
            if len(idea_seeds) > 1:
                print(f"{name:24s} over seeds {idea_seeds}: smallest FF/this {min(ratios):.1f}, mean {np.mean(ratios):.1f}"
                      , flush=True)


def _idea_row(name: str, seed: int, design: armocp.ArmModel, plant: armocp.ArmModel, sol, reference,
              ff: cl.ClosedLoopMetrics) -> float:
    """One --ideas row on one seed; returns FF/this."""
    kw, noise = IDEAS[name]
    kw = dict(_with_scenarios(kw, design))
    inner = kw.pop("inner_collocated", False)
    quiet = kw.pop("quiet_after", None)
    c = design_mpc(design, **kw) if not noise else design_mpc(design, noise_std=noise, **kw)
    if inner:
        c = _InnerAndMpc(c, cl.collocated_controller(design))
    if quiet is not None:
        c = _QuietAfter(c, quiet, seed)
    run = cl.simulate_closed_loop(plant, sol.torque, T_FINAL, controller=c, torque_bound=BOUND, seed=seed,
                                  reference=reference, noise=noise is not None)
    m = cl.closed_loop_metrics(run, DURATION, ANGLE)
    c_tip = np.asarray(cl.design_linear_model(design, damping_ratio=kw.get("design_damping")).C)[0]
    true = run.tip_deflection - reference.tip_deflection[:run.t.size]
    est = c_tip @ run.estimate[:c_tip.size]
    cells = []
    for a, b in ((0.0, 5.0), (5.0, 6.0), (6.0, 8.0 + TS)):
        s = (run.t >= a) & (run.t < b)
        cells.append(f"{np.sqrt(np.mean((est - true)[s] ** 2)):10.2e} {np.sqrt(np.mean(true[s] ** 2)):9.2e}")
    print(f"{name:24s} {seed:4d} {m.residual_tip:12.3e} {ff.residual_tip / m.residual_tip:8.1f} "
          f"{m.final_angle_error:10.2e} {' '.join(cells)} {os.getloadavg()[0]:5.2f}", flush=True)
    return ff.residual_tip / m.residual_tip


if __name__ == "__main__":
    main()
