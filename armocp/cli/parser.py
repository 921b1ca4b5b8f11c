"""The argument parser of the ``armocp`` command: its subcommands, options and help."""

from __future__ import annotations

import argparse

from .commands import _cmd_campbell, _cmd_identify, _cmd_list, _cmd_run, _cmd_simulate, _cmd_solve

__all__ = ["build_parser"]


#: the modes ``armocp solve`` designs on without --modes: the main job's (problems/rest_to_rest.toml), on which the
#: residual has converged in modes (docs/guide/model.md; tests/test_cli.py checks that they are the file's)
SOLVE_MODES = (1, 2, 3, 4, 5)


def _common(p: argparse.ArgumentParser, name: str, modes: tuple[int, ...] = (1,)) -> None:
    p.add_argument("--modes", type=int, nargs="+", default=list(modes),
                   help=f"assumed mode numbers (default {' '.join(map(str, modes))}"
                        + (": the main job's, converged in modes)" if len(modes) > 1 else ")"))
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

    ide = sub.add_parser("identify", help="fit a problem's arm to a recording (CSV or NPZ)",
                         description="Fit the physical parameters of a problem's model to a recording (the torque "
                         "applied and any of the outputs; docs/guide/identification.md) and write identified.toml (a "
                         "rest_to_rest problem on the identified arm: armocp run it to re-design the torque), "
                         "fit_report.json, fit_report.txt, fit.png and summary.json. Exit codes: 0 done, 2 bad input "
                         "(nothing written), 130 interrupted.")
    ide.add_argument("recording", help="the recording: a CSV (trajectory.csv's columns) or an NPZ")
    ide.add_argument("--problem", required=True, help="problem file or bundled problem whose [parameters] and [model] "
                     "are the fit model (and its [ocp] the manoeuvre to re-design)")
    ide.add_argument("--out", required=True, help="output directory")
    ide.add_argument("--force", action="store_true", help="overwrite an existing output directory")
    ide.add_argument("--parameters", default="rigidity,tip_mass", help="comma-separated parameters to fit (default "
                     "rigidity,tip_mass; also mass_per_length, tip_inertia, damping_ratio, base_stiffness, "
                     "base_stiffness_x, base_stiffness_y)")
    ide.set_defaults(func=_cmd_identify)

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
    _common(sol, "solve", SOLVE_MODES)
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
    sol.add_argument("--robust-ei", type=float, metavar="F", help="a design that holds for EI anywhere within +- F "
                     "(a fraction, e.g. 0.2: EI x 0.8 ... 1.2), checked over the range (default none)")
    sol.add_argument("--base", choices=["auto", "flexible", "rigid"],
                     help="collocation: the base in the NLP: auto (rigid when the mesh does not resolve it), flexible, rigid")
    sol.add_argument("--max-tip", type=float, metavar="M", help="|tip deflection| <= M [m] throughout the manoeuvre "
                     "(default none)")
    sol.add_argument("--max-hub-speed", type=float, metavar="W", help="|hub speed| <= W [rad/s] (default none)")
    sol.add_argument("--max-root-moment", type=float, metavar="M", help="|root bending moment| <= M [N m] (default none)")
    sol.add_argument("--max-base", type=float, metavar="D", help="base displacement <= D [m] (a compliant base; "
                     "default none)")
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
    from .._version import __version__
    return f"armocp {__version__}"
