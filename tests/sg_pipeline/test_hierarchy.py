"""Tests of `sg_pipeline.hierarchy`: rooms, floors and the building in the scene graph, and their
annotation through the LLM port.

The rooms come from `segment_rooms` on a hand-built occupancy grid (0.05 m voxels): three 4 x 4 m
rooms in a row, A, B and C, with 0.1 m walls and 0.9 m doors between them; optionally a second
storey of one open room above. Places and objects are put by hand where the answer is known.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from sg_pipeline.errors import LLMError
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.hierarchy import HierarchySummary, add_hierarchy, annotate_hierarchy, object_floor, room_objects
from sg_pipeline.mesh_layer import FREE, OCCUPIED, UNKNOWN, VoxelGrid
from sg_pipeline.room_classification import RoomAnnotationConfig
from sg_pipeline.rooms import RoomSegmentation, RoomsConfig, segment_rooms

VS = 0.05
NO_OBJECTS = np.zeros((0, 3), np.int64)
#: x ranges of the interiors of rooms A, B, C (y is [0.6, 4.6) for all); walls between at
#: [4.6, 4.7) and [8.7, 8.8) with doors at y in [2.15, 3.05).
ROOM_X = ((0.6, 4.6), (4.7, 8.7), (8.8, 12.8))


def c(m: float) -> int:
    return round(m / VS)


def storey(states: np.ndarray, floor_z: float, ceiling_z: float, partitions: tuple[float, ...]) -> None:
    """Interior [0.6, 12.8) x [0.6, 4.6) with 0.1 m walls, floor slab, ceiling; partition walls at
    each x in `partitions`, each with a 0.9 m door up to 2.1 m above the floor."""
    kf, kc, w = c(floor_z), c(ceiling_z), c(0.1)
    states[c(0.6) - w:c(12.8) + w, c(0.6) - w:c(4.6) + w, kf:kc + 1] = OCCUPIED
    states[c(0.6):c(12.8), c(0.6):c(4.6), kf + 1:kc] = FREE
    for x in partitions:
        states[c(x):c(x) + w, c(0.6):c(4.6), kf:kc + 1] = OCCUPIED
        states[c(x):c(x) + w, c(2.15):c(3.05), kf + 1:kf + c(2.1)] = FREE


def segmentation(second_storey: bool = False, floor_heights=(0.0, 2.9)) -> RoomSegmentation:
    states = np.full((288, 144, 112 if second_storey else 52), UNKNOWN, np.int8)
    storey(states, 0.0, 2.5, (4.6, 8.7))
    if second_storey:
        storey(states, 2.9, 5.4, ())
    heights = list(floor_heights) if second_storey else [0.0]
    return segment_rooms(VoxelGrid(np.zeros(3), VS, states), NO_OBJECTS, heights)


def place(g: SceneGraph, i: int, xy, floor: int = 0, z: float = 0.0) -> None:
    g.add_node(f"P{i}", Layer.PLACES, "place", [xy[0], xy[1], z], clearance=0.5, floor=floor)


def obj(g: SceneGraph, i: int, label: str, lo, hi) -> None:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    g.add_node(f"O{i}", Layer.OBJECTS, "object", (lo + hi) / 2, label=label,
               bbox={"aabb": [lo.tolist(), hi.tolist()]})


def one_storey_graph() -> SceneGraph:
    """Places and objects in rooms A and B; nothing in room C."""
    g = SceneGraph()
    place(g, 0, (1.5, 1.5))  # A
    place(g, 1, (3.5, 3.5))  # A
    place(g, 2, (6.0, 2.0))  # B
    place(g, 3, (0.55, 2.0))  # on A's outer wall, within 0.5 m of its cells
    place(g, 4, (2.0, 5.4))  # outside, 0.85 m from A's cells: no room
    g.add_edge("P0", "P1", "adjacent")
    g.add_edge("P1", "P2", "adjacent")
    obj(g, 1, "refrigerator", (0.7, 3.7, 0.0), (1.3, 4.3, 1.8))  # A
    obj(g, 2, "oven", (2.7, 4.0, 0.0), (3.3, 4.5, 0.9))  # A
    obj(g, 3, "picture", (8.7, 1.7, 1.2), (8.74, 2.3, 1.8))  # on the wall B shares with C, nearer B
    obj(g, 4, "chair", (5.8, 2.8, 0.0), (6.2, 3.2, 0.9))  # B
    obj(g, 5, "lamp", (1.9, 5.7, 0.0), (2.1, 5.9, 1.5))  # outside, 1.25 m from any room: no parent
    return g


def edges_of(g: SceneGraph, layers) -> set[tuple[str, str, str]]:
    out = set()
    for a, b, d in g.g.edges(data=True):
        if {g.g.nodes[a]["layer"], g.g.nodes[b]["layer"]} & set(layers):
            a, b = sorted((a, b))
            out.add((a, b, d["kind"]))
    return out


@pytest.fixture(scope="module")
def seg1() -> RoomSegmentation:
    seg = segmentation()
    # Rooms A, B, C in order of birth (equal peaks: scan order), doors between neighbours.
    assert [r.index for r in seg.rooms] == [0, 1, 2] and seg.adjacency == [(0, 1), (1, 2)]
    for r, (x0, x1) in zip(seg.rooms, ROOM_X):
        assert x0 < r.peak[0] < x1
    return seg


@pytest.fixture(scope="module")
def seg2() -> RoomSegmentation:
    return segmentation(second_storey=True)


def test_object_floor():
    np.testing.assert_array_equal(object_floor(np.array([0.0, -0.3, -2.0, 2.3, 2.5, 2.95, 10.0]), np.array([0.0, 2.9])),
                                  [0, 0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(object_floor(np.array([1.0]), np.array([])), [0])


def test_add_hierarchy_one_storey(seg1):
    g = one_storey_graph()
    summary = add_hierarchy(g, seg1, np.array([0.0]))
    # Room C holds no place and no object: dropped.
    assert summary == HierarchySummary(rooms=2, floors=1, dropped_rooms=1)
    rooms = g.nodes(Layer.ROOMS)
    assert [r["id"] for r in rooms] == ["R0", "R1"]
    for r, old in zip(rooms, seg1.rooms[:2]):
        assert r["kind"] == "room" and r["layer"] == Layer.ROOMS
        assert r["floor"] == 0
        assert r["polygon"] == old.polygon.tolist()
        assert r["area"] == pytest.approx(old.area) and r["area"] == pytest.approx(16.0, rel=0.02)
        assert r["clearance"] == pytest.approx(2.0)
        assert r["position"] == pytest.approx(old.position.tolist())
        assert (r["label"], r["description"], r["method"], r["direct_label"], r["polled_label"]) == (None,) * 5
        assert (r["votes"], r["invalid"], r["failed"], r["errors"]) == ({}, 0, 0, [])
    assert rooms[0]["persistence"] is None  # never merged (inf is not JSON)
    assert rooms[1]["persistence"] == pytest.approx(1.55)
    assert [r["places"] for r in rooms] == [3, 1]
    assert {p["id"]: p["room"] for p in g.nodes(Layer.PLACES)} == {"P0": "R0", "P1": "R0", "P2": "R1", "P3": "R0",
                                                                    "P4": None}
    # Objects -> rooms; rooms adjacent (the B-C door is gone with C); rooms -> floor -> building.
    assert edges_of(g, {Layer.OBJECTS, Layer.ROOMS, Layer.FLOORS, Layer.BUILDING}) == {
        ("O1", "R0", "parent"), ("O2", "R0", "parent"), ("O3", "R1", "parent"), ("O4", "R1", "parent"),
        ("R0", "R1", "adjacent"), ("F0", "R0", "parent"), ("F0", "R1", "parent"), ("B0", "F0", "parent")}
    assert "R2" not in g.g and g.g.degree("O5") == 0
    # The floor: B's objects' low quartile is 0.3 (the chair at 0, the picture at 1.2), but the
    # robot stood in B on the floor at 0.0, which is lower: both rooms are at 0.0, so is the floor.
    (f0,) = g.nodes(Layer.FLOORS)
    assert (f0["id"], f0["index"], f0["label"], f0["description"], f0["errors"]) == ("F0", 0, "floor 0", None, [])
    assert f0["elevation"] == pytest.approx(0.0)
    xy = np.mean([seg1.rooms[0].position[:2], seg1.rooms[1].position[:2]], axis=0)
    assert f0["position"] == pytest.approx([xy[0], xy[1], 0.0])
    (b0,) = g.nodes(Layer.BUILDING)
    assert (b0["id"], b0["kind"], b0["label"]) == ("B0", "building", "building")
    assert b0["position"] == pytest.approx(f0["position"])
    assert room_objects(g, "R0") == ["oven", "refrigerator"] and room_objects(g, "R1") == ["chair", "picture"]
    # Every edge joins the same or adjacent layers.
    for a, b in g.g.edges:
        assert abs(g.g.nodes[a]["layer"] - g.g.nodes[b]["layer"]) <= 1, (a, b)


def test_a_room_reached_only_by_an_object_is_kept(seg1):
    g = one_storey_graph()
    obj(g, 6, "box", (10.0, 2.0, 0.0), (10.4, 2.4, 0.4))  # in room C
    assert add_hierarchy(g, seg1, np.array([0.0])) == HierarchySummary(rooms=3, floors=1, dropped_rooms=0)
    assert g.g.nodes["R2"]["places"] == 0
    assert ("O6", "R2") in g.g.edges and ("R1", "R2") in g.g.edges


def test_no_places_and_no_objects_gives_no_hierarchy(seg1):
    g = SceneGraph()
    assert add_hierarchy(g, seg1, np.array([0.0])) == HierarchySummary(rooms=0, floors=0, dropped_rooms=3)
    assert g.g.number_of_nodes() == 0


def test_add_hierarchy_two_storeys(seg2):
    assert [(r.floor, r.elevation) for r in seg2.rooms] == [(0, 0.0)] * 3 + [(1, 2.9)]
    g = SceneGraph()
    place(g, 0, (2.0, 2.0))
    place(g, 1, (6.0, 2.0))
    place(g, 2, (6.0, 2.0), floor=1, z=2.9)  # the same (x, y), upstairs
    obj(g, 1, "chair", (1.8, 1.8, 0.0), (2.2, 2.2, 0.9))
    obj(g, 2, "bed", (5.0, 1.0, 2.95), (7.0, 3.0, 3.5))  # upstairs: its floor from its bottom
    summary = add_hierarchy(g, seg2, np.array([0.0, 2.9]))
    assert summary == HierarchySummary(rooms=3, floors=2, dropped_rooms=1)
    assert [(r["id"], r["floor"]) for r in g.nodes(Layer.ROOMS)] == [("R0", 0), ("R1", 0), ("R2", 1)]
    assert g.g.nodes["R2"]["area"] == pytest.approx(12.2 * 4.0)
    assert {p["id"]: p["room"] for p in g.nodes(Layer.PLACES)} == {"P0": "R0", "P1": "R1", "P2": "R2"}
    # Upstairs the robot stood on the floor at 2.9, below the bed's bottom at 2.95.
    assert [(f["id"], f["elevation"]) for f in g.nodes(Layer.FLOORS)] == [("F0", 0.0), ("F1", 2.9)]
    assert edges_of(g, {Layer.OBJECTS, Layer.ROOMS, Layer.FLOORS, Layer.BUILDING}) == {
        ("O1", "R0", "parent"), ("O2", "R2", "parent"), ("R0", "R1", "adjacent"),
        ("F0", "R0", "parent"), ("F0", "R1", "parent"), ("F1", "R2", "parent"),
        ("B0", "F0", "parent"), ("B0", "F1", "parent")}
    for a, b in g.g.edges:
        assert abs(g.g.nodes[a]["layer"] - g.g.nodes[b]["layer"]) <= 1, (a, b)


#: What the oracle LLM knows of each room: its label and description.
TRUTH = {"R0": ("kitchen", "A kitchen."), "R1": ("garage", "A garage.")}


class Wrapped:
    """An LLM of the port that passes every request to `inner`; subclasses intercept `chat`."""

    def __init__(self, inner) -> None:
        self.inner = inner

    @property
    def name(self) -> str:
        return self.inner.name

    def chat(self, request):
        return self.inner.chat(request)


def test_annotate_hierarchy_with_the_oracle(seg1, oracle_llm):
    g = one_storey_graph()
    add_hierarchy(g, seg1, np.array([0.0]))
    annotate_hierarchy(g, oracle_llm(TRUTH))
    r0, r1 = g.g.nodes["R0"], g.g.nodes["R1"]
    # Kitchen is a typical label: five unanimous votes label the room.
    assert (r0["label"], r0["method"], r0["votes"], r0["polled_label"], r0["direct_label"]) == (
        "kitchen", "polling", {"kitchen": 5}, "kitchen", "kitchen")
    assert (r0["description"], r0["invalid"], r0["failed"], r0["errors"]) == (None, 0, 0, [])
    # Garage is not: every vote is invalid, the room gets a description; direct names it.
    assert (r1["label"], r1["votes"], r1["polled_label"], r1["direct_label"]) == (None, {}, None, "garage")
    assert (r1["description"], r1["invalid"], r1["failed"], r1["errors"]) == ("A garage.", 5, 0, [])
    # Both prompt variants ran (the oracle answers both alike), the structure one labels the room.
    assert r0["cues"] == "structure" and r0["by_cues"] == {
        c: {"polled_label": "kitchen", "direct_label": "kitchen", "votes": {"kitchen": 5}, "invalid": 0, "failed": 0,
            "errors": []} for c in ("structure", "objects")}
    f0 = g.g.nodes["F0"]
    assert (f0["description"], f0["errors"]) == ("A floor of the home.", [])


def test_annotate_hierarchy_records_failed_calls(seg1, oracle_llm):
    g = one_storey_graph()
    add_hierarchy(g, seg1, np.array([0.0]))
    annotate_hierarchy(g, oracle_llm({"R0": TRUTH["R0"]}))  # knows nothing of R1: its calls fail
    r0, r1 = g.g.nodes["R0"], g.g.nodes["R1"]
    assert (r0["label"], r0["failed"], r0["errors"]) == ("kitchen", 0, [])
    # Five votes, the description and the direct query all failed, none raised.
    assert (r1["label"], r1["description"], r1["direct_label"], r1["polled_label"]) == (None,) * 4
    assert (r1["failed"], r1["invalid"], r1["votes"]) == (7, 0, {})
    assert r1["errors"] == ["oracle: no ground truth for room 'R1' (1 rooms known)"] * 7
    assert g.g.nodes["F0"]["description"] == "A floor of the home."

    class NoFloors(Wrapped):
        def chat(self, request):
            if "Task: describe the floor." in request.prompt:
                raise LLMError("floor service down")
            return super().chat(request)

    annotate_hierarchy(g, NoFloors(oracle_llm(TRUTH)), RoomAnnotationConfig(method="direct", compare=False))
    r1 = g.g.nodes["R1"]
    assert (r1["label"], r1["method"], r1["direct_label"], r1["polled_label"], r1["failed"]) == (
        "garage", "direct", "garage", None, 0)
    f0 = g.g.nodes["F0"]
    assert (f0["description"], f0["errors"]) == (None, ["floor service down"])


def test_floor_prompt_lists_room_labels(seg1, oracle_llm):
    g = one_storey_graph()
    add_hierarchy(g, seg1, np.array([0.0]))
    asked = []

    class Recording(Wrapped):
        def chat(self, request):
            asked.append(request)
            return super().chat(request)

    annotate_hierarchy(g, Recording(oracle_llm(TRUTH)))
    (floor,) = [r for r in asked if r.template == "floor_annotate@1"]
    assert "Floor: F0\n" in floor.prompt
    assert "The floor has these rooms: 1 kitchen, 1 unlabeled room." in floor.prompt


def test_graph_round_trips(seg1, oracle_llm, tmp_path):
    g = one_storey_graph()
    add_hierarchy(g, seg1, np.array([0.0]))
    annotate_hierarchy(g, oracle_llm(TRUTH))
    path = tmp_path / "graph.json"
    g.write(path)
    back = SceneGraph.read(path)
    assert back.g.number_of_nodes() == g.g.number_of_nodes() == 14  # 5 places, 5 objects, 2 rooms, F0, B0
    assert back.g.number_of_edges() == g.g.number_of_edges() == 10
    assert set(back.g.nodes) == set(g.g.nodes)
    assert edges_of(back, set(Layer)) == edges_of(g, set(Layer))
    assert back.to_json() == g.to_json()
    doc = nx.node_link_data(back.g, edges="edges")
    assert len(doc["nodes"]) == 14 and len(doc["edges"]) == 10
    r0 = back.g.nodes["R0"]
    assert (r0["label"], r0["floor"], r0["persistence"]) == ("kitchen", 0, None)
    np.testing.assert_allclose(r0["polygon"], seg1.rooms[0].polygon)
    assert back.g.nodes["P4"]["room"] is None and back.g.nodes["P3"]["room"] == "R0"
    assert [r["id"] for r in back.nodes(Layer.ROOMS)] == ["R0", "R1"]
    # Byte-stable: writing what was read gives the same file.
    back.write(tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()


def test_unsorted_floor_heights():
    seg = segmentation(second_storey=True, floor_heights=(2.9, 0.0))
    assert [(r.floor, r.elevation) for r in seg.rooms] == [(0, 2.9)] + [(1, 0.0)] * 3
    g = SceneGraph()
    place(g, 0, (2.0, 2.0), floor=1)
    place(g, 1, (6.0, 2.0), floor=1)
    place(g, 2, (6.0, 2.0), floor=0, z=2.9)
    obj(g, 1, "bed", (5.0, 1.0, 0.05), (7.0, 3.0, 0.6))  # downstairs, in room B
    summary = add_hierarchy(g, seg, np.array([2.9, 0.0]))
    rooms = {r["id"]: r for r in g.nodes(Layer.ROOMS)}
    assert [r["area"] for r in rooms.values()] == pytest.approx([12.2 * 4, 16.045, 16.09])  # R0 upstairs
    assert ("O1", "R2") in g.g.edges  # the room of B
    assert summary.floors == 2


def test_a_wall_mounted_object_does_not_make_a_floor(seg1):
    g = SceneGraph()
    place(g, 0, (2.0, 2.0))
    place(g, 1, (6.0, 2.0))
    obj(g, 1, "chair", (1.8, 1.8, 0.0), (2.2, 2.2, 0.9))
    obj(g, 2, "picture", (8.6, 1.7, 1.3), (8.69, 2.3, 1.9))  # B's only object, on its wall
    summary = add_hierarchy(g, seg1, np.array([0.0]))
    assert [r["floor"] for r in g.nodes(Layer.ROOMS)] == [0, 0]
    assert summary.floors == 1


def test_an_open_plan_room_is_two_rooms_by_its_objects():
    # One 12.2 x 4 m space without partitions: a kitchen at its west end, a sitting area at its east end.
    states = np.full((288, 144, 52), UNKNOWN, np.int8)
    storey(states, 0.0, 2.5, ())
    g = SceneGraph()
    place(g, 0, (2.0, 2.5))
    place(g, 1, (10.0, 2.5))
    obj(g, 1, "refrigerator", (0.7, 3.7, 0.0), (1.3, 4.3, 1.8))
    obj(g, 2, "oven", (2.7, 4.0, 0.0), (3.3, 4.5, 0.9))
    obj(g, 3, "couch", (10.0, 0.7, 0.0), (12.0, 1.6, 0.8))
    obj(g, 4, "coffee table", (10.5, 2.0, 0.0), (11.5, 2.6, 0.45))
    obj(g, 5, "chair", (6.0, 2.0, 0.0), (6.4, 2.4, 0.9))  # says nothing; west of the cut midway (x = 6.65)
    # Without the split (or to the filtration alone) it is one room.
    seg = segment_rooms(VoxelGrid(np.zeros(3), VS, states), NO_OBJECTS, [0.0], RoomsConfig(split_open_plan=False))
    g1 = SceneGraph()
    g1.g = g.g.copy()
    assert len(seg.rooms) == 1 and add_hierarchy(g1, seg, np.array([0.0])).rooms == 1
    g2 = SceneGraph()
    g2.g = g.g.copy()
    seg = segment_rooms(VoxelGrid(np.zeros(3), VS, states), NO_OBJECTS, [0.0])
    assert len(seg.rooms) == 1
    assert add_hierarchy(g2, seg, np.array([0.0])) == HierarchySummary(rooms=2, floors=1, dropped_rooms=0)
    assert edges_of(g2, {Layer.OBJECTS}) == {("O1", "R0", "parent"), ("O2", "R0", "parent"), ("O5", "R0", "parent"),
                                            ("O3", "R1", "parent"), ("O4", "R1", "parent")}
    assert ("R0", "R1", "adjacent") in edges_of(g2, {Layer.ROOMS})
    assert {p["id"]: p["room"] for p in g2.nodes(Layer.PLACES)} == {"P0": "R0", "P1": "R1"}
    assert sum(r["area"] for r in g2.nodes(Layer.ROOMS)) == pytest.approx(12.2 * 4.0)
