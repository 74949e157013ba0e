"""One search result against its query: success, rank, hierarchy levels, and why it failed.

Answers are node ids of the graph searched; a `Resolver` maps them to ground-truth ids: the
identity on a ground-truth graph, the scorer's one-to-one object matching and room overlap on a
built graph (`simharness.evaluation.scoring`), so perception errors and reasoning errors part ways.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.search import SearchResult
from simharness.evaluation.gt_graph import room_adjacency
from simharness.evaluation.queries.generate import Query, is_path

#: Query types whose answer is an object.
OBJECT_TYPES = ("object", "attribute", "affordance", "relation", "hierarchical")
#: Why an answer that was given is wrong (beside the search failures of `sg_pipeline.search.FAILURES`).
WRONG = ("wrong_node", "said_none", "missed_none", "wrong_count", "invalid_path")


@dataclass(frozen=True)
class Resolver:
    """Nodes of a searched graph as ground-truth ids.

    Attributes
    ----------
    objects : dict
        Graph object id -> scene object id (matched objects only).
    rooms : dict
        Graph room id -> scene room id (None: it stands for no true room).
    object_rooms : dict
        Graph object id -> scene room id of the object, or of its parent room where it matches no
        object (for the room level of an answer).
    """

    objects: dict[str, str] = field(default_factory=dict)
    rooms: dict[str, str | None] = field(default_factory=dict)
    object_rooms: dict[str, str | None] = field(default_factory=dict)

    @classmethod
    def identity(cls, doc: dict) -> Resolver:
        return cls({o["id"]: o["id"] for o in doc["objects"]}, {r["id"]: r["id"] for r in doc["rooms"]},
                   {o["id"]: o["room"] for o in doc["objects"]})

    @classmethod
    def matched(cls, scene, graph: SceneGraph) -> Resolver:
        """Through the scorer: object matching (all objects, seen or not) and room overlap."""
        from simharness.evaluation.scoring import ScoreConfig, match_objects, room_overlap

        m = match_objects(scene, graph, None, ScoreConfig())
        objects = {m.nodes[i]["id"]: m.gt[j].id for i, j in m.pairs}
        rooms = room_overlap(scene, graph).best_gt() if graph.nodes(Layer.ROOMS) else {}
        g = graph.g
        gt_room = {o.id: o.room for o in scene.objects}
        object_rooms = {}
        for n in graph.nodes(Layer.OBJECTS):
            parent = next((r for r in g.neighbors(n["id"]) if g.nodes[r]["layer"] == Layer.ROOMS), None)
            object_rooms[n["id"]] = gt_room[objects[n["id"]]] if n["id"] in objects else rooms.get(parent)
        return cls(objects, rooms, object_rooms)


class Truth:
    """What scoring needs of a scene.json document: rooms' floors and the doors between rooms."""

    def __init__(self, doc: dict) -> None:
        self.room_floor = {r["id"]: r["floor"] for r in doc["rooms"]}
        self.object_room = {o["id"]: o["room"] for o in doc["objects"]}
        self.adjacency = room_adjacency(doc)


def _collapse(path: Sequence[str | None]) -> list[str | None]:
    out: list[str | None] = []
    for r in path:
        if not out or out[-1] != r:
            out.append(r)
    return out


def score_result(query: Query, result: SearchResult, resolver: Resolver, truth: Truth) -> dict:
    """The outcome of one search (a row of results.json)."""
    row = {"query": query.id, "type": query.type, "success": False, "reason": result.reason, "rank": None,
           "levels": None, "calls": result.calls, "prompt_tokens": result.prompt_tokens,
           "completion_tokens": result.completion_tokens, "expanded": result.expanded,
           "answer": result.signature(), "failure": result.failure}
    if result.failure:
        return row
    t = query.type
    if t == "plan":
        mapped = _collapse([resolver.rooms.get(r) for r in result.path])
        ok = None not in mapped and is_path(truth.adjacency, mapped, query.start, query.goal)
        row.update(success=ok, reason=None if ok else "invalid_path")
        return row
    if t == "count":
        ok = result.count == query.count
        row.update(success=ok, reason=None if ok else "wrong_count")
        return row
    if t == "none":
        ok = not result.nodes
        row.update(success=ok, reason=None if ok else "missed_none")
        return row
    if not result.nodes:
        row["reason"] = "said_none"
        return row
    rank = next((i + 1 for i, n in enumerate(result.nodes) if _right(query, n, resolver)), None)
    row.update(success=rank == 1, rank=rank, reason=None if rank == 1 else "wrong_node")
    if t in OBJECT_TYPES or (t == "task" and result.nodes[0] in resolver.object_rooms):
        first = result.nodes[0]
        gt_obj = resolver.objects.get(first)
        room = resolver.object_rooms.get(first)
        floors = {truth.room_floor[truth.object_room[o]] for o in query.objects}
        row["levels"] = {"floor": room is not None and truth.room_floor.get(room) in floors,
                         "room": room in query.rooms, "object": gt_obj in query.objects}
    return row


def _right(query: Query, node: str, resolver: Resolver) -> bool:
    if query.type == "room":
        return resolver.rooms.get(node) in query.rooms
    if query.type == "task" and node in resolver.rooms:
        return resolver.rooms[node] in query.rooms
    return resolver.objects.get(node) in query.objects
