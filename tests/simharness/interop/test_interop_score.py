"""Graphs made elsewhere scored like ours: a Spark-DSG round trip scores as graph.json does, an
objects-only file is scored on objects and reports rooms and floors as not scored."""

import json

import pytest

from scenes import read_scene
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.spark_export import export_spark
from simharness.cli import main
from simharness.errors import UsageError
from simharness.interop.imports import score_prediction, sniff
from simharness.evaluation.scoring import score


@pytest.fixture(scope="module")
def scene(tiny_run):
    return read_scene(tiny_run / "scene")


@pytest.fixture(scope="module")
def direct(scene, tiny_run):
    return score(scene, tiny_run / "graph" / "graph.json", tiny_run / "dataset")


OBJECT_KEYS = ("nodes", "ground_truth", "matched", "precision", "recall", "f1", "splits", "split_rate",
               "label_accuracy")


def test_spark_round_trip_scores_like_graph_json(scene, tiny_run, direct, tmp_path):
    export_spark(SceneGraph.read(tiny_run / "graph" / "graph.json"), tmp_path / "dsg.json")
    assert sniff(tmp_path / "dsg.json") == "spark"
    via = score_prediction(scene, tmp_path / "dsg.json", None, tiny_run / "dataset")
    assert direct["rooms"] is not None and direct["objects"]["matched"] > 0
    assert via["rooms"] == direct["rooms"]
    assert via["floors"] == direct["floors"]
    assert {k: via["objects"][k] for k in OBJECT_KEYS} == {k: direct["objects"][k] for k in OBJECT_KEYS}
    # Spark-DSG carries neither the mesh nor point clouds: those are not scored, not zero.
    assert via["mesh"] is None and via["not_scored"] == ["mesh"]
    assert via["prediction"]["layers"]["rooms"] == len(SceneGraph.read(tiny_run / "graph" / "graph.json")
                                                       .nodes(Layer.ROOMS))


def test_a_damaged_round_trip_changes_the_room_metrics(scene, tiny_run, direct, tmp_path):
    """The equality above is able to fail: a room label changed in the Spark file changes the scores."""
    export_spark(SceneGraph.read(tiny_run / "graph" / "graph.json"), tmp_path / "dsg.json")
    doc = json.loads((tmp_path / "dsg.json").read_text())
    for n in doc["nodes"]:
        if n["attributes"]["type"] == "RoomNodeAttributes":
            n["attributes"]["name"] = "garage"  # no room of the tiny apartment is one
    (tmp_path / "dsg.json").write_text(json.dumps(doc))
    via = score_prediction(scene, tmp_path / "dsg.json", "spark", tiny_run / "dataset")
    assert direct["rooms"]["label_accuracy"] > 0 and via["rooms"]["label_accuracy"] == 0.0
    assert via["rooms"] != direct["rooms"]


