import csv
import os

os.environ.setdefault("MPLBACKEND", "Agg")

DATA = os.path.join(os.path.dirname(__file__), "data")


def read_table(name):
    """Rows of a CSV in tests/data as dicts of strings; lines starting with '#' are comments."""
    with open(os.path.join(DATA, name)) as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))
