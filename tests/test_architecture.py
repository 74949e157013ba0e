"""Imports point down DESIGN.md's package list only; the checker is shown to catch a bad import."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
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
        assert (ROOT / package / "__init__.py").exists(), package
        for path in sorted((ROOT / package).rglob("*.py")):
            found += violations(package, path.read_text(), str(path.relative_to(ROOT)))
    assert found == []


def test_checker_catches_an_upward_import():
    assert violations("scenes", "from simharness.cli import main\nimport numpy") == [
        "<string>:1 scenes imports simharness.cli"]
    assert violations("sg_pipeline", "import scenes.io") == ["<string>:1 sg_pipeline imports scenes.io"]
    assert violations("sg_pipeline", "from sensors import x") == []


#: The design card's top level (DESIGN.md "Packages"), plus README, scripts, benchmarks, CI and docs.
TOP_LEVEL = {"pyproject.toml", "simharness", "scenes", "sensors", "sg_pipeline", "prompts", "tests",
             "README.md", "scripts", "benchmarks", ".ci", "docs", ".gitignore"}


def tracked_top_level(files: list[str]) -> set[str]:
    return {f.split("/")[0] for f in files}


def test_the_top_level_is_the_design_cards():
    import subprocess

    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    if not files:  # not a git checkout (an unpacked sdist): nothing to check
        return
    assert tracked_top_level(files) - TOP_LEVEL == set()
    assert {"simharness", "scenes", "sensors", "sg_pipeline", "prompts", "tests"} <= tracked_top_level(files)


def test_the_top_level_check_catches_a_stray_folder():
    assert tracked_top_level(["src/simharness/run.py", "README.md"]) - TOP_LEVEL == {"src"}
