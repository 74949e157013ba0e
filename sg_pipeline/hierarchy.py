"""Layers 3 to 5 in the scene graph: rooms with their places and objects, floors, the building,
and their annotation through the LLM port.

`add_hierarchy` puts the room segmentation into a `SceneGraph` that holds places and objects,
first splitting open-plan rooms by the functions of their objects (`sg_pipeline.rooms.split_by_function`):
each place gets the ``room`` of its cell (places are layer 1 and rooms layer 3, which no edge may
join), each object a ``parent`` edge to the room of its centre on its floor, rooms ``adjacent``
edges, floors ``parent`` edges to their rooms and the building to its floors. `annotate_hierarchy`
then labels rooms (polling or direct, `sg_pipeline.room_classification`, from their objects and,
with the structure prompt, the cues `sg_pipeline.room_structure` reads from the graph) and
describes floors.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sg_pipeline.floors import FloorsConfig, cluster_floors, describe_floors, room_height
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.llm.port import LLM
from sg_pipeline.room_classification import RoomAnnotationConfig, RoomLabel, RoomQuery, annotate_rooms
from sg_pipeline.room_structure import room_structures
from sg_pipeline.rooms import RoomSegmentation, split_by_function
from sg_pipeline.stairs import Flight, StairsConfig, flight_rooms

#: Metres an object's bottom may lie below a floor's elevation and still stand on that floor
#: (the floor estimate and the lowest fused points each blur by a few centimetres).
_FLOOR_TOLERANCE_M = 0.5
#: Metres from a cell with a room within which an object on a wall still takes that room.
_OBJECT_REACH_M = 1.0


@dataclass(frozen=True)
class HierarchySummary:
    rooms: int
    floors: int
    dropped_rooms: int


def object_floor(bottom_z: np.ndarray, floor_heights: np.ndarray) -> np.ndarray:
    """(k,) index into `floor_heights` (in its order) of the floor each object stands on: the
    highest floor at most `_FLOOR_TOLERANCE_M` above the object's (k,) bottom z in metres."""
    heights = np.asarray(floor_heights, np.float64).reshape(-1)
    order = np.argsort(heights, kind="stable")
    f = np.searchsorted(heights[order], np.asarray(bottom_z, np.float64) + _FLOOR_TOLERANCE_M, side="right") - 1
    return order[np.clip(f, 0, max(len(heights) - 1, 0))] if len(heights) else np.zeros(len(f), np.int64)


def add_hierarchy(graph: SceneGraph, seg: RoomSegmentation, floor_heights: np.ndarray,
                  floors_config: FloorsConfig = FloorsConfig(), flights: Sequence[Flight] = (),
                  stairs_config: StairsConfig = StairsConfig()) -> HierarchySummary:
    """Add rooms, floors and the building to a graph of places and objects, in place; a room
    holding one of `flights` (`sg_pipeline.stairs`) gets ``stairs`` True."""
    places = graph.nodes(Layer.PLACES)
    objects = graph.nodes(Layer.OBJECTS)
    o_bottom = np.array([o["bbox"]["aabb"][0][2] if "bbox" in o else o["position"][2] for o in objects])
    o_floor = object_floor(o_bottom, floor_heights)
    o_xy = np.array([o["position"][:2] for o in objects]).reshape(-1, 2)
    # Open plan: one space to the geometry, two rooms to what stands in it (`split_by_function`).
    seg = split_by_function(seg, o_xy, o_floor, [o.get("label") or "" for o in objects], _OBJECT_REACH_M)
    o_room = seg.room_at(o_xy, o_floor, max_distance=_OBJECT_REACH_M)
    p_xy = np.array([p["position"][:2] for p in places]).reshape(-1, 2)
    p_room = seg.room_at(p_xy, np.array([p.get("floor", 0) for p in places], np.int64), max_distance=0.5)
    # A room holds a place or an object, or it is free space the robot neither reached nor saw
    # anything in (the far side of a stairwell): no room.
    used = sorted(set(p_room[p_room >= 0].tolist()) | set(o_room[o_room >= 0].tolist()))
    new_id = {old: i for i, old in enumerate(used)}
    with_stairs = flight_rooms(seg, flights, stairs_config.reach, among=used)
    heights = []
    for old in used:
        r = seg.rooms[old]
        # The floor lies under everything in the room: the objects' low quantile, or, where the
        # robot stood in the room, the floor found under its cameras if that is lower (a room
        # holding only a picture on the wall must not float up to a storey of its own).
        h = room_height(o_bottom[o_room == old], r.elevation, floors_config)
        heights.append(min(h, r.elevation) if (p_room == old).any() else h)
    floors = cluster_floors(heights, floors_config)
    floor_of = {k: f.index for f in floors for k in f.rooms}
    for i, old in enumerate(used):
        r = seg.rooms[old]
        graph.add_node(SceneGraph.node_id(Layer.ROOMS, i), Layer.ROOMS, "room", r.position, floor=floor_of[i],
                       polygon=np.asarray(r.polygon).tolist(), area=r.area, clearance=r.clearance,
                       persistence=None if not np.isfinite(r.persistence) else r.persistence,
                       places=int((p_room == old).sum()), stairs=old in with_stairs, label=None, votes={},
                       description=None, method=None, cues=None, by_cues={}, direct_label=None, polled_label=None,
                       invalid=0, failed=0, errors=[])
    for p, old in zip(places, p_room):
        graph.g.nodes[p["id"]]["room"] = SceneGraph.node_id(Layer.ROOMS, new_id[old]) if old in new_id else None
    for o, old in zip(objects, o_room):
        if old in new_id:
            graph.add_edge(o["id"], SceneGraph.node_id(Layer.ROOMS, new_id[old]), "parent")
    for a, b in seg.adjacency:
        if a in new_id and b in new_id:
            graph.add_edge(SceneGraph.node_id(Layer.ROOMS, new_id[a]), SceneGraph.node_id(Layer.ROOMS, new_id[b]),
                           "adjacent", contact=seg.contact.get((a, b)))
    building = SceneGraph.node_id(Layer.BUILDING, 0)
    floor_pos = []
    for f in floors:
        xy = np.mean([seg.rooms[used[k]].position[:2] for k in f.rooms], axis=0)
        floor_pos.append([xy[0], xy[1], f.elevation])
        fid = SceneGraph.node_id(Layer.FLOORS, f.index)
        graph.add_node(fid, Layer.FLOORS, "floor", floor_pos[-1], index=f.index, elevation=f.elevation,
                       label=f"floor {f.index}", description=None, errors=[])
        for k in f.rooms:
            graph.add_edge(SceneGraph.node_id(Layer.ROOMS, k), fid, "parent")
    if floors:
        graph.add_node(building, Layer.BUILDING, "building", np.mean(floor_pos, axis=0), label="building",
                       description=None)
        for f in floors:
            graph.add_edge(SceneGraph.node_id(Layer.FLOORS, f.index), building, "parent")
    return HierarchySummary(len(used), len(floors), len(seg.rooms) - len(used))


