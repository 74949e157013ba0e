"""Tests of `sg_pipeline.stairs` and `sg_pipeline.room_structure`: what the map says of a room beyond
its objects (its size and shape, its doors and openings, stairs, floor and neighbours).

The map is a hand-built occupancy grid (0.05 m voxels) of three 4 x 4 m rooms in a row, A, B and C,
with 0.1 m walls and a 0.9 m door between each two; room C holds a flight of stairs along its far
wall (steps of 0.18 m every 0.25 m, free space above each tread, as a depth camera sees them).
"""

from __future__ import annotations

import numpy as np
import pytest

from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.hierarchy import add_hierarchy
from sg_pipeline.mesh_layer import FREE, OCCUPIED, UNKNOWN, VoxelGrid
from sg_pipeline.room_structure import RoomStructure, equivalent_rectangle, room_structures, structure_text
from sg_pipeline.rooms import segment_rooms
from sg_pipeline.stairs import StairsConfig, find_stairs, flight_rooms

VS = 0.05
NO_OBJECTS = np.zeros((0, 3), np.int64)


def c(m: float) -> int:
    return round(m / VS)


def grid(step: float = 0.18) -> np.ndarray:
    """The three rooms (interior [0.6, 12.8) x [0.6, 4.6), floor at z 0, ceiling at 2.5) and a
    flight of `step`-high treads at x [9.5, 12.0), y [3.6, 4.6) in room C."""
    states = np.full((288, 144, 52), UNKNOWN, np.int8)
    w = c(0.1)
    states[c(0.6) - w:c(12.8) + w, c(0.6) - w:c(4.6) + w, 0:c(2.5) + 1] = OCCUPIED
    states[c(0.6):c(12.8), c(0.6):c(4.6), 1:c(2.5)] = FREE
    for x in (4.6, 8.7):
        states[c(x):c(x) + w, c(0.6):c(4.6), :c(2.5) + 1] = OCCUPIED
        states[c(x):c(x) + w, c(2.15):c(3.05), 1:c(2.1)] = FREE
    for i in range(10):
        top = c((i + 1) * step)
        states[c(9.5 + 0.25 * i):c(9.75 + 0.25 * i), c(3.6):c(4.6), 1:top] = OCCUPIED
    return states


def built_graph(states: np.ndarray) -> tuple[SceneGraph, list]:
    free = VoxelGrid(np.zeros(3), VS, states)
    seg = segment_rooms(free, NO_OBJECTS, [0.0])
    flights = find_stairs(free, NO_OBJECTS, [0.0])
    g = SceneGraph()
    for i, (x, y) in enumerate([(2.0, 2.0), (6.0, 2.0), (10.0, 2.0)]):
        g.add_node(f"P{i}", Layer.PLACES, "place", [x, y, 0.0], clearance=0.5, floor=0)
    for i, (label, x) in enumerate([("toilet", 1.0), ("bed", 6.0)]):
        lo, hi = np.array([x - 0.2, 1.0, 0.0]), np.array([x + 0.2, 1.4, 0.5])
        g.add_node(f"O{i}", Layer.OBJECTS, "object", (lo + hi) / 2, label=label,
                   bbox={"aabb": [lo.tolist(), hi.tolist()]})
    add_hierarchy(g, seg, np.array([0.0]), flights=flights)
    return g, flights


def test_a_flight_of_stairs_is_found_in_the_map_and_given_to_its_room():
    g, flights = built_graph(grid())
    assert len(flights) == 1 and flights[0].floor == 0
    lo, hi = flights[0].rise
    assert 0.15 < lo < 0.5 and 1.3 < hi < 1.7  # the treads' 10th and 90th percentile over the floor
    assert 9.4 < flights[0].xy[:, 0].min() and flights[0].xy[:, 0].max() < 12.0
    assert {r["id"]: r["stairs"] for r in g.nodes(Layer.ROOMS)} == {"R0": False, "R1": False, "R2": True}


def test_one_height_is_no_flight():
    # A low platform (every tread at 0.18 m: a sill, a piece of furniture no label claimed) is no
    # flight of stairs: the check fails on it.
    states = grid()
    states[c(9.5):c(12.0), c(3.6):c(4.6), 1:c(2.5)] = FREE
    states[c(9.5):c(12.0), c(3.6):c(4.6), 1:c(0.18)] = OCCUPIED
    g, flights = built_graph(states)
    assert flights == [] and not any(r["stairs"] for r in g.nodes(Layer.ROOMS))
    # ... and a flight smaller than min_area is a speck.
    assert find_stairs(VoxelGrid(np.zeros(3), VS, grid()), NO_OBJECTS, [0.0], StairsConfig(min_area=5.0)) == []


