"""Imports point down the package list of docs/architecture.md only; the checker is shown to catch a bad import."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("scenes", "sensors", "prompts", "sg_pipeline", "simharness")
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


#: The design card's top level (docs/architecture.md "Packages"), plus README, scripts, benchmarks, CI and docs.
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
#: No function (or method) over this many lines, from its ``def`` to its last line.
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


#: What the module and class size check reads: every package.
SIZE_CHECKED = PACKAGES
#: No module over this many lines, and no class over this many, from its ``class`` line to its last.
MAX_MODULE_LINES = 600
MAX_CLASS_LINES = 300
#: Modules still over the limit, waiting for their split; each must still be over it (a stale entry fails).
SPLIT_PENDING: set[str] = set()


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


# -- Inside the packages: sub-package order and no circles -------------------------------------------

#: simharness's parts, lowest first, as simharness/__init__.py writes them down: a part imports only
#: the parts of lower levels (and of its own level, where no circle forms), never one above it, also
#: not inside a function.
SIMHARNESS_LEVELS = (
    {"", "errors", "configs", "outdir", "scene_source", "signals", "text_table"},  # the plumbing every part shares
    {"sim"},  # the simulated world
    {"llm"},  # LLM backends and mocks
    {"agents"},  # policies acting on the pipeline's own map
    {"evaluation"},  # scoring, studies on given graphs, reports
    {"run_config", "run"},  # the run of one apartment: its settings, and the run
    {"studies"},  # studies that start runs
    {"suites"},  # benchmark suites and sweeps over runs
    {"interop"},  # exports and imports for other pipelines
    {"cli", "pytest_plugin"},  # the entry points
)


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(module: str, source: str, known: set[str], is_package: bool = False) -> set[str]:
    """The modules of `known` that `source` (module `module`) imports anywhere, in functions too;
    ``from a.b import c`` counts as an import of ``a.b.c`` where that is a module, else of ``a.b``.
    A module's own ancestors (its packages' __init__) are left out: Python runs them first anyway."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[:len(base) - node.level + 1]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            targets = [stem, *(f"{stem}.{a.name}" for a in node.names)]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != module and not module.startswith(target + "."):
                found.add(target)
    return found


def import_graph(root: Path = ROOT, packages=PACKAGES) -> dict[str, set[str]]:
    paths = {module_name(p, root): p for pkg in packages for p in sorted((root / pkg).rglob("*.py"))}
    known = set(paths)
    return {m: imported_modules(m, p.read_text(), known, p.name == "__init__.py") for m, p in paths.items()}


def part(module: str, package: str = "simharness") -> str:
    return module.split(".")[1] if module.count(".") else ""


def order_violations(graph: dict[str, set[str]], levels=SIMHARNESS_LEVELS, package: str = "simharness") -> list[str]:
    level = {name: i for i, names in enumerate(levels) for name in names}
    out = []
    for module, targets in sorted(graph.items()):
        if not module.startswith(package + ".") and module != package:
            continue
        if part(module) not in level:
            out.append(f"{module}: part {part(module)!r} has no level in SIMHARNESS_LEVELS")
            continue
        for target in sorted(targets):
            if target.split(".")[0] == package and level.get(part(target), -1) > level[part(module)]:
                out.append(f"{module} imports {target}: {part(target)!r} is above {part(module)!r}")
    return out


def circles(graph: dict[str, set[str]], depth: int | None = None) -> list[list[str]]:
    """Circles of modules (depth None) or of the parts `depth` names deep (1: scenes.floorplan)."""
    import networkx as nx

    cut = (lambda m: m) if depth is None else (lambda m: ".".join(m.split(".")[:depth + 1]))
    g = nx.DiGraph()
    for module, targets in graph.items():
        g.add_node(cut(module))
        g.add_edges_from((cut(module), cut(t)) for t in targets if cut(t) != cut(module))
    return sorted(sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1)


def test_simharness_parts_import_only_downward():
    assert order_violations(import_graph()) == []


def test_no_circle_of_modules_or_of_parts_in_any_package():
    graph = import_graph()
    assert circles(graph) == []
    assert circles(graph, depth=1) == []


def test_order_and_circle_checks_catch_a_planted_import(tmp_path):
    for name, source in {"simharness/__init__.py": "", "simharness/llm/__init__.py": "",
                         "simharness/llm/mock.py": "def f():\n    from simharness.evaluation.scoring import score\n",
                         "simharness/evaluation/__init__.py": "",
                         "simharness/evaluation/scoring.py": "from simharness.llm import mock\n"}.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(source)
    graph = import_graph(tmp_path, ("simharness",))
    assert graph["simharness.llm.mock"] == {"simharness.evaluation.scoring"}  # the function-level import counts
    assert order_violations(graph) == ["simharness.llm.mock imports simharness.evaluation.scoring: 'evaluation' is "
                                       "above 'llm'"]
    assert circles(graph) == [["simharness.evaluation.scoring", "simharness.llm.mock"]]
    assert circles(graph, depth=1) == [["simharness.evaluation", "simharness.llm"]]


