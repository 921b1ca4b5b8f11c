"""What pyproject.toml ships, and the boundaries between armocp's packages.

The boundaries are tested on the import graph that Python runs: every ``import`` and ``from ... import`` in a
module, those inside functions and methods included (they run when the function is called), those under
``if TYPE_CHECKING:`` excluded (they never run). No cycle in it, no module that imports the package above it,
no private name taken from another package, and no module named like a public name of its own package (which
would hide the name once the module loads).
"""

import ast
import importlib
import pkgutil
import tomllib
from pathlib import Path

import pytest

import armocp

ROOT = Path(__file__).resolve().parent.parent


def test_every_subpackage_and_the_bundled_problems_are_listed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "armocp").rglob("__init__.py")}
    assert set(config["packages"]) == on_disk | {"armocp.bundled_problems"}
    assert config["package-dir"] == {"armocp.bundled_problems": "problems"}
    assert config["package-data"]["armocp.bundled_problems"] == ["*.toml"]
    assert (ROOT / "problems" / "paper_case.toml").is_file()     # what bundled_problems_dir() looks for


def _modules() -> dict[str, Path]:
    """armocp's modules by dotted name (a package by its own name, for its __init__.py)."""
    out = {}
    for path in (ROOT / "armocp").rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _is_type_checking(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


def _run_time_imports(tree: ast.AST):
    """Every import statement that can run: the whole tree but the bodies of ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        children = list(ast.iter_child_nodes(node))
        if _is_type_checking(node):
            children = list(node.orelse)
        stack.extend(children)


def _imports(name: str, path: Path, modules: dict[str, Path]) -> list[tuple[str, str]]:
    """(module, imported name) for each armocp module that ``name`` imports at run time; the imported name is ""
    for ``import x`` and for a submodule imported by ``from package import submodule``."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = []
    for node in _run_time_imports(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("armocp")):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            target = ".".join(base + (node.module.split(".") if node.module else []))
            for a in node.names:
                sub = f"{target}.{a.name}"
                found.append((sub, "") if sub in modules else (target, a.name))
        elif isinstance(node, ast.Import):
            found.extend((a.name, "") for a in node.names if a.name.startswith("armocp"))
    return [(m, n) for m, n in found if m in modules and m != name]


@pytest.fixture(scope="module")
def graph():
    modules = _modules()
    return modules, {name: _imports(name, path, modules) for name, path in modules.items()}


def test_the_import_graph_sees_imports_inside_functions(graph):
    modules, edges = graph
    assert len(modules) > 60
    # armocp.cli.commands imports the tasks inside its functions only (after the output directory is checked)
    assert "armocp.tasks" in {m for m, _ in edges["armocp.cli.commands"]}


def test_no_import_runs_back_up_to_its_own_package(graph):
    _, edges = graph
    upward = {(m, d) for m, deps in edges.items() for d, _ in deps if m.startswith(d + ".")}
    assert upward == set()


def test_no_import_cycle_at_run_time(graph):
    _, edges = graph
    deps = {m: sorted({d for d, _ in e}) for m, e in edges.items()}
    done, on_path, cycles = set(), [], []

    def visit(m: str) -> None:
        on_path.append(m)
        for d in deps[m]:
            if d in on_path:
                cycles.append(" -> ".join(on_path[on_path.index(d):] + [d]))
            elif d not in done:
                visit(d)
        on_path.pop()
        done.add(m)

    for m in sorted(deps):
        if m not in done:
            visit(m)
    assert cycles == []


def _package_of(module: str, modules: dict[str, Path]) -> str:
    return module if modules[module].name == "__init__.py" else module.rsplit(".", 1)[0]


def _top_package(module: str) -> str:
    """The package of armocp a module belongs to: ``armocp.ocp`` for armocp.ocp.collocation.method, ``armocp`` for
    armocp.model and armocp._validate."""
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 and (ROOT / "armocp" / parts[1]).is_dir() else "armocp"


def test_no_private_name_is_taken_from_another_package(graph):
    """A name with a leading underscore stays in its package (armocp.ocp and its subpackages are one package;
    armocp's private modules, armocp._validate and the like, belong to the top-level package: their public names
    are for every package)."""
    _, edges = graph
    crossing = sorted((m, f"{d}.{n}") for m, e in edges.items() for d, n in e
                      if n.startswith("_") and not n.startswith("__") and _top_package(m) != _top_package(d))
    assert crossing == []


def _packages() -> list:
    found = [armocp]
    for info in pkgutil.walk_packages(armocp.__path__, "armocp."):
        if info.ispkg:
            found.append(importlib.import_module(info.name))
    return found


@pytest.mark.parametrize("package", _packages(), ids=lambda p: p.__name__)
def test_no_submodule_is_named_like_a_public_name_of_its_package(package):
    submodules = {info.name for info in pkgutil.iter_modules(package.__path__)}
    assert submodules & set(package.__all__) == set()
