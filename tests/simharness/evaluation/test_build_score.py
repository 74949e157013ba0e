"""Acceptance of every layer on a furnished 2-floor, 12-room apartment (320x240, 2 frames a second).

One dataset serves both segmenters: the yolov8-like preset only adds simulated detections, so its
colour, depth and label images are the clean ones. Rendering it and building and scoring it twice
takes a few minutes: the fixtures are shared, and the tests that change a graph score only the layers
they look at.
"""

import json

import numpy as np
import pytest

from scenes import ApartmentSpec, generate
from sensors.camera import camera
from sensors.dataset import DatasetReader
from sg_pipeline.build import BuildConfig, build
from sg_pipeline.graph import Layer, SceneGraph
from simharness.cli import main
from simharness.sim.render_dataset import RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig
from simharness.evaluation.scoring import ScoreConfig, match_objects, room_overlap, score, score_objects, score_rooms, seen_objects

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together


@pytest.fixture(scope="module")
def scene(two_floor):
    """Seed 3's 2-floor, 12-room apartment (the session's: tests/conftest.py)."""
    return two_floor


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """ds/ the dataset, graph/ the clean build, det/graph/ the detector's."""
    return tmp_path_factory.mktemp("apartment")


@pytest.fixture(scope="module")
def dataset(scene, root):
    render_dataset(scene, root / "ds", camera("femto-bolt", (320, 240)),
                   RenderConfig(renderer="egl", noise="yolov8-like", robot=RobotConfig(fps=2.0)))
    return root / "ds"


def _run(scene, dataset, out, segmenter):
    build(dataset, out / "graph", BuildConfig(segmenter=segmenter))
    return score(scene, out / "graph" / "graph.json", dataset)


@pytest.fixture(scope="module")
def clean(scene, dataset, root):
    return root, _run(scene, dataset, root, "gt")


@pytest.fixture(scope="module")
def seen(dataset):
    return seen_objects(DatasetReader(dataset), ScoreConfig())


def _walled_rooms(scene) -> int:
    """Rooms once those joined by an open-plan opening (no wall, no door) count as one."""
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from(r.id for r in scene.rooms)
    g.add_edges_from(d.rooms for d in scene.doors if d.kind == "opening")
    return nx.number_connected_components(g)


def test_objects_from_ground_truth_masks(clean):
    o = clean[1]["objects"]
    # Homes like real ones: furniture in tight groups and runs, pictures hung side by side; on this
    # apartment recall 0.957, precision 0.904 (0.98 / 0.96 on the old rectangular flats).
    assert o["recall"] >= 0.95 and o["precision"] >= 0.88, o
    assert o["split_rate"] <= 0.08  # 0.072: appliances in a run and pictures side by side split
    assert o["pointcloud_mean_error"] <= 0.02
    assert o["label_accuracy"] == 1.0


def test_mesh_and_places(clean):
    m, p = clean[1]["mesh"], clean[1]["places"]
    # 0.875 / 0.890 here: radiators, coat racks and shoe racks on the walls are finer than the TSDF's voxels
    # (0.888 / 0.893 before them, 0.90+ on the rectangular flats of earlier versions).
    assert m["accuracy"] >= 0.86 and m["completeness"] >= 0.88, m
    assert p["in_free_space"] >= 0.99 and p["min_clearance"] > 0 and p["connected_per_floor"], p


