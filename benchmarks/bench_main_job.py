"""The main job, ``armocp run rest_to_rest``, phase by phase, with the compiled libraries kept.

Each run is a fresh process, as the command line's is. First the job is run (untimed) until a run starts no
background compile, so that every library it uses is kept (armocp._compiled.library), and with Python's
bytecode cache written (as an installed package has it: pip compiles it; the warm-up runs ignore
PYTHONDONTWRITEBYTECODE, so that a stale cache does not count as import time); then ``--runs`` runs of the job
in-process, each timed phase by phase, and as many runs of the command itself (``armocp run rest_to_rest --out
DIR --force``), timed whole. A phase's time is its own: a call inside another phase's (a simulation inside the
verification, a model built inside the solve) counts for the inner one. The job runs phases in several threads
at once (the baselines' replays and the plots beside the solve), and the replays in a child process where
armocp.tasks.ocp.replay_route says so (the header names the route): each thread's phases are timed in that
thread, the child's in the child (sent back through a file), so the wall column adds up to more than the job's
wall time, and "in threads" says how much of a phase ran outside the main thread (the child's included). Wall
and CPU time (the thread's; a compiler started in the background is another process) in seconds, medians over
the runs; the job's total CPU is the process's, all threads, and its children's (the replays' process). The CPU column
is the steadier one on a machine shared with other work; the command's line gives its CPU (the process's and
its children's) and what the rest of the machine used meanwhile ("others": busy cores from /proc/stat less the
command's own CPU, averaged over its run; Linux only). The children run numpy's BLAS on one thread unless the
environment says otherwise, as the ``armocp`` command does (on small matrices its threads cost more than they
bring); the header says what was set. Prints; asserts nothing.

    python benchmarks/bench_main_job.py [--runs 3] [--problem rest_to_rest] [--replays auto|threads|process]

``--replays`` sets the baselines' route for every run, the command's included (default: replay_route's choice).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

#: the phases, in the order of the table, with what each holds
PHASES = {
    "imports": "python start, armocp.cli and armocp.tasks, and the modules the job calls (not matplotlib)",
    "problem file": "load_problem",
    "model, design modes": "ArmModel(...) on the problem's modes",
    "model, richer": "ArmModel(...) on the richer verification's modes",
    "solve": "solve_rest_to_rest's own time (the shooting and its simulations)",
    "verification, design model": "verify(): one simulation of the manoeuvre, the coast by the linearised arm",
    "verification, richer model": "verify_richer(): one simulation on the richer model",
    "baselines: shaping": "shaped_torque (ZV, ZVD)",
    "baselines: replays": "replay_coasting() of each baseline torque on the design and the richer model",
    "matplotlib import": "matplotlib's figure and Agg canvas (tasks.common's drawing thread; else the first _plt())",
    "plots": "write_trajectory_plot: the figures and savefig",
    "files": "Trajectory.save (CSV, NPZ) and numpy.savetxt (torque.csv)",
    "rest": "the main thread outside the phases above: summaries, result directory, JSON, waiting for the threads",
}


class _Clock:
    """Exclusive wall and CPU time per phase and thread: a call inside a phase is charged to the inner phase only.

    The main thread's time outside every phase is "rest"; another thread's counts only inside a phase.
    """

    def __init__(self) -> None:
        self.wall: dict[str, float] = defaultdict(float)
        self.cpu: dict[str, float] = defaultdict(float)
        self.wall_threads: dict[str, float] = defaultdict(float)      # the part outside the main thread
        self._lock = threading.Lock()
        self._local = threading.local()
        self._state()

    def _state(self) -> threading.local:
        local = self._local
        if not hasattr(local, "stack"):
            local.stack = ["rest"] if threading.current_thread() is threading.main_thread() else [None]
            local.mark = (time.perf_counter(), time.thread_time())
        return local

    @property
    def stack(self) -> list[str]:
        return self._state().stack

    def _charge(self) -> None:
        local = self._state()
        now = (time.perf_counter(), time.thread_time())
        phase = local.stack[-1]
        if phase is not None:
            with self._lock:
                self.wall[phase] += now[0] - local.mark[0]
                self.cpu[phase] += now[1] - local.mark[1]
                if threading.current_thread() is not threading.main_thread():
                    self.wall_threads[phase] += now[0] - local.mark[0]
        local.mark = now

    def wrap(self, fn: Callable[..., Any], label: str | Callable[..., str]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            stack = self.stack
            name = label(stack, *args, **kwargs) if callable(label) else label
            self._charge()
            stack.append(name)
            try:
                return fn(*args, **kwargs)
            finally:
                self._charge()
                stack.pop()
        return timed


def _find(name: str) -> tuple[Any, Any] | None:
    """(the function named ``name`` in a loaded armocp module, that module), or None."""
    for mod_name, mod in sorted(sys.modules.items()):
        if mod_name.startswith("armocp") and callable(getattr(mod, name, None)):
            fn = getattr(mod, name)
            if getattr(fn, "__module__", "") == mod_name:
                return fn, mod
    return None


def _replace(old: Any, new: Any) -> None:
    """Point every loaded armocp module's name for ``old`` at ``new``."""
    for mod_name, mod in list(sys.modules.items()):
        if mod_name.startswith("armocp"):
            for key, value in list(vars(mod).items()):
                if value is old:
                    setattr(mod, key, new)


