import atexit
import csv
import os
import shutil
import tempfile

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
# one BLAS thread per test process, as the armocp command runs (armocp.cli.app): the suite's parallelism is
# pytest-xdist's workers, one per core, and BLAS threads beside them only contend for the same cores (set before
# numpy is imported: the workers import this file first)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
# compiled libraries (armocp._compiled.library) of this test run: not the user's cache, removed at the end. One
# directory for the run: pytest-xdist's workers (started by the process that loaded this file first) inherit it and
# find what another worker compiled, as a process pool's workers do; the process that made it removes it.
_SHARED = "ARMOCP_TEST_RUN_CACHE_DIR"
if os.path.isdir(os.environ.get(_SHARED, "")):
    _CACHE = os.environ[_SHARED]
else:
    _CACHE = os.environ[_SHARED] = tempfile.mkdtemp(prefix="armocp_test_cache_")
    atexit.register(shutil.rmtree, _CACHE, True)
os.environ["ARMOCP_CACHE_DIR"] = _CACHE

DATA = os.path.join(os.path.dirname(__file__), "data")


def pytest_addoption(parser):
    parser.addoption("--run-notebooks", action="store_true", default=False,
                     help="also execute the notebooks (tests/test_notebooks.py); the docs build executes them anyway "
                          "(python -m sphinx -W --keep-going -b html docs docs/_build/html, run by .ci/run)")


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(items):
    """The tests marked slow (over ~10 s each) first, each group in its collected order: pytest-xdist's workers then
    take the long tests while the short ones are still queued, and the run does not end on one worker finishing a
    long test alone. (pytest-xdist's --dist loadgroup puts a group of several tests, xdist_group, before single
    tests anyway.)"""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


def read_table(name):
    """Rows of a CSV in tests/data as dicts of strings; lines starting with '#' are comments."""
    with open(os.path.join(DATA, name)) as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def check_bundled_run(path, out):
    """What every run of a bundled problem file ``path`` into the directory ``out`` leaves: the task's files, and a
    summary that names the problem and its task and has only the task's sections. Returns (summary, problem)."""
    import json

    from armocp.problems import SUMMARY_SECTIONS, load_problem
    from armocp.tasks import STATUS_FILE

    outputs = {"simulate": ("trajectory.csv", "trajectory.npz", "trajectory.png"),
               "rest_to_rest": ("trajectory.csv", "trajectory.npz", "trajectory.png", "torque.csv", "comparison.png"),
               "minimum_time": ("trajectory.csv", "trajectory.npz", "trajectory.png", "torque.csv", "comparison.png"),
               "campbell": ("campbell.csv", "campbell.npz", "campbell.png"),
               "floquet": ("floquet.csv", "floquet.png"),
               "closed_loop": ("closed_loop.csv", "closed_loop.npz", "closed_loop.png"),
               "mpc": ("mpc.csv", "mpc.npz", "mpc.png"),
               "sweep": ("sweep.csv", "sweep.png", STATUS_FILE)}
    summary = json.loads((out / "summary.json").read_text())
    problem = load_problem(path)
    for f in outputs[problem.task]:
        assert (out / f).is_file(), f
    assert summary["problem"] == problem.name and summary["task"] == problem.task
    assert set(summary) <= SUMMARY_SECTIONS[problem.task], set(summary) - SUMMARY_SECTIONS[problem.task]
    return summary, problem
