"""Sphinx configuration of the armocp docs: the guide (MyST Markdown), the API reference and the notebooks.

Build (warnings are errors)::

    pip install ".[docs]"
    python -m sphinx -W --keep-going -b html docs docs/_build/html

The five notebooks of ``notebooks/`` are copied to ``docs/notebooks/`` and executed by myst-nb during
the build, so the site shows their outputs (the repository keeps them without). ``ARMOCP_DOCS_EXECUTE=0``
renders them without executing (for a quick build while writing).
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))

import armocp  # noqa: E402

project = "armocp"
author = "the armocp authors"
copyright = "2026, the armocp authors"
version = release = armocp.__version__

extensions = [
    "myst_nb",                 # Markdown (MyST) pages and notebooks; brings myst_parser with it
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "armocp_api",              # docs/_ext/armocp_api.py: a namespace's reference from its __all__
]

exclude_patterns = ["_build", "jupyter_execute", "_ext", "**.ipynb_checkpoints", "README.md"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}

# -- MyST ---------------------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3          # [text](ocp.md#a-heading) links resolve (and a wrong anchor is a warning)

# -- the notebooks: copied from notebooks/ and executed when the docs build ------------------------
NOTEBOOK_SOURCES = sorted((ROOT / "notebooks").glob("*.ipynb"))
_copies = DOCS / "notebooks"
for _old in _copies.glob("*.ipynb"):
    if not (ROOT / "notebooks" / _old.name).exists():
        _old.unlink()                                     # a notebook removed or renamed in notebooks/
for _nb in NOTEBOOK_SOURCES:
    _copy = _copies / _nb.name
    if not _copy.exists() or _copy.read_bytes() != _nb.read_bytes():
        shutil.copy2(_nb, _copy)

EXECUTE = os.environ.get("ARMOCP_DOCS_EXECUTE", "1") != "0"
nb_execution_mode = "force" if EXECUTE else "off"
nb_execution_raise_on_error = True      # a cell that fails fails the build
nb_execution_timeout = 600              # per cell [s]
nb_execution_in_temp = True             # files a notebook writes go to a temporary directory
nb_execution_show_tb = True
nb_merge_streams = True
# the kernels inherit this process's environment: the bundled problems from this checkout, and
# matplotlib's inline backend (MPLBACKEND=Agg, as CI exports it, would keep the figures out of the pages)
os.environ.setdefault("ARMOCP_PROBLEMS", str(ROOT / "problems"))
os.environ.pop("MPLBACKEND", None)
os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")

# -- API reference: autodoc + numpydoc --------------------------------------------------------------
autosummary_generate = False            # the tables link to the entries on the same page
autodoc_typehints = "none"              # types are in the numpydoc Parameters and Returns
autodoc_member_order = "bysource"
autodoc_default_options = {"exclude-members": "__init__, __new__, __post_init__"}
numpydoc_show_class_members = False     # autodoc's :members: documents methods and properties once
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# -- HTML -----------------------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"armocp {release}"
html_show_sourcelink = False
