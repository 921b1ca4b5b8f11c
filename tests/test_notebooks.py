"""Every notebook in notebooks/ is committed clean and runs top to bottom, headless, in under three minutes.

The docs build (docs/conf.py, myst-nb; ``.ci/run`` runs it after the tests, warnings and cell errors as errors)
executes every notebook and renders it with its outputs, so the suite does not run them a second time unless
asked: ``python -m pytest tests/test_notebooks.py --run-notebooks`` executes each with nbclient on the
"python3" kernel in a temporary working directory (nothing is written into the repository) with
MPLBACKEND=Agg, and holds it to the three-minute budget.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

# Older jupyter_core 5.x releases emit "DeprecationWarning: Jupyter is migrating its paths to use
# standard platformdirs" when jupyter_client is imported (below, through nbclient); under the
# project's filterwarnings = error that fails collection. Opting in to the platformdirs layout (the
# default from jupyter_core 6 on) removes the cause instead of hiding it; on Linux the user data and
# runtime directories are the same either way. The kernels started below inherit the setting.
os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")

import pytest  # noqa: E402

nbformat = pytest.importorskip("nbformat", reason="the notebook tests need nbformat (pip install '.[test]')")
nbclient = pytest.importorskip("nbclient", reason="the notebook tests need nbclient (pip install '.[test]')")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
BUDGET_S = 180.0          # wall time allowed for a whole notebook [s]
KERNEL = "python3"

# appended to the in-memory copy only: the kernel must run the Python of this test session
_WHICH_PYTHON = "import sys\nprint(sys.prefix)"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_is_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    dirty = [i for i, cell in enumerate(nb.cells)
             if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count") is not None)]
    assert not dirty, (f"{path.name}: code cells {dirty} have outputs or execution counts; commit notebooks clean "
                       "(e.g. jupyter nbconvert --clear-output --inplace, or write them with nbformat)")


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch, request):
    if not request.config.getoption("--run-notebooks"):
        pytest.skip("executed by the docs build (python -m sphinx -W --keep-going -b html docs docs/_build/html); "
                    "--run-notebooks runs it here too")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # the kernel runs in a temporary directory, and a non-editable install has no problems/ beside
    # the package: point notebooks that read problem files at this checkout's
    monkeypatch.setenv("ARMOCP_PROBLEMS", str(ROOT / "problems"))
    nb = nbformat.read(path, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(_WHICH_PYTHON))
    client = nbclient.NotebookClient(nb, kernel_name=KERNEL, timeout=int(BUDGET_S),
                                     resources={"metadata": {"path": str(tmp_path)}})
    start = time.perf_counter()
    try:
        client.execute()
    except nbclient.exceptions.CellTimeoutError:
        pytest.fail(f"{path.name}: a cell ran longer than {BUDGET_S:.0f} s (the budget for the whole notebook)")
    elapsed = time.perf_counter() - start
    assert elapsed < BUDGET_S, (f"{path.name} took {elapsed:.0f} s to run top to bottom; notebooks must finish in "
                                f"< {BUDGET_S:.0f} s (make the computation smaller, or move it to a script under benchmarks/)")
    printed = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.output_type == "stream").strip()
    assert Path(printed) == Path(sys.prefix), (f"{path.name} ran on the kernel of {printed!r}, not on this test's "
                                               f"Python ({sys.prefix!r}); install ipykernel in this environment")
