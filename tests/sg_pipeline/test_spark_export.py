"""Spark-DSG export: a hand-built five-layer graph written, loaded back with spark_dsg and checked."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import networkx as nx
import pytest
import spark_dsg as sd

from sg_pipeline.errors import PipelineError
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.spark_export import (
    SparkExportError,
    SparkExportSummary,
    SparkUnavailableError,
    export_spark,
    node_symbol,
)

S = sd.NodeSymbol

THIRD = 1.0 / 3.0  # not exact at 6 decimals: the graph.json round trip must still export the same
F1_ELEVATION = 2.7 + THIRD


def scene() -> SceneGraph:
    """Four places, three objects, two rooms on two floors (R1 unlabeled), one building."""
    g = SceneGraph()
    g.g.graph["labels"] = ["none", "table", "cup", "bed"]
    g.g.graph["mesh"] = "mesh.ply"
    places = [((0.0, 0.0, 0.2), 0.5 + THIRD, 0, "R0"), ((1.0, 0.0, 0.2), 0.6, 0, "R0"),
              ((1.0, 1.0, 2.9), 0.7, 1, "R1"), ((5.0, 5.0, 0.2), 0.3, 0, None)]
    for i, (p, clearance, floor, room) in enumerate(places):
        g.add_node(f"P{i}", Layer.PLACES, "place", p, clearance=clearance, floor=floor, room=room)
    g.add_edge("P0", "P1", "adjacent", clearance=0.5)
    g.add_edge("P1", "P2", "adjacent", clearance=0.6)

    def obj(node_id: str, label: str, lo: tuple, hi: tuple) -> None:
        center = [(a + b) / 2 for a, b in zip(lo, hi)]
        extents = [b - a for a, b in zip(lo, hi)]
        g.add_node(node_id, Layer.OBJECTS, "object", center, label=label,
                   bbox={"aabb": [list(lo), list(hi)], "center": center, "extents": extents, "yaw": THIRD},
                   description=f"a {label}", attributes={"state": "clean"}, operable=label == "cup")

    obj("O3", "table", (0.0, 0.0, 0.0), (1.6, 0.9, 0.75))
    obj("O4", "cup", (0.5, 0.3, 0.76), (0.6, 0.4, 0.86 + THIRD))
    obj("O5", "lamp", (1.0, 1.0, 2.7), (1.2, 1.2, 3.2))  # "lamp" is not in graph["labels"]
    g.add_edge("O4", "O3", "on")

    g.add_node("R0", Layer.ROOMS, "room", (0.5, 0.5, 1.2), floor=0, polygon=[[0, 0], [2, 0], [2, 2], [0, 2]],
               area=4.0, label="kitchen", votes={"kitchen": 3, "dining room": 1}, description="A kitchen.",
               direct_label="kitchen")
    g.add_node("R1", Layer.ROOMS, "room", (1.0, 1.0, 3.9), floor=1, polygon=[[0, 0], [3, 0], [3, 3]],
               area=4.5, label=None, votes={"bedroom": 1, "office": 1}, description="A room with a lamp.",
               direct_label=None)
    g.add_edge("O3", "R0", "parent")
    g.add_edge("O4", "R0", "parent")
    g.add_edge("O5", "R1", "parent")
    g.add_edge("R0", "R1", "adjacent")

    g.add_node("F0", Layer.FLOORS, "floor", (1.0, 1.0, 0.0), index=0, elevation=0.0, description="ground floor")
    g.add_node("F1", Layer.FLOORS, "floor", (1.0, 1.0, F1_ELEVATION), index=1, elevation=F1_ELEVATION,
               description="upper floor")
    g.add_edge("R0", "F0", "parent")
    g.add_edge("R1", "F1", "parent")
    g.add_node("B0", Layer.BUILDING, "building", (1.0, 1.0, 1.5), label="apartment", description="Two floors.")
    g.add_edge("F0", "B0", "parent")
    g.add_edge("F1", "B0", "parent")
    return g


def meta(node) -> dict:
    return dict(node.attributes.metadata.get())


def test_export_loads_in_spark_dsg_with_every_layer_attribute_and_edge(tmp_path):
    out = tmp_path / "dsg.json"
    summary = export_spark(scene(), out)
    assert summary == SparkExportSummary(path=out, objects=3, places=4, rooms=2, buildings=1, floors=2, edges=12)
    assert not [p.name for p in tmp_path.iterdir() if p.name != "dsg.json"]  # no temporary file left

    dsg = sd.DynamicSceneGraph.load(out)
    assert not dsg.has_mesh()
    counts = {name: dsg.get_layer(name).num_nodes() for name in ("OBJECTS", "PLACES", "ROOMS", "BUILDINGS")}
    assert counts == {"OBJECTS": 3, "PLACES": 4, "ROOMS": 2, "BUILDINGS": 1}
    assert dsg.num_edges() == 12

    p0 = dsg.get_node(S("p", 0))
    assert isinstance(p0.attributes, sd.PlaceNodeAttributes)
    assert p0.attributes.distance == pytest.approx(round(0.5 + THIRD, 6))
    assert list(p0.attributes.position) == [0.0, 0.0, 0.2]
    assert meta(p0) == {"floor": 0, "room": "R0"}

    cup = dsg.get_node(S("O", 4)).attributes
    assert isinstance(cup, sd.ObjectNodeAttributes)
    assert cup.name == "cup"
    assert cup.semantic_label == 2
    assert cup.bounding_box.type == sd.BoundingBoxType.AABB
    assert list(cup.bounding_box.dimensions) == pytest.approx([0.1, 0.1, 0.1 + THIRD], abs=1e-6)
    assert list(cup.bounding_box.world_P_center) == pytest.approx([0.55, 0.35, 0.81 + THIRD / 2], abs=1e-6)
    assert meta(dsg.get_node(S("O", 4)))["operable"] is True
    lamp = dsg.get_node(S("O", 5)).attributes
    assert (lamp.name, lamp.semantic_label) == ("lamp", sd.ObjectNodeAttributes.NO_SEMANTIC_LABEL)

    kitchen, r1 = dsg.get_node(S("R", 0)), dsg.get_node(S("R", 1))
    assert isinstance(kitchen.attributes, sd.RoomNodeAttributes)
    assert (kitchen.attributes.name, kitchen.attributes.semantic_label) == ("kitchen", 0)
    assert meta(kitchen)["votes"] == {"kitchen": 3, "dining room": 1}
    assert meta(kitchen)["polygon"] == [[0, 0], [2, 0], [2, 2], [0, 2]]
    assert (r1.attributes.name, r1.attributes.semantic_label) == ("", sd.RoomNodeAttributes.NO_SEMANTIC_LABEL)
    assert meta(r1) == {"description": "A room with a lamp.", "votes": {"bedroom": 1, "office": 1}, "floor": 1,
                        "floor_id": "F1", "floor_elevation": round(F1_ELEVATION, 6), "direct_label": None,
                        "area": 4.5, "polygon": [[0, 0], [3, 0], [3, 3]], "stairs": None, "cues": None,
                        "by_cues": None}

    building = dsg.get_node(S("B", 0))
    assert building.attributes.name == "apartment"
    floors = meta(building)["floors"]
    assert [(f["id"], f["index"], f["elevation"], f["rooms"]) for f in floors] == [
        ("F0", 0, 0.0, ["R0"]), ("F1", 1, round(F1_ELEVATION, 6), ["R1"])]
    graph_meta = dict(dsg.metadata.get())
    assert graph_meta["floors"] == floors
    assert graph_meta["room_labels"] == ["kitchen"]
    assert graph_meta["labelspaces"]["ROOMS"] == [[0, "kitchen"]]
    assert dsg.get_labelspace("OBJECTS").get_category(2) == "cup"

    for a, b in [(S("R", 0), S("p", 0)), (S("R", 0), S("p", 1)), (S("R", 1), S("p", 2)),  # room -> place
                 (S("R", 0), S("O", 3)), (S("R", 0), S("O", 4)), (S("R", 1), S("O", 5)),  # room -> object
                 (S("B", 0), S("R", 0)), (S("B", 0), S("R", 1)),  # building -> room, past the floors
                 (S("R", 0), S("R", 1)), (S("p", 0), S("p", 1)), (S("p", 1), S("p", 2)), (S("O", 3), S("O", 4))]:
        assert dsg.has_edge(a, b), (a.str(), b.str())
    assert not dsg.get_node(S("p", 3)).has_parent()  # its room is None
    assert p0.get_parent() == S("R", 0).value
    assert dsg.get_node(S("R", 1)).get_parent() == S("B", 0).value
    assert dict(dsg.get_edge(S("O", 3), S("O", 4)).info.metadata.get()) == {"kind": "on"}
    assert dict(dsg.get_edge(S("B", 0), S("R", 1)).info.metadata.get()) == {"kind": "parent", "floor": "F1"}


def test_export_is_byte_identical_and_survives_the_graph_json_round_trip(tmp_path):
    g = scene()
    export_spark(g, tmp_path / "a.json")
    export_spark(g, tmp_path / "b.json")
    first = (tmp_path / "a.json").read_bytes()
    assert first == (tmp_path / "b.json").read_bytes()

    g.write(tmp_path / "graph.json")
    export_spark(SceneGraph.read(tmp_path / "graph.json"), tmp_path / "c.json")
    assert (tmp_path / "c.json").read_bytes() == first

    # The same graph built in the opposite order: nx reports every edge the other way round.
    h = nx.Graph(**g.g.graph)
    h.add_nodes_from(reversed(list(g.g.nodes(data=True))))
    h.add_edges_from((b, a, d) for a, b, d in reversed(list(g.g.edges(data=True))))
    assert next(iter(h.edges)) != next(iter(g.g.edges))
    export_spark(SceneGraph(h), tmp_path / "d.json")
    assert (tmp_path / "d.json").read_bytes() == first


def test_node_symbol_maps_our_ids_and_refuses_unknown_layers():
    assert [node_symbol(i).str() for i in ("P12", "O3", "R1", "B0")] == ["p12", "O3", "R1", "B0"]
    with pytest.raises(SparkExportError, match=r"'X5'.*valid prefixes are P"):
        node_symbol("X5")
    with pytest.raises(SparkExportError, match=r"'F0' is a floor"):
        node_symbol("F0")
    with pytest.raises(SparkExportError, match=r"'Pa'.*decimal integer"):
        node_symbol("Pa")
    # NodeSymbol wraps an index of 2**56 to 0 silently; this one would collide with P0.
    with pytest.raises(SparkExportError, match=str(2**56)):
        node_symbol(f"P{2**56}")


def test_a_node_of_an_unknown_layer_is_refused(tmp_path):
    g = scene()
    g.g.add_node("X5", id="X5", layer=7, kind="thing", position=[0.0, 0.0, 0.0])
    with pytest.raises(SparkExportError, match="'X5'"):
        export_spark(g, tmp_path / "dsg.json")
    assert not (tmp_path / "dsg.json").exists()


def test_an_edge_spark_dsg_refuses_raises_and_writes_nothing(tmp_path):
    g = scene()
    g.add_edge("P0", "P0", "adjacent")  # a self-loop: insert_edge returns False
    with pytest.raises(SparkExportError, match="refused edge P0-P0"):
        export_spark(g, tmp_path / "dsg.json")
    assert list(tmp_path.iterdir()) == []


def test_broken_inputs_raise_with_the_bad_value(tmp_path):
    out = tmp_path / "dsg.json"
    g = scene()
    g.g.nodes["P3"]["room"] = "R9"
    with pytest.raises(SparkExportError, match="place P3 has room 'R9'"):
        export_spark(g, out)

    g = scene()
    g.add_edge("O5", "R0", "parent")  # O5 is in R1 already
    with pytest.raises(SparkExportError, match="O5 would have two Spark-DSG parents"):
        export_spark(g, out)

    g = scene()
    g.g.nodes["R0"]["area"] = math.nan
    with pytest.raises(SparkExportError, match="room R0 holds nan"):
        export_spark(g, out)

    g = scene()
    g.g.nodes["O3"]["bbox"]["aabb"] = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]
    with pytest.raises(SparkExportError, match=r"object O3 has bbox.aabb .*max >= min"):
        export_spark(g, out)

    g = scene()
    g.g.nodes["R1"]["floor"] = 0  # its parent F1 has index 1
    with pytest.raises(SparkExportError, match="room R1 has floor 0 but its parent F1 has index 1"):
        export_spark(g, out)

    with pytest.raises(SparkExportError, match=r"'.*dsg\.sparkdsg' must end in '\.json'"):
        export_spark(scene(), tmp_path / "dsg.sparkdsg")
    assert list(tmp_path.iterdir()) == []


def test_without_spark_dsg_the_error_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "spark_dsg", None)
    with pytest.raises(SparkUnavailableError, match="pip install spark-dsg") as info:
        export_spark(scene(), tmp_path / "dsg.json")
    assert isinstance(info.value, PipelineError) and "[spark]" in str(info.value)
    with pytest.raises(SparkUnavailableError):
        node_symbol("P0")
    assert not Path(tmp_path / "dsg.json").exists()
