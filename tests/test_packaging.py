"""What pyproject.toml ships (every subpackage, the bundled problems); modules stay small and import downwards."""

import ast
import tomllib
from pathlib import Path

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


def _module_level_imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The armocp modules that ``name`` imports when it is imported (top-level statements only)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    deps = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("armocp")):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            target = ".".join(base + (node.module.split(".") if node.module else []))
            deps.update(f"{target}.{a.name}" if f"{target}.{a.name}" in modules else target for a in node.names)
        elif isinstance(node, ast.Import):
            deps.update(a.name for a in node.names)
    return {d for d in deps if d in modules and d != name}


def test_no_module_is_over_500_lines():
    long = {name: n for name, path in _modules().items() if (n := len(path.read_text().splitlines())) > 500}
    assert long == {}


def test_no_import_runs_back_up_or_round_in_a_cycle():
    modules = _modules()
    graph = {name: _module_level_imports(name, path, modules) for name, path in modules.items()}
    assert len(graph) > 40 and graph["armocp.ocp.solve"]               # the parser sees the package
    upward = {(m, d) for m, deps in graph.items() for d in deps if m.startswith(d + ".")}
    assert upward == set()
    done, on_path = set(), []

    def visit(m: str) -> None:
        on_path.append(m)
        for d in graph[m]:
            assert d not in on_path, " -> ".join(on_path[on_path.index(d):] + [d])
            if d not in done:
                visit(d)
        on_path.pop()
        done.add(m)

    for m in graph:
        if m not in done:
            visit(m)
