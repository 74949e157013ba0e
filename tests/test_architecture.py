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


#: What the function length check reads: every package, the tests, benchmarks and scripts.
LENGTH_CHECKED = ("scenes", "sensors", "prompts", "sg_pipeline", "simharness", "tests", "benchmarks", "scripts")
#: Issue 11: no function (or method) over this many lines, from its ``def`` to its last line.
MAX_FUNCTION_LINES = 80


def long_functions(source: str, filename: str = "<string>") -> list[tuple[str, str, int]]:
    """(filename, name, lines) of every function of `source` over `MAX_FUNCTION_LINES` lines."""
    out = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines = node.end_lineno - node.lineno + 1
            if lines > MAX_FUNCTION_LINES:
                out.append((filename, node.name, lines))
    return out


def test_no_function_is_over_80_lines():
    found = []
    for top in LENGTH_CHECKED:
        for path in sorted((ROOT / top).rglob("*.py")):
            found += long_functions(path.read_text(), path.relative_to(ROOT).as_posix())
    assert found == []


def test_length_check_catches_an_81_line_function():
    def source(name: str, lines: int) -> str:  # a def line and lines - 1 of body
        return f"def {name}():\n" + "".join(f"    x{i} = {i}\n" for i in range(lines - 1))

    assert long_functions(source("long", 81) + source("fits", 80)) == [("<string>", "long", 81)]
    method = "class A:\n" + "".join("    " + line + "\n" for line in source("long", 81).splitlines())
    assert long_functions(method) == [("<string>", "long", 81)]


#: What the module and class size check reads, for now; the other packages join it as they are split.
SIZE_CHECKED = ("scenes", "sensors")
#: No module over this many lines, and no class over this many, from its ``class`` line to its last.
MAX_MODULE_LINES = 600
MAX_CLASS_LINES = 300
#: Modules still over the limit, waiting for their split; each must still be over it (a stale entry fails).
SPLIT_PENDING = {"sensors/dataset.py"}


def oversized(source: str, filename: str = "<string>") -> list[tuple[str, str, int]]:
    """(filename, ``"module"`` or ``"class NAME"``, lines) of `source` if it is over `MAX_MODULE_LINES`
    lines, and of each of its classes over `MAX_CLASS_LINES`."""
    out = []
    lines = len(source.splitlines())
    if lines > MAX_MODULE_LINES:
        out.append((filename, "module", lines))
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.ClassDef) and node.end_lineno - node.lineno + 1 > MAX_CLASS_LINES:
            out.append((filename, f"class {node.name}", node.end_lineno - node.lineno + 1))
    return out


def test_no_module_is_over_600_lines_and_no_class_over_300():
    found = []
    for top in SIZE_CHECKED:
        for path in sorted((ROOT / top).rglob("*.py")):
            found += oversized(path.read_text(), path.relative_to(ROOT).as_posix())
    assert [f for f in found if f[1] != "module" or f[0] not in SPLIT_PENDING] == []
    assert {f[0] for f in found if f[1] == "module"} == SPLIT_PENDING


def test_size_check_catches_a_601_line_module_and_a_301_line_class():
    def klass(name: str, lines: int) -> str:  # a class line and lines - 1 of body
        return f"class {name}:\n" + "".join(f"    x{i} = {i}\n" for i in range(lines - 1))

    assert oversized(klass("Long", 301) + klass("Fits", 300)) == [("<string>", "module", 601),
                                                                   ("<string>", "class Long", 301)]
    assert oversized(klass("Fits", 300) + "y = 1\n" * 300) == []  # 600 lines, a class of 300
    nested = "def f():\n" + "".join("    " + line + "\n" for line in klass("Inner", 301).splitlines())
    assert oversized(nested) == [("<string>", "class Inner", 301)]