def test_the_free_space_map_agrees_with_the_world(clean, scene):
    """free_space.npz beside graph.json: per floor, its free cells are free in the world's exact
    occupancy and its occupied cells lie on or next to an obstacle."""
    from sg_pipeline.free_map import read_free_map
    from sg_pipeline.mesh_layer import FREE, OCCUPIED
    from simharness.sim.world import World

    root, _ = clean
    floors = read_free_map(root / "graph" / "free_space.npz")
    assert [f.index for f in floors] == [0, 1]
    assert [round(f.elevation, 1) for f in floors] == [f.elevation for f in scene.floors]
    with World(scene) as world:
        for f in floors:
            bare, origin = world.occupancy(f.index, 0.05, 0.0)
            near, _ = world.occupancy(f.index, 0.05, 0.1)

            def truth(grid, cells):
                rows, cols = f.cells(f.centres(*cells))
                ij = np.floor((f.centres(rows, cols) - origin) / 0.05).astype(int)
                ok = (ij >= 0).all(axis=1) & (ij[:, 0] < grid.shape[1]) & (ij[:, 1] < grid.shape[0])
                return grid[ij[ok, 1], ij[ok, 0]]

            # The stairwell's opening is air to the camera, a wall to the world (its blocker box): left out.
            cells = np.nonzero(f.states == FREE)
            xy = f.centres(*cells)
            hole = np.zeros(len(xy), bool)
            for s in scene.stairs:
                if scene.room(s.rooms[1]).floor == f"F{f.index}":
                    (x0, y0), (x1, y1) = s.opening
                    hole |= (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
            free = truth(bare, (cells[0][~hole], cells[1][~hole]))
            occupied = truth(near, np.nonzero(f.states == OCCUPIED))
            # 2.2% on seed 3: free space the TSDF saw under tables and between chair legs, where the
            # world's boxes are solid.
            assert free.size > 20000 and free.mean() < 0.04, (f.index, free.mean())
            assert occupied.size > 2000 and occupied.mean() > 0.9, (f.index, occupied.mean())


def test_objects_from_the_yolov8_like_detector(scene, dataset, root):
    o = _run(scene, dataset, root / "det", "detector")["objects"]
    assert o["recall"] > 0.8 and o["precision"] > 0.8, o


def test_rooms_floors_and_object_parents_on_clean_data(clean, scene):
    r, f = clean[1]["rooms"], clean[1]["floors"]
    assert r["precision"] >= 0.9 and r["recall"] >= 0.9, r
    # Ten walled spaces hold the twelve rooms (a hall and a kitchen-living pair open onto each other without a
    # wall): one space to the clearance filtration, split by what stands in it into all twelve.
    assert _walled_rooms(scene) == 10
    assert r["ground_truth"] == r["predicted"] == 12
    # 0.976 (0.726 when the open-plan spaces stayed whole: the objects of the second room of a pair counted wrong).
    assert r["object_parent_accuracy"] >= 0.95
    assert f["predicted"] == f["ground_truth"] == 2 and f["accuracy"] == 1.0 and f["room_floor_accuracy"] == 1.0
    assert f["elevation_error"] < 0.05
    # Without an LLM no room is labelled: coverage 0, accuracy undefined.
    assert r["label_coverage"] == 0.0 and r["label_accuracy"] is None
    # Every true room is some predicted room's best match, the open-plan ones too.
    assert {x["gt"] for x in r["per_room"]} == {room.id for room in scene.rooms}


def test_oracle_labels_every_labeled_room_right(clean, scene, seen):
    from sg_pipeline.hierarchy import annotate_hierarchy
    from sg_pipeline.room_classification import TYPICAL_ROOM_TYPES_STRUCTURE as TYPICAL
    from simharness.llm.mocks import oracle_for_graph

    root = clean[0]
    g = SceneGraph.read(root / "graph" / "graph.json")
    annotate_hierarchy(g, oracle_for_graph(scene, room_overlap(scene, g).best_gt()))
    config = ScoreConfig()
    r = score_rooms(scene, g, config, match_objects(scene, g, seen, config))
    assert r["label_accuracy"] == 1.0 and r["direct_label_accuracy"] == 1.0
    # Polling (with the structure prompt, the default) labels exactly the rooms whose true label is
    # typical; the others get a description.
    typical = sum(scene.room(x["gt"]).label in TYPICAL for x in r["per_room"])
    assert r["labeled_rooms"] == typical and 0 < typical < 12
    unlabeled = [n for n in g.nodes(Layer.ROOMS) if n["label"] is None]
    assert unlabeled and all(n["description"] for n in unlabeled)
    assert all(f["description"] for f in g.nodes(Layer.FLOORS))


def test_graph_json_round_trips_and_exports_to_spark_dsg(clean, tmp_path):
    import networkx as nx
    import spark_dsg

    from sg_pipeline.spark_export import export_spark

    path = clean[0] / "graph" / "graph.json"
    doc = json.loads(path.read_text())
    g = nx.node_link_graph(doc, edges="edges")
    back = SceneGraph.read(path)
    assert g.number_of_nodes() == back.g.number_of_nodes() and g.number_of_edges() == back.g.number_of_edges()
    back.write(tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()
    export_spark(back, tmp_path / "dsg.json")
    dsg = spark_dsg.DynamicSceneGraph.load(str(tmp_path / "dsg.json"))
    layers = {name: dsg.get_layer(getattr(spark_dsg.DsgLayers, name)).num_nodes()
              for name in ("PLACES", "OBJECTS", "ROOMS", "BUILDINGS")}
    assert layers == {"PLACES": len(back.nodes(Layer.PLACES)), "OBJECTS": len(back.nodes(Layer.OBJECTS)),
                      "ROOMS": len(back.nodes(Layer.ROOMS)), "BUILDINGS": 1}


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
    assert {d["kind"] for _, _, d in g.g.edges(data=True)} >= {"adjacent", "on", "parent"}
    for n in g.nodes(Layer.ROOMS):
        assert {"label", "votes", "description", "polygon", "floor", "area"} <= set(n)
    assert all(p["room"] is None or p["room"].startswith("R") for p in places)
    assert len(g.nodes(Layer.FLOORS)) == 2 and len(g.nodes(Layer.BUILDING)) == 1


def test_the_scorer_sees_a_broken_graph(clean, scene, seen):
    root = clean[0]
    g = SceneGraph.read(root / "graph" / "graph.json")
    config = ScoreConfig()
    o = score_objects(scene, g, seen, config, root / "graph")
    assert o["recall"] >= 0.95, o  # the same call on the unbroken graph
    for n in g.nodes(Layer.OBJECTS)[::2]:
        g.g.nodes[n["id"]]["position"] = list(np.asarray(n["position"]) + [1.0, 0.0, 0.0])
    o = score_objects(scene, g, seen, config, root / "graph")
    assert o["recall"] < 0.6 and o["precision"] < 0.6


def test_build_and_score_commands_with_llm_attributes(tmp_path, capsys):
    small = generate(ApartmentSpec(seed=1, floors=1, rooms=3))
    render_dataset(small, tmp_path / "ds", camera("femto-bolt", (160, 120)),
                   RenderConfig(renderer="egl", robot=RobotConfig(fps=2.0)))
    assert main(["build", str(tmp_path / "ds"), "--out", str(tmp_path / "g"), "--segmenter", "gt", "--llm", "prior",
                 "--quiet"]) == 0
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
