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


class UserError(Exception):
    """An error in what the user asked for: printed as one line, exit code 2."""


def bundled_problems_dir() -> Path:
    """The bundled problems/ folder: ./problems if there is one, else the one beside the package source."""
    here = Path.cwd() / "problems"
    return here if here.is_dir() else Path(__file__).resolve().parent.parent / "problems"


def run_problem(path: str | Path, out: str | Path, *, force: bool = False, quiet: bool = False) -> dict[str, Any]:
    """Run a problem file and write its outputs to ``out``; returns the summary dict.

    The directory is written in a temporary sibling and renamed into place at the end, so an
    error never leaves a partial result; an existing ``out`` is replaced only with ``force``.
    """
    from .problems import load_problem
    return run_loaded(load_problem(path), out, force=force, quiet=quiet)


def run_loaded(problem: Any, out: str | Path, *, force: bool = False, quiet: bool = False) -> dict[str, Any]:
    """Run a validated :class:`armocp.problems.Problem` (see :func:`run_problem`)."""
    from .report import manoeuvre_summary
    from .simulate import IntegrationError, jsonable, simulate

    out = Path(out)
    if out.exists() and not force:
        raise UserError(f"{out} exists; use --force to overwrite it")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        model = problem.model()
        x0 = model.state(**problem.initial) if problem.initial else None
        try:
            traj = simulate(model, problem.torque, problem.t_final, t_eval=problem.t_eval(), x0=x0,
                            rtol=problem.rtol, atol=problem.atol, method=problem.method)
        except IntegrationError as err:
            raise UserError(str(err)) from None
        summary: dict[str, Any] = {
            "problem": problem.name, "description": problem.description, "source": problem.source,
            "task": problem.task, "modes": list(problem.modes), "formulation": problem.formulation,
            "parameters": {k: getattr(problem.params, k) for k in (
                "length", "flexural_rigidity", "mass_per_length", "hub_radius", "hub_mass", "setting_angle",
                "S1", "S2", "damping_ratio")},
            "torque": repr(problem.torque),
            "linear_clamped_frequencies_rad_s": [float(w) for w in model.natural_frequencies],
        }
        if problem.manoeuvre_end < problem.t_final:
            summary["manoeuvre"] = manoeuvre_summary(traj, problem.manoeuvre_end)
        summary["simulation"] = {k: traj.stats[k] for k in ("method", "rtol", "atol", "nsteps", "nfevals",
                                                             "wall_time", "restarts_at") if k in traj.stats}
        (tmp / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
        if problem.outputs["csv"]:
            traj.save(tmp / "trajectory.csv")
        if problem.outputs["npz"]:
            traj.save(tmp / "trajectory.npz")
        if problem.outputs["plots"]:
            from .plotting import plot_trajectory
            plot_trajectory(traj, tmp / "trajectory.png", title=problem.name)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if not quiet:
        _print_summary(summary, out)
    return summary


def _print_summary(summary: dict[str, Any], out: Path) -> None:
    print(f"{summary['problem']}: modes {summary['modes']}, {summary['formulation']} model, {summary['torque']}")
    m = summary.get("manoeuvre")
    if m:
        print(f"  final hub angle          {m['final_hub_angle_deg']:.5f} deg")
        print(f"  peak tip deflection      {1e3 * m['peak_tip_deflection_m']:.4f} mm")
        print(f"  residual tip amplitude   {1e3 * m['residual_tip_amplitude_m']:.4f} mm "
              f"(over the {m['coast_s']:.3g} s coast after the manoeuvre)")
        f = m["residual_tip_frequency_rad_s"]
        if f is not None and math.isfinite(f):
            print(f"  residual frequency       {f:.4f} rad/s")
        print(f"  peak torque              {m['peak_torque_Nm']:.4f} N m")
    s = summary["simulation"]
    print(f"  simulation               {s['method']}, rtol {s['rtol']:g}, {s['nsteps']} steps, {s['wall_time']:.3f} s")
    print(f"  written to               {out}/")


def _cmd_run(args: argparse.Namespace) -> None:
    run_problem(args.file, args.out or Path("results") / Path(args.file).stem, force=args.force)


def _cmd_list(args: argparse.Namespace) -> None:
    import tomllib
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


def _cmd_simulate(args: argparse.Namespace) -> None:
    """A quick simulation of the paper's manoeuvre with a few overrides (validated like a problem file)."""
    doc = {"problem": {"name": "simulate", "description": "armocp simulate"},
           "parameters": {"setting_angle_deg": args.setting_angle_deg, "S1": args.S1, "S2": args.S2},
           "model": {"modes": args.modes, "formulation": args.formulation},
           "torque": {"kind": "cycloidal", "angle_deg": args.angle_deg, "duration": args.duration},
           "simulate": {"t_final": args.t_final, "rtol": args.rtol}}
    from .problems import parse_problem
    problem = parse_problem(doc, source="command line")   # validates and reports like a file would
    run_loaded(problem, args.out or Path("results") / "simulate", force=args.force)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="armocp", description="Flexible rotating arm: model, simulation, optimal control.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a problem file", description="Run a problem file (TOML) and write "
                         "summary.json, trajectory.csv/.npz and plots to the output directory.")
    run.add_argument("file", help="problem file (.toml)")
    run.add_argument("--out", help="output directory (default results/<file stem>)")
    run.add_argument("--force", action="store_true", help="overwrite an existing output directory")
    run.set_defaults(func=_cmd_run)

    ls = sub.add_parser("list", help="list the bundled problem files")
    ls.add_argument("--dir", help="folder to list (default: the bundled problems/)")
    ls.set_defaults(func=_cmd_list)

    sim = sub.add_parser("simulate", help="simulate the paper's cycloidal manoeuvre with overrides")
    sim.add_argument("--modes", type=int, nargs="+", default=[1], help="assumed mode numbers (default 1)")
    sim.add_argument("--formulation", choices=["derived", "paper"], default="derived")
    sim.add_argument("--setting-angle-deg", type=float, default=0.0)
    sim.add_argument("--S1", type=float, default=1e6, help="dimensionless base stiffness (inf: rigid)")
    sim.add_argument("--S2", type=float, default=1e6)
    sim.add_argument("--angle-deg", type=float, default=22.5, help="rotation [deg]")
    sim.add_argument("--duration", type=float, default=5.0, help="manoeuvre time [s]")
    sim.add_argument("--t-final", type=float, default=10.0, help="end of simulation [s]")
    sim.add_argument("--rtol", type=float, default=1e-10)
    sim.add_argument("--out", help="output directory (default results/simulate)")
    sim.add_argument("--force", action="store_true")
    sim.set_defaults(func=_cmd_simulate)
    return parser


def _version() -> str:
    from . import __version__
    return f"armocp {__version__}"


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 user error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from .problems import ProblemError
    try:
        args.func(args)
    except (UserError, ProblemError) as err:
        print(f"armocp: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
