"""`run` builds while it renders where it can: the same graph bytes as a build after the render."""

import json

import pytest

from sg_pipeline import build as build_module
from sg_pipeline.build import BuildConfig, build
from simharness.cli import main
from scenes.spec import PRESETS
from simharness.run import RunConfig, run
from simharness.scene_source import SceneSource

TINY = ["--seed", "2", "--preset", "tiny", "--size", "64x48", "--fps", "0.5", "--renderer", "tiny", "--llm", "none",
        "--quiet"]


def test_a_run_builds_alongside_its_render_with_the_bytes_of_a_build_after_it(tmp_path):
    out = tmp_path / "run"
    assert main(["run", *TINY, "--out", str(out)]) == 0
    record = json.loads((out / "run.json").read_text())["stages"]["build"]
    assert record["alongside"] == "render" and 0 < record["overlap"] <= record["seconds"]
    timing = json.loads((out / "graph" / "timing.json").read_text())
    assert timing["frames"] > 10 and timing["seconds"]["read"] >= 0
    # The same dataset built after the fact, beside the run's graph (the dataset is named relative to it).
    build(out / "dataset", out / "again", BuildConfig(segmenter="gt"))
    for name in ("graph.json", "mesh.ply", "trajectory.txt"):
        assert (out / "again" / name).read_bytes() == (out / "graph" / name).read_bytes(), name
    report = (out / "report.md").read_text()
    assert "the total counts the" in report and "overlapped once" in report


def test_a_run_that_corrects_its_poses_builds_after_the_render(tmp_path):
    # A pose pass needs every frame before the first is fused: no stream.
    out = tmp_path / "run"
    assert main(["run", *TINY, "--noise", "drift", "--out", str(out)]) == 0
    stages = json.loads((out / "run.json").read_text())["stages"]
    assert "alongside" not in stages["build"] and "overlap" not in stages["build"]
    assert json.loads((out / "graph" / "graph.json").read_text())["graph"]["poses"]["used"] == "corrected"


def test_a_failed_build_stops_the_render_and_is_the_error_raised(tmp_path, monkeypatch):
    real, seen = build_module.Pipeline.add, []

    def failing(self, frame):
        seen.append(frame.index)
        if frame.index == 3:
            raise MemoryError("the build gave up (simulated)")
        return real(self, frame)

    monkeypatch.setattr(build_module.Pipeline, "add", failing)
    config = RunConfig(seed=2, scene=SceneSource(PRESETS["tiny"]), size=(64, 48), llm=None)
    config = _with(config, renderer="tiny", fps=0.5)
    with pytest.raises(MemoryError, match="simulated"):
        run(config, tmp_path / "run")
    stages = json.loads((tmp_path / "run" / "run.json").read_text())["stages"]
    assert list(stages) == ["generate"]  # neither render nor build is recorded as done
    assert seen == [0, 1, 2, 3]
    # The render stopped at the failure, before the end of its tour.
    rendered = len(list((tmp_path / "run" / "dataset" / "rgb").glob("*.png")))
    assert 4 <= rendered < _frames(config) and not (tmp_path / "run" / "dataset" / "render.json").exists()


def _frames(config) -> int:
    from scenes import generate
    from simharness.sim.trajectory import plan_tours
    from simharness.sim.world import World

    scene = generate(config.spec())
    with World(scene) as world:
        return sum(len(t.poses) for t in plan_tours(scene, world, config.render.robot, rng_or_seed=config.seed))


def _with(config, *, renderer, fps):
    from dataclasses import replace

    from simharness.sim.robot import RobotConfig

    return replace(config, render=replace(config.render, renderer=renderer, robot=RobotConfig(fps=fps)))