def _child(problem: str, out: str, replays: str) -> None:
    """One timed run of the job in this (fresh) process; prints the phases as JSON."""
    import armocp.cli  # noqa: F401  (what the command line imports)
    import armocp.ocp
    import armocp.plotting
    import armocp.report
    import armocp.shaping
    import armocp.tasks
    from armocp import _compiled
    from armocp.model import ArmModel
    from armocp.trajectory import Trajectory

    run_problem = armocp.tasks.run_problem
    import numpy as np

    clock = _Clock()
    clock.wall["imports"] = _since_exec()               # from the interpreter's start
    clock.cpu["imports"] = time.process_time()          # CPU time since the process started
    missing = []

    design_modes: list[int] = []

    def model_label(stack: list[str], self: Any, params: Any, modes: Any = (1,), *a: Any, **k: Any) -> str:
        modes = tuple(k.get("modes", modes))
        if not design_modes:
            design_modes.extend(modes)
        return "model, design modes" if list(modes) == design_modes else "model, richer"

    ArmModel.__init__ = clock.wrap(ArmModel.__init__, model_label)
    Trajectory.save = clock.wrap(Trajectory.save, "files")
    np.savetxt = clock.wrap(np.savetxt, "files")

    def replay_label(stack: list[str], *a: Any, **k: Any) -> str:
        return stack[-1] if (stack[-1] or "").startswith("verification") else "baselines: replays"

    def verify_label(stack: list[str], *a: Any, **k: Any) -> str:
        return "verification, richer model" if stack[-1] == "verification, richer model" else \
            "verification, design model"

    plt_seen: list[bool] = []

    def plt_label(stack: list[str]) -> str:
        first = not plt_seen
        plt_seen.append(True)
        return "matplotlib import" if first else stack[-1]

    for name, label in (("load_problem", "problem file"), ("solve_rest_to_rest", "solve"),
                        ("verify_richer", "verification, richer model"), ("verify", verify_label),
                        ("replay_coasting", replay_label), ("shaped_torque", "baselines: shaping"),
                        ("write_trajectory_plot", "plots"), ("_import_matplotlib", "matplotlib import"),
                        ("_plt", plt_label)):
        found = _find(name)
        if found is None:
            missing.append(name)
            continue
        _replace(found[0], clock.wrap(found[0], label))
    from armocp.tasks import ocp as ocp_tasks

    _route(replays)
    route = ocp_tasks.replay_route()
    sent = tempfile.mkdtemp(prefix="armocp_bench_child_")
    serve = getattr(ocp_tasks, "_serve", None)
    if serve is not None:
        def served(*args: Any, **kwargs: Any) -> None:        # in the replays' child: its phases to a file
            before = (dict(clock.wall), dict(clock.cpu))
            try:
                serve(*args, **kwargs)
            finally:
                clock._charge()
                delta = {kind: {k: v - start.get(k, 0.0) for k, v in now.items() if k != "rest"}
                         for kind, now, start in (("wall", clock.wall, before[0]), ("cpu", clock.cpu, before[1]))}
                with open(os.path.join(sent, f"{os.getpid()}.json"), "w") as f:
                    json.dump(delta, f)
        ocp_tasks._serve = served
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = (time.perf_counter(), time.process_time())
    run_problem(problem, out, force=True)
    clock._charge()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    children = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
    for name in sorted(os.listdir(sent)):
        with open(os.path.join(sent, name)) as f:
            delta = json.load(f)
        for phase, wall in delta["wall"].items():
            clock.wall[phase] += wall
            clock.wall_threads[phase] += wall
            clock.cpu[phase] += delta["cpu"].get(phase, 0.0)
    shutil.rmtree(sent, ignore_errors=True)
    total = (time.perf_counter() - t0[0] + clock.wall["imports"],
             time.process_time() - t0[1] + children + clock.cpu["imports"])
    compiles = bool(_compiled._pending or getattr(_compiled, "_queue", None))   # started now, or at this process's exit
    _compiled.wait(300)
    print(json.dumps({"wall": clock.wall, "cpu": clock.cpu, "threads": clock.wall_threads, "total": total,
                      "compiles": compiles, "missing": missing, "route": route}))


