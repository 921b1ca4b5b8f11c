"""The ``armocp`` command line: run problem files, list the bundled ones, quick simulations."""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["main", "run_problem"]

EXIT_USAGE = 2
EXIT_NOT_SOLVED = 1


class UserError(Exception):
    """An error in what the user asked for: printed as one line, exit code 2."""


def run_problem(path: str | Path, out: str | Path, *, force: bool = False, quiet: bool = False,
                verbose: bool = False) -> dict[str, Any]:
    """Run a problem file and write its outputs to ``out``; returns the summary dict.

    The directory is written in a temporary sibling and renamed into place at the end, so an
    error never leaves a partial result; an existing ``out`` is replaced only with ``force``.
    """
    from .problems import load_problem
    return run_loaded(load_problem(path), out, force=force, quiet=quiet, verbose=verbose)


def run_loaded(problem: Any, out: str | Path, *, force: bool = False, quiet: bool = False,
               verbose: bool = False) -> dict[str, Any]:
    """Run a validated :class:`armocp.problems.Problem` (see :func:`run_problem`).

    ``verbose`` shows IPOPT's iteration log live (OCP tasks); unless ``quiet``, long work shows a
    progress bar on stderr and the summary is printed at the end.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out} exists and is not a directory")
    if out.exists() and not force:
        raise UserError(f"{out} exists; use --force to overwrite it")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)                      # mkdtemp makes it 0700; the result is an ordinary directory
    try:
        runner = {"simulate": _run_simulate, "rest_to_rest": _run_ocp, "minimum_time": _run_ocp,
                  "campbell": _run_campbell, "floquet": _run_floquet, "sweep": _run_sweep}[problem.task]
        try:
            summary, printer = runner(problem, tmp, quiet=quiet, verbose=verbose)
        except ValueError as err:                  # a request the physics or the solver options cannot take
            raise UserError(str(err)) from None
        from .simulate import jsonable
        (tmp / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
        old = None
        if out.exists():                           # keep the old result until the new one is in place
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
            os.replace(out, old / "result")
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if not quiet:
        printer(summary, out)
    return summary


def _header(problem: Any, model: Any) -> dict[str, Any]:
    return {
        "problem": problem.name, "description": problem.description, "source": problem.source,
        "task": problem.task, "modes": list(problem.modes), "formulation": problem.formulation,
        "parameters": {k: getattr(problem.params, k) for k in (
            "length", "flexural_rigidity", "mass_per_length", "hub_radius", "hub_mass", "setting_angle",
            "S1", "S2", "damping_ratio")},
        "linear_clamped_frequencies_rad_s": [float(w) for w in model.natural_frequencies],
    }


def _save_trajectory(problem: Any, traj: Any, tmp: Path, title: str) -> None:
    if problem.outputs["csv"]:
        traj.save(tmp / "trajectory.csv")
    if problem.outputs["npz"]:
        traj.save(tmp / "trajectory.npz")
    if problem.outputs["plots"]:
        from .plotting import plot_trajectory
        plot_trajectory(traj, tmp / "trajectory.png", title=title)


def _run_simulate(problem: Any, tmp: Path, *, quiet: bool, verbose: bool) -> tuple[dict[str, Any], Any]:
    from .report import manoeuvre_summary
    from .simulate import IntegrationError, simulate

    model = problem.model()
    x0 = model.state(**problem.initial) if problem.initial else None
    try:
        traj = simulate(model, problem.torque, problem.t_final, t_eval=problem.t_eval(), x0=x0,
                        rtol=problem.rtol, atol=problem.atol, method=problem.method)
    except IntegrationError as err:
        raise UserError(str(err)) from None
    summary = _header(problem, model)
    summary["torque"] = repr(problem.torque)
    if problem.manoeuvre_end < problem.t_final:
        summary["manoeuvre"] = manoeuvre_summary(traj, problem.manoeuvre_end)
    summary["simulation"] = {k: traj.stats[k] for k in ("method", "rtol", "atol", "nsteps", "nfevals",
                                                         "wall_time", "restarts_at") if k in traj.stats}
    _save_trajectory(problem, traj, tmp, problem.name)
    return summary, _print_summary


def _length(x: float) -> str:
    """A length [m] in the unit that shows it (m, mm, um, nm)."""
    if not math.isfinite(x):
        return f"{x}"
    for unit, f in (("m", 1.0), ("mm", 1e3), ("um", 1e6), ("nm", 1e9)):
        if abs(x) * f >= 1.0 or unit == "nm":
            return f"{x * f:.4g} {unit}"
    return f"{x:.4g} m"  # pragma: no cover


def _run_ocp(problem: Any, tmp: Path, *, quiet: bool, verbose: bool) -> tuple[dict[str, Any], Any]:
    import numpy as np

    from .inputs import cycloidal_torque
    from .model import ArmModel
    from .ocp import Collocation, RestToRest, cycloid_duration, minimum_time, solve_refined
    from .shaping import shaped_torque

    o = problem.options
    model = problem.model()
    method = Collocation(o["intervals"], o["degree"], o["scheme"])
    from .ocp import SolverOptions
    common = dict(coast=o["coast"], options=SolverOptions(max_time=o["max_time"], verbose=verbose), base=o["base"])
    robust_models: tuple = ()
    if problem.task == "rest_to_rest":
        if "robust" in o:
            robust_models = tuple(ArmModel(problem.params.with_rigidity_error(f), problem.modes, problem.formulation,
                                           nodes=problem.nodes) for f in o["robust"]["rigidity_factors"])
        rb = o.get("robust", {})
        pr = RestToRest(model, o["angle"], o["duration"], torque_bound=o["torque_bound"], rate_bound=o["rate_bound"],
                        zero_end_torque=o["zero_end_torque"], objective=o["objective"], robust_models=robust_models,
                        robust_measure=rb.get("measure", "worst"), robust_weight=rb.get("weight", 1.0))
        res = solve_refined(pr, method, residual_tol=o["residual_tol"], max_intervals=o["max_intervals"],
                            progress=not quiet, **common)
        paper_duration = o["duration"]
    else:
        res = minimum_time(model, o["angle"], o["torque_bound"], rate_bound=o["rate_bound"],
                           residual_tol=o["residual_tol"], method=method, smoothing=o["smoothing"], **common)
        # the paper's cycloid at the duration where its peak equals the bound
        paper_duration = cycloid_duration(model, o["angle"], o["torque_bound"])
    if res.verification is None:                   # pragma: no cover - verification is always requested here
        raise UserError(f"the OCP did not produce a result: {res.status}: {res.message}")
    v = res.verification
    tf = res.final_time
    summary = _header(problem, model)
    stats = {k: res.stats[k] for k in ("ipopt_status", "iterations", "construction_time", "solve_time", "nlp_cached",
                                       "n_variables", "n_constraints", "intervals", "degree", "scheme",
                                       "transcription_base", "base_in_nlp", "base_switch", "final_time", "peak_torque",
                                       "refinement", "smoothing")
             if k in res.stats}
    summary["ocp"] = {"status": res.status, "message": res.message, "cost": res.cost, "angle_rad": o["angle"],
                      "torque_bound_Nm": o["torque_bound"], "rate_bound_Nm_s": o["rate_bound"], "stats": stats,
                      "verification": {"residual_tip_amplitude_m": v.residual_tip_amplitude,
                                       "residual_base_amplitude_m": v.residual_base_amplitude,
                                       "final_angle_error_rad": v.final_angle_error,
                                       "state_mismatch": v.state_mismatch, "coast_s": v.coast}}
    if robust_models:
        summary["robust"] = [{"rigidity_factor": f, "residual_tip_amplitude_m": rv.residual_tip_amplitude}
                             for f, rv in zip(o["robust"]["rigidity_factors"], res.robust)]
    # baselines beside the optimal torque, simulated the same way (rtol 1e-10, the same coast)
    from .report import manoeuvre_summary
    from .simulate import simulate
    paper = cycloidal_torque(model, o["angle"], paper_duration)
    runs = {"optimal": (res.torque, tf, v.trajectory)}
    for name in o["compare"]:
        T = paper if name == "paper" else shaped_torque(model, paper, name)
        te = paper_duration if name == "paper" else T.duration
        t_end = te + o["coast"]
        runs[name] = (T, te, simulate(model, T, t_end, t_eval=np.linspace(0.0, t_end, int(200 * t_end) + 1),
                                      rtol=1e-10, atol=1e-13))
    comparison = {}
    for name in [*o["compare"], "optimal"]:
        _, te, traj = runs[name]
        m = manoeuvre_summary(traj, te)
        comparison[name] = {"manoeuvre_end_s": te, **{k: m[k] for k in (
            "residual_tip_amplitude_m", "peak_tip_deflection_m", "peak_torque_Nm", "torque_energy_N2m2s")}}
    summary["comparison"] = comparison
    _save_trajectory(problem, v.trajectory, tmp, f"{problem.name}: optimal torque, verified")
    t = v.trajectory.t
    if problem.outputs["csv"]:
        names = list(comparison)
        np.savetxt(tmp / "torque.csv", np.column_stack([t] + [runs[n][0](t) for n in names]), delimiter=",",
                   header=",".join(["t [s]"] + [f"{n} [N m]" for n in names]), comments="")
    if problem.outputs["plots"]:
        from .plotting import plot_trajectory
        names = list(comparison)
        plot_trajectory([runs[n][2] for n in names], tmp / "comparison.png",
                        title=f"{problem.name}: optimal and baseline torques", labels=names)
    return summary, _print_ocp


def _print_ocp(summary: dict[str, Any], out: Path) -> None:
    o = summary["ocp"]
    st = o["stats"]
    print(f"{summary['problem']}: {summary['task']}, modes {summary['modes']}, {summary['description']}")
    print(f"  status                   {o['status']}: {o['message']}")
    mesh = st.get("refinement")
    print(f"  NLP                      {st['intervals']} x {st['scheme']}-{st['degree']}, {st['iterations']} iterations, "
          f"construction {st['construction_time']:.3f} s, solve {st['solve_time']:.3f} s"
          + (f"; meshes {[n for n, _ in mesh]}" if mesh else ""))
    if "smoothing" in st:
        print("  minimum time tries       " + "; ".join(f"w {w:g}: {tf:.4f} s, {_length(r)}" for w, tf, r, _ in st["smoothing"]))
    ver = o["verification"]
    print(f"  verified (CVODES 1e-10)  residual tip {_length(ver['residual_tip_amplitude_m'])}, final angle error "
          f"{ver['final_angle_error_rad']:.2e} rad, base {_length(ver['residual_base_amplitude_m'])}")
    comp = summary["comparison"]
    names = list(comp)
    print("  " + f"{'(coast: max |tip - mean|)':26s}" + "".join(f"{n:>15s}" for n in names))
    for key, label, fmt in (("manoeuvre_end_s", "duration [s]", lambda x: f"{x:.4f}"),
                            ("residual_tip_amplitude_m", "residual tip", _length),
                            ("peak_tip_deflection_m", "peak tip deflection", _length),
                            ("peak_torque_Nm", "peak torque [N m]", lambda x: f"{x:.4f}"),
                            ("torque_energy_N2m2s", "int T^2 dt [N^2 m^2 s]", lambda x: f"{x:.4f}")):
        print("  " + f"{label:26s}" + "".join(f"{fmt(comp[n][key]):>15s}" for n in names))
    if "paper" in comp and comp["optimal"]["residual_tip_amplitude_m"] > 0:
        ratio = comp["paper"]["residual_tip_amplitude_m"] / comp["optimal"]["residual_tip_amplitude_m"]
        print(f"  the optimal torque leaves {ratio:.3g} times less residual vibration than the paper's")
    for r in summary.get("robust", []):
        print(f"  robust model EI x {r['rigidity_factor']:<6g}   residual tip {_length(r['residual_tip_amplitude_m'])}")
    print(f"  written to               {out}/")


def _run_campbell(problem: Any, tmp: Path, *, quiet: bool, verbose: bool) -> tuple[dict[str, Any], Any]:
    import numpy as np

    from .linear import campbell
    o = problem.options
    model = problem.model()
    speeds = np.linspace(0.0, o["speed_max"], o["n_speeds"])
    try:
        res = campbell(model, speeds, hub=o["hub"])
    except ValueError as err:
        raise UserError(str(err)) from None
    summary = _header(problem, model)
    unstable = speeds[np.any(res.growth > 1e-8, axis=1)]
    summary["campbell"] = {"hub": o["hub"], "speed_max_rad_s": o["speed_max"], "n_speeds": o["n_speeds"],
                           "frequencies_at_rest_rad_s": res.frequencies[0].tolist(),
                           "frequencies_at_speed_max_rad_s": res.frequencies[-1].tolist(),
                           "unstable_speeds_rad_s": [float(unstable.min()), float(unstable.max())] if unstable.size else []}
    if problem.outputs["csv"]:
        k = res.frequencies.shape[1]
        np.savetxt(tmp / "campbell.csv", np.column_stack([speeds, res.frequencies, res.growth]), delimiter=",",
                   header=",".join(["hub_speed [rad/s]"] + [f"omega_{i + 1} [rad/s]" for i in range(k)]
                                   + [f"growth_{i + 1} [1/s]" for i in range(k)]), comments="")
    if problem.outputs["npz"]:
        np.savez(tmp / "campbell.npz", hub_speeds=speeds, frequencies=res.frequencies, growth=res.growth)
    if problem.outputs["plots"]:
        res.plot(tmp / "campbell.png", title=problem.name)
    return summary, _print_campbell


def _print_campbell(summary: dict[str, Any], out: Path) -> None:
    c = summary["campbell"]
    print(f"{summary['problem']}: Campbell diagram, modes {summary['modes']}, {c['hub']} hub, "
          f"0 ... {c['speed_max_rad_s']:g} rad/s")
    print("  at rest                  " + ", ".join(f"{w:.4f}" for w in c["frequencies_at_rest_rad_s"]) + " rad/s")
    print(f"  at {c['speed_max_rad_s']:<8g} rad/s        " + ", ".join(f"{w:.4f}" for w in c["frequencies_at_speed_max_rad_s"])
          + " rad/s")
    u = c["unstable_speeds_rad_s"]
    print("  unstable speeds          " + (f"{u[0]:g} ... {u[1]:g} rad/s" if u else "none on the grid"))
    print(f"  written to               {out}/")


def _run_floquet(problem: Any, tmp: Path, *, quiet: bool, verbose: bool) -> tuple[dict[str, Any], Any]:
    import numpy as np
    from tqdm.std import tqdm

    from .linear import floquet_sweep
    o = problem.options
    model = problem.model()
    speeds = np.asarray(o["speeds"], dtype=float)
    mult, growth = np.full(speeds.size, np.nan), np.full(speeds.size, np.nan)
    for i, w in enumerate(tqdm(speeds, desc="floquet", unit="speed", disable=quiet, leave=False)):
        fs = floquet_sweep(model, [float(w)], hub=o["hub"])      # nan where no periodic orbit is found
        mult[i], growth[i] = fs.max_multiplier[0], fs.growth[0]
    summary = _header(problem, model)
    summary["floquet"] = {"hub": o["hub"], "speeds_rad_s": speeds.tolist(), "max_multiplier": mult.tolist(),
                          "growth_rate_1_s": growth.tolist(),
                          "largest_growth_rate_1_s": float(np.nanmax(growth)) if np.isfinite(growth).any() else None,
                          "unstable_speeds_rad_s": speeds[growth > 1e-5].tolist(),
                          "no_orbit_speeds_rad_s": speeds[np.isnan(mult)].tolist()}
    if problem.outputs["csv"]:
        np.savetxt(tmp / "floquet.csv", np.column_stack([speeds, mult, growth]), delimiter=",",
                   header="hub_speed [rad/s],max |multiplier|,growth rate [1/s]", comments="")
    if problem.outputs["plots"]:
        from .plotting import _finish, _plt
        fig, ax = _plt().subplots(figsize=(7, 3.5), constrained_layout=True)
        ax.plot(speeds, growth, "o-")
        ax.axhline(0.0, color="0.5", lw=0.8)
        for w in speeds[np.isnan(mult)]:
            ax.axvline(w, color="r", ls=":", lw=0.8)
        ax.set_xlabel("hub speed Ω [rad/s]")
        ax.set_ylabel("growth rate ln|μ|/T [1/s]")
        ax.set_title(f"{problem.name}: Floquet (dotted: no periodic orbit found)")
        ax.grid(alpha=0.3)
        _finish(fig, tmp / "floquet.png")
    return summary, _print_floquet


def _print_floquet(summary: dict[str, Any], out: Path) -> None:
    f = summary["floquet"]
    print(f"{summary['problem']}: Floquet stability, modes {summary['modes']}, {f['hub']} hub, S1 = "
          f"{summary['parameters']['S1']:g}, S2 = {summary['parameters']['S2']:g}")
    for w, m, g in zip(f["speeds_rad_s"], f["max_multiplier"], f["growth_rate_1_s"]):
        state = "no periodic orbit found" if m is None or not math.isfinite(m) else ("unstable" if g > 1e-5 else "stable")
        mm = m if m is not None else float("nan")
        gg = g if g is not None else float("nan")
        print(f"  {w:8.4g} rad/s   max |mu| {mm:.10f}   growth {gg:+.3e} 1/s   {state}")
    print(f"  written to               {out}/")


def _dig(summary: dict[str, Any], path: str) -> Any:
    value: Any = summary
    for part in path.split("."):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def sweep_case(case: int, document: dict[str, Any], out: str, outputs: tuple[str, ...]) -> dict[str, Any]:
    """One case of a sweep problem: run it into ``out`` (quietly) and pick ``outputs`` from its summary."""
    from .problems import parse_problem
    summary = run_loaded(parse_problem(document, source=f"sweep case {case}"), out, quiet=True)
    row = {}
    for path in outputs:
        try:
            row[path] = _dig(summary, path)
        except (KeyError, IndexError, TypeError, ValueError):
            raise KeyError(f"{path!r} is not in the summary of a {document['problem']['task']} case") from None
    return row


def _run_sweep(problem: Any, tmp: Path, *, quiet: bool, verbose: bool) -> tuple[dict[str, Any], Any]:
    import numpy as np

    from .sweep import sweep
    o = problem.options
    cases = [{"case": i, "document": doc, "out": str(tmp / "cases" / f"{i:03d}"), "outputs": o["outputs"]}
             for i, doc in enumerate(o["documents"])]
    (tmp / "cases").mkdir()
    res = sweep(sweep_case, cases, executor="serial" if o["executor"] == "serial" else None, progress=not quiet)
    rows = []
    for i, v in enumerate(o["values"]):
        row = {"case": i, o["parameter"]: v, "error": res.column("error")[i]}
        for path in o["outputs"]:
            col = res.column(path) if path in res.outputs else np.full(len(cases), np.nan)
            row[path] = col[i].item() if hasattr(col[i], "item") else col[i]
        rows.append(row)
    summary = {"problem": problem.name, "description": problem.description, "source": problem.source, "task": "sweep",
               "base_task": o["base_task"], "parameter": o["parameter"], "n_cases": len(rows),
               "n_failed": int(res.n_failed), "wall_time_s": res.elapsed, "rows": rows}
    if problem.outputs["csv"]:
        import csv
        with open(tmp / "sweep.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()} for r in rows)
    numeric = [p for p in o["outputs"] if all(isinstance(r[p], (int, float)) and not isinstance(r[p], bool) for r in rows)]
    if problem.outputs["plots"] and numeric and all(isinstance(v, (int, float)) for v in o["values"]):
        from .plotting import _finish, _plt
        fig, axes = _plt().subplots(len(numeric), 1, figsize=(7, 2.4 * len(numeric)), sharex=True, squeeze=False,
                                 constrained_layout=True)
        for ax, path in zip(axes[:, 0], numeric):
            ax.plot(o["values"], [r[path] for r in rows], "o-")
            ax.set_ylabel(path.split(".")[-1], fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel(o["parameter"])
        fig.suptitle(problem.name)
        _finish(fig, tmp / "sweep.png")
    return summary, _print_sweep


def _print_sweep(summary: dict[str, Any], out: Path) -> None:
    rows = summary["rows"]
    cols = [k for k in rows[0] if k not in ("case", "error")]
    print(f"{summary['problem']}: sweep of {summary['base_task']} over {summary['parameter']}, {summary['n_cases']} cases, "
          f"{summary['n_failed']} failed, {summary['wall_time_s']:.1f} s")
    print("  " + "".join(f"{c.split('.')[-1][:22]:>24s}" for c in cols))
    for r in rows:
        cells = [f"{r[c]:.6g}" if isinstance(r[c], float) else str(r[c]) for c in cols]
        print("  " + "".join(f"{c:>24s}" for c in cells) + (f"   error: {r['error']}" if r["error"] else ""))
    print(f"  written to               {out}/ (sweep.csv, one result directory per case in cases/)")


def _print_summary(summary: dict[str, Any], out: Path) -> None:
    print(f"{summary['problem']}: modes {summary['modes']}, {summary['formulation']} model, {summary['torque']}")
    m = summary.get("manoeuvre")
    if m:
        print(f"  final hub angle          {m['final_hub_angle_deg']:.5f} deg at the end of the run, "
              f"{m['coast_mean_hub_angle_deg']:.5f} deg mean over the coast")
        print(f"  peak tip deflection      {_length(m['peak_tip_deflection_m'])}")
        print(f"  residual tip amplitude   {_length(m['residual_tip_amplitude_m'])} "
              f"(over the {m['coast_s']:.3g} s coast after the manoeuvre)")
        f = m["residual_tip_frequency_rad_s"]
        if f is not None and math.isfinite(f):
            print(f"  residual frequency       {f:.4f} rad/s")
        print(f"  peak torque              {m['peak_torque_Nm']:.4f} N m")
    s = summary["simulation"]
    print(f"  simulation               {s['method']}, rtol {s['rtol']:g}, {s['nsteps']} steps, {s['wall_time']:.3f} s")
    print(f"  written to               {out}/")


def _cmd_run(args: argparse.Namespace) -> dict[str, Any]:
    return run_problem(args.file, args.out or Path("results") / Path(args.file).stem, force=args.force,
                       verbose=args.verbose)


def _cmd_list(args: argparse.Namespace) -> None:
    import tomllib

    from .problems import bundled_problems_dir
    folder = Path(args.dir) if args.dir else bundled_problems_dir()
    files = sorted(folder.glob("*.toml"))
    if not files:
        raise UserError(f"no problem files in {folder}")
    for f in files:
        try:
            desc = tomllib.loads(f.read_text()).get("problem", {}).get("description", "")
        except tomllib.TOMLDecodeError:
            desc = "(not valid TOML)"
        print(f"{f.name:32s} {desc}")


def _shortcut(args: argparse.Namespace, name: str, task_tables: dict[str, Any]) -> dict[str, Any]:
    """Build a problem from command-line options, validate it like a file, run it."""
    doc = {"problem": {"name": name, "description": f"armocp {name}", "task": task_tables.pop("task")},
           "parameters": {"setting_angle_deg": args.setting_angle_deg, "S1": args.S1, "S2": args.S2},
           "model": {"modes": args.modes, "formulation": getattr(args, "formulation", "derived")}, **task_tables}
    from .problems import parse_problem
    problem = parse_problem(doc, source="command line")   # validates and reports like a file would
    return run_loaded(problem, args.out or Path("results") / name, force=args.force,
                      verbose=getattr(args, "verbose", False))


def _cmd_simulate(args: argparse.Namespace) -> dict[str, Any]:
    """A quick simulation of the paper's manoeuvre with a few overrides."""
    return _shortcut(args, "simulate", {
        "task": "simulate", "torque": {"kind": "cycloidal", "angle_deg": args.angle_deg, "duration": args.duration},
        "simulate": {"t_final": args.t_final, "rtol": args.rtol}})


