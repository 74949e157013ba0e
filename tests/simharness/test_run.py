"""`simharness run`, `check` and `export` on a small seeded apartment (one floor, six rooms, 160x120)."""

import json
import re

import numpy as np
import pytest

from sg_pipeline.build import BuildConfig, build
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.rooms import RoomsConfig
from simharness.cli import main
from simharness.evaluation.scoring import score

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

ARGS = ["--seed", "3", "--preset", "small", "--size", "160x120", "--quiet"]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert main(["run", *ARGS, "--out", str(out)]) == 0
    return out


def test_run_writes_every_output(small_run):
    out = small_run
    for rel in ("scene/scene.json", "scene/scene.glb", "scene/map.png", "dataset/poses.txt", "graph/graph.json",
                "metrics.json", "report.md", "rooms.png", "confusion.png", "run.json"):
        assert (out / rel).exists(), rel
    assert (out / "rooms.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (out / "report.md").read_text()
    for heading in ("## Metrics", "## Rooms: ground truth and predicted", "## Confusion matrix of room labels",
                    "## Time per stage"):
        assert heading in report
    for stage in ("generate", "render", "build", "score"):
        assert re.search(rf"^\| {stage} \| \d+\.\d \|$", report, re.M), stage
    metrics = json.loads((out / "metrics.json").read_text())
    assert f"| rooms: segmentation precision (Hydra) | {metrics['rooms']['precision']:.3f} |" in report
    state = json.loads((out / "run.json").read_text())
    assert state["schema"] == "simharness.run/1" and list(state["stages"]) == ["generate", "render", "build", "score",
                                                                                "report"]


def test_small_apartment_scores(small_run):
    m = json.loads((small_run / "metrics.json").read_text())
    r, f = m["rooms"], m["floors"]
    assert r["predicted"] == r["ground_truth"] == 6
    assert r["precision"] >= 0.9 and r["recall"] >= 0.9, r
    assert r["object_parent_accuracy"] >= 0.95
    assert f["accuracy"] == 1.0 and f["room_floor_accuracy"] == 1.0


def test_polling_beats_direct_with_the_prior_mock_in_the_same_run(small_run):
    r = json.loads((small_run / "metrics.json").read_text())["rooms"]
    assert r["label_accuracy"] is not None and r["direct_label_accuracy"] is not None
    assert r["label_accuracy"] >= r["direct_label_accuracy"], r
    # Polling buys its accuracy with coverage.
    assert r["label_coverage"] < r["direct_label_coverage"]
    g = SceneGraph.read(small_run / "graph" / "graph.json")
    assert all(n["votes"] for n in g.nodes(Layer.ROOMS))


def test_both_prompt_variants_side_by_side_in_the_run(small_run):
    r = json.loads((small_run / "metrics.json").read_text())["rooms"]
    # The structure prompt labels the rooms; the object list alone is scored beside it.
    assert set(r["by_cues"]) == {"objects", "structure"}
    assert r["by_cues"]["structure"]["label_coverage"] == r["label_coverage"]
    assert r["by_cues"]["objects"]["label_coverage"] < r["label_coverage"]
    g = SceneGraph.read(small_run / "graph" / "graph.json")
    rooms = g.nodes(Layer.ROOMS)
    assert {n["cues"] for n in rooms} == {"structure"} and all(set(n["by_cues"]) == {"objects", "structure"}
                                                                 for n in rooms)
    assert all(n["stairs"] is False for n in rooms)  # one floor: no flight of stairs
    ids = {n["id"] for n in rooms}
    contacts = [d["contact"] for a, b, d in g.g.edges(data=True) if d["kind"] == "adjacent" and {a, b} <= ids]
    assert contacts and all(x >= 0.3 for x in contacts)  # metres of doorway or open boundary
    report = (small_run / "report.md").read_text()
    coverage = r["by_cues"]["objects"]["label_coverage"]
    assert f"| rooms, objects-only prompt: polling coverage | {coverage:.3f} |" in report


def test_score_command_gives_the_runs_metrics(small_run, tmp_path):
    # The run scores the scene as written, so `score` on its files reproduces metrics.json exactly.
    assert main(["score", "--gt", str(small_run / "scene" / "scene.json"), "--pred",
                 str(small_run / "graph" / "graph.json"), "--dataset", str(small_run / "dataset"),
                 "--out", str(tmp_path / "m.json")]) == 0
    run_metrics = json.loads((small_run / "metrics.json").read_text())
    # The run adds its count of LLM calls, which `score` (given only the files) cannot know, and
    # `score` says which prediction format it read.
    assert run_metrics.pop("llm")["failed"] == 0
    scored = json.loads((tmp_path / "m.json").read_text())
    scored.pop("prediction", None)
    assert scored == run_metrics


def test_resume_skips_the_finished_stages(small_run, capsys):
    before = (small_run / "metrics.json").read_bytes()
    assert main(["run", *ARGS, "--out", str(small_run), "--resume"]) == 0
    out = capsys.readouterr().out
    for stage in ("generate", "render", "build", "score"):
        assert f"{stage}: done before with the same settings, skipped" in out
    assert (small_run / "metrics.json").read_bytes() == before
    assert "(from an earlier run)" in (small_run / "report.md").read_text()


def test_check_passes_on_the_baseline_and_fails_on_a_degraded_pipeline(small_run, tmp_path, capsys):
    from scenes import read_scene

    baseline = small_run / "metrics.json"
    assert main(["check", str(baseline), "--baseline", str(baseline)]) == 0
    assert "ok:" in capsys.readouterr().out
    from simharness.llm.mocks import PriorConfig, PriorLLM

    # Degraded: no saddle counts as a door, so the floor becomes one room (same LLM as the run).
    build(small_run / "dataset", tmp_path / "g",
          BuildConfig(segmenter="gt", rooms=RoomsConfig(max_door_clearance=0.0)),
          PriorLLM(PriorConfig()))
    metrics = score(read_scene(small_run / "scene"), tmp_path / "g" / "graph.json", small_run / "dataset")
    r = metrics["rooms"]
    assert r["predicted"] == 1 and r["count_error"] == -5
    # Hydra's definition: merging costs precision (the merged room is mostly other rooms), not recall
    # (each true room lies whole inside the predicted one).
    assert r["precision"] < 0.5 and r["recall"] > 0.9, r
    (tmp_path / "metrics.json").write_text(json.dumps(metrics))
    assert main(["check", str(tmp_path / "metrics.json"), "--baseline", str(baseline),
                 "--out", str(tmp_path / "check.json")]) == 1
    out = capsys.readouterr().out
    assert "rooms.precision" in out and "rooms.count_error" in out and "FAILED" in out
    doc = json.loads((tmp_path / "check.json").read_text())
    assert doc["ok"] is False and {"rooms.precision", "rooms.count_error"} <= set(doc["regressed"])
    # Wide tolerances let every change of value pass, but a metric that went missing still fails
    # (here the merged room got no label, so label accuracy has no value).
    wide = ["--tolerance", "1", "--tolerance", "rooms.count_error=10"]
    assert main(["check", str(tmp_path / "metrics.json"), "--baseline", str(baseline), *wide]) == 1
    last = capsys.readouterr().out.strip().splitlines()[-1]
    missing = {k for k in ("rooms.label_accuracy", "rooms.direct_label_accuracy") if k in last}
    assert missing and "rooms.precision" not in last
    base = json.loads(baseline.read_text())
    for key in missing:
        metrics["rooms"][key.split(".")[1]] = base["rooms"][key.split(".")[1]]
    (tmp_path / "metrics.json").write_text(json.dumps(metrics))
    assert main(["check", str(tmp_path / "metrics.json"), "--baseline", str(baseline), *wide]) == 0


def test_check_and_export_errors_name_the_file(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.json"), "--baseline", str(tmp_path / "b.json")]) == 2
    assert "nope.json" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{}")
    assert main(["export", str(tmp_path / "bad.json"), "--spark", str(tmp_path / "x.json")]) == 2
    assert "graph.schema" in capsys.readouterr().err


def test_export_command_writes_a_spark_dsg_file(small_run, tmp_path, capsys):
    import spark_dsg

    assert main(["export", str(small_run / "graph" / "graph.json"), "--spark", str(tmp_path / "dsg.json")]) == 0
    assert "rooms" in capsys.readouterr().out
    dsg = spark_dsg.DynamicSceneGraph.load(str(tmp_path / "dsg.json"))
    assert dsg.get_layer(spark_dsg.DsgLayers.ROOMS).num_nodes() == 6


def test_run_with_simulated_detections_uses_the_detector(tmp_path):
    out = tmp_path / "det"
    assert main(["run", "--seed", "2", "--preset", "tiny", "--size", "96x72", "--fps", "0.5", "--noise", "yolov8-like",
                 "--llm", "none", "--quiet", "--out", str(out)]) == 0
    g = SceneGraph.read(out / "graph" / "graph.json")
    assert g.g.graph["config"]["segmenter"] == "detector"
    assert g.nodes(Layer.ROOMS) and all(n["label"] is None for n in g.nodes(Layer.ROOMS))
    assert json.loads((out / "run.json").read_text())["config"]["llm"] is None


def test_the_same_dataset_gives_the_same_graph_bytes(small_run, tmp_path):
    from sg_pipeline.llm.cache import CachedLLM
    from simharness.llm.mocks import PriorConfig, PriorLLM

    import shutil

    # The run's own settings and LLM answers, in another folder: graph.json and mesh.ply come out
    # byte for byte (the dataset is named relative to the graph).
    shutil.copytree(small_run / "dataset", tmp_path / "dataset")
    build(tmp_path / "dataset", tmp_path / "graph", BuildConfig(segmenter="gt"),
          CachedLLM(PriorLLM(PriorConfig()), tmp_path / "c"))
    for name in ("graph.json", "mesh.ply"):
        assert (tmp_path / "graph" / name).read_bytes() == (small_run / "graph" / name).read_bytes(), name
    assert SceneGraph.read(tmp_path / "graph" / "graph.json").g.graph["dataset"] == "../dataset"
    assert json.loads((tmp_path / "graph" / "timing.json").read_text())["frames"] > 0


def test_the_committed_ci_baseline_holds(small_run):
    from pathlib import Path

    from simharness.evaluation.check import check, load_metrics

    baseline = Path(__file__).parents[1] / "baselines" / "ci-small-prior.json"
    result = check(load_metrics(small_run / "metrics.json"), load_metrics(baseline))
    assert result.ok, result.format_table()


def test_run_with_the_oracle_labels_every_labeled_room_right(tmp_path):
    from sg_pipeline.room_classification import TYPICAL_ROOM_TYPES_STRUCTURE as TYPICAL

    out = tmp_path / "oracle"
    assert main(["run", "--seed", "2", "--preset", "tiny", "--size", "96x72", "--fps", "0.5", "--llm", "oracle",
                 "--quiet", "--out", str(out)]) == 0
    r = json.loads((out / "metrics.json").read_text())["rooms"]
    assert r["label_accuracy"] == 1.0 and r["direct_label_accuracy"] == 1.0, r
    # The run says which oracles it used: the gt segmenter (no detector noise) as well as the LLM.
    assert json.loads((out / "run.json").read_text())["stages"]["build"]["segmenter"] == "gt (oracle)"
    assert "Segmenter `gt` (oracle: the ground-truth masks" in (out / "report.md").read_text()
    typical = [x for x in r["per_room"] if x["label"] is not None]
    assert len(typical) == r["labeled_rooms"] and all(x["label"] in TYPICAL for x in typical)


def test_frames_fed_one_by_one_give_the_same_graph(small_run, tmp_path):
    from sensors.dataset import DatasetReader
    from sg_pipeline.build import Pipeline
    from sg_pipeline.segmentation.registry import make_segmenter

    ds = small_run / "dataset"
    reader = DatasetReader(ds)
    pipe = Pipeline(reader.intrinsics, make_segmenter("gt", reader), BuildConfig(segmenter="gt"))
    for i in range(len(reader)):
        pipe.add(reader.frame(i))
    live = pipe.finish(tmp_path)
    built = SceneGraph.read(small_run / "graph" / "graph.json")
    assert len(live.nodes(Layer.OBJECTS)) == len(built.nodes(Layer.OBJECTS)) > 0
    assert [n["label"] for n in live.nodes(Layer.OBJECTS)] == [n["label"] for n in built.nodes(Layer.OBJECTS)]
    assert np.allclose([n["position"] for n in live.nodes(Layer.OBJECTS)],
                       [n["position"] for n in built.nodes(Layer.OBJECTS)])
    assert np.allclose([n["area"] for n in live.nodes(Layer.ROOMS)], [n["area"] for n in built.nodes(Layer.ROOMS)])
