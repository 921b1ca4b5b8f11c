"""The guide and the README say what holds now: no dated re-run notes, no history, no timings in prose.

How the figures got there is CHANGELOG.md's and the commit messages'; a figure that moves from run to run
(a wall time) is a benchmark's output. These tests read the Markdown sources of the guide (docs/), the
README and the notebooks' Markdown cells.
"""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

MONTHS = "January|February|March|April|May|June|July|August|September|October|November|December"
#: phrases of a lab notebook, not of a guide
HISTORY = [
    rf"\b({MONTHS}) 20\d\d\b",                          # "December 2026"
    rf"\b\d{{1,2}} ({MONTHS})\b",                       # "22 December"
    r"\b20\d\d-\d\d-\d\d\b",                            # an ISO date
    r"\bre-?run on\b",
    r"\bthe commit before\b",
    r"\bin the (two|three|last) runs? before\b",
    r"\bearlier sessions?\b",
]
#: a wall time stated in prose ("took 59 s", "solves in 0.71 s of wall time"); a manoeuvre's duration ("22.5 deg in 5 s")
#: is physics, not a timing
TIMING = r"\b(took|takes|taking|ran in|runs in|solves in|solved in|wall[- ]time of)\b[^.;:\n]{0,25}?\d+(\.\d+)? ?(s|ms|min)\b"


def _markdown_of(path: Path) -> str:
    if path.suffix == ".ipynb":
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
    return path.read_text(encoding="utf-8")


def _prose(text: str) -> str:
    """The text without fenced code blocks (a printed table may show what a command printed)."""
    return re.sub(r"```.*?```", "", text, flags=re.S)


def test_there_is_a_guide():
    names = {p.name for p in PAGES}
    assert {"index.md", "model.md", "simulation.md", "ocp.md", "closed_loop.md", "linear.md", "problems.md"} <= names


@pytest.mark.parametrize("path", PAGES + NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_page_states_what_holds_without_its_history(path):
    prose = _prose(_markdown_of(path))
    found = [m.group(0) for pattern in HISTORY for m in re.finditer(pattern, prose, flags=re.I)]
    assert found == [], f"{path.name}: history belongs in CHANGELOG.md, not in the guide: {found}"


@pytest.mark.parametrize("path", PAGES + NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_page_quotes_no_wall_time(path):
    prose = _prose(_markdown_of(path))
    found = [m.group(0) for m in re.finditer(TIMING, prose)]
    assert found == [], f"{path.name}: timings live in a benchmark's output, not in prose: {found}"


def test_the_readme_is_a_front_door():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 200
