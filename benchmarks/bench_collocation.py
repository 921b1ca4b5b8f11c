"""Direct collocation against single shooting and rockit-meco on the paper's case, N = 1, 3, 5, 8 modes.

The paper's case (22.5 deg in 5 s, Table 1, S1 = S2 = 1e6, min int T''^2 dt), designed on N modes,
unconstrained and with |tip| <= 10 mm over the manoeuvre, solved by

- collocation on the issue's mesh, ``Collocation(60, 5)`` (base "auto": rigid in the NLP where the mesh
  does not resolve it);
- collocation on a mesh that resolves the design modes, ``Collocation(max(60, resolving_intervals(problem)), 5)``
  (omega h <= 8 for the arm's highest free-hub mode) with the compliant base in the NLP (N <= 5; with
  ``--all`` also N = 8);
- with ``--fatrop``, the same resolving mesh solved by fatrop instead of IPOPT (``SolverOptions(solver="fatrop")``,
  the NLP stage by stage, armocp.ocp.collocation.fatrop), N <= 3 (on five modes fatrop did not converge in 12
  iterations where IPOPT takes 4, and fatrop has no time limit);
- with ``--warm``, the same resolving mesh warm-started from single shooting's result
  (``initial_guess=``: its torque and the states simulated from it); the row's time is the whole of both calls;
- with ``--split``, under each armocp collocation row where its wall time went: the warm start's simulation,
  the rest of the construction (the NLP's build, or its cache), IPOPT's evaluations of the Lagrangian's Hessian,
  of the constraints' Jacobian and of the rest (``stats["evaluation_times"]``), IPOPT's own work (the linear
  algebra, MUMPS, and the rest of the solve), the verification on the design model, and the rest of the call
  (the verification on the richer model, the model's creation);
- the collocation rows above are the full transcription (``condensed=False``); with ``--condensed``
  (unconstrained case), under the resolving mesh's row, the same mesh and base by the condensed transcription
  (what ``Collocation()``'s default ``condensed="auto"`` takes for this problem; ``condensed=True``,
  armocp.ocp.collocation.condensed: IPOPT's
  variables are the mesh states and the jerk only, each interval's collocation-point accelerations the root of its
  block, with the implicit function theorem's exact derivatives), timed the same way (the whole call); the same
  discrete equations, so it prints the two torques' largest difference over the torque's peak, both costs and the
  block solves' counts; on eight modes without ``--all`` the condensed row alone; with ``--coarse``, also the
  condensed transcription on the mesh with omega h <= 10
  (``resolving_intervals(problem, 10.0)``);
- single shooting, the default method;
- rockit-meco's ``DirectCollocation(degree=5, scheme="radau", N=60)`` on the same mesh, states, torque and
  jerk scaled by the same magnitudes armocp's NLP uses (the warm start's peaks, T_n), the same objective,
  end conditions and IPOPT tolerance, IPOPT's defaults otherwise, the rigid-base twin as the NLP model
  (as armocp's base="auto" does), started from the cycloid's rigid-body motion (one run each, N <= 5;
  skipped when rockit is not installed).

Each armocp row is the whole call ``solve_rest_to_rest(problem, method)`` on a fresh model (build,
solve, verification on the design model and on the richer model, N + 2 modes), median of ``--runs``;
the residuals are re-simulated (armocp.ocp.verify) for every method alike. Columns: wall time [s],
the process's CPU time [s] (the wall time moves with the machine's load, the CPU time less), IPOPT (or
Newton) iterations, status, residual tip amplitude on the design model and on N + 2 modes [m], the
largest omega h of the arm's modes on the mesh, the verified peak |tip| [mm]; the machine's load average
(1 min) after each row. Prints, asserts nothing.

    python benchmarks/bench_collocation.py [--runs 3] [--modes 1,3,5,8] [--cases unconstrained,tip] [--all]
                                           [--no-rockit] [--fatrop] [--warm] [--split] [--condensed] [--coarse]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

import armocp
from armocp.ocp import Collocation, RestToRest, SingleShooting, SolverOptions, resolving_intervals, solve_rest_to_rest, verify

ANGLE, DURATION, TIP = math.radians(22.5), 5.0, 0.01


def _problem(model, constrained):
    return RestToRest(model, ANGLE, DURATION, constraints={"tip_deflection": TIP} if constrained else {})


def _peak_tip(ver):
    checks = [c for c in ver.constraints if c.name == "tip_deflection"]
    if checks:
        return 1e3 * max(checks[0].largest, -checks[0].smallest)
    tr = ver.trajectory
    return 1e3 * float(np.abs(tr.tip_deflection[tr.t <= DURATION]).max())


def _armocp(n, constrained, method, runs, base="auto", solver="ipopt", warm=False):
    p = armocp.ArmParameters.paper()
    out = []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        model = armocp.ArmModel(p, tuple(range(1, n + 1)))
        pr = _problem(model, constrained)
        m = method(pr)
        kw = {"base": base, "options": SolverOptions(solver=solver)} if isinstance(m, Collocation) else {}
        if warm:                                       # from single shooting's result, timed with it
            kw["initial_guess"] = solve_rest_to_rest(pr, SingleShooting())
        r = solve_rest_to_rest(pr, m, **kw)
        out.append((time.perf_counter() - t0, time.process_time() - c0, r, m))
    t, c = statistics.median(x[0] for x in out), statistics.median(x[1] for x in out)
    _, _, r, m = out[-1]
    return (t, c), r, m


def _row(label, n, t, it, status, own, richer, wh, tip):
    wh_txt = f"{wh:7.3g}" if wh is not None else f"{'-':>7s}"
    wall, cpu = t
    print(f"{n:2d} {label:34s} {wall:8.2f} {cpu:8.2f} {it:>5} {status[:22]:22s} {own:11.3e} {richer:11.3e} {wh_txt} "
          f"{tip:8.3f} {os.getloadavg()[0]:5.1f}", flush=True)


def _split(t, r):
    """Where the whole call's wall time ``t[0]`` went (see the module's ``--split``)."""
    s = r.stats
    ev = s["evaluation_times"]
    ipopt_rest = s["solve_time"] - sum(ev.values())
    known = s["construction_time"] + s["solve_time"] + s["verification_time"]
    print(f"   split [s]: warm start {s['warm_start_time']:.2f}, build {s['construction_time'] - s['warm_start_time']:.2f}"
          f"; IPOPT: Hessian {ev['hessian']:.2f}, Jacobian {ev['jacobian']:.2f}, other evaluations {ev['other']:.2f}, "
          f"its own (linear algebra) {ipopt_rest:.2f}; verification {s['verification_time']:.2f}, "
          f"richer model and the rest {t[0] - known:.2f}", flush=True)


def _condensed_rows(n, full, runs, split, coarse):
    """The condensed transcription (``--condensed``) on the resolving mesh, the compliant base in the NLP, beside the
    full transcription's result ``full`` (on the same mesh; None: the condensed row alone); with ``coarse`` also on
    the mesh with omega h <= 10."""
    meshes = [lambda pr: Collocation(max(60, resolving_intervals(pr)), 5, condensed=True)]
    if coarse:
        meshes.append(lambda pr: Collocation(resolving_intervals(pr, 10.0), 5, condensed=True))
    for mesh in meshes:
        t, r, m = _armocp(n, False, mesh, runs, base="flexible")
        _row(f"condensed {m.intervals} x R-5, flexible", n, t, r.stats["iterations"], str(r.status),
             r.verification.residual_tip_amplitude, r.richer.residual_tip_amplitude, r.stats["arm_omega_h"],
             _peak_tip(r.verification))
        if split:
            _split(t, r)
        c = r.stats["condensed"]
        text = (f"   condensed: {r.stats['n_variables']} variables; {c['block_solves']} block solves, {c['jacobians']} "
                f"block Jacobians, {c['chord']} chord steps, {c['hessians']} Hessians")
        if full is not None and m.intervals == full.stats["intervals"]:
            grid = np.linspace(0.0, DURATION, 20 * m.intervals + 1)
            ref = full.torque(grid)
            text += (f"; against the full NLP ({full.stats['n_variables']} variables): largest torque difference / "
                     f"peak {np.abs(r.torque(grid) - ref).max() / np.abs(ref).max():.2e}, cost {r.cost:.12g} "
                     f"(full {full.cost:.12g})")
        print(text, flush=True)


def _arm_omega_h(model, intervals):
    from armocp.ocp.collocation.nlp_model import _highest_arm_frequency

    return _highest_arm_frequency(model) * DURATION / intervals


def _rockit(n, constrained, intervals=60, degree=5, max_time=300.0):
    """rockit-meco's DirectCollocation on the same problem; (time, iterations, status, torque) or an error text."""
    import casadi as ca
    import rockit

    from armocp import cycloidal_torque, simulate
    from armocp.inputs import PiecewiseQuadraticTorque
    from armocp.ocp.collocation.nlp_model import _rigid_twin
    from armocp.ocp.problem import _torque_scale

    p = armocp.ArmParameters.paper()
    t0, c0 = time.perf_counter(), time.process_time()
    design = armocp.ArmModel(p, tuple(range(1, n + 1)))
    model = _rigid_twin(design)                       # the NLP's model, as armocp's base="auto"
    guess = cycloidal_torque(model, ANGLE, DURATION)
    grid = np.linspace(0.0, DURATION, intervals + 1)
    warm = simulate(model, guess, DURATION, t_eval=np.linspace(0.0, DURATION, 20 * intervals + 1), rtol=1e-8,
                    atol=1e-11)
    xs = np.maximum(np.abs(warm.x).max(axis=1), 1e-12)
    xs[model.i_theta] = max(xs[model.i_theta], ANGLE)
    Tn = _torque_scale(model, ANGLE, DURATION)
    dTn = Tn / DURATION * 2 * math.pi
    un = dTn / DURATION * 2 * math.pi
    ocp = rockit.Ocp(T=DURATION)
    # scaled by hand (x = ys xs, T = T_n Ts, ...): rockit's own scale= on a vector state fails in 0.6.7
    states = [ocp.state() for _ in range(model.n_states)]
    xsc, Ts, dTs, us = ca.vertcat(*states), ocp.state(), ocp.state(), ocp.control()
    x, T, dT, u = xsc * ca.DM(xs), Ts * Tn, dTs * dTn, us * un
    rates = model.ode(x, T) / ca.DM(xs)
    for k, v in enumerate(states):
        ocp.set_der(v, rates[k])
    ocp.set_der(Ts, dT / Tn)
    ocp.set_der(dTs, u / dTn)
    end = np.zeros(model.n_states)
    end[model.i_theta] = ANGLE / xs[model.i_theta]
    ocp.subject_to(ocp.at_t0(xsc) == 0)
    ocp.subject_to(ocp.at_tf(xsc) == end)
    for v in (Ts, dTs):
        ocp.subject_to(ocp.at_t0(v) == 0)
        ocp.subject_to(ocp.at_tf(v) == 0)
    if constrained:
        tip = p.length * ca.dot(ca.DM(model.tip_values), x[model.i_q]) / TIP
        ocp.subject_to(-1 <= (tip <= 1))
    ocp.add_objective(ocp.integral(us**2))
    # the cycloid's rigid-body motion as the guess (rockit 0.6.7's set_initial fails on a sampled array for
    # DirectCollocation: an expression of time instead)
    s_ = 2 * math.pi * ocp.t / DURATION
    ocp.set_initial(states[model.i_theta], ANGLE * (ocp.t / DURATION - ca.sin(s_) / (2 * math.pi)) / xs[model.i_theta])
    ocp.set_initial(states[model.n_dof + model.i_theta], ANGLE / DURATION * (1 - ca.cos(s_)) / xs[model.n_dof + model.i_theta])
    ocp.set_initial(Ts, guess.amplitude * ca.sin(s_) / Tn)
    ocp.method(rockit.DirectCollocation(degree=degree, scheme="radau", N=intervals))
    ocp.solver("ipopt", {"ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-9, "ipopt.mu_strategy": "adaptive",
                         "ipopt.max_wall_time": max_time, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False})
    try:
        sol = ocp.solve()
        stats = sol.stats
    except RuntimeError:
        sol = ocp.non_converged_solution
        stats = sol.stats
    _, Tv = sol.sample(T, grid="control")
    _, dTv = sol.sample(dT, grid="control")
    _, uv = sol.sample(u, grid="control")
    Tv, dTv, uv = (np.asarray(v, dtype=float).ravel() for v in (Tv, dTv, uv))
    torque = PiecewiseQuadraticTorque(grid, float(Tv[0]), float(dTv[0]), uv[:intervals])
    return ((time.perf_counter() - t0, time.process_time() - c0), int(stats.get("iter_count", -1)),
            str(stats.get("return_status", "?")), torque)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3, help="runs per armocp row (the median is printed)")
    ap.add_argument("--modes", default="1,3,5,8")
    ap.add_argument("--all", action="store_true", help="also the resolving mesh on 8 modes")
    ap.add_argument("--no-rockit", action="store_true")
    ap.add_argument("--fatrop", action="store_true", help="also the resolving mesh solved by fatrop (N <= 3)")
    ap.add_argument("--warm", action="store_true", help="also the resolving mesh warm-started from single shooting")
    ap.add_argument("--split", action="store_true", help="where each collocation row's time went")
    ap.add_argument("--condensed", action="store_true", help="the condensed transcription beside the resolving mesh "
                    "(unconstrained)")
    ap.add_argument("--coarse", action="store_true", help="with --condensed, also on the mesh with omega h <= 10")
    ap.add_argument("--cases", default="unconstrained,tip", help="unconstrained, tip (|tip| <= 10 mm) or both")
    args = ap.parse_args()
    cases = [c.strip() for c in args.cases.split(",")]
    if not cases or set(cases) - {"unconstrained", "tip"}:
        ap.error(f"--cases={args.cases!r}; allowed: unconstrained, tip or both, comma-separated")
    modes = [int(v) for v in args.modes.split(",")]
    try:
        import rockit  # noqa: F401
        have_rockit = not args.no_rockit
    except ImportError:
        have_rockit = False
    p = armocp.ArmParameters.paper()
    blas = {k: os.environ[k] for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS") if k in os.environ}
    print(f"paper's case, 22.5 deg in 5 s, designed on N modes, verified on N and N + 2 modes; armocp rows: the whole "
          f"call, median of {args.runs} (fresh model each run); rockit: one run; BLAS threads: {blas or 'as set by default'}")
    for constrained in [c == "tip" for c in ("unconstrained", "tip") if c in cases]:
        print(f"\n{'|tip| <= 10 mm over the manoeuvre' if constrained else 'unconstrained'}")
        print(f"{'N':>2s} {'method':34s} {'time [s]':>8s} {'cpu [s]':>8s} {'iter':>5s} {'status':22s} {'own [m]':>11s} "
              f"{'N+2 [m]':>11s} {'max wh':>7s} {'tip [mm]':>8s} {'load':>5s}")
        for n in modes:
            t, r, m = _armocp(n, constrained, lambda pr: Collocation(60, 5, condensed=False), args.runs)
            _row("collocation 60 x Radau-5, full", n, t, r.stats["iterations"], str(r.status),
                 r.verification.residual_tip_amplitude, r.richer.residual_tip_amplitude, r.stats["arm_omega_h"],
                 _peak_tip(r.verification))
            if args.split:
                _split(t, r)
            if n <= 5 or args.all:
                t, r, m = _armocp(n, constrained, lambda pr: Collocation(max(60, resolving_intervals(pr)), 5,
                                                                            condensed=False),
                                  args.runs, base="flexible")
                _row(f"collocation {m.intervals} x R-5, flex., full", n, t, r.stats["iterations"], str(r.status),
                     r.verification.residual_tip_amplitude, r.richer.residual_tip_amplitude, r.stats["arm_omega_h"],
                     _peak_tip(r.verification))
                if args.split:
                    _split(t, r)
                if args.condensed and not constrained:
                    _condensed_rows(n, r, args.runs, args.split, args.coarse)
            elif args.condensed and not constrained:          # the default route alone (the full one takes minutes)
                _condensed_rows(n, None, args.runs, args.split, args.coarse)
            if args.warm and (n <= 5 or args.all):
                t, r, m = _armocp(n, constrained, lambda pr: Collocation(max(60, resolving_intervals(pr)), 5,
                                                                            condensed=False),
                                  args.runs, base="flexible", warm=True)
                _row(f"coll. {m.intervals} x R-5, flex., from SS", n, t, r.stats["iterations"], str(r.status),
                     r.verification.residual_tip_amplitude, r.richer.residual_tip_amplitude, r.stats["arm_omega_h"],
                     _peak_tip(r.verification))
            if args.fatrop and n <= 3:
                t, r, m = _armocp(n, constrained, lambda pr: Collocation(max(60, resolving_intervals(pr)), 5,
                                                                            condensed=False),
                                  args.runs, base="flexible", solver="fatrop")
                _row(f"collocation {m.intervals} x Radau-5, fatrop", n, t, r.stats["iterations"], str(r.status),
                     r.verification.residual_tip_amplitude, r.richer.residual_tip_amplitude, r.stats["arm_omega_h"],
                     _peak_tip(r.verification))
            t, r, m = _armocp(n, constrained, lambda pr: SingleShooting(), args.runs)
            _row("single shooting (default)", n, t, r.stats.get("iterations", -1), str(r.status),
                 r.verification.residual_tip_amplitude, r.richer.residual_tip_amplitude, None,
                 _peak_tip(r.verification))
            if have_rockit and n <= 5:
                try:
                    t, it, status, torque = _rockit(n, constrained)
                except Exception as e:  # noqa: BLE001 - a peer's failure is a row, not the end of the table
                    print(f"{n:2d} {'rockit DirectCollocation 60 x 5':34s} failed: {type(e).__name__}: {e}"[:200])
                    continue
                model = armocp.ArmModel(p, tuple(range(1, n + 1)))
                pr = _problem(model, constrained)
                own = verify(pr, torque)
                richer = verify(_problem(armocp.ArmModel(p, tuple(range(1, n + 3))), constrained), torque)
                _row("rockit DirectCollocation 60 x 5", n, t, it, status, own.residual_tip_amplitude,
                     richer.residual_tip_amplitude, _arm_omega_h(model, 60), _peak_tip(own))


if __name__ == "__main__":
    main()
