"""The thread count is a field of the run's config: handed to every part that runs threads, read from the
environment in one place only, and no setting of the run (the same bytes, and a resume, with any count)."""

import re
import shutil
from pathlib import Path

import pytest

import scenes
import sensors
import sg_pipeline
import simharness
from sensors import threads
from sensors.dataset import DatasetWriter
from sensors.render import lighting, pyrender_backend, tiny
from sg_pipeline.objects import ObjectMap
from simharness.cli import main
from simharness.evaluation import scoring
from simharness.run import RunConfig

#: run64's command (tests/simharness/conftest.py) but its folder.
RUN64 = ["run", "--seed", "3", "--preset", "tiny", "--size", "64x48", "--fps", "0.5", "--llm", "none", "--quiet"]
#: The files of a run that hold how long its stages took.
_TIMED = ("run.json", "report.md", "timing.json")
#: A read (or a write) of the thread variable: the constant that names it, or the environment at its name
#: (a docstring or help text may name the variable).
_READS = re.compile(r"THREADS_ENV|(environ|getenv)\W[^\n]*SIMHARNESS_THREADS")


@pytest.mark.parametrize("value, expected", [(None, 2), ("1", 1), (" 3 ", 3), ("64", 64), ("65", 2), ("0", 2),
                                             ("-1", 2), ("x", 2), ("", 2)])
def test_the_environment_sets_the_default_of_the_field_and_nothing_else(monkeypatch, value, expected):
    if value is None:
        monkeypatch.delenv(threads.THREADS_ENV, raising=False)
    else:
        monkeypatch.setenv(threads.THREADS_ENV, value)
    assert threads.default_threads() == expected == RunConfig().threads
    assert RunConfig(threads=5).threads == 5  # the field given wins over the environment


def test_the_thread_count_is_no_setting_of_the_run():
    one, two = RunConfig(threads=1), RunConfig(threads=2)
    assert "threads" not in one.recorded() and one.recorded() == two.recorded()
    assert RunConfig.from_dict({"threads": 3}, "t.json").threads == 3  # a config file may still set it


class _Spies:
    """The thread count each part was handed during a run."""

    def __init__(self, monkeypatch) -> None:
        self.got: dict[str, list[int]] = {"bake": [], "writer": [], "objects": [], "score": []}
        bake, writer_init, objects_init, score = lighting.bake, DatasetWriter.__init__, ObjectMap.__init__, scoring.score

        def spy_bake(meshes, lights, model=lighting.LightingModel(), *, threads=lighting.BAKE_THREADS):
            self.got["bake"].append(threads)
            return bake(meshes, lights, model, threads=threads)

        def spy_writer(writer, *args, threads=0, **kw):
            self.got["writer"].append(threads)
            writer_init(writer, *args, threads=threads, **kw)

        def spy_objects(om, config, descriptor, threads=2):
            self.got["objects"].append(threads)
            objects_init(om, config, descriptor, threads)

        def spy_score(*args, threads=scoring.SCORE_THREADS, **kw):
            self.got["score"].append(threads)
            return score(*args, threads=threads, **kw)

        for module in (tiny, pyrender_backend):
            monkeypatch.setattr(module, "bake", spy_bake)
        monkeypatch.setattr(DatasetWriter, "__init__", spy_writer)
        monkeypatch.setattr(ObjectMap, "__init__", spy_objects)
        monkeypatch.setattr(scoring, "score", spy_score)

    def wrong(self, n: int) -> list[str]:
        """The parts not handed `n` threads (the writers: none beside the loop for 1), or never called."""
        want = {"bake": n, "writer": 0 if n == 1 else n, "objects": n, "score": n}
        return [part for part, got in self.got.items() if not got or set(got) != {want[part]}]


def test_the_same_run_on_another_thread_count_is_the_same_bytes_and_resumes(run64, tmp_path, monkeypatch, capsys):
    other = 2 if threads.default_threads() == 1 else 1  # run64 ran on the default count
    spies = _Spies(monkeypatch)
    out = tmp_path / "run"
    assert main([*RUN64, "--threads", str(other), "--out", str(out)]) == 0
    assert spies.wrong(other) == []
    assert _files(out) == _files(run64) and len(_files(out)) > 100
    assert "graph/graph.json" in _files(out) and "metrics.json" in _files(out)
    # The earlier run, resumed on this count: every stage is done before with the same settings.
    resumed = tmp_path / "resumed"
    shutil.copytree(run64, resumed)
    capsys.readouterr()
    assert main([*RUN64, "--threads", str(other), "--out", str(resumed), "--resume"]) == 0
    said = capsys.readouterr().out
    assert all(f"{stage}: done before with the same settings, skipped" in said
               for stage in ("generate", "render", "build", "score"))
    assert (resumed / "run.json").read_text().count('"threads"') == 0


def _files(run: Path) -> dict[str, bytes]:
    """Every file of a run folder by path, but those that hold its times."""
    return {p.relative_to(run).as_posix(): p.read_bytes() for p in sorted(run.rglob("*"))
            if p.is_file() and p.name not in _TIMED}


def test_the_spies_name_a_part_handed_another_count(monkeypatch):
    spies = _Spies(monkeypatch)
    spies.got.update(bake=[1], writer=[0], objects=[1, 2], score=[])
    assert spies.wrong(1) == ["objects", "score"]
    assert spies.wrong(2) == ["bake", "writer", "objects", "score"]


def _readers(roots: list[Path]) -> list[str]:
    """The modules under `roots` but sensors/threads.py that name the thread variable."""
    found = []
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            if path.as_posix().endswith("sensors/threads.py"):
                continue
            if _READS.search(path.read_text()):
                found.append(path.relative_to(root.parent).as_posix())
    return found


def test_no_module_but_sensors_threads_reads_the_variable(tmp_path):
    roots = [Path(p.__file__).parent for p in (scenes, sensors, sg_pipeline, simharness)]
    assert _readers(roots) == []
    planted = tmp_path / "pkg"
    planted.mkdir()
    (planted / "part.py").write_text('import os\nn = int(os.environ.get("SIMHARNESS_THREADS", "2"))\n')
    (planted / "other.py").write_text("from sensors.threads import THREADS_ENV\n")
    (planted / "doc.py").write_text('"""SIMHARNESS_THREADS sets the default of RunConfig.threads."""\n')
    assert _readers([planted]) == ["pkg/other.py", "pkg/part.py"]
