"""Rest-to-rest optimal control: armocp (collocation + IPOPT) against python-control's solve_optimal_trajectory.

The paper's case (Table 1, Psi = 0, S1 = S2 = 1e6, mode 1): turn 22.5 deg in 5 s from rest to rest,
minimising int T''^2 dt with T = T' = 0 at both ends.

* armocp: ``solve_rest_to_rest(RestToRest(model, angle, 5), method, base=...)`` on three meshes that
  meet the 1 um bar: 40 x Radau-5 with the stiff base taken as rigid in the NLP (``base="auto"``;
  its residual floor, ~1e-7 m, is the base compliance detuning the arm's mode) and 60 x Radau-5
  and 30 x Radau-7 (the bundled problems/rest_to_rest.toml) with the flexible base in the NLP
  (``base="flexible"``: the unresolved base modes are damped by the L-stable scheme and the base's
  end state is left free), which reach a few nm and below 1 nm. Times are
  its own ``stats``: the NLP build (symbolic transcription, derivatives, IPOPT set-up), the
  initial guess (warm-start simulation, scales, initial point) and the solve; the wall time of the
  whole call adds the verification. The NLP is cached on the model, so two rows each: a fresh
  model every run (the NLP is built: the first solve a user sees) and repeats on one model
  (cached). Medians of repeated runs.
* python-control: ``OptimalControlProblem`` + ``compute_trajectory`` (what ``solve_optimal_trajectory``
  does, split to time the construction) on an ``nlsys`` of the same rigid-base equations (the
  model's CasADi ``ode`` called from numpy), augmented by T and T' as states with the jerk T'' as
  the input, states and input scaled by the magnitudes of the warm start; the same cost, the
  initial state at rest, terminal constraints rest at the final angle with T = T' = 0. SLSQP with
  scipy's finite-difference derivatives (python-control passes none); "collocation" (trapezoidal)
  on 41 points (armocp's mesh) and 81 points, and "shooting" (solve_ivp LSODA, rtol 1e-10, SLSQP
  finite-difference step eps = 1e-6: at the default 1.5e-8 the integrator's noise spoils the
  gradients, and 20 iterations ended with the terminal constraints still violated) with a
  piecewise-linear jerk on 11 points; ``--bezier`` adds shooting with a Bezier jerk
  (BezierFamily(10) on 21 points, 2-3 more minutes). Each run is capped by
  ``maxiter`` and run once (they are slow). Their warm start is a rigid-body rest-to-rest torque
  (4/3) A (sin wt - sin 2wt / 2) with zero end rates, a better start than armocp's cycloid.
* Every torque is verified the same way: ``armocp.ocp.verify`` re-simulates the full model (paper
  base) by CVODES at rtol 1e-10 over the 5 s manoeuvre and a 5 s coast. python-control's torque is
  replayed as it defines it: shooting integrates the linearly interpolated jerk exactly (a
  piecewise cubic, what its solve_ivp simulated); collocation uses the trapezoidal method's own
  C1 piecewise-quadratic interpolant through the T, T' states (Kelly, SIAM Review 2017). Each torque
  is also re-simulated on the rigid-base model both NLPs see, to separate discretisation and
  convergence errors from the model error of the rigid base.

Prints a table (cost: int T''^2 dt of the replayed torque [N^2 m^2 / s^3]), the ratios and the
issue's targets as measured; asserts nothing.

One BLAS thread (OPENBLAS_NUM_THREADS=1 unless set): on this shared 2-core machine OpenBLAS's
threads made python-control's SLSQP runs up to 8x slower (41-point collocation 34 s against 4.4 s);
armocp's times do not change.

    python benchmarks/bench_ocp.py [--quick] [--bezier]
"""
# ruff: noqa: E402

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")     # before numpy is imported

import argparse
import math
import statistics
import time
import warnings

import casadi as ca
import control
import control.optimal as opt
import numpy as np
from control.flatsys import BezierFamily
from scipy.interpolate import PPoly
from scipy.optimize import LinearConstraint

import armocp
from armocp.inputs import CallableTorque, PiecewisePolynomialTorque
from armocp.ocp import Collocation, RestToRest, solve_rest_to_rest, verify

ANGLE = math.radians(22.5)      # rad
DURATION = 5.0                  # s


