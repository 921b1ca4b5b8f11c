"""The API reference's one directive: ``armocp-namespace``, a public namespace documented from its ``__all__``.

    ```{armocp-namespace} armocp.ocp
    ```

renders the namespace's docstring, a summary table of every name in its ``__all__`` and then each
object in full (autodoc, numpydoc), by its public path (``armocp.ocp.solve_rest_to_rest``), never by
the internal module that defines it, so that moving code between modules inside the package changes
nothing here. An object that several namespaces export is documented once, in the first of
``HOMES`` that exports it under the same name; the others link to it. ``:modules:`` documents the
package's public top-level modules instead (those that are not namespaces of ``HOMES``, found by
``pkgutil``), each with what none of the namespaces documents.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import sys
from functools import cache
from types import ModuleType

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.errors import PycodeError
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.docutils import SphinxDirective

#: where an object exported by several namespaces is documented: the first that exports it
HOMES = ("armocp.ocp", "armocp.linear", "armocp.closed_loop", "armocp.identification", "armocp.export",
         "armocp.problems", "armocp.tasks", "armocp.cli", "armocp")


def public_names(module: ModuleType) -> list[str]:
    """The module's ``__all__`` (its public names), without dunder names such as ``__version__``."""
    return [n for n in getattr(module, "__all__", ()) if not n.startswith("__")]


def home_of(name: str, obj: object) -> str | None:
    """The first namespace of HOMES that exports ``obj`` as ``name``, or None."""
    for ns in HOMES:
        module = importlib.import_module(ns)
        if name in public_names(module) and getattr(module, name) is obj:
            return ns
    return None


def public_modules() -> list[str]:
    """armocp's public top-level modules and packages that are not namespaces of HOMES (sorted)."""
    import armocp

    out = []
    for info in pkgutil.iter_modules(armocp.__path__):
        full = f"armocp.{info.name}"
        if info.name.startswith("_") or full in HOMES or info.name == "bundled_problems":
            continue
        if public_names(importlib.import_module(full)):
            out.append(full)
    return sorted(out)


def _directive(obj: object) -> str:
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    if inspect.isfunction(obj) or inspect.isbuiltin(obj) or inspect.ismethod(obj):
        return "autofunction"
    return "autodata"


_PY_DIRECTIVE = {"autoclass": "class", "autoexception": "exception", "autofunction": "function", "autodata": "data"}


def namespace_rst(ns: str, *, heading: str | None = None) -> list[str]:
    """reStructuredText for one namespace: docstring, summary table, each object homed here, links to the rest."""
    module = importlib.import_module(ns)
    here, elsewhere = [], []
    for name in public_names(module):
        obj = getattr(module, name)
        if inspect.ismodule(obj):
            continue
        home = home_of(name, obj)
        if home is None or home == ns:
            here.append((name, obj))
        else:
            elsewhere.append((name, obj, home))
    lines: list[str] = []
    if heading:
        lines += [heading, "-" * len(heading), ""]
    lines += [f".. automodule:: {ns}", "   :no-members:", ""]
    names = [name for name, _ in here] + [name for name, _, _ in elsewhere]
    if names:
        lines += [".. autosummary::", "   :nosignatures:", ""] + [f"   {name}" for name in names] + [""]
    for name, obj in here:
        lines += [f".. {_directive(obj)}:: {ns}.{name}"]
        if inspect.isclass(obj):
            lines += ["   :members:"]
        elif _directive(obj) == "autodata" and len(repr(obj)) > 100:
            lines += ["   :no-value:"]                # a long table: its doc comment says what it holds
        lines += [""]
    if elsewhere:
        lines += [".. rubric:: Documented with their own namespace", ""]
    for name, obj, home in elsewhere:
        # a target for ns.name (so that a reference to it resolves) that sends the reader on
        lines += [f".. py:{_PY_DIRECTIVE[_directive(obj)]}:: {ns}.{name}", "",
                  f"   The same object as :py:obj:`{home}.{name}`.", ""]
    return lines


class NamespaceDirective(SphinxDirective):
    """``armocp-namespace NAME`` (one namespace) or ``armocp-namespace :modules:`` (the other public modules)."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        target = self.arguments[0]
        if target == ":modules:":
            lines: list[str] = []
            for ns in public_modules():
                lines += namespace_rst(ns, heading=f"``{ns}``")
        else:
            lines = namespace_rst(target)
        source = self.get_source_info()[0]
        content = StringList(lines, source=source)
        node = nodes.section() if target == ":modules:" else nodes.container()
        node.document = self.state.document
        self.state.nested_parse(content, self.content_offset, node, match_titles=True)
        return node.children


_LITERAL = re.compile(r"(``.+?``)")


@cache
def _attr_docs(modname: str) -> dict[tuple[str, str], list[str]]:
    try:
        return dict(ModuleAnalyzer.for_module(modname).find_attr_docs())
    except PycodeError:
        return {}


def data_comment(name: str, obj: object) -> list[str]:
    """The ``#:`` comment above the constant ``name`` in the armocp module that defines it (or [])."""
    short = name.rsplit(".", 1)[-1]
    for modname, module in sorted(sys.modules.items()):
        if not (modname == "armocp" or modname.startswith("armocp.")) or module is None:
            continue
        if module.__dict__.get(short, None) is obj and ("", short) in _attr_docs(modname):
            return list(_attr_docs(modname)[("", short)])
    return []


def process_docstring(app, what, name, obj, options, lines: list[str]) -> None:
    """A constant's doc comment instead of its type's docstring; then ``escape_bars``."""
    if what == "data":
        lines[:] = data_comment(name, obj)
    escape_bars(lines)


def escape_bars(lines: list[str]) -> None:
    """Write the docstrings' ``|x|`` (absolute values, "a" | "b" choices) as text, not substitutions.

    The docstrings are plain text first: ``|mu|`` means the modulus, which reStructuredText would
    read as a substitution reference. Bars inside ``literals``, doctest blocks and literal blocks
    (after a line ending in ``::``) are left alone.
    """
    in_literal_block, block_indent, in_doctest = False, 0, False
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if not stripped:
            in_doctest = False
            continue
        if in_literal_block:
            if indent > block_indent:
                continue
            in_literal_block = False
        if stripped.startswith(">>>") or in_doctest:
            in_doctest = True
            continue
        if "|" in line:
            parts = _LITERAL.split(line)
            lines[i] = "".join(part if part.startswith("``") else part.replace("|", r"\|") for part in parts)
        if stripped.endswith("::"):
            in_literal_block, block_indent = True, indent


def setup(app):  # noqa: D103 - Sphinx's extension entry point
    app.add_directive("armocp-namespace", NamespaceDirective)
    app.connect("autodoc-process-docstring", process_docstring, priority=900)   # after numpydoc (500)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
