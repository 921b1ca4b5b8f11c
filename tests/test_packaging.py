"""The package list of pyproject.toml ships every subpackage and the bundled problem files."""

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
