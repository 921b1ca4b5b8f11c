"""The exported C against Python: largest error over 1,000 random inputs per exported function, and what it costs.

Exports the optimal torque of the rest-to-rest manoeuvre (Table 1, 22.5 deg in 5 s, modes 1-3: a
PiecewiseQuadraticTorque), a 1,001-point cubic and a linear table of it, the same torque ZVD-shaped on the first
mode (a ShapedTorque), the LQR/Kalman loop designed on modes 1-3
(with its roll-off filter and without) and the PD hub loop, compiles each with the machine's C compiler
(armocp.export.compile_library) and prints, per function:

* the error over 1,000 random inputs against Python: the torque's ``torque(t)`` at random times around its span; the
  loop's step as ``simulate_closed_loop`` takes it, written out here in numpy, at random readings, references,
  feedforwards, bounds (a quarter of them inf) and memories. ``rel`` is the largest |C - Python| divided by that
  output's largest magnitude over the inputs (the worst output and entry), ``abs`` the largest |C - Python| in SI
  units, ``bitwise`` how many of the 1,000 agree in every output bit for bit;
* the time to generate the files and to compile them (wall and the compiler's CPU time);
* the C function's CPU time per call, from a C program that calls it a million times (no Python in the loop).

Usage: OPENBLAS_NUM_THREADS=1 python benchmarks/bench_export.py
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import armocp
from armocp._compiled import compiler
from armocp.closed_loop import design_tracking_controller, pd_hub_controller
from armocp.export import COMPILE_FLAGS, compile_library, export_controller, export_torque
from armocp.inputs import TabulatedTorque
from armocp.ocp import RestToRest, solve_rest_to_rest
from armocp.shaping import shaped_torque

N_RANDOM = 1000
N_TIMED = 1_000_000


def python_step(ctrl, *args):
    """The step simulate_closed_loop takes at one sample (armocp/closed_loop/loop.py), line for line."""
    if hasattr(ctrl, "kp"):
        y, y_ref, bound, (theta_prev, started) = args
        rate = 0.0 if not started else (y[0] - theta_prev) / ctrl.sample_time
        command = ctrl.kp * (y_ref[0] - y[0]) - ctrl.kd * rate
        return [np.array([min(max(command, -bound), bound)]), np.array([y[0], 1.0])]
    y, y_ref, u_ff, bound, memory = args
    n = len(ctrl.state_names)
    xbar, f = memory[:n], memory[n]
    xhat = xbar + ctrl.estimator_gain @ ((y - y_ref) - ctrl.C @ xbar)
    K = ctrl.gain
    if ctrl.rolloff is None:
        dT = -float(K @ xhat)
    else:
        a = ctrl.filter_pole
        dT = f
        f = a * f + (1.0 - a) * (-float(K[:-1] @ xhat) - float(K[-1]) * f)
    applied = min(max(u_ff + dT, -bound), bound)
    return [np.array([applied]), np.r_[ctrl.A_d @ xhat + ctrl.B_d[:, 0] * (applied - u_ff), f], xhat]


def random_inputs(ctrl, rng):
    bound = math.inf if rng.random() < 0.25 else rng.uniform(1.0, 15.0)
    if hasattr(ctrl, "kp"):
        y = rng.uniform(-1.0, 1.0, 1)
        return y, y + rng.normal(0.0, 0.05, 1), bound, np.array([y[0] + rng.normal(0.0, 1e-3), float(rng.random() < 0.9)])
    scale = {"hub_angle": 1.0, "root_moment": 20.0}
    y = np.array([rng.uniform(-scale[s], scale[s]) for s in ctrl.sensors])
    y_ref = y + np.array([rng.normal(0.0, 1e-2 * scale[s]) for s in ctrl.sensors])
    memory = np.r_[rng.normal(0.0, 1e-3, len(ctrl.state_names)), rng.uniform(-5.0, 5.0)]
    return y, y_ref, rng.uniform(-10.0, 10.0), bound, memory


def compile_timed(export):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    path, _ = compile_library(export)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return path, wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def torque_errors(export, torque, lib_path):
    import ctypes

    f = getattr(ctypes.CDLL(str(lib_path)), export.function)
    f.restype, f.argtypes = ctypes.c_double, [ctypes.c_double]
    t0, t1 = export.constants["ARMOCP_TORQUE_T_START"], export.constants["ARMOCP_TORQUE_T_END"]
    t = np.random.default_rng(0).uniform(t0 - 0.1 * (t1 - t0), t1 + 0.1 * (t1 - t0), N_RANDOM)
    c, p = np.array([f(float(v)) for v in t]), torque(t)
    err = np.abs(c - p)
    return float(err.max() / np.abs(p).max()), float(err.max()), int(np.count_nonzero(c == p))


def step_errors(export, ctrl, lib_path):
    import ctypes

    f = getattr(ctypes.CDLL(str(lib_path)), export.function)
    arr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    f.restype = ctypes.c_int
    f.argtypes = [arr if s.shape else ctypes.c_double for s in export.inputs] + [arr for _ in export.outputs]
    rng = np.random.default_rng(0)
    c_all, p_all = [], []
    for _ in range(N_RANDOM):
        args = random_inputs(ctrl, rng)
        outs = [np.zeros(s.shape or (1,)) for s in export.outputs]
        f(*[np.ascontiguousarray(a) if np.ndim(a) else float(a) for a in args], *outs)
        c_all.append(outs)
        p_all.append(python_step(ctrl, *args))
    rel, absolute, same = 0.0, 0.0, np.ones(N_RANDOM, dtype=bool)
    for i in range(len(export.outputs)):
        c = np.array([o[i] for o in c_all])
        p = np.array([o[i] for o in p_all])
        err = np.abs(c - p)
        rel = max(rel, float((err.max(axis=0) / np.maximum(np.abs(p).max(axis=0), np.finfo(float).tiny)).max()))
        absolute = max(absolute, float(err.max()))
        same &= np.all(c == p, axis=1)
    return rel, absolute, int(np.count_nonzero(same))


def c_time_per_call(export, directory: Path) -> float:
    """CPU seconds per call of the exported function, from a C program that calls it N_TIMED times."""
    up = export.name.upper()
    if export.kind == "torque":
        body = (f"double t0 = {up}_T_START, span = {up}_T_END - {up}_T_START;\n"
                f"    for (k = 0; k < {N_TIMED}; ++k) acc += {export.function}(t0 + span * (double) (k % 9973) / 9973.0);\n")
    else:
        sizes = f"double y[{up}_N_SENSORS] = {{0}}, y_ref[{up}_N_SENSORS] = {{0}}, memory[{up}_N_MEMORY] = {{0}}, T = 0.0;\n"
        ff = "1.0, " if export.kind == "tracking_controller" else ""
        est = ", NULL" if export.kind == "tracking_controller" else ""
        body = (sizes + f"    for (k = 0; k < {N_TIMED}; ++k) {{\n"
                f"        y[0] = 1e-3 * (double) (k % 101);\n"
                f"        {export.function}(y, y_ref, {ff}10.0, memory, &T, memory{est});\n"
                "        acc += T;\n    }\n")
    main = directory / "timing.c"
    main.write_text(f'#include <stdio.h>\n#include <time.h>\n#include "{export.header.name}"\n'
                    "int main(void) {\n    long k; double acc = 0.0; clock_t start, stop;\n    start = clock();\n    "
                    + body + "    stop = clock();\n"
                    f'    printf("%.6e %g\\n", (double) (stop - start) / CLOCKS_PER_SEC / {N_TIMED}, acc);\n'
                    "    return 0;\n}\n")
    exe = directory / "timing"
    subprocess.run([*compiler().split(), *COMPILE_FLAGS, "-o", str(exe), str(main), str(export.source), "-lm"],
                   check=True, capture_output=True)
    return float(subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()[0])


def main() -> None:
    if compiler() is None:
        print("no C compiler on this machine (CC, cc, gcc, clang): nothing to measure")
        return
    print(f"load before: {os.getloadavg()[0]:.2f} (1-min average, {os.cpu_count()} cores); compiler: {compiler()}")
    p = armocp.ArmParameters.paper()
    model = armocp.ArmModel(p, (1, 2, 3))
    sol = solve_rest_to_rest(RestToRest(model, math.radians(22.5), 5.0))
    grid = np.linspace(0.0, 5.0, 1001)
    torques = {"ocp (3 modes)": sol.torque, "cubic table": TabulatedTorque(grid, sol.torque(grid), kind="cubic"),
               "linear table": TabulatedTorque(grid, sol.torque(grid)),
               "ocp, zvd-shaped": shaped_torque(model, sol.torque, "zvd")}
    controllers = {"lqg, roll-off": design_tracking_controller(model),
                   "lqg, no roll-off": design_tracking_controller(model, rolloff=None),
                   "pd": pd_hub_controller(model)}
    print(f"{'function':<18} {'size':>11} {'generate':>9} {'compile':>8} {'cc cpu':>7} {'rel err':>9} {'abs err':>9} "
          f"{'bitwise':>8} {'C call':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, item in [*torques.items(), *controllers.items()]:
            out = Path(tmp) / label.replace(" ", "_").replace(",", "").replace("(", "").replace(")", "")
            start = time.perf_counter()
            if label in torques:
                export = export_torque(item, out)
                size = f"{int(export.constants['ARMOCP_TORQUE_N_PIECES'])} pieces"
            else:
                export = export_controller(item, out)
                size = f"{int(export.constants['ARMOCP_CONTROLLER_N_MEMORY'])} memory"
            generate = time.perf_counter() - start
            lib, wall, cpu = compile_timed(export)
            if label in torques:
                rel, absolute, same = torque_errors(export, item, lib)
            else:
                rel, absolute, same = step_errors(export, item, lib)
            per_call = c_time_per_call(export, out)
            print(f"{label:<18} {size:>11} {generate:>8.3f}s {wall:>7.3f}s {cpu:>6.3f}s {rel:>9.2e} {absolute:>9.2e} "
                  f"{same:>4}/{N_RANDOM} {per_call * 1e9:>7.1f}ns")
    print(f"load after: {os.getloadavg()[0]:.2f}; rel: largest |C - Python| / the output's largest |Python| over "
          f"{N_RANDOM} random inputs (worst output, worst entry); abs in SI units (N m, rad, ...); C call: CPU time per "
          "call in a C loop")


if __name__ == "__main__":
    main()
