"""The commands of ``armocp``: ``run`` a problem file, ``list`` the bundled ones, and the quick studies
``simulate``, ``solve``, ``campbell`` (a problem document built from the options, validated like a file).

Each command checks its output directory before the numerical modules are imported, so a refused ``--out``
is reported at once.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..tasks.resultdir import check_output
from .printing import report

__all__: list[str] = []


def _cmd_run(args: argparse.Namespace) -> dict[str, Any]:
    out = check_output(args.out if args.out is not None else Path("results") / Path(args.file).stem, force=args.force,
                       resume=args.resume)                          # before the heavy imports
    args.out_dir = out
    from ..tasks import run_problem as run
    return report(run(args.file, out, force=args.force, resume=args.resume, progress=True, verbose=args.verbose), out)


def _cmd_identify(args: argparse.Namespace) -> dict[str, Any]:
    """Fit a problem's model to a recording; write the identified problem file and the fit report."""
    out = check_output(args.out, force=args.force)                 # before the heavy imports
    args.out_dir = out
    import tomllib

    from ..errors import InvalidArgument
    from ..identification import read_recording
    from ..problems import load_problem
    from ..tasks.common import header
    from ..tasks.identify import identify_into
    from ..tasks.resultdir import write_json, write_result_dir

    problem = load_problem(args.problem)
    names = tuple(p.strip() for p in args.parameters.split(",") if p.strip())
    if not names:
        raise InvalidArgument(f"--parameters {args.parameters!r} names no parameter; allowed: a comma-separated list, "
                              "e.g. rigidity,tip_mass")
    read_recording(args.recording)                                  # a bad recording: refused before anything is written
    ocp: dict[str, Any] = {"angle_deg": 22.5, "duration": 5.0}
    if problem.task == "identify":
        ocp = dict(problem.options["ocp"])
    elif problem.task in ("rest_to_rest", "closed_loop") and Path(problem.source).is_file():
        ocp = tomllib.loads(Path(problem.source).read_text(encoding="utf-8")).get("ocp", ocp)
    model = problem.model()

    def fill(tmp: Path) -> dict[str, Any]:
        report = identify_into(model, args.recording, tmp, parameters=names, ocp=ocp,
                               name=f"{problem.name}_identified", plots=problem.outputs["plots"])
        summary = {**header(problem, model), "task": "identify", "identification": report}
        write_json(tmp / "summary.json", summary)
        return summary
    return report(write_result_dir(out, fill, force=args.force), out)


def _cmd_list(args: argparse.Namespace) -> None:
    import tomllib

    from ..errors import InvalidArgument
    from ..problems import bundled_problems_dir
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
    from ..problems import ProblemError, parse_problem
    from ..tasks import run
    try:
        problem = parse_problem(doc, source="command line")   # validates and reports like a file would
    except ProblemError as err:                                # ... naming the options, not the file's keys
        raise ProblemError(_option_names(str(err))) from None
    return report(run(problem, out, force=args.force, progress=True, verbose=getattr(args, "verbose", False)), out)


#: the problem-file keys the command line's options fill in, and the options
_OPTIONS = {"parameters.setting_angle_deg": "--setting-angle-deg", "parameters.S1": "--S1", "parameters.S2": "--S2",
            "parameters.tip_mass": "--tip-mass", "parameters.tip_inertia": "--tip-inertia", "model.modes": "--modes",
            "model.formulation": "--formulation", "torque.angle_deg": "--angle-deg", "torque.duration": "--duration",
            "simulate.t_final": "--t-final", "simulate.rtol": "--rtol", "ocp.angle_deg": "--angle-deg",
            "ocp.duration": "--duration", "ocp.method": "--method", "ocp.residual_tol": "--residual-tol",
            "ocp.richer_modes": "--richer-modes", "ocp.intervals": "--intervals", "ocp.degree": "--degree",
            "ocp.base": "--base", "ocp.torque_bound": "--torque-bound", "campbell.speed_max": "--speed-max",
            "constraints.tip_deflection": "--max-tip", "constraints.hub_speed": "--max-hub-speed",
            "constraints.root_moment": "--max-root-moment", "constraints.base_displacement": "--max-base",
            "campbell.n_speeds": "--n-speeds", "campbell.hub": "--hub", "robust.rigidity_range": "--robust-ei"}