def test_the_built_graphs_structure_cues():
    g, _ = built_graph(grid())
    s = room_structures(g)
    # Rooms A and C have one door each, B two; each door about 0.9 m of contact.
    assert [(k, v.doors, v.openings) for k, v in sorted(s.items())] == [("R0", 1, 0), ("R1", 2, 0), ("R2", 1, 0)]
    contacts = [d["contact"] for _, _, d in g.g.edges(data=True) if d["kind"] == "adjacent"]
    assert len(contacts) == 2 and all(0.8 <= x <= 1.2 for x in contacts)
    a = s["R0"]
    # 4 x 4 m and the half of the doorway its cells take: square, a little ragged.
    assert a.area == pytest.approx(16.4, abs=0.3) and 1.0 <= a.elongation < 1.3 and a.width > 3.5
    assert a.floor == 0 and a.floors == 1 and a.stairs is False
    assert s["R1"].neighbours == ((), ("toilet",)) and s["R2"].stairs is True


def test_equivalent_rectangle_keeps_an_l_shaped_corridor_long_and_narrow():
    assert equivalent_rectangle([(0, 0), (6, 0), (6, 1.2), (0, 1.2)]) == pytest.approx((6.0, 1.2))
    # An L of two 1.2 m wide arms, 5 m and 4 m long: a 2 x 2 box would call it square.
    length, width = equivalent_rectangle([(0, 0), (5, 0), (5, 1.2), (1.2, 1.2), (1.2, 4), (0, 4)])
    assert width == pytest.approx(1.2, abs=0.05) and length == pytest.approx(7.8, abs=0.1)
    assert equivalent_rectangle([(np.cos(t), np.sin(t)) for t in np.linspace(0, 2 * np.pi, 64, endpoint=False)]) \
        == pytest.approx((np.sqrt(np.pi), np.sqrt(np.pi)), abs=0.01)


def test_ground_truth_passages_by_kind_and_the_prompt_text():
    g = SceneGraph()
    for i, poly in enumerate([[(0, 0), (4, 0), (4, 4), (0, 4)], [(4, 0), (10, 0), (10, 1.2), (4, 1.2)],
                              [(4, 1.2), (10, 1.2), (10, 6), (4, 6)]]):
        g.add_node(f"R{i}", Layer.ROOMS, "room", [0, 0, 0], floor=1, polygon=poly, stairs=i == 0)
    g.add_node("F0", Layer.FLOORS, "floor", [0, 0, 0])
    g.add_node("F1", Layer.FLOORS, "floor", [0, 0, 2.9])
    g.add_edge("R0", "R1", "adjacent", kinds=["door"])
    g.add_edge("R1", "R2", "adjacent", kinds=["opening"])
    g.add_edge("R0", "R2", "adjacent", kinds=["stairs"])  # a flight to another floor is no door
    s = room_structures(g)
    assert (s["R1"].doors, s["R1"].openings, s["R0"].doors, s["R2"].openings) == (1, 1, 1, 1)
    assert s["R1"].elongation == pytest.approx(5.0) and s["R0"].stairs is True and s["R0"].floors == 2
    assert structure_text(s["R1"]).splitlines() == [
        "Floor area: 7.2 square metres.",
        "Shape: about 6.0 m long and 1.2 m wide (elongation 5.0).",
        "Doors to other rooms: 1; open-plan openings to other rooms: 1.",
        "Stairs in the room: none seen.",
        "Floor: floor 1 above the ground floor, of 2 floors.",
        "Next to: a room with no objects seen (2 such rooms)."]
    unknown = RoomStructure(3.0, 2.0, 1.5, 0, 0, None, 0, 1, (tuple(f"o{i}" for i in range(8)),))
    text = structure_text(unknown)
    assert "Stairs in the room: unknown." in text and "the only floor of the home" in text
    assert "Next to: a room with o0, o1, o2, o3, o4, o5 and 2 more." in text


def test_flight_rooms_skips_the_void_over_a_stairwell():
    free = VoxelGrid(np.zeros(3), VS, grid())
    seg = segment_rooms(free, NO_OBJECTS, [0.0])
    flights = find_stairs(free, NO_OBJECTS, [0.0])
    assert flight_rooms(seg, flights) == {2}
    assert flight_rooms(seg, flights, among=[0, 1]) == set()  # C not a room: B is beyond reach
    assert flight_rooms(seg, flights, reach=5.0, among=[0, 1]) == {1}
