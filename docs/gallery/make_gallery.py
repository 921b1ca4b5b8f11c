"""Run the notebooks and collect their main figures here, with a README.md listing them.

    python docs/gallery/make_gallery.py                      # every notebooks/*.ipynb
    python docs/gallery/make_gallery.py notebooks/03_*.ipynb # some of them

The convention every notebook follows: its first code cell reads
``GALLERY = os.environ.get("ARMOCP_GALLERY")``; when that is set, the notebook saves each main figure
as ``<GALLERY>/<NN>_<name>.png``, NN being the notebook's number (``03_campbell_psi0.png``), and
writes a one-line caption next to it in ``<NN>_<name>.txt``.

This script executes the notebooks (headless, MPLBACKEND=Agg, on the "python3" kernel, in a
temporary working directory) with ARMOCP_GALLERY set to this directory, after deleting the figures
an earlier run of the same notebooks left here; then it writes README.md listing every PNG in this
directory with its caption. It exits with status 1 if a notebook failed or a figure has no caption.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CELL_TIMEOUT_S = 600


def number(notebook: Path) -> str:
    """The notebook's number, the prefix of its figures: '03' for 03_linear_analysis.ipynb."""
    head = notebook.name.split("_", 1)[0]
    if not head.isdigit():
        raise SystemExit(f"{notebook}: notebook names start with their number and an underscore, "
                         "e.g. 03_linear_analysis.ipynb")
    return head


def execute(notebook: Path) -> float:
    """Run the notebook top to bottom in a temporary directory; return the wall time [s]."""
    import nbclient
    import nbformat

    nb = nbformat.read(notebook, as_version=4)
    with tempfile.TemporaryDirectory(prefix="armocp-gallery-") as workdir:
        client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=CELL_TIMEOUT_S,
                                         resources={"metadata": {"path": workdir}})
        start = time.perf_counter()
        client.execute()
        return time.perf_counter() - start


def write_readme(notebooks: dict[str, str]) -> list[str]:
    """Write README.md listing every PNG here by notebook; return the PNGs that have no caption file."""
    pngs = sorted(HERE.glob("*.png"))
    uncaptioned = []
    lines = ["# Gallery", "",
             "The main figures of the notebooks in `notebooks/`, written by `python docs/gallery/make_gallery.py`",
             "(which executes them with `ARMOCP_GALLERY` set to this directory). Generated: do not edit by hand.", ""]
    groups: dict[str, list[Path]] = {}
    for png in pngs:
        groups.setdefault(png.name.split("_", 1)[0], []).append(png)
    for prefix, files in groups.items():
        source = notebooks.get(prefix)
        lines += [f"## {source}" if source else f"## {prefix}_* (no notebook of that number)", ""]
        for png in files:
            caption_file = png.with_suffix(".txt")
            if caption_file.exists():
                caption = " ".join(caption_file.read_text().split())
            else:
                caption = "(no caption)"
                uncaptioned.append(png.name)
            lines.append(f"- [{png.name}]({png.name}): {caption}")
        lines.append("")
    (HERE / "README.md").write_text("\n".join(lines))
    return uncaptioned


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("notebooks", nargs="*", type=Path, help="notebooks to run (default: notebooks/*.ipynb)")
    args = ap.parse_args()
    every = sorted((ROOT / "notebooks").glob("*.ipynb"))
    chosen = [p.resolve() for p in args.notebooks] or every
    for nb in chosen:
        if not nb.is_file():
            raise SystemExit(f"{nb}: no such notebook")

    os.environ["ARMOCP_GALLERY"] = str(HERE)
    os.environ["MPLBACKEND"] = "Agg"
    # opt in to jupyter_core's platformdirs layout (its future default); older 5.x releases warn otherwise
    os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")

    failed = []
    for nb in chosen:
        prefix = number(nb)
        for old in [*HERE.glob(f"{prefix}_*.png"), *HERE.glob(f"{prefix}_*.txt")]:
            old.unlink()
        print(f"{nb.name}: running ...", flush=True)
        try:
            seconds = execute(nb)
        except Exception as err:        # report the notebook that failed, run the others
            failed.append(nb.name)
            print(f"{nb.name}: FAILED: {type(err).__name__}: {str(err).strip().splitlines()[-1] if str(err).strip() else ''}",
                  file=sys.stderr)
            continue
        figures = sorted(p.name for p in HERE.glob(f"{prefix}_*.png"))
        print(f"{nb.name}: {seconds:.0f} s, {len(figures)} figures: {', '.join(figures) or 'none'}")

    uncaptioned = write_readme({number(nb): nb.name for nb in every})
    print(f"wrote {HERE / 'README.md'}")
    if uncaptioned:
        print("figures without a caption file:", ", ".join(uncaptioned), file=sys.stderr)
    if failed:
        print("failed notebooks:", ", ".join(failed), file=sys.stderr)
    return 1 if failed or uncaptioned else 0


if __name__ == "__main__":
    sys.exit(main())