def _option_names(message: str) -> str:
    """A problem's error message with the keys of the options' problem document as the options' names."""
    for key in sorted(_OPTIONS, key=len, reverse=True):
        message = message.replace(key, _OPTIONS[key])
    return message.replace("set method = 'collocation' to use it", "give --method collocation to use it") \
        .replace("(inf: no bound)", "(leave the option out for no bound)") \
        .replace("(S1 = S2 = inf in [parameters])", "(--S1 inf --S2 inf)")


def _cmd_simulate(args: argparse.Namespace) -> dict[str, Any]:
    """A quick simulation of the paper's manoeuvre with a few overrides."""
    return _shortcut(args, "simulate", {
        "task": "simulate", "torque": {"kind": "cycloidal", "angle_deg": args.angle_deg, "duration": args.duration},
        "simulate": {"t_final": args.t_final, "rtol": args.rtol}})


def _cmd_solve(args: argparse.Namespace) -> dict[str, Any]:
    """The optimal rest-to-rest torque for the paper's arm with a few overrides."""
    from .. import _validate
    from ..errors import InvalidArgument, ProblemError
    if args.robust_ei is not None:        # a fraction; the range it makes is checked as the file's key
        try:
            _validate.real("--robust-ei", args.robust_ei, low=0.0, low_open=True, high=1.0, high_open=True,
                           unit="(a fraction of EI: 0.2 is EI x 0.8 ... 1.2)")
        except InvalidArgument as err:    # as the other options' errors read
            raise ProblemError(f"command line: {err}") from None
    ocp = {"angle_deg": args.angle_deg, "duration": args.duration, "method": args.method,
           "residual_tol": args.residual_tol, "compare": ["paper", "zv", "zvd"], "richer_modes": args.richer_modes}
    # the collocation settings only when given (given, they choose collocation under method "auto")
    for key in ("intervals", "degree", "base", "torque_bound"):
        if getattr(args, key) is not None:
            ocp[key] = getattr(args, key)
    constraints = {key: getattr(args, option) for option, key in _CONSTRAINT_OPTIONS.items()
                   if getattr(args, option) is not None}
    robust: dict[str, Any] = {}
    if args.robust_ei is not None:
        robust = {"rigidity_range": [1.0 - args.robust_ei, 1.0 + args.robust_ei]}
    return _shortcut(args, "solve", {"task": "rest_to_rest", "ocp": ocp, **({"constraints": constraints} if constraints
                                                                           else {}), **({"robust": robust} if robust
                                                                                        else {})})


#: the options of ``armocp solve`` that bound an output (args attribute -> [constraints] key)
_CONSTRAINT_OPTIONS = {"max_tip": "tip_deflection", "max_hub_speed": "hub_speed", "max_root_moment": "root_moment",
                       "max_base": "base_displacement"}


def _cmd_campbell(args: argparse.Namespace) -> dict[str, Any]:
    """A Campbell diagram of the paper's arm with a few overrides."""
    return _shortcut(args, "campbell", {"task": "campbell", "campbell": {
        "speed_max": args.speed_max, "n_speeds": args.n_speeds, "hub": args.hub}})


def _sweep_hint(args: argparse.Namespace) -> None:
    """After a sweep stopped early: what it kept and how to go on."""
    out = getattr(args, "out_dir", None)
    if out is None or "armocp.tasks.sweep" not in sys.modules:     # stopped before any task started
        return
    status = sys.modules["armocp.tasks.sweep"].read_sweep_status(out)
    if status is None or status.get("state") == "complete":
        return
    print(f"armocp: the sweep kept {status['n_done']} of {status['n_cases']} cases in {out}/cases/ "
          f"(sweep_status.json lists the missing ones); run the rest with: armocp run {args.file} --out {out} --resume",
          file=sys.stderr)