def _route(replays: str) -> None:
    """The baselines' replays in ``replays`` ("threads", "process"; "auto": replay_route's own choice)."""
    if replays != "auto":
        from armocp.tasks import ocp as ocp_tasks

        ocp_tasks.replay_route = lambda: replays


def _since_exec() -> float:
    """Wall time since this process started [s], to the clock's tick (Linux: /proc; elsewhere 0)."""
    try:
        with open("/proc/self/stat") as f:
            start_ticks = float(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return 0.0


def _cache_files() -> set[str]:
    """The names of the libraries and markers in the cache directory."""
    from armocp._compiled import cache_directory

    return {p.name for p in cache_directory().glob("*")} if cache_directory().is_dir() else set()


def _sources() -> set[str]:
    """The C sources of the compiles running in the cache directory (a source is there while one runs)."""
    from armocp._compiled import cache_directory, running_compiles

    return {p.name for p in running_compiles(cache_directory())} if cache_directory().is_dir() else set()


def _compiles_done(timeout: float, others: set[str]) -> None:
    """Wait until no compile is left in the cache directory but ``others`` (those running before the job: another
    process's, on a machine shared with other work)."""
    deadline = time.monotonic() + timeout
    while _sources() - others and time.monotonic() < deadline:
        time.sleep(0.2)


#: what the ``armocp`` console script runs (after the route of ``--replays``, the first argument, is set)
_CLI = ("import sys; from armocp.cli import main; import armocp.tasks.ocp as o; replays = sys.argv.pop(1); "
        "o.replay_route = o.replay_route if replays == 'auto' else (lambda: replays); "
        "sys.argv[0] = 'armocp'; sys.exit(main())")


def _busy() -> float:
    """CPU seconds every core of the machine has been busy since boot (Linux /proc/stat; nan elsewhere)."""
    try:
        with open("/proc/stat") as f:
            ticks = [int(v) for v in f.readline().split()[1:]]
        return (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")      # less idle and iowait
    except (OSError, ValueError, IndexError):
        return float("nan")


def _timed(args: list[str], env: dict[str, str]) -> tuple[float, float, float, str]:
    """(wall [s], CPU of the process and its children [s], others' load [cores], stdout) of one run of ``args``."""
    r0, b0, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), _busy(), time.perf_counter()
    out = _run(args, env).stdout
    wall = time.perf_counter() - t0
    b1, r1 = _busy(), resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
    return wall, cpu, (b1 - b0 - cpu) / wall, out


def _run(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    run = subprocess.run(args, capture_output=True, text=True, env=env)
    if run.returncode != 0:
        sys.exit(f"{' '.join(args)} failed ({run.returncode}):\n{run.stderr}")
    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="timed runs of each kind (medians)")
    parser.add_argument("--problem", default="rest_to_rest", help="the bundled problem (or a path)")
    parser.add_argument("--replays", choices=("auto", "threads", "process"), default="auto",
                        help="where the baselines' replays run (default: armocp.tasks.ocp.replay_route's choice)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.problem, args.out, args.replays)
        return
    env = dict(os.environ, MPLBACKEND="Agg")
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):      # as the armocp command sets them
        env.setdefault(var, "1")
    with tempfile.TemporaryDirectory(prefix="armocp_bench_main_") as out:
        child = [sys.executable, __file__, "--child", "--problem", args.problem, "--out", out, "--replays", args.replays]
        warm = 0
        warm_env = {k: v for k, v in env.items() if k != "PYTHONDONTWRITEBYTECODE"}      # the bytecode cache written
        while warm < 8:                            # until a run leaves the cache as it found it
            warm += 1
            before, others = _cache_files(), _sources()
            compiles = json.loads(_run(child, warm_env).stdout.splitlines()[-1])["compiles"]
            _compiles_done(600, others)
            if not compiles and _cache_files() == before:
                break
        timed = [_timed(child, env) for _ in range(args.runs)]
        runs = [json.loads(t[3].splitlines()[-1]) for t in timed]
        load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
        cli = [_timed([sys.executable, "-c", _CLI, args.replays, "run", args.problem, "--out", out, "--force"], env)
               for _ in range(args.runs)]
    blas = {k: env[k] for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS") if k in env}
    routes = sorted({r.get("route", "threads") for r in runs})
    print(f"{args.problem}: phases of the job, medians of {args.runs} runs in fresh processes, libraries kept "
          f"({warm} warm-up run{'s' if warm != 1 else ''} first); BLAS threads: "
          f"{', '.join(f'{k}={v}' for k, v in blas.items()) or 'the library default'}; baselines' replays in "
          f"{' and '.join(routes)}")
    print(f"  {'phase':30s} {'wall [s]':>9s} {'CPU [s]':>9s} {'in threads':>10s}  what")
    for phase, what in PHASES.items():
        wall = statistics.median(r["wall"].get(phase, 0.0) for r in runs)
        cpu = statistics.median(r["cpu"].get(phase, 0.0) for r in runs)
        beside = statistics.median(r.get("threads", {}).get(phase, 0.0) for r in runs)
        print(f"  {phase:30s} {wall:9.3f} {cpu:9.3f} {beside:10.3f}  {what}")
    print(f"  {'job, in-process (total)':30s} {statistics.median(r['total'][0] for r in runs):9.3f} "
          f"{statistics.median(r['total'][1] for r in runs):9.3f} {'':>10s}  others used "
          f"{statistics.median(t[2] for t in timed):.2f} cores meanwhile (median; runs "
          f"{', '.join(f'{t[2]:.2f}' for t in timed)})")
    print(f"  {'armocp run (the command)':30s} {statistics.median(c[0] for c in cli):9.3f} "
          f"{statistics.median(c[1] for c in cli):9.3f} {'':>10s}  whole process (wall runs: "
          f"{', '.join(f'{c[0]:.2f}' for c in cli)}); others used {statistics.median(c[2] for c in cli):.2f} "
          f"cores meanwhile (median; runs {', '.join(f'{c[2]:.2f}' for c in cli)}); load average before the "
          f"commands {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}")
    missing = sorted({m for r in runs for m in r["missing"]})
    if missing:
        print(f"  not found, so not separated (counted in the phase around them): {', '.join(missing)}")


if __name__ == "__main__":
    main()
