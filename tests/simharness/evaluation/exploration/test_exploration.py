"""The closed loop end to end on tiny flats: the tour through the live loop is run's bytes; a frontier
exploration stops by itself without a collision, its curves never decrease, and the same seed gives
the same commands and curves.json on one thread and on two; the measures' known answers."""

import json

import numpy as np
import pytest

from scenes.spec import preset
from sg_pipeline.free_map import FloorGrid
from sg_pipeline.graph import SceneGraph
from sg_pipeline.mesh_layer import FREE, OCCUPIED, UNKNOWN
from simharness.cli import main
from simharness.evaluation.exploration.curves import AMOUNTS, CurveRecorder, CurvesConfig
from simharness.evaluation.exploration.truth import ExploreTruth
from simharness.run import RunConfig, run
from simharness.scene_source import SceneSource
from simharness.sim.render_dataset import RenderConfig
from simharness.sim.robot import RobotConfig
from simharness.sim.world import World

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

TINY = dict(seed=2, scene=SceneSource(preset("tiny")), size=(64, 48), llm="prior",
            render=RenderConfig(robot=RobotConfig(fps=0.5)))
SAME = ("graph/graph.json", "graph/mesh.ply", "metrics.json", "graph/free_space.npz", "dataset/poses.txt")


def test_the_tour_through_the_live_loop_is_runs_bytes(tmp_path, monkeypatch):
    a = run(RunConfig(**TINY), tmp_path / "run")
    b = run(RunConfig(**TINY, frames="explore:tour"), tmp_path / "live")
    for name in SAME:
        assert (a.out / name).read_bytes() == (b.out / name).read_bytes(), name
    assert a.metrics["objects"]["nodes"] > 5 and b.skipped == ()
    # The folder follows run's rules: resumed, every stage done with these settings is skipped.
    again = run(RunConfig(**TINY, frames="explore:tour"), tmp_path / "live", resume=True)
    assert again.skipped == ("generate", "render", "build", "score")
    record = json.loads((b.out / "exploration.json").read_text())
    frames = len((a.out / "dataset" / "poses.txt").read_text().splitlines())
    assert record["policy"] == "tour" and record["collisions"] == 0 and record["frames"] == frames > 10
    # The comparison sees the bits of the poses: a live stream that skipped their TUM round trip differs.
    import sensors.stream

    monkeypatch.setattr(sensors.stream, "_tum_row", lambda t, pose, name: (float(t), np.array(pose, np.float64)))
    c = run(RunConfig(**{**TINY, "llm": None}, frames="explore:tour"), tmp_path / "raw")
    assert (c.out / "graph" / "mesh.ply").read_bytes() != (a.out / "graph" / "mesh.ply").read_bytes()


def never_decrease(doc: dict) -> list[str]:
    """The amounts of a curves.json part that decrease somewhere (there should be none)."""
    return [c for c in AMOUNTS if any(b < a for a, b in zip(doc["curves"][c], doc["curves"][c][1:]))]


def test_the_monotony_check_catches_a_dip():
    doc = {"curves": {c: [0.1, 0.2, 0.2, 0.3] for c in AMOUNTS}}
    assert never_decrease(doc) == []
    doc["curves"]["objects_mapped"] = [0.1, 0.3, 0.29, 0.4]
    assert never_decrease(doc) == ["objects_mapped"]


ARGS = ["explore", "--seed", "1", "--preset", "tiny", "--size", "160x120", "--llm", "none", "--quiet"]


@pytest.fixture(scope="module")
def explored(tmp_path_factory):
    """The frontier policy on tiny seed 1 (with the tour's curves beside), once on one thread and once on two."""
    root = tmp_path_factory.mktemp("explored")
    outs = {}
    for threads in ("1", "2"):
        assert main([*ARGS, "--threads", threads, "--out", str(root / threads)]) == 0
        outs[threads] = root / threads
    return outs