def room_objects(graph: SceneGraph, room_id: str) -> list[str]:
    """Labels of the objects whose parent is `room_id`, sorted."""
    g = graph.g
    return sorted(g.nodes[n]["label"] for n in g.neighbors(room_id)
                  if g.nodes[n]["layer"] == Layer.OBJECTS and g.edges[n, room_id]["kind"] == "parent")


def _cue_fields(polled: RoomLabel | None, direct: RoomLabel | None) -> dict:
    """A room node's fields of one prompt variant's polling and direct outcomes."""
    asked = [x for x in (polled, direct) if x is not None]
    return {"polled_label": polled.label if polled is not None else None,
            "direct_label": direct.label if direct is not None else None,
            "votes": dict(polled.votes) if polled is not None else {},
            "invalid": sum(x.invalid for x in asked), "failed": sum(x.failed for x in asked),
            "errors": [e for x in asked for e in x.errors]}


def annotate_hierarchy(graph: SceneGraph, llm: LLM, config: RoomAnnotationConfig = RoomAnnotationConfig(), *,
                       progress: Callable[[int], None] | None = None) -> None:
    """Label rooms and describe unlabeled rooms and floors through `llm`, in place. Failed calls
    are recorded on the node (``failed``, ``errors``), never raised."""
    rooms = graph.nodes(Layer.ROOMS)
    structure = room_structures(graph)
    queries = [RoomQuery(r["id"], tuple(room_objects(graph, r["id"])), structure[r["id"]]) for r in rooms]
    for r, a in zip(rooms, annotate_rooms(llm, queries, config, progress=progress)):
        polled, direct = a.polled, a.direct
        graph.g.nodes[r["id"]].update(
            label=a.label, method=config.method, cues=a.cues, votes=dict(a.result.votes),
            description=polled.description if polled is not None else None,
            polled_label=polled.label if polled is not None else None,
            direct_label=direct.label if direct is not None else None,
            by_cues={c: _cue_fields(x.polled, x.direct) for c, x in a.by_cues.items()},
            **{k: v for k, v in _cue_fields(polled, direct).items() if k in ("invalid", "failed", "errors")})
    floors = graph.nodes(Layer.FLOORS)
    g = graph.g
    listing = []
    for f in floors:
        names = []
        for n in sorted(g.neighbors(f["id"])):
            d = g.nodes[n]
            if d["layer"] == Layer.ROOMS:
                names.append((d["label"] or "unlabeled room").replace("_", " "))
        listing.append((f["id"], names))
    pc = config.polling
    for f, (text, err) in zip(floors, describe_floors(llm, listing, temperature=pc.temperature, seed=pc.seed,
                                                      concurrency=pc.concurrency)):
        g.nodes[f["id"]].update(description=text, errors=[err] if err else [])