def jerk_cost(pp: PPoly) -> float:
    """int T''^2 dt of a piecewise polynomial torque (Gauss-Legendre, exact up to cubic T) [N^2 m^2 / s^3]."""
    d2 = pp.derivative(2)
    xg, wg = np.polynomial.legendre.leggauss(4)
    a, b = pp.x[:-1], pp.x[1:]
    t = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * xg[None, :]
    return float(np.sum(0.5 * (b - a)[:, None] * wg[None, :] * d2(t) ** 2))


#: armocp's runs: (label, mesh, base treatment); both meshes meet the 1 um bar
ARMOCP_RUNS = [("armocp 40 x Radau-5, rigid-base NLP", Collocation(40, 5, "radau"), "auto"),
               ("armocp 60 x Radau-5, flexible-base NLP", Collocation(60, 5, "radau"), "flexible"),
               ("armocp 30 x Radau-7, flexible-base NLP", Collocation(30, 7, "radau"), "flexible")]


def run_armocp(repeats: int, rigid: armocp.ArmModel) -> list[dict]:
    """Rows for a first solve on a fresh model (the NLP is built) and for repeats on one model (the NLP cached)."""
    paper = lambda: armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    solve_rest_to_rest(RestToRest(paper(), ANGLE, DURATION), Collocation(10, 3))    # first-call costs of the process
    rows = []
    for name, method, base in ARMOCP_RUNS:
        cached_model = paper()
        solve_rest_to_rest(RestToRest(cached_model, ANGLE, DURATION), method, base=base)      # fills its cache
        for cached in (False, True):
            build, guess, solve, wall = [], [], [], []
            for _ in range(repeats):
                problem = RestToRest(cached_model if cached else paper(), ANGLE, DURATION)
                t0 = time.perf_counter()
                res = solve_rest_to_rest(problem, method, base=base)
                wall.append(time.perf_counter() - t0)
                nlp_build = 0.0 if cached else res.stats["nlp_build_time"]
                build.append(nlp_build)
                guess.append(res.stats["construction_time"] - nlp_build)
                solve.append(res.stats["solve_time"])
                if res.stats["nlp_cached"] != cached:
                    raise RuntimeError(f"{name}: stats['nlp_cached'] = {res.stats['nlp_cached']}")
            cost = float(np.sum(res.torque.jerk**2 * np.diff(res.torque.knots)))      # T'' is constant per interval
            rows.append(dict(name=f"{name}, {'NLP cached' if cached else 'NLP built'}", build=statistics.median(build),
                             guess=statistics.median(guess), solve=statistics.median(solve), wall=statistics.median(wall),
                             iterations=res.stats["iterations"], success=res.success, status=res.status, cost=cost,
                             residual=res.verification.residual_tip_amplitude, cached=cached,
                             angle_error=res.verification.final_angle_error, n_var=res.stats["n_variables"],
                             note=res.stats["transcription_base"],
                             residual_rigid=verify(RestToRest(rigid, ANGLE, DURATION), res.torque).residual_tip_amplitude))
    return rows