# -- Docs that stand alone ----------------------------------------------------------------------------

#: What a clone does not have: files outside the repository and the tracker's issue numbers.
STRAY = re.compile(r"\.\./shared|DESIGN\.md|\bissue #?\d+", re.IGNORECASE)
README_MAX_LINES = 200


def stray_references(text: str) -> list[str]:
    return [m.group(0) for m in STRAY.finditer(text)]


def test_docs_and_docstrings_stand_alone():
    paths = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    paths += [p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*")) if p.suffix in (".py", ".md", ".txt")]
    found = [f"{p.relative_to(ROOT)}: {ref}" for p in paths for ref in stray_references(p.read_text())]
    assert found == []
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) < README_MAX_LINES
    # Every page the front page points to is there.
    links = re.findall(r"\]\((docs/[^)#]+)", readme)
    assert len(links) >= 10 and [link for link in links if not (ROOT / link).is_file()] == []


def test_the_stray_check_catches_a_path_outside_and_an_issue_number():
    assert stray_references("as ../shared/DESIGN.md says (Issue 12)") == ["../shared", "DESIGN.md", "Issue 12"]
    assert stray_references("the Stanford data, 12 issues") == []


#: Test folders that hold data or fixtures of the tests, not the tests of a package.
TEST_DATA = {"baselines", "simharness/data"}


def orphan_test_folders(tests: Path, root: Path) -> list[str]:
    """Folders under `tests` (but `TEST_DATA`) that mirror no package or sub-package under `root`."""
    out = []
    for d in sorted(p for p in tests.rglob("*") if p.is_dir() and p.name != "__pycache__"):
        rel = d.relative_to(tests).as_posix()
        if rel not in TEST_DATA and not (root / rel / "__init__.py").exists():
            out.append(rel)
    return out


def test_test_folders_mirror_the_packages():
    """tests/X/Y holds the tests of the package X/Y, so a sub-package's tests are where its code is."""
    assert orphan_test_folders(ROOT / "tests", ROOT) == []
    assert {"scenes/floorplan", "sensors/render", "sg_pipeline/objects", "simharness/evaluation/tasks"} <= {
        p.relative_to(ROOT / "tests").as_posix() for p in (ROOT / "tests").rglob("*") if p.is_dir()}


def test_the_mirror_check_catches_a_folder_without_its_package(tmp_path):
    (tmp_path / "src" / "pkg" / "sub").mkdir(parents=True)
    (tmp_path / "src" / "pkg" / "__init__.py").write_text("")
    (tmp_path / "src" / "pkg" / "sub" / "__init__.py").write_text("")
    for rel in ("pkg/sub", "pkg/gone", "baselines"):
        (tmp_path / "tests" / rel).mkdir(parents=True)
    assert orphan_test_folders(tmp_path / "tests", tmp_path / "src") == ["pkg/gone"]


# -- Tests at their package's level -------------------------------------------------------------------

#: Test folders of the packages below the harness: their test modules import no `simharness`; what they
#: need of it (rendered datasets, LLM mocks, scene meshes) comes from fixtures of a conftest.py.
BELOW_THE_HARNESS = ("scenes", "sensors", "sg_pipeline")


def harness_imports(source: str, filename: str = "<string>") -> list[str]:
    """``filename:line`` of every import of `simharness` in `source`, inside functions too."""
    out = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        if any(name.split(".")[0] == "simharness" for name in names):
            out.append(f"{filename}:{node.lineno}")
    return out


def test_tests_below_the_harness_import_no_simharness_outside_their_conftest():
    found = []
    for folder in BELOW_THE_HARNESS:
        for path in sorted((ROOT / "tests" / folder).rglob("*.py")):
            if path.name != "conftest.py":
                found += harness_imports(path.read_text(), path.relative_to(ROOT).as_posix())
    assert found == []


def test_the_harness_import_check_catches_a_test_that_imports_the_harness():
    assert harness_imports("import numpy\ndef f():\n    from simharness.sim.robot import RobotConfig\n") == [
        "<string>:3"]
    assert harness_imports("import simharness.cli as cli\nimport scenes") == ["<string>:1"]
    assert harness_imports('"""simharness.scene/1"""\nfrom sg_pipeline.build import build') == []
