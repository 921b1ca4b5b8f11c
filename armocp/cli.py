"""The ``armocp`` command line: run problem files, list the bundled ones, quick studies.

This module parses arguments, calls :mod:`armocp.tasks` and prints the summaries; nothing else. Exit codes: 0 done; 1 a
summary that missed its goal (:func:`armocp.outcome.goal_missed`: an OCP that did not solve, an unstable closed loop),
a sweep with failed or unsolved cases (outputs written), or a bug (with its traceback); 2 an error in what was asked
(any :class:`~armocp.errors.ArmocpError`: one line on stderr); 130 Ctrl-C; 141 the reader went away (``| head``).

The output directory is checked before the numerical modules (CasADi, SciPy, python-control) are imported, so a refused
``--out`` is reported at once.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import traceback
from pathlib import Path
from typing import Any

from .errors import ArmocpError
from .resultdir import check_output

__all__ = ["main", "run_problem", "build_parser"]

EXIT_NOT_SOLVED = 1
EXIT_BUG = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141          # what a shell reports for a command killed by SIGPIPE (128 + 13)



def run_problem(path: str | os.PathLike[str], out: str | os.PathLike[str], *, force: bool = False, resume: bool = False,
                progress: bool = False, verbose: bool = False) -> dict[str, Any]:
    """:func:`armocp.tasks.run_problem` (kept here for scripts that import it from the command line's module).

    Parameters
    ----------
    path : path
        A problem file, or a bundled problem's name.
    out : path
        The output directory.
    force, resume, progress, verbose : bool
        As in :func:`armocp.tasks.run`.

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    ArmocpError
        What :func:`armocp.tasks.run_problem` raises.
    """
    from .tasks import run_problem as run
    return run(path, out, force=force, resume=resume, progress=progress, verbose=verbose)


def _length(x: float, *, trim: bool = False) -> str:
    """A length [m] in the unit that shows it (m, mm, um, nm), to four digits ("6.000 um"; ``trim``: "1 um")."""
    if not math.isfinite(x):
        return f"{x}"
    for unit, f in (("m", 1.0), ("mm", 1e3), ("um", 1e6), ("nm", 1e9)):
        if abs(x) * f >= 1.0 or unit == "nm":
            return f"{x * f:{'' if trim else '#'}.4g} {unit}"
    return f"{x:.4g} m"  # pragma: no cover


def _modes(n: int) -> str:
    return f"{n} mode{'' if n == 1 else 's'}"                 # "1 mode", "5 modes"


def _print_summary(summary: dict[str, Any], out: Path) -> None:
    print(f"{summary['problem']}: modes {summary['modes']}, {summary['formulation']} model, {summary['torque']}")
    m = summary.get("manoeuvre")
    if m:
        print(f"  final hub angle          {m['final_hub_angle_deg']:.5f} deg at the end of the run, "
              f"{m['coast_mean_hub_angle_deg']:.5f} deg mean over the coast")
        print(f"  peak tip deflection      {_length(m['peak_tip_deflection_m'])}")
        print(f"  residual tip amplitude   {_length(m['residual_tip_amplitude_m'])} "
              f"(largest |tip deflection| over the {m['coast_s']:.3g} s coast after the manoeuvre)")
        f = m["residual_tip_frequency_rad_s"]
        if f is not None and math.isfinite(f):
            print(f"  residual frequency       {f:.4f} rad/s")
        print(f"  peak torque              {m['peak_torque_Nm']:.4f} N m")
    s = summary["simulation"]
    if not m and s.get("no_manoeuvre_section"):
        print(f"  no manoeuvre figures     {s['no_manoeuvre_section']}")
    print(f"  simulation               {s['method']}, rtol {s['rtol']:g}, {s['nsteps']} steps, {s['wall_time']:.3f} s")
    print(f"  written to               {out}/")


def _print_ocp(summary: dict[str, Any], out: Path) -> None:
    o = summary["ocp"]
    st = o["stats"]
    print(f"{summary['problem']}: {summary['task']}, modes {summary['modes']}"
          + (f", {summary['description']}" if summary["description"] else ""))
    print(f"  status                   {o['status']}: {o['message']}")
    mesh = st.get("refinement")
    method = st.get("method", "")
    iterations = "" if "iteration" in method else f"{st['iterations']} iterations, "     # shooting's names them
    print(f"  method                   {method}, {iterations}"
          f"construction {st['construction_time']:.3f} s, solve {st['solve_time']:.3f} s"
          + (f"; meshes {[n for n, _ in mesh]}" if mesh else ""))
    for modes, d, rmodes, r in st.get("mode_ladder", []):
        print(f"  converged design         modes {list(modes)}: {_length(d)}; on modes {list(rmodes)}: {_length(r)}")
    if "smoothing" in st:
        print("  minimum time tries       " + "; ".join(f"w {w:g}: {tf:.4f} s, {_length(r)}" for w, tf, r, _ in st["smoothing"]))
    ver, rich = o["verification"], o.get("richer")
    if ver is None:
        print("  no torque to verify")
        print(f"  written to               {out}/")
        return
    design = o.get("design_modes", summary["modes"])
    print(f"  verified (CVODES 1e-10)  modes {design}: residual tip {_length(ver['residual_tip_amplitude_m'])}, final "
          f"angle error {ver['final_angle_error_rad']:.2e} rad, base {_length(ver['residual_base_amplitude_m'])}")
    if rich:
        verdict = "converged in modes" if rich["mode_converged"] else "not converged in modes"
        bar, r = o.get("residual_tol_m"), rich["residual_tip_amplitude_m"]
        if bar is not None and r <= bar and not rich["mode_converged"]:
            verdict += f", below the bar of {_length(bar, trim=True)}"
        elif bar is not None and r > bar:
            verdict += f", {r / bar:.3g} times the bar of {_length(bar, trim=True)}"
        print(f"  verified on richer model modes {rich['modes']}: residual tip {_length(rich['residual_tip_amplitude_m'])} "
              f"({verdict})")
    comp = summary["comparison"]
    names = list(comp)
    print("  " + f"{'(residual: max |tip|, coast)':30s}" + "".join(f"{n:>15s}" for n in names))
    rows = [("manoeuvre_end_s", "duration [s]", lambda x: f"{x:.4f}"),
            ("residual_tip_amplitude_m", f"residual tip, {_modes(len(design))}", _length)]
    if rich:
        rows.append(("richer_residual_tip_amplitude_m", f"residual tip, {_modes(len(rich['modes']))}", _length))
    rows += [("peak_tip_deflection_m", "peak tip deflection", _length),
             ("peak_torque_Nm", "peak torque [N m]", lambda x: f"{x:.4f}"),
             ("torque_energy_N2m2s", "int T^2 dt [N^2 m^2 s]", lambda x: f"{x:.4f}")]
    for key, label, fmt in rows:
        print("  " + f"{label:30s}" + "".join(f"{fmt(comp[n][key]):>15s}" for n in names))
    if "best" in o:
        print(f"  {o['best']['verdict']}")
    labels = [_robust_label(r) for r in summary.get("robust", [])]
    for label, r in zip(labels, summary.get("robust", [])):
        print(f"  robust model {label:<{max(map(len, labels))}s}   residual tip {_length(r['residual_tip_amplitude_m'])}")
    print(f"  written to               {out}/")


def _robust_label(entry: dict[str, Any]) -> str:
    """What a robust model of a summary changes: "EI x 0.9", "K x 2", "m_t 1.2 kg"."""
    if "rigidity_factor" in entry:
        return f"EI x {entry['rigidity_factor']:g}"
    if "base_stiffness_factor" in entry:
        return f"K x {entry['base_stiffness_factor']:g}"
    return f"m_t {entry['tip_mass_kg']:g} kg"


def _print_campbell(summary: dict[str, Any], out: Path) -> None:
    c = summary["campbell"]
    print(f"{summary['problem']}: Campbell diagram, modes {summary['modes']}, {c['hub']} hub, "
          f"0 ... {c['speed_max_rad_s']:g} rad/s")
    print("  at rest                  " + ", ".join(f"{w:.4f}" for w in c["frequencies_at_rest_rad_s"]) + " rad/s")
    at = f"at {c['speed_max_rad_s']:g} rad/s"
    print(f"  {at:<25s}" + ", ".join(f"{w:.4f}" for w in c["frequencies_at_speed_max_rad_s"]) + " rad/s")
    runs = c.get("unstable_ranges_rad_s", [c["unstable_speeds_rad_s"]] if c["unstable_speeds_rad_s"] else [])
    print("  unstable speeds          " + (", ".join(f"{a:g} ... {b:g}" if b > a else f"{a:g}" for a, b in runs)
                                           + " rad/s (grid speeds)" if runs else "none on the grid"))
    print(f"  written to               {out}/")


def _print_floquet(summary: dict[str, Any], out: Path) -> None:
    f = summary["floquet"]
    print(f"{summary['problem']}: Floquet stability, modes {summary['modes']}, {f['hub']} hub, S1 = "
          f"{summary['parameters']['S1']:g}, S2 = {summary['parameters']['S2']:g}")
    for w, m, g, tip, how in zip(f["speeds_rad_s"], f["max_multiplier"], f["growth_rate_1_s"],
                                 f["tip_amplitude_over_length"], f["found_by"]):
        if m is None or not math.isfinite(m):
            print(f"  {w:8.4g} rad/s   no periodic orbit found")
            continue
        state = "unstable" if g > f["unstable_threshold_1_s"] else "stable"
        print(f"  {w:8.4g} rad/s   max |mu| {m:.10f}   growth {g:+.3e} 1/s   {state:8s}   max |tip|/l {tip:.3g} ({how})")
    print(f"  written to               {out}/")


def _column_names(paths: list[str]) -> list[str]:
    """The shortest tail of each dotted path that tells it from the others (``rows.0.residual_tip``)."""
    names = []
    for path in paths:
        parts = path.split(".")
        k = 1
        while k < len(parts) and sum(p.split(".")[-k:] == parts[-k:] for p in paths) > 1:
            k += 1
        names.append(".".join(parts[-k:]))
    return names


def _print_sweep(summary: dict[str, Any], out: Path) -> None:
    rows = summary["rows"]
    cols = [k for k in rows[0] if k not in ("case", "error")]
    run_now = "" if summary["cases_run"] == summary["n_cases"] else f" ({summary['cases_run']} run now, the others resumed)"
    print(f"{summary['problem']}: sweep of {summary['base_task']} over {summary['parameter']}, {summary['n_cases']} cases"
          f"{run_now}, {summary['n_failed']} failed, {summary['wall_time_s']:.1f} s")
    names = _column_names(cols)
    table = [[f"{r[c]:.6g}" if isinstance(r[c], float) else str(r[c]) for c in cols] for r in rows]
    widths = [max(14, len(name), *(len(row[k]) for row in table)) + 2 for k, name in enumerate(names)]   # names whole
    print("  " + "".join(f"{name:>{w}s}" for name, w in zip(names, widths)))
    for r, cells in zip(rows, table):
        print("  " + "".join(f"{c:>{w}s}" for c, w in zip(cells, widths)) + (f"   error: {r['error']}" if r["error"] else ""))
    if "residual_definition" in summary:
        print(f"  residual: {summary['residual_definition']}")
    print(f"  written to               {out}/ (sweep.csv, one result directory per case in cases/)")


def _print_closed_loop(summary: dict[str, Any], out: Path) -> None:
    o, c = summary["ocp"], summary["closed_loop"]
    print(f"{summary['problem']}: closed loop, design modes {summary['modes']}; feedforward: {o['status']} "
          f"({_length(o['residual_tip_amplitude_m']) if o['residual_tip_amplitude_m'] is not None else 'no torque'} "
          "on the design model)")
    if c["status"] != "done":
        print(f"  {c['message']}\n  written to               {out}/")
        return
    p = c["plant"]
    print(f"  true plant               modes {p['modes']}, EI x {p['rigidity_factor']:g}, base K x {p['base_stiffness_factor']:g}"
          f", payload {p['tip_mass_kg']:g} kg, {p['tip_inertia_kg_m2']:g} kg m^2, damping {p.get('damping_ratio', 0.0):g}")
    print(f"  loop                     {c['loop']['message']}")
    sp = c.get("loop_spillover_plant", {"modes": p["modes"], "stable": True})
    if sp["modes"] != p["modes"]:
        print(f"  {'on modes 1-' + str(sp['modes'][-1]):<25s}" + ("stable" if sp["stable"] else
              f"UNSTABLE: the mode at {sp['largest_pole_open_loop_frequency_rad_s']:.4g} rad/s grows at "
              f"{sp['growth_rate_per_s']:.3g} /s (spillover)"))
    r0 = c["rows"][0]
    print(f"  (residual: largest |tip| over [t_end + {r0['delay']:g} s, t_end + {r0['delay'] + r0['window']:g} s]; "
          "settling: after t_end, last time above 1 % of the peak)")
    print(f"  {'':22s}{'residual tip':>14s}{'settling [s]':>14s}{'peak torque':>13s}{'final angle err':>17s}")
    for r in c["rows"]:
        settle = "never" if r["settling_time"] is None or r["settling_time"] == float("inf") else f"{r['settling_time']:.3f}"
        print(f"  {r['configuration']:22s}{_length(r['residual_tip']):>14s}{settle:>14s}{r['peak_torque']:13.4f}"
              f"{r['final_angle_error']:17.3e}")
    ratio = c["improvement"]
    why = (" (the loop is unstable on the true plant)" if not c["loop"]["stable"] else "" if sp["stable"] else
           f" on modes {p['modes']}; on modes 1-{sp['modes'][-1]} the loop is unstable")
    if ratio is None or not 0.0 < ratio < math.inf:            # nan, zero, infinite: no ratio to state
        print(f"  feedforward + feedback against the feedforward alone: no ratio ({ratio})")
    else:
        print(f"  feedforward + feedback leaves {max(ratio, 1 / ratio):.3g} times {'less' if ratio >= 1.0 else 'MORE'} "
              f"tip vibration than the feedforward alone{why}")
    if "adaptive" in c:
        a, ra, sp2 = c["adaptive"], c["adaptive"].get("improvement"), c["adaptive"].get("second_loop_spillover_plant", {})
        print(f"  adaptive loop            {a['status']}: {a['message']}" + ("" if not sp2 else " On modes 1-"
              f"{sp2['modes'][-1]} the second phase is {'stable' if sp2['stable'] else 'UNSTABLE'}."))
        if ra is not None and 0.0 < ra < math.inf:
            print(f"  identify + re-plan leaves {max(ra, 1 / ra):.3g} times {'less' if ra >= 1.0 else 'MORE'} tip vibration "
                  "than the feedforward alone")
    print(f"  written to               {out}/")


_PRINTERS = {"simulate": _print_summary, "rest_to_rest": _print_ocp, "minimum_time": _print_ocp, "campbell": _print_campbell,
             "floquet": _print_floquet, "closed_loop": _print_closed_loop, "sweep": _print_sweep}


def _report(summary: dict[str, Any], out: Path) -> dict[str, Any]:
    _PRINTERS[summary["task"]](summary, out)
    return summary


def _cmd_run(args: argparse.Namespace) -> dict[str, Any]:
    out = check_output(args.out if args.out is not None else Path("results") / Path(args.file).stem, force=args.force,
                       resume=args.resume)                          # before the heavy imports
    args.out_dir = out
    from .tasks import run_problem as run
    return _report(run(args.file, out, force=args.force, resume=args.resume, progress=True, verbose=args.verbose), out)


def _cmd_list(args: argparse.Namespace) -> None:
    import tomllib

    from .errors import InvalidArgument
    from .problems import bundled_problems_dir
    folder = Path(args.dir) if args.dir else bundled_problems_dir()
    if not folder.is_dir():
        raise InvalidArgument(f"--dir {folder}: {'not a directory' if folder.exists() else 'no such directory'}")
    files = sorted(f for f in folder.glob("*.toml") if f.is_file())
    if not files:
        raise InvalidArgument(f"--dir {folder}: no problem files (*.toml) there")
    for f in files:
        try:
            desc = tomllib.loads(f.read_text(encoding="utf-8")).get("problem", {}).get("description", "")
        except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
            desc = "(not valid TOML)"
        print(f"{f.name:32s} {desc}")
    print(f"({folder}; run one with: armocp run NAME, e.g. armocp run {files[0].stem})")


def _shortcut(args: argparse.Namespace, name: str, task_tables: dict[str, Any]) -> dict[str, Any]:
    """Build a problem from command-line options, validate it like a file, run it."""
    out = check_output(args.out if args.out is not None else Path("results") / name, force=args.force)   # before the
    args.out_dir = out                                                                                 # heavy imports
    doc = {"problem": {"name": name, "description": f"armocp {name}", "task": task_tables.pop("task")},
           "parameters": {"setting_angle_deg": args.setting_angle_deg, "S1": args.S1, "S2": args.S2,
                          "tip_mass": args.tip_mass, "tip_inertia": args.tip_inertia},
           "model": {"modes": args.modes, "formulation": getattr(args, "formulation", "derived")}, **task_tables}
    from .problems import ProblemError, parse_problem
    from .tasks import run
    try:
        problem = parse_problem(doc, source="command line")   # validates and reports like a file would
    except ProblemError as err:                                # ... naming the options, not the file's keys
        raise ProblemError(_option_names(str(err))) from None
    return _report(run(problem, out, force=args.force, progress=True, verbose=getattr(args, "verbose", False)), out)


#: the problem-file keys the command line's options fill in, and the options
_OPTIONS = {"parameters.setting_angle_deg": "--setting-angle-deg", "parameters.S1": "--S1", "parameters.S2": "--S2",
            "parameters.tip_mass": "--tip-mass", "parameters.tip_inertia": "--tip-inertia", "model.modes": "--modes",
            "model.formulation": "--formulation", "torque.angle_deg": "--angle-deg", "torque.duration": "--duration",
            "simulate.t_final": "--t-final", "simulate.rtol": "--rtol", "ocp.angle_deg": "--angle-deg",
            "ocp.duration": "--duration", "ocp.method": "--method", "ocp.residual_tol": "--residual-tol",
            "ocp.richer_modes": "--richer-modes", "ocp.intervals": "--intervals", "ocp.degree": "--degree",
            "ocp.base": "--base", "ocp.torque_bound": "--torque-bound", "campbell.speed_max": "--speed-max",
            "campbell.n_speeds": "--n-speeds", "campbell.hub": "--hub"}


def _option_names(message: str) -> str:
    """A problem's error message with the keys of the options' problem document as the options' names."""
    for key in sorted(_OPTIONS, key=len, reverse=True):
        message = message.replace(key, _OPTIONS[key])
    return message.replace("set method = 'collocation' to use it", "give --method collocation to use it") \
        .replace("(math.inf for no bound)", "(leave the option out for no bound)")


def _cmd_simulate(args: argparse.Namespace) -> dict[str, Any]:
    """A quick simulation of the paper's manoeuvre with a few overrides."""
    return _shortcut(args, "simulate", {
        "task": "simulate", "torque": {"kind": "cycloidal", "angle_deg": args.angle_deg, "duration": args.duration},
        "simulate": {"t_final": args.t_final, "rtol": args.rtol}})


def _cmd_solve(args: argparse.Namespace) -> dict[str, Any]:
    """The optimal rest-to-rest torque for the paper's arm with a few overrides."""
    ocp = {"angle_deg": args.angle_deg, "duration": args.duration, "method": args.method,
           "residual_tol": args.residual_tol, "compare": ["paper", "zv", "zvd"], "richer_modes": args.richer_modes}
    # the collocation settings only when given (given, they choose collocation under method "auto")
    for key in ("intervals", "degree", "base", "torque_bound"):
        if getattr(args, key) is not None:
            ocp[key] = getattr(args, key)
    return _shortcut(args, "solve", {"task": "rest_to_rest", "ocp": ocp})


def _cmd_campbell(args: argparse.Namespace) -> dict[str, Any]:
    """A Campbell diagram of the paper's arm with a few overrides."""
    return _shortcut(args, "campbell", {"task": "campbell", "campbell": {
        "speed_max": args.speed_max, "n_speeds": args.n_speeds, "hub": args.hub}})


def _common(p: argparse.ArgumentParser, name: str) -> None:
    p.add_argument("--modes", type=int, nargs="+", default=[1], help="assumed mode numbers (default 1)")
    p.add_argument("--setting-angle-deg", type=float, default=0.0, help="setting angle Psi [deg] (default 0)")
    p.add_argument("--S1", type=float, default=1e6, help="dimensionless base stiffness in X (default 1e6; a rigid "
                   "base: --S1 inf --S2 inf, both)")
    p.add_argument("--S2", type=float, default=1e6, help="dimensionless base stiffness in Y (default 1e6)")
    p.add_argument("--tip-mass", type=float, default=0.0, help="payload mass at the tip [kg] (default 0)")
    p.add_argument("--tip-inertia", type=float, default=0.0,
                   help="payload moment of inertia about its centre [kg m^2] (default 0)")
    p.add_argument("--out", help=f"output directory (default results/{name})")
    p.add_argument("--force", action="store_true", help="overwrite an existing output directory")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``armocp`` command.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(prog="armocp", description="Flexible rotating arm: model, simulation, optimal control.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a problem file", description="Run a problem file (TOML) and write "
                         "summary.json, time series (CSV, NPZ) and plots to the output directory. Exit codes: 0 "
                         "done, 1 an OCP that did not solve, an unstable closed loop or a sweep with failed cases "
                         "(outputs written, the status says why) or a bug (traceback), 2 bad input (one line), 130 "
                         "interrupted.")
    run.add_argument("file", help="problem file (.toml), or the name of a bundled problem (see armocp list)")
    run.add_argument("--out", help="output directory (default results/<file stem>)")
    what = run.add_mutually_exclusive_group()
    what.add_argument("--force", action="store_true", help="overwrite an existing output directory")
    what.add_argument("--resume", action="store_true",
                      help="sweeps: continue the sweep in --out, running only the cases it does not have yet")
    run.add_argument("--verbose", action="store_true", help="show the solver's iteration log live (OCP tasks: IPOPT's "
                     "for collocation, the Newton iterations for single shooting)")
    run.set_defaults(func=_cmd_run)

    ls = sub.add_parser("list", help="list the bundled problem files")
    ls.add_argument("--dir", help="folder to list (default: the bundled problems)")
    ls.set_defaults(func=_cmd_list)

    sim = sub.add_parser("simulate", help="simulate the paper's cycloidal manoeuvre with overrides")
    _common(sim, "simulate")
    sim.add_argument("--formulation", choices=["derived", "paper"], default="derived",
                     help="derived (default: from the energies) or paper (the printed equations, one mode)")
    sim.add_argument("--angle-deg", type=float, default=22.5, help="rotation [deg] (default 22.5)")
    sim.add_argument("--duration", type=float, default=5.0, help="manoeuvre time [s] (default 5)")
    sim.add_argument("--t-final", type=float, default=10.0, help="end of simulation [s] (default 10; after --duration for "
                     "the residual over the coast)")
    sim.add_argument("--rtol", type=float, default=1e-10, help="integrator's relative tolerance (default 1e-10)")
    sim.set_defaults(func=_cmd_simulate)

    sol = sub.add_parser("solve", help="optimal rest-to-rest torque (verified) with overrides")
    _common(sol, "solve")
    sol.add_argument("--angle-deg", type=float, default=22.5, help="rotation [deg] (default 22.5)")
    sol.add_argument("--duration", type=float, default=5.0, help="manoeuvre time [s] (default 5)")
    sol.add_argument("--torque-bound", type=float, help="|T| bound [N m] (default none)")
    sol.add_argument("--method", choices=["auto", "collocation", "shooting"], default="auto",
                     help="auto (default: single shooting, or collocation when --degree/--base are given), collocation, "
                          "shooting")
    sol.add_argument("--intervals", type=int, help="collocation intervals of the first mesh, or shooting's torque pieces")
    sol.add_argument("--degree", type=int, help="Radau collocation degree 1..7 (collocation)")
    sol.add_argument("--richer-modes", type=int, default=2, help="modes added for the richer verification (default 2)")
    sol.add_argument("--residual-tol", type=float, default=1e-6, help="verified residual tip amplitude bar [m] (default 1e-6)")
    sol.add_argument("--base", choices=["auto", "flexible", "rigid"],
                     help="collocation: the base in the NLP: auto (rigid when the mesh does not resolve it), flexible, rigid")
    sol.add_argument("--verbose", action="store_true", help="show the solver's iteration log live (IPOPT's for "
                     "collocation, the Newton iterations for single shooting)")
    sol.set_defaults(func=_cmd_solve)

    cam = sub.add_parser("campbell", help="Campbell diagram (frequencies against hub speed)")
    _common(cam, "campbell")
    cam.add_argument("--speed-max", type=float, default=30.0, help="largest hub speed [rad/s] (default 30)")
    cam.add_argument("--n-speeds", type=int, default=121, help="number of hub speeds from 0 to --speed-max (default 121)")
    cam.add_argument("--hub", choices=["prescribed", "free"], default="prescribed",
                     help="prescribed (ideal drive; the default, as in campbell() and [campbell]) or free (torque-driven)")
    cam.set_defaults(func=_cmd_campbell)
    return parser


def _version() -> str:
    from . import __version__
    return f"armocp {__version__}"


def _sweep_hint(args: argparse.Namespace) -> None:
    """After a sweep stopped early: what it kept and how to go on."""
    out = getattr(args, "out_dir", None)
    if out is None or "armocp.tasks" not in sys.modules:           # stopped before any task started
        return
    status = sys.modules["armocp.tasks"].read_sweep_status(out)
    if status is None or status.get("state") == "complete":
        return
    print(f"armocp: the sweep kept {status['n_done']} of {status['n_cases']} cases in {out}/cases/ "
          f"(sweep_status.json lists the missing ones); run the rest with: armocp run {args.file} --out {out} --resume",
          file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``armocp`` command.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 done; 1 an OCP or sweep case not solved (outputs written), or a bug
        (traceback printed); 2 an :class:`~armocp.errors.ArmocpError` (one line on stderr);
        130 interrupted; 141 stdout closed by its reader.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except ArmocpError as err:
        print(f"armocp: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("armocp: interrupted", file=sys.stderr)
        _sweep_hint(args)
        return EXIT_INTERRUPTED
    except BrokenPipeError:                          # the reader went away (armocp list | head): not a bug
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())        # so that flushing stdout at exit does not fail again
        return EXIT_BROKEN_PIPE
    except Exception:                                # a bug: show where, do not dress it up as bad input
        traceback.print_exc()
        print("armocp: this is a bug in armocp (not in what you asked for); please report it with the traceback above",
              file=sys.stderr)
        _sweep_hint(args)
        return EXIT_BUG
    # did not reach its goal (OCP, closed loop unstable, sweep cases): outputs written, exit code for scripts
    if isinstance(result, dict):
        from .outcome import goal_missed
        if goal_missed(result) or result.get("n_failed", 0) > 0 or result.get("n_unsolved", 0) > 0:
            return EXIT_NOT_SOLVED
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
