"""Acceptance of layers 1 and 2 on a furnished 2-floor apartment (320x240, 2 frames a second).

Rendering, building and scoring both datasets takes about two minutes: the fixtures are shared.
"""

import json

import numpy as np
import pytest

from scenes import ApartmentSpec, generate
from sensors.camera import camera
from sg_pipeline.build import BuildConfig, build
from sg_pipeline.graph import Layer, SceneGraph
from simharness.cli import main
from simharness.render_dataset import RenderConfig, render_dataset
from simharness.robot import RobotConfig
from simharness.scoring import score


@pytest.fixture(scope="module")
def scene():
    return generate(ApartmentSpec(seed=3, floors=2, rooms=12))


def _run(scene, root, noise, segmenter):
    render_dataset(scene, root / "ds", camera("femto-bolt", (320, 240)),
                   RenderConfig(renderer="egl", noise=noise, robot=RobotConfig(fps=2.0)))
    build(root / "ds", root / "graph", BuildConfig(segmenter=segmenter))
    return score(scene, root / "graph" / "graph.json", root / "ds")


@pytest.fixture(scope="module")
def clean(scene, tmp_path_factory):
    root = tmp_path_factory.mktemp("clean")
    return root, _run(scene, root, "none", "gt")


def test_objects_from_ground_truth_masks(clean):
    o = clean[1]["objects"]
    assert o["recall"] >= 0.95 and o["precision"] >= 0.95, o
    assert o["split_rate"] <= 0.02
    assert o["pointcloud_mean_error"] <= 0.02
    assert o["label_accuracy"] == 1.0


def test_mesh_and_places(clean):
    m, p = clean[1]["mesh"], clean[1]["places"]
    assert m["accuracy"] >= 0.90 and m["completeness"] >= 0.90, m
    assert p["in_free_space"] == 1.0 and p["min_clearance"] > 0 and p["connected_per_floor"], p


def test_objects_from_the_yolov8_like_detector(scene, tmp_path_factory):
    o = _run(scene, tmp_path_factory.mktemp("det"), "yolov8-like", "detector")["objects"]
    assert o["recall"] > 0.8 and o["precision"] > 0.8, o


def test_graph_json_is_the_documented_format(clean):
    root = clean[0]
    doc = json.loads((root / "graph" / "graph.json").read_text())
    assert doc["graph"]["schema"] == "sg_pipeline.graph/1" and doc["graph"]["mesh"] == "mesh.ply"
    g = SceneGraph.read(root / "graph" / "graph.json")
    objects, places = g.nodes(Layer.OBJECTS), g.nodes(Layer.PLACES)
    assert objects and places
    for n in objects:
        assert {"id", "layer", "kind", "position", "label", "bbox", "description", "attributes", "operable"} <= set(n)
        assert (root / "graph" / n["pointcloud"]).exists()
    for a, b, d in g.g.edges(data=True):
        assert abs(g.g.nodes[a]["layer"] - g.g.nodes[b]["layer"]) <= 1 and d["kind"]
    assert {d["kind"] for _, _, d in g.g.edges(data=True)} >= {"adjacent", "on"}


def test_frames_fed_one_by_one_give_the_same_graph(clean, tmp_path):
    from sensors.dataset import DatasetReader
    from sg_pipeline.build import Pipeline
    from sg_pipeline.segmentation.gt import GroundTruthSegmenter, read_categories

    root = clean[0]
    reader = DatasetReader(root / "ds")
    labels, objects = read_categories(root / "ds")
    pipe = Pipeline(reader.intrinsics, GroundTruthSegmenter(labels, objects), [labels[i] for i in objects])
    for i in range(len(reader)):
        pipe.add(reader.frame(i))
    live = pipe.finish(tmp_path)
    built = SceneGraph.read(root / "graph" / "graph.json")
    assert [n["label"] for n in live.nodes(Layer.OBJECTS)] == [n["label"] for n in built.nodes(Layer.OBJECTS)]
    assert np.allclose([n["position"] for n in live.nodes(Layer.OBJECTS)],
                       [n["position"] for n in built.nodes(Layer.OBJECTS)])


def test_the_scorer_sees_a_broken_graph(clean, scene, tmp_path):
    root = clean[0]
    g = SceneGraph.read(root / "graph" / "graph.json")
    for n in g.nodes(Layer.OBJECTS)[::2]:
        g.g.nodes[n["id"]]["position"] = list(np.asarray(n["position"]) + [1.0, 0.0, 0.0])
    g.write(root / "graph" / "broken.json")
    o = score(scene, root / "graph" / "broken.json", root / "ds")["objects"]
    assert o["recall"] < 0.6 and o["precision"] < 0.6


def test_build_and_score_commands_with_llm_attributes(tmp_path, capsys):
    small = generate(ApartmentSpec(seed=1, floors=1, rooms=3))
    render_dataset(small, tmp_path / "ds", camera("femto-bolt", (160, 120)),
                   RenderConfig(renderer="egl", robot=RobotConfig(fps=1.0)))
    assert main(["build", str(tmp_path / "ds"), "--out", str(tmp_path / "g"), "--llm", "prior", "--quiet"]) == 0
    assert "ms/frame" in capsys.readouterr().out
    g = SceneGraph.read(tmp_path / "g" / "graph.json")
    described = [n for n in g.nodes(Layer.OBJECTS) if n["description"]]
    assert described and all(isinstance(n["operable"], bool) for n in g.nodes(Layer.OBJECTS))
    assert main(["score", "--gt", str(tmp_path / "ds" / "scene.json"), "--pred", str(tmp_path / "g" / "graph.json"),
                 "--dataset", str(tmp_path / "ds"), "--out", str(tmp_path / "metrics.json")]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["schema"] == "simharness.metrics/1" and metrics["objects"]["nodes"] == len(g.nodes(Layer.OBJECTS))
    assert main(["build", str(tmp_path / "ds"), "--out", str(tmp_path / "x"), "--segmenter", "gtt"]) == 2
    assert "Did you mean 'gt'" in capsys.readouterr().err
