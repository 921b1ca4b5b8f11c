"""A measurement, not in the package: the one-mode simulation with its right-hand side compiled.

The paper's case (Table 1, cycloidal torque 22.5 deg in 5 s) to 10 s at rtol 1e-8, on one mode: the
DAE that ``simulate`` builds (armocp.simulate's one integrator over the whole run), its right-hand
side and Jacobian generated as C by CasADi's CodeGenerator, compiled with ``gcc -O2`` and loaded as
an external function, integrated by CVODES (BDF and Adams); beside it the same DAE interpreted.
Prints the compile time and, per method, the integrator's build and run times (medians of 3), steps
and the hub angle at 10 s of both (they agree to the last digit: the same arithmetic).

    python benchmarks/compiled_one_mode.py
"""

from __future__ import annotations

import importlib
import math
import os
import statistics
import subprocess
import tempfile
import time

import casadi as ca
import numpy as np

import armocp

simulate_module = importlib.import_module("armocp.simulate")


def median_run(dae, grid, U, x0, method):
    builds, runs, out = [], [], None
    for _ in range(3):
        t0 = time.perf_counter()
        F = ca.integrator("sim", "cvodes", dae, 0.0, list(grid[1:]),
                          {"reltol": 1e-8, "abstol": 1e-10, "max_num_steps": 10**6, "linear_multistep_method": method})
        t1 = time.perf_counter()
        out = F(x0=x0, u=U)
        runs.append(time.perf_counter() - t1)
        builds.append(t1 - t0)
    return statistics.median(builds), statistics.median(runs), F.stats()["nsteps"], float(np.array(out["xf"])[2, -1])


def main():
    model = armocp.ArmModel(armocp.ArmParameters.paper(), (1,))
    torque = armocp.cycloidal_torque(model, math.radians(22.5), 5.0)
    grid = np.linspace(0.0, 10.0, 1001)
    run = simulate_module._Run(model, torque, grid, "cvodes", {})
    dae = run.dae
    x0 = np.zeros(dae["x"].shape[0])                     # the arm's states, then the torque's work
    rhs = ca.Function("rhs", [dae["x"], dae["t"], dae["u"]], [dae["ode"]])
    with tempfile.TemporaryDirectory() as d:
        cg = ca.CodeGenerator("armocp_rhs.c", {"with_header": False})
        cg.add(rhs)
        cg.add(rhs.jacobian())
        cg.generate(d + os.sep)
        t0 = time.perf_counter()
        subprocess.check_call(["gcc", "-O2", "-shared", "-fPIC", os.path.join(d, "armocp_rhs.c"), "-o",
                               os.path.join(d, "armocp_rhs.so")])
        print(f"compile: {time.perf_counter() - t0:.2f} s ({rhs.n_instructions()} + {rhs.jacobian().n_instructions()} "
              "instructions)")
        external = ca.external("rhs", os.path.join(d, "armocp_rhs.so"))
        x, t, u = ca.MX.sym("x", x0.size), ca.MX.sym("t"), ca.MX.sym("u", dae["u"].shape[0])
        compiled = {"x": x, "t": t, "u": u, "ode": external(x, t, u)}
        print(f"{'':12s} {'method':6s} {'build [s]':>9s} {'run [s]':>8s} {'steps':>6s} {'theta(10 s) [rad]':>18s}")
        for name, system in (("interpreted", dae), ("compiled", compiled)):
            for method in ("bdf", "adams"):
                b, r, n, theta = median_run(system, grid, run.U, x0, method)
                print(f"{name:12s} {method:6s} {b:9.4f} {r:8.4f} {n:6d} {theta:18.12f}")


if __name__ == "__main__":
    main()