class PeerProblem:
    """The same problem as a python-control nlsys: states z = (theta, q1, theta', q1', T, T') / scale, input T'' / us."""

    def __init__(self, rigid: armocp.ArmModel) -> None:
        n = rigid.n_states
        self.n = n
        w = 2.0 * math.pi / DURATION
        amp = rigid.params.rigid_inertia * ANGLE * w / DURATION * 4.0 / 3.0
        self.torque = lambda t: amp * (np.sin(w * t) - 0.5 * np.sin(2 * w * t))        # rest to rest, rigid body
        self.rate = lambda t: amp * w * (np.cos(w * t) - np.cos(2 * w * t))
        self.jerk = lambda t: amp * w**2 * (2 * np.sin(2 * w * t) - np.sin(w * t))
        tt = np.linspace(0.0, DURATION, 501)
        self.warm = armocp.simulate(rigid, CallableTorque(lambda t: float(self.torque(t)), breakpoints=[DURATION]),
                                    DURATION, t_eval=tt, rtol=1e-9, atol=1e-12)
        xs = np.maximum(np.abs(self.warm.x).max(axis=1), 1e-12)
        xs[rigid.i_theta] = abs(ANGLE)
        self.scale = np.r_[xs, np.abs(self.torque(tt)).max(), np.abs(self.rate(tt)).max()]
        self.us = float(np.abs(self.jerk(tt)).max())
        z, v = ca.SX.sym("z", n + 2), ca.SX.sym("v")
        y = z * self.scale
        rhs = ca.Function("rhs", [z, v], [ca.vertcat(rigid.ode(y[:n], y[n]), y[n + 1], v * self.us) / self.scale])
        self.sys = control.nlsys(lambda t, x, u, params: np.asarray(rhs(x, u[0])).ravel(), None,
                                 states=n + 2, inputs=1, outputs=n + 2, name="arm_rigid_base")
        end = np.zeros(n + 2)
        end[rigid.i_theta] = ANGLE / self.scale[rigid.i_theta]
        self.terminal = [(LinearConstraint, np.hstack([np.eye(n + 2), np.zeros((n + 2, 1))]), end, end)]

    def guess(self, method: str, timepts: np.ndarray) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        u = self.jerk(timepts)[None, :] / self.us
        if method == "shooting":
            return u
        x = np.array([np.interp(timepts, self.warm.t, xi) for xi in self.warm.x])
        return np.vstack([x, self.torque(timepts), self.rate(timepts)]) / self.scale[:, None], u

    def replay(self, method: str, timepts: np.ndarray, jerk: np.ndarray, states: np.ndarray) -> PPoly:
        """The torque [N m] python-control's solution defines; ``jerk`` at timepts [N m/s^2], ``states`` unscaled."""
        h = np.diff(timepts)
        if method == "shooting":        # linear jerk between the points, integrated exactly from T = T' = 0
            c = np.zeros((4, h.size))
            T = dT = 0.0
            for k, hk in enumerate(h):
                dj = jerk[k + 1] - jerk[k]
                c[:, k] = (dj / (6 * hk), jerk[k] / 2, dT, T)
                T, dT = T + dT * hk + jerk[k] * hk**2 / 2 + dj * hk**2 / 6, dT + jerk[k] * hk + dj * hk / 2
        else:                           # trapezoidal collocation: T quadratic from (T_k, T'_k, T'_k+1)
            T, dT = states[self.n], states[self.n + 1]
            c = np.vstack([np.diff(dT) / (2 * h), dT[:-1], T[:-1]])
        return PPoly(c, timepts)


