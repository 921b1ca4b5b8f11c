import atexit
import csv
import os
import shutil
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")
# compiled libraries (armocp._compiled.library) of this test run: not the user's cache, removed at the end
_CACHE = tempfile.mkdtemp(prefix="armocp_test_cache_")
os.environ["ARMOCP_CACHE_DIR"] = _CACHE
atexit.register(shutil.rmtree, _CACHE, True)

DATA = os.path.join(os.path.dirname(__file__), "data")


def read_table(name):
    """Rows of a CSV in tests/data as dicts of strings; lines starting with '#' are comments."""
    with open(os.path.join(DATA, name)) as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))
