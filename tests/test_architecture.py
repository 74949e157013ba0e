"""Imports point down DESIGN.md's package list only; the checker is shown to catch a bad import."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
ALLOWED = {
    "scenes": set(),
    "sensors": set(),
    "prompts": set(),
    "sg_pipeline": {"sensors", "prompts"},
    "simharness": {"scenes", "sensors", "prompts", "sg_pipeline"},
}


def violations(package: str, source: str, filename: str = "<string>") -> list[str]:
    """Imports of our other packages that `package` may not make."""
    out = []
    for node in ast.walk(ast.parse(source, filename)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        for name in names:
            top = name.split(".")[0]
            if top in ALLOWED and top != package and top not in ALLOWED[package]:
                out.append(f"{filename}:{node.lineno} {package} imports {name}")
    return out


def test_packages_import_only_downward():
    found = []
    for package in ALLOWED:
        assert (SRC / package / "__init__.py").exists(), package
        for path in sorted((SRC / package).rglob("*.py")):
            found += violations(package, path.read_text(), str(path.relative_to(SRC)))
    assert found == []


def test_checker_catches_an_upward_import():
    assert violations("scenes", "from simharness.cli import main\nimport numpy") == [
        "<string>:1 scenes imports simharness.cli"]
    assert violations("sg_pipeline", "import scenes.io") == ["<string>:1 sg_pipeline imports scenes.io"]
    assert violations("sg_pipeline", "from sensors import x") == []