def _cmd_solve(args: argparse.Namespace) -> dict[str, Any]:
    """The optimal rest-to-rest torque for the paper's arm with a few overrides."""
    ocp = {"angle_deg": args.angle_deg, "duration": args.duration, "intervals": args.intervals,
           "degree": args.degree, "residual_tol": args.residual_tol, "base": args.base, "compare": ["paper", "zv", "zvd"]}
    if args.torque_bound is not None:
        ocp["torque_bound"] = args.torque_bound
    return _shortcut(args, "solve", {"task": "rest_to_rest", "ocp": ocp})


def _cmd_campbell(args: argparse.Namespace) -> dict[str, Any]:
    """A Campbell diagram of the paper's arm with a few overrides."""
    return _shortcut(args, "campbell", {"task": "campbell", "campbell": {
        "speed_max": args.speed_max, "n_speeds": args.n_speeds, "hub": args.hub}})


def _common(p: argparse.ArgumentParser, name: str) -> None:
    p.add_argument("--modes", type=int, nargs="+", default=[1], help="assumed mode numbers (default 1)")
    p.add_argument("--setting-angle-deg", type=float, default=0.0, help="setting angle Psi [deg] (default 0)")
    p.add_argument("--S1", type=float, default=1e6, help="dimensionless base stiffness (default 1e6; inf: rigid)")
    p.add_argument("--S2", type=float, default=1e6)
    p.add_argument("--out", help=f"output directory (default results/{name})")
    p.add_argument("--force", action="store_true", help="overwrite an existing output directory")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="armocp", description="Flexible rotating arm: model, simulation, optimal control.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a problem file", description="Run a problem file (TOML) and write "
                         "summary.json, time series (CSV, NPZ) and plots to the output directory. Exit codes: 0 "
                         "done, 1 an OCP that did not solve (outputs written, the status says why), 2 bad input.")
    run.add_argument("file", help="problem file (.toml)")
    run.add_argument("--out", help="output directory (default results/<file stem>)")
    run.add_argument("--force", action="store_true", help="overwrite an existing output directory")
    run.add_argument("--verbose", action="store_true", help="show IPOPT's iteration log live (OCP tasks)")
    run.set_defaults(func=_cmd_run)

    ls = sub.add_parser("list", help="list the bundled problem files")
    ls.add_argument("--dir", help="folder to list (default: the bundled problems/)")
    ls.set_defaults(func=_cmd_list)

    sim = sub.add_parser("simulate", help="simulate the paper's cycloidal manoeuvre with overrides")
    _common(sim, "simulate")
    sim.add_argument("--formulation", choices=["derived", "paper"], default="derived")
    sim.add_argument("--angle-deg", type=float, default=22.5, help="rotation [deg]")
    sim.add_argument("--duration", type=float, default=5.0, help="manoeuvre time [s]")
    sim.add_argument("--t-final", type=float, default=10.0, help="end of simulation [s]")
    sim.add_argument("--rtol", type=float, default=1e-10)
    sim.set_defaults(func=_cmd_simulate)

    sol = sub.add_parser("solve", help="optimal rest-to-rest torque (verified) with overrides")
    _common(sol, "solve")
    sol.add_argument("--angle-deg", type=float, default=22.5, help="rotation [deg]")
    sol.add_argument("--duration", type=float, default=5.0, help="manoeuvre time [s]")
    sol.add_argument("--torque-bound", type=float, help="|T| bound [N m] (default none)")
    sol.add_argument("--intervals", type=int, default=40, help="collocation intervals of the first mesh")
    sol.add_argument("--degree", type=int, default=5, help="Radau collocation degree 1..7")
    sol.add_argument("--residual-tol", type=float, default=1e-6, help="verified residual tip amplitude bar [m]")
    sol.add_argument("--base", choices=["auto", "flexible", "rigid"], default="auto",
                     help="the base in the NLP: auto (rigid when the mesh does not resolve it), flexible, rigid")
    sol.add_argument("--verbose", action="store_true", help="show IPOPT's iteration log live")
    sol.set_defaults(func=_cmd_solve)

    cam = sub.add_parser("campbell", help="Campbell diagram (frequencies against hub speed)")
    _common(cam, "campbell")
    cam.add_argument("--speed-max", type=float, default=30.0, help="largest hub speed [rad/s]")
    cam.add_argument("--n-speeds", type=int, default=121)
    cam.add_argument("--hub", choices=["prescribed", "free"], default="free")
    cam.set_defaults(func=_cmd_campbell)
    return parser


def _version() -> str:
    from . import __version__
    return f"armocp {__version__}"


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 done, 1 an OCP or sweep case not solved, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from .problems import ProblemError
    try:
        result = args.func(args)
    except (UserError, ProblemError) as err:
        print(f"armocp: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    # an OCP that ran but did not reach its goal (infeasible, iteration limit, residual above the
    # tolerance), or a sweep with failed or unsolved cases, has written its outputs and says why;
    # the exit code tells scripts
    if isinstance(result, dict):
        unsolved = result.get("ocp", {}).get("status", "solved") != "solved"
        failed_cases = result.get("n_failed", 0) > 0 or any(
            r.get("ocp.status", "solved") != "solved" for r in result.get("rows", []))
        if unsolved or failed_cases:
            return EXIT_NOT_SOLVED
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