def test_frontier_stops_by_itself_without_a_collision_and_covers_the_flat(explored):
    out = explored["1"]
    record = json.loads((out / "exploration.json").read_text())
    curves = json.loads((out / "curves.json").read_text())
    assert record["stopped"] == "no frontier left on any floor it reached" and record["collisions"] == 0
    assert record["commands"][0] == {"command": "Turn", "angle": 6.283185, "status": "done", "frames": 12}
    final = curves["explored"]["final"]
    assert final["coverage"] > 0.85 and final["objects_seen"] > 0.8 and final["rooms_discovered"] == 1.0
    # The last point holds the final snapshot too (taken after the last sample, it was once left out: 0.52).
    assert final["objects_mapped"] > 0.85 and final["rooms_segmented"] == 1.0
    assert curves["totals"]["rooms"] == 3 and curves["reference"]["final"]["coverage"] > 0.8
    for part in ("explored", "reference"):
        assert never_decrease(curves[part]) == [] and len(curves[part]["axes"]["actions"]) > 5
    assert curves["explored"]["axes"]["actions"][-1] == record["frames"] - 1
    # The graph was built and scored on the frames it saw, like a run's.
    assert (out / "graph" / "graph.json").exists() and json.loads((out / "metrics.json").read_text())["rooms"]
    report = (out / "report.md").read_text()
    assert "## Exploration" in report and "![curves](curves.png)" in report and (out / "curves.png").exists()


def test_the_same_seed_explores_alike_on_one_thread_and_on_two(explored):
    for name in ("curves.json", "exploration.json", "graph/graph.json", "dataset/poses.txt"):
        assert (explored["1"] / name).read_bytes() == (explored["2"] / name).read_bytes(), name


# --- the measures' known answers, on the tiny flat's truth ---

@pytest.fixture(scope="module")
def truth(generated):
    scene = generated.one(preset("tiny", seed=1))
    with World(scene) as world:
        return ExploreTruth(scene, world, RobotConfig())


def _grid_of(truth: ExploreTruth, keep: np.ndarray | None = None, extra: int = 0) -> FloorGrid:
    f = truth.floors[0]
    states = np.where(f.free, FREE, OCCUPIED).astype(np.int8)
    if keep is not None:
        states[f.free & ~keep] = UNKNOWN
    if extra:
        rows, cols = np.nonzero(~f.free)
        states[rows[:extra], cols[:extra]] = FREE
    return FloorGrid(0, f.elevation, f.origin, 0.05, states, (0.1, 1.4))


def test_a_map_that_is_the_truth_covers_it_all_and_only_it(truth):
    m = truth.measure([_grid_of(truth)])
    assert m.covered[0].all() and m.precision == 1.0 and m.map_free == truth.free_cells > 1000


def test_coverage_and_precision_count_cells(truth):
    f = truth.floors[0]
    half = np.zeros(f.free.shape, bool)
    half[:, : f.free.shape[1] // 2] = True
    m = truth.measure([_grid_of(truth, keep=half, extra=100)])
    held = int(np.count_nonzero(f.free & half))
    assert int(m.covered[0].sum()) == held and m.map_free == held + 100
    assert m.precision == pytest.approx(held / (held + 100))
    # A map whose floor is another's (1 m off) covers nothing of this one.
    far = _grid_of(truth)
    moved = FloorGrid(0, far.elevation + 1.0, far.origin, far.resolution, far.states, far.band)
    assert not truth.measure([moved]).covered[0].any()


def test_objects_seen_take_fifty_pixels_in_one_frame(truth):
    rec = CurveRecorder(truth, CurvesConfig(seen_pixels=50))
    a, b = int(truth.objects[0]), int(truth.objects[1])
    image = np.zeros((48, 64), np.uint16)
    image.ravel()[:50] = a
    image.ravel()[50:99] = b  # 49 pixels: not seen
    rec.frame(image)
    rec.map((_grid_of(truth),))
    rec.snapshot(SceneGraph())
    rec.point(0, 0.0, 0.0)
    values = rec.values()
    assert values["objects_seen"] == pytest.approx(1 / len(truth.objects))
    assert values["objects_mapped"] == 0.0 and values["rooms_segmented"] == 0.0
    assert values["coverage"] == 1.0 and values["rooms_discovered"] == 1.0
