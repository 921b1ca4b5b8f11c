"""Identification from a recording (issue 34's acceptance table): recordings simulated on an eleven-mode plant,
the fit on a few modes, the torque re-designed from the fit and replayed on the true plant.

The excitation: the optimal rest-to-rest torque of the nominal paper arm (22.5 deg in 5 s, designed on modes 1-3
by ``solve_rest_to_rest``), sampled every 5 ms and held, then 5 s of coast (zero torque); the true plant
(modes 1-11, each case's parameters) runs it in the sample-and-hold loop without feedback
(:func:`armocp.closed_loop.simulate_closed_loop`, CVODES 1e-8), and the recording is its hub angle and root moment
at the samples plus Gaussian noise of the closed loop's sensors (:data:`armocp.closed_loop.SENSORS`: encoder
1e-6 rad, strain gauge 1e-3 N m), one noise draw per seed. Each fit starts from the nominal arm (EI x 1, no
payload, no damping) on the plant's base stiffnesses (known, as measured on a rig) and fits EI, the tip mass and
the damping ratio. The anisotropic base (K_Y = 0.3 K_X): ``aniso`` so, its base known; ``aniso_recorded`` fits
K_X and K_Y too (from the nominal isotropic base), the recording holding the base displacement ``base_X``,
``base_Y`` (a sensor of ``BASE_NOISE``, 1 nm); ``aniso_unrecorded`` fits them from the hub angle and root moment
alone (not run by default: what a fit that cannot determine them reports).
Per case: the worst error over the seeds of EI (bar 1 %), of the payload (bar 1 % of the payload, or of the arm
mass where there is none), of the damping ratio (bar 10 %), how many seeds' 95 % intervals hold the truth (bar
>= 18 of 20, every fitted parameter; the intervals hold the noise and the fit's measured truncation term, modes
1-N against 1-(N+2) and on up to the first mode above the sampling frequency 2 pi / 5 ms (``--no-aliased-modes``:
1-(N+2) alone), :func:`armocp.identification.identify`; a comment line per case gives the noise's intervals
alone about the fit model's own answer), each fit's wall and CPU time with its truncation check (bar 30 s), and
(the first seed) the residual on the true plant of the torque re-designed from the fit
(:func:`armocp.identification.redesign_problem`: held at rest at the fitted damping ratio -+ 2 % too, on modes 1-5
as the main job designs, ``--design-modes``; bar 1 um, the largest |tip deflection| over the 5 s after the
manoeuvre; a comment line gives the re-design at the fitted values alone beside it).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_identify.py [--cases ei0.8,payload2,...] [--seeds 0-19]
        [--modes 5] [--noise given|estimated] [--no-redesign] [--design-modes 5] [--no-aliased-modes]
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import armocp
from armocp.closed_loop import SENSORS, simulate_closed_loop
from armocp.identification import DAMPING_MARGIN, Recording, identify, redesign_problem
from armocp.ocp import RestToRest, solve_rest_to_rest
from armocp.signals import residual_amplitude

ANGLE, DURATION, COAST, TS = math.radians(22.5), 5.0, 5.0, 0.005
NOMINAL = armocp.ArmParameters.paper()
ARM_MASS = NOMINAL.arm_mass
PLANT_MODES = tuple(range(1, 12))
#: the base displacement sensor of the recorded-base rows (``base_X``, ``base_Y`` columns): noise standard deviation [m]
BASE_NOISE = 1e-9
#: case -> (EI factor, tip mass [kg], damping ratio, S2 / S1, base): the base case is EI x 1, half an arm mass, 0.5 %;
#: base "known": the fit model has the plant's base stiffnesses (as measured on the rig) and fits EI, the payload and
#: the damping; "recorded": K_X and K_Y fitted too (from the nominal isotropic base), the recording holding base_X and
#: base_Y (noise ``BASE_NOISE``); "unrecorded": K_X and K_Y fitted from the hub angle and root moment alone
CASES = {
    "ei0.8": (0.8, 0.5 * ARM_MASS, 0.005, 1.0, "known"),
    "ei1.2": (1.2, 0.5 * ARM_MASS, 0.005, 1.0, "known"),
    "payload0": (1.0, 0.0, 0.005, 1.0, "known"),
    "payload1": (1.0, ARM_MASS, 0.005, 1.0, "known"),
    "payload2": (1.0, 2 * ARM_MASS, 0.005, 1.0, "known"),
    "damping0.1": (1.0, 0.5 * ARM_MASS, 0.001, 1.0, "known"),
    "damping2": (1.0, 0.5 * ARM_MASS, 0.02, 1.0, "known"),
    "aniso": (1.0, 0.5 * ARM_MASS, 0.005, 0.3, "known"),
    "aniso_recorded": (1.0, 0.5 * ARM_MASS, 0.005, 0.3, "recorded"),
    "aniso_unrecorded": (1.0, 0.5 * ARM_MASS, 0.005, 0.3, "unrecorded"),
}
#: the cases run by default (``aniso_unrecorded`` shows what a fit that cannot determine K_X, K_Y reports)
DEFAULT_CASES = tuple(c for c in CASES if c != "aniso_unrecorded")


def seeds_of(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def case_parameters(case: str) -> tuple[armocp.ArmParameters, armocp.ArmParameters]:
    """The plant's parameters of ``case`` and those the fit starts from: the nominal arm (EI x 1, no payload, no
    damping) on the plant's base (base "known") or on the nominal isotropic base (K_X, K_Y fitted). Both bases are
    physical: K_X nominal and K_Y = (S2 / S1) K_X whatever the EI factor (:meth:`ArmParameters.with_rigidity_error`)."""
    ei, m_t, zeta, ratio, base = CASES[case]
    base_p = NOMINAL.replace(S2=NOMINAL.S2 * ratio)
    truth = base_p.with_rigidity_error(ei).replace(tip_mass=m_t, damping_ratio=zeta)
    return truth, base_p if base == "known" else NOMINAL


def redesign_residuals(fit, plant: armocp.ArmModel, design_modes: int) -> tuple[float, float]:
    """The residual on ``plant`` of the torque re-designed from ``fit`` on modes 1..``design_modes``: designed at
    the fitted parameters alone, and (the identify task's route, :data:`armocp.identification.DAMPING_MARGIN`)
    held at rest on the models at the fitted damping ratio -+ the margin too."""
    out = []
    for robust in (False, True):
        pr = redesign_problem(fit, ANGLE, DURATION, modes=tuple(range(1, design_modes + 1)), robust=robust)
        sol = solve_rest_to_rest(pr)
        traj = armocp.simulate(plant, sol.torque, DURATION + COAST, rtol=1e-10, atol=1e-12)
        out.append(residual_amplitude(traj.t, traj.tip_deflection, DURATION))
    return out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES),
                    help="comma-separated, from " + ", ".join(CASES) + " (default: all but aniso_unrecorded)")
    ap.add_argument("--seeds", default="0-19", help="noise seeds, e.g. 0-19 or 0,3,5")
    ap.add_argument("--modes", type=int, default=5, help="the fit model's modes 1..N (default 5)")
    ap.add_argument("--noise", choices=["given", "estimated"], default="given",
                    help="the fit's noise levels: the sensors' (given) or estimated from the residuals")
    ap.add_argument("--no-redesign", action="store_true", help="skip the re-design from the fit")
    ap.add_argument("--no-aliased-modes", action="store_true", help="the truncation check on modes 1-(N+2) alone "
                    "(identify's aliased_modes=False), not up to the first mode above the sampling frequency")
    ap.add_argument("--design-modes", type=int, default=5, help="the re-design's modes 1..N on the fitted parameters "
                    "(default 5, the main job's: converged in modes)")
    args = ap.parse_args()
    seeds = seeds_of(args.seeds)
    fit_modes = tuple(range(1, args.modes + 1))
    print(f"# load {os.getloadavg()[0]:.1f} {os.getloadavg()[1]:.1f} on {os.cpu_count()} cores; plant modes 1-11, fit "
          f"modes 1-{args.modes}, noise {args.noise}, seeds {args.seeds}, truncation check "
          f"{'modes 1-' + str(args.modes + 2) if args.no_aliased_modes else 'up to the sampling frequency'}")
    design = armocp.ArmModel(NOMINAL, (1, 2, 3))
    feedforward = solve_rest_to_rest(RestToRest(design, ANGLE, DURATION)).torque
    header = (f"{'case':16s} {'EI err':>9s} {'m_t err':>9s} {'zeta err':>9s} {'covered':>8s} {'EI/m_t/zeta in':>14s} "
              f"{'wall s':>6s} {'max':>6s} {'cpu s':>6s} {'max':>6s} {'iters':>5s} {'redesign':>10s}  "
              "bars: 1 %, 1 %, 10 %, >= 18/20, 30 s, 1 um (times: median and largest over the seeds)")
    rows = []
    for case in args.cases.split(","):
        if case not in CASES:
            raise SystemExit(f"--cases has {case!r}; allowed: {', '.join(CASES)}")
        ei, m_t, zeta, ratio, base = CASES[case]
        truth_p, start_p = case_parameters(case)
        plant = armocp.ArmModel(truth_p, PLANT_MODES)
        c0 = time.process_time()
        run = simulate_closed_loop(plant, feedforward, DURATION + COAST, sample_time=TS, noise=False)
        sim_cpu = time.process_time() - c0
        names = ["rigidity", "tip_mass", "damping_ratio"] + (["base_stiffness_x", "base_stiffness_y"]
                                                             if base != "known" else [])
        sensors = {k: SENSORS[k][1] for k in SENSORS}
        measured = {k: run.measurements[k] for k in SENSORS}
        if base == "recorded":       # the base displacement [m] at the samples: l X, l Y of the plant's state
            sensors.update(base_X=BASE_NOISE, base_Y=BASE_NOISE)
            measured.update({f"base_{c}": truth_p.length * run.x[run.state_names.index(c)] for c in "XY"})
        truth = {"rigidity": ei, "tip_mass": m_t, "damping_ratio": zeta, "base_stiffness_x": truth_p.K_X,
                 "base_stiffness_y": truth_p.K_Y}
        fit_model = armocp.ArmModel(start_p, fit_modes)
        errs = {n: [] for n in names}
        covered, walls, cpus, iters, first, statuses = 0, [], [], [], None, {}
        inside = {n: 0 for n in names}
        inside_noise = {n: 0 for n in names}
        for seed in seeds:
            rng = np.random.default_rng(seed)
            y = {k: measured[k] + sensors[k] * rng.standard_normal(run.t.size) for k in measured}
            noise = dict(sensors) if args.noise == "given" else None
            rec = Recording.from_arrays(run.t, run.torque, y, noise=noise, source=f"{case} seed {seed}")
            fit = identify(fit_model, rec, tuple(names), aliased_modes=not args.no_aliased_modes)
            first = first or fit
            for n in names:
                ref = truth[n] if n != "tip_mass" or truth[n] > 0 else ARM_MASS
                errs[n].append(abs(fit.value(n) - truth[n]) / ref)
            lo, hi = fit.intervals.T
            t = np.array([truth[n] for n in names])
            ok = fit.success                             # a failed fit's infinite intervals hold nothing
            covered += bool(ok and np.all((lo <= t) & (t <= hi)))
            for n, a, b, v in zip(names, lo, hi, t):
                inside[n] += bool(ok and a <= v <= b)
            half = 1.959963984540054 * fit.std_noise     # the noise's interval alone, about the fit model's own answer
            for n, v, fv, h in zip(names, t, fit.fit_model_values, half):
                inside_noise[n] += bool(ok and abs(fv - v) <= h)
            walls.append(fit.wall_time)
            cpus.append(fit.cpu_time)
            iters.append(fit.iterations)
            statuses[fit.status] = statuses.get(fit.status, 0) + 1
            print(f"#   {case} seed {seed}: {fit.status}, check modes 1-{max(fit.truncation_model_modes, default=0)}, "
                  + ", ".join(
                f"{n} {fit.value(n):.10g} (truth {truth[n]:.10g}, +- {1.96 * s:.3g}: noise {1.96 * sn:.3g}, "
                f"truncation {d:+.3g})" for n, s, sn, d in zip(names, fit.std, fit.std_noise, fit.truncation))
                + f"; rms/noise {', '.join(f'{v:.2f}' for v in fit.rms.values())}; {fit.wall_time:.1f} s wall, "
                f"{fit.cpu_time:.1f} s cpu, load {os.getloadavg()[0]:.1f}", flush=True)
            if not fit.success:
                print(f"#     message: {fit.message}", flush=True)
        redesign = plain = math.nan
        if not args.no_redesign and first is not None:
            c0 = time.process_time()
            plain, redesign = redesign_residuals(first, plant, args.design_modes)
            print(f"#   {case} seed {seeds[0]} re-design: {redesign:.3g} m on the true plant (held at the fitted damping "
                  f"ratio -+ {DAMPING_MARGIN:.0%}), {plain:.3g} m designed at the fitted damping alone; "
                  f"{time.process_time() - c0:.1f} s cpu, load {os.getloadavg()[0]:.1f}", flush=True)
        row = (f"{case:16s} {100 * max(errs['rigidity']):8.3f}% {100 * max(errs['tip_mass']):8.3f}% "
               f"{100 * max(errs['damping_ratio']):8.2f}% {covered:4d}/{len(seeds):<3d} "
               f"{'/'.join(str(inside[n]) for n in ('rigidity', 'tip_mass', 'damping_ratio')):>14s} "
               f"{np.median(walls):6.1f} {max(walls):6.1f} {np.median(cpus):6.1f} {max(cpus):6.1f} "
               f"{int(np.median(iters)):5d} {redesign:10.3g}")
        if base != "known":
            row += (f"  K_X err {100 * max(errs['base_stiffness_x']):.3g}%, K_Y err "
                    f"{100 * max(errs['base_stiffness_y']):.3g}%, K_X/K_Y in "
                    f"{inside['base_stiffness_x']}/{inside['base_stiffness_y']}")
        if statuses.get("success", 0) != len(seeds):
            row += "  status " + ", ".join(f"{k} {v}" for k, v in statuses.items())
        rows.append(row)
        print(f"#   {case}: plant simulated in {sim_cpu:.1f} s cpu; fit times are medians; max fit wall "
              f"{max(walls):.1f} s; the noise's intervals alone about the fit model's answer hold EI/m_t/zeta in "
              + "/".join(str(inside_noise[n]) for n in ("rigidity", "tip_mass", "damping_ratio"))
              + f" of {len(seeds)}", flush=True)
    print(header)
    for row in rows:
        print(row)


if __name__ == "__main__":
    main()