def test_objects_only_file_is_scored_on_objects(scene, tiny_run, tmp_path, capsys):
    objs = []
    for i, o in enumerate(scene.objects):
        lo, hi = o.aabb
        entry = {"class": o.category if i % 2 else f"their {o.category}"}
        if i % 3 == 0:
            entry["aabb"] = [list(lo), list(hi)]
        else:
            c = [(a + b) / 2 for a, b in zip(lo, hi)]
            entry["box"] = {"center": c, "extents": [b - a for a, b in zip(lo, hi)], "yaw": 0.0}
        entry["room"] = scene.room(o.room).label if i != 1 else "garage"
        objs.append(entry)
    path = tmp_path / "objects.json"
    path.write_text(json.dumps({"schema": "simharness.objects/1", "objects": objs}))
    label_map = tmp_path / "labels.json"
    label_map.write_text(json.dumps({f"their {o.category}": o.category for o in scene.objects}))
    out = tmp_path / "metrics.json"
    assert main(["score", "--gt", str(tiny_run / "scene"), "--pred", str(path), "--label-map", str(label_map),
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "rooms: not scored (objects prediction has no room nodes)" in printed
    assert "floors: not scored (objects prediction has no floor nodes)" in printed
    m = json.loads(out.read_text())
    assert m["rooms"] is None and m["floors"] is None
    assert m["not_scored"] == ["mesh", "places", "rooms", "floors"]
    o = m["objects"]
    assert o["nodes"] == len(scene.objects) and o["matched"] == len(scene.objects) and o["precision"] == 1.0
    assert o["room_label_accuracy"] == pytest.approx((len(scene.objects) - 1) / len(scene.objects))
    # Without the label map, "their ..." labels are other classes: half the objects no longer match.
    bare = score_prediction(scene, path, "objects")
    assert bare["objects"]["matched"] == len(scene.objects) // 2


def test_bad_prediction_files_are_named(scene, tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text(json.dumps({"objects": [{"class": "chair"}]}))
    with pytest.raises(UsageError, match=r"objects\[0\]: needs one of 'box', 'aabb' or 'points'"):
        score_prediction(scene, bad, "objects")
    bad.write_text(json.dumps({"something": 1}))
    with pytest.raises(UsageError, match="cannot tell its format"):
        sniff(bad)
    with pytest.raises(UsageError, match="unknown prediction format 'sprak'. Did you mean 'spark'"):
        score_prediction(scene, bad, "sprak")


def _hydra_like_dsg(scene, path):
    """A DSG as Hydra builds one: unnamed nodes with semantic labels into labelspaces keyed
    `_l<layer>p0`, objects hanging from places, places from rooms, no floors, no polygons."""
    import numpy as np
    import shapely
    import spark_dsg as sd

    object_names = sorted({f"their {o.category}" for o in scene.objects})
    room_names = sorted({r.label for r in scene.rooms})
    dsg = sd.DynamicSceneGraph()
    for j, room in enumerate(scene.rooms):
        c = shapely.Polygon(room.polygon).representative_point()
        z = scene.floors[0].elevation + 1.0
        r = sd.RoomNodeAttributes()
        r.position = np.array([c.x, c.y, z])
        r.semantic_label = room_names.index(room.label)
        dsg.add_node("ROOMS", sd.NodeSymbol("R", j), r)
        p = sd.PlaceNodeAttributes()
        p.position = np.array([c.x, c.y, z])
        p.distance = 0.8
        dsg.add_node("PLACES", sd.NodeSymbol("p", j), p)
        dsg.insert_edge(sd.NodeSymbol("R", j), sd.NodeSymbol("p", j))
    room_index = {r.id: j for j, r in enumerate(scene.rooms)}
    for i, o in enumerate(scene.objects):
        lo, hi = np.asarray(o.aabb, float)
        a = sd.ObjectNodeAttributes()
        a.position = np.asarray(o.T_world_object, float)[:3, 3]
        a.semantic_label = object_names.index(f"their {o.category}")
        a.bounding_box = sd.BoundingBox(hi - lo, (lo + hi) / 2)
        dsg.add_node("OBJECTS", sd.NodeSymbol("O", i), a)
        dsg.insert_edge(sd.NodeSymbol("p", room_index[o.room]), sd.NodeSymbol("O", i))
    dsg.metadata.add({"labelspaces": {"_l2p0": list(enumerate(object_names)), "_l4p0": list(enumerate(room_names))}})
    dsg.save(str(path), include_mesh=False)
    return object_names


def test_a_hydra_graph_is_scored_through_its_labelspaces(scene, tmp_path):
    names = _hydra_like_dsg(scene, tmp_path / "hydra.json")
    label_map = {n: n.removeprefix("their ") for n in names}
    m = score_prediction(scene, tmp_path / "hydra.json", None, None, label_map=label_map)
    assert m["prediction"]["format"] == "spark" and m["prediction"]["relabelled"] == len(scene.objects)
    assert m["objects"]["matched"] == len(scene.objects) and m["objects"]["precision"] == 1.0
    r = m["rooms"]
    assert r["predicted"] == len(scene.rooms) and r["label_accuracy"] == 1.0
    assert r["precision"] == 1.0 and 0 < r["recall"] < 1  # discs of 0.8 m inside each room
    assert r["object_parent_accuracy"] == 1.0  # object -> place -> room
    assert "floors" in m["not_scored"] and m["floors"] is None
    bare = score_prediction(scene, tmp_path / "hydra.json", "spark")
    assert bare["objects"]["matched"] == 0  # "their chair" is no class of ours without the map