def run_peer(peer: PeerProblem, full: armocp.ArmModel, rigid: armocp.ArmModel, method: str, points: int, *,
             basis: int | None = None, maxiter: int = 100) -> dict:
    timepts = np.linspace(0.0, DURATION, points)
    kwargs = dict(trajectory_method=method, minimize_method="SLSQP", minimize_options={"maxiter": maxiter})
    label = f"python-control {method} {points} pts"
    if method == "shooting":
        kwargs.update(solve_ivp_method="LSODA", solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12},
                      minimize_options={"maxiter": maxiter, "eps": 1e-6})
        label += ", LSODA"
    family = BezierFamily(basis, DURATION) if basis else None
    if basis:
        label += f", Bezier({basis})"
    t0 = time.perf_counter()
    ocp = opt.OptimalControlProblem(peer.sys, timepts, lambda x, u: float(u[0]) ** 2,
                                    terminal_constraints=peer.terminal, initial_guess=peer.guess(method, timepts),
                                    basis=family, **kwargs)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # "unable to solve optimal control problem": reported below
        res = ocp.compute_trajectory(np.zeros(peer.n + 2), print_summary=False)
    solve = time.perf_counter() - t0
    pp = peer.replay(method, timepts, np.asarray(res.inputs).ravel() * peer.us,
                     np.asarray(res.states) * peer.scale[:, None])
    torque = PiecewisePolynomialTorque(pp)
    ver = verify(RestToRest(full, ANGLE, DURATION), torque)
    return dict(name=label, build=build, solve=solve, wall=build + solve, iterations=res.nit, success=bool(res.success),
                status=res.message, cost=jerk_cost(pp), residual=ver.residual_tip_amplitude,
                angle_error=ver.final_angle_error, n_var=ocp.initial_guess.size, simulations=ocp.system_simulations,
                residual_rigid=verify(RestToRest(rigid, ANGLE, DURATION), torque).residual_tip_amplitude)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="python-control: only the 41-point collocation (about 30 s)")
    ap.add_argument("--bezier", action="store_true", help="also python-control shooting with a Bezier jerk (+3 min)")
    args = ap.parse_args()
    repeats = 5
    load = os.getloadavg()[0]
    rigid = armocp.ArmModel(armocp.ArmParameters.paper(S1=math.inf, S2=math.inf), (1,))
    ours = run_armocp(repeats, rigid)
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    peer = PeerProblem(rigid)
    variants = [("collocation", 41, None, 100)]            # (trajectory method, time points, Bezier size, maxiter)
    if not args.quick:
        variants += [("collocation", 81, None, 100), ("shooting", 11, None, 30)]
    if args.bezier:
        variants += [("shooting", 21, 10, 30)]
    peers = [run_peer(peer, model, rigid, method, points, basis=basis, maxiter=maxiter) | {"maxiter": maxiter, "guess": 0.0}
             for method, points, basis, maxiter in variants]

    print(f"paper case, mode 1, {math.degrees(ANGLE):g} deg in {DURATION:g} s, rest to rest, min int T''^2 dt")
    for r in ours[::2]:
        print(f"{r['name'].rsplit(',', 1)[0]}: {r['note']}")
    print(f"armocp: medians of {repeats} runs (NLP built: a fresh model each run); python-control: one run each; "
          f"load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end ({os.cpu_count()} cores)")
    print(f"{'run':58s} {'vars':>5s} {'NLP [s]':>8s} {'guess [s]':>9s} {'solve [s]':>9s} {'total [s]':>9s} "
          f"{'wall [s]':>8s} {'iter':>5s} {'ok':>3s} {'cost':>8s} {'resid tip [m]':>13s} {'angle err':>9s} {'rigid [m]':>9s}")
    total = lambda r: r["build"] + r["guess"] + r["solve"]  # noqa: E731
    for r in [*ours, *peers]:
        print(f"{r['name']:58s} {r['n_var']:5d} {r['build']:8.3f} {r['guess']:9.3f} {r['solve']:9.3f} {total(r):9.3f} "
              f"{r['wall']:8.3f} {r['iterations']:5d} {'yes' if r['success'] else 'no':>3s} {r['cost']:8.2f} "
              f"{r['residual']:13.3e} {r['angle_error']:9.2e} {r['residual_rigid']:9.2e}")
    print("NLP: building the NLP and its solver (0 when cached); guess: armocp's warm-start simulation, scaling and initial")
    print("point (python-control's initial guess is prepared before its timer starts: 0 here); total: NLP + guess + solve;")
    print("wall: armocp's whole solve_rest_to_rest call (with the verification), python-control's build + solve")
    print("cost: int T''^2 dt of the replayed torque [N^2 m^2 / s^3]; resid tip, angle err [rad]: re-simulated on the")
    print("full model (paper base); rigid: residual tip amplitude re-simulated on the rigid-base model")
    for r in peers:
        print(f"  {r['name']}: {r['status']} (maxiter {r['maxiter']}, {r['simulations']} system simulations)")

    print("issue targets, as measured:")
    for r in ours:
        if r["cached"]:
            continue
        print(f"  {r['name']}: construction + solve < 1 s: {total(r):.3f} s -> {'met' if total(r) < 1.0 else 'not met'}; "
              f"NLP construction shorter than the solve: {r['build']:.3f} vs {r['solve']:.3f} s -> "
              f"{'met' if r['build'] < r['solve'] else 'not met'} (with the guess: {r['build'] + r['guess']:.3f} s -> "
              f"{'met' if r['build'] + r['guess'] < r['solve'] else 'not met'})")
    for p in peers:
        for r in ours:
            if r["cached"]:
                continue
            ratio = total(p) / total(r)
            better = r["residual"] < p["residual"]
            print(f"  {r['name']} vs {p['name']}: {ratio:.0f}x faster, residual {r['residual']:.2e} vs "
                  f"{p['residual']:.2e} m -> {'met' if ratio >= 50 and better else 'not met'}")


if __name__ == "__main__":
    main()
