"""Which predicted node stands for which true one: the matching that scoring, the reports, the query
study and the oracle LLM share.

Objects: a node matches a ground-truth object of its class within `ScoreConfig.match_radius` of the
object's centre, one to one, nearest first (`match_objects`). Floors: one to one by elevation within
`ScoreConfig.floor_tolerance` (`match_floors`). Rooms: on a grid of `ScoreConfig.room_cell` metres
over each floor, a true room is the cells inside its polygon and a predicted room the cells inside
its ``polygon`` (or, for graphs without polygons, within the clearance of its places); stair
flights and stairwell openings belong to neither; each predicted room stands for the true room it
overlaps most (`room_overlap`, `RoomOverlap.best_gt`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment

from scenes.model import Scene
from sg_pipeline.graph import Layer, SceneGraph
from simharness.evaluation.score_config import ScoreConfig


@dataclass
class ObjectMatch:
    """Predicted object nodes against the ground-truth objects they are scored against."""

    gt: list  # scenes.model.SceneObject
    nodes: list[dict]
    dist: np.ndarray  # (nodes, gt) metres between centres
    same: np.ndarray  # (nodes, gt) bool, same class
    pairs: list[tuple[int, int]]  # (node index, gt index), one to one


def match_objects(scene: Scene, graph: SceneGraph, seen: set[int] | None, config: ScoreConfig) -> ObjectMatch:
    gt = [o for o in scene.objects if seen is None or o.instance_id in seen]
    nodes = graph.nodes(Layer.OBJECTS)
    gt_pos = np.array([o.T_world_object[:3, 3] for o in gt]).reshape(-1, 3)
    pr_pos = np.array([n["position"] for n in nodes]).reshape(-1, 3)
    dist = np.linalg.norm(pr_pos[:, None, :] - gt_pos[None, :, :], axis=-1) if len(gt) and len(nodes) else \
        np.zeros((len(nodes), len(gt)))
    same = np.array([[n["label"] == o.category for o in gt] for n in nodes], dtype=bool).reshape(len(nodes), len(gt))
    ok = (dist <= config.match_radius) & same
    pairs = []
    if len(nodes) and len(gt):
        rows, cols = linear_sum_assignment(np.where(ok, dist, 1e6))
        pairs = [(int(r), int(c)) for r, c in zip(rows, cols) if ok[r, c]]
    return ObjectMatch(gt, nodes, dist, same, pairs)


def match_floors(scene: Scene, graph: SceneGraph, config: ScoreConfig) -> dict[str, str]:
    """Predicted floor id -> true floor id, one to one by elevation within `floor_tolerance`.

    Without floor nodes, the graph's ``floor_heights`` (the places' floors) stand in, as ``F<i>``.
    """
    pred = [(f["id"], float(f.get("elevation", f["position"][2]))) for f in graph.nodes(Layer.FLOORS)]
    if not pred:
        pred = [(f"F{i}", float(h)) for i, h in enumerate(graph.g.graph.get("floor_heights", []))]
    if not pred or not scene.floors:
        return {}
    cost = np.abs(np.array([h for _, h in pred])[:, None] - np.array([f.elevation for f in scene.floors])[None, :])
    rows, cols = linear_sum_assignment(cost)
    return {pred[r][0]: scene.floors[c].id for r, c in zip(rows, cols) if cost[r, c] <= config.floor_tolerance}


@dataclass
class RoomOverlap:
    """Predicted rooms against true rooms on the scoring grid.

    Attributes
    ----------
    gt : list of scenes.model.Room
    pred : list of dict
        Room nodes of the graph.
    overlap : (len(gt), len(pred)) int64
        Shared cells.
    gt_cells, pred_cells : (len(gt),), (len(pred),) int64
        Cells of each room.
    """

    gt: list
    pred: list[dict]
    overlap: np.ndarray
    gt_cells: np.ndarray
    pred_cells: np.ndarray

    def best_gt(self) -> dict[str, str | None]:
        """Predicted room id -> id of the true room it overlaps most (None: none)."""
        out = {}
        for j, r in enumerate(self.pred):
            col = self.overlap[:, j] if len(self.gt) else np.zeros(0)
            out[r["id"]] = self.gt[int(np.argmax(col))].id if len(col) and col.max() > 0 else None
        return out


def room_overlap(scene: Scene, graph: SceneGraph, config: ScoreConfig = ScoreConfig()) -> RoomOverlap:
    """Cell overlaps of every predicted room with every true room on the same floor."""
    floor_map = match_floors(scene, graph, config)
    pred = graph.nodes(Layer.ROOMS)
    pred_floor = [room_floor(graph, r, floor_map) for r in pred]
    gt = list(scene.rooms)
    overlap = np.zeros((len(gt), len(pred)), np.int64)
    gt_cells = np.zeros(len(gt), np.int64)
    pred_cells = np.zeros(len(pred), np.int64)
    places = graph.nodes(Layer.PLACES)
    for floor in scene.floors:
        g_idx = [i for i, r in enumerate(gt) if r.floor == floor.id]
        p_idx = [j for j, f in enumerate(pred_floor) if f == floor.id]
        if not g_idx:
            continue
        xmin, ymin, xmax, ymax = shapely.union_all([shapely.Polygon(gt[i].polygon) for i in g_idx]).bounds
        pad = 2.0  # predicted rooms may spill past the true ones: they count against precision
        xs = np.arange(xmin - pad, xmax + pad, config.room_cell) + config.room_cell / 2
        ys = np.arange(ymin - pad, ymax + pad, config.room_cell) + config.room_cell / 2
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        X, Y = X.ravel(), Y.ravel()
        # Stair flights rising from this floor are structure, and the stairwell opening above one is
        # a hole in this floor: neither is room, on either side.
        flight = np.zeros(len(X), bool)
        for st in scene.stairs:
            lo, hi = np.asarray(st.aabb[0]), np.asarray(st.aabb[1])
            if lo[2] <= floor.elevation + 0.5 <= hi[2]:
                flight |= (X >= lo[0]) & (X <= hi[0]) & (Y >= lo[1]) & (Y <= hi[1])
            if scene.room(st.rooms[1]).floor == floor.id:
                (ox0, oy0), (ox1, oy1) = st.opening
                flight |= (X >= ox0) & (X <= ox1) & (Y >= oy0) & (Y <= oy1)
        g_masks = np.array([shapely.contains_xy(shapely.Polygon(gt[i].polygon), X, Y) & ~flight for i in g_idx])
        gt_cells[g_idx] = g_masks.sum(axis=1)
        if not p_idx:
            continue
        p_masks = np.array([_pred_room_mask(pred[j], places, X, Y) & ~flight for j in p_idx])
        pred_cells[p_idx] = p_masks.sum(axis=1)
        overlap[np.ix_(g_idx, p_idx)] = g_masks.astype(np.int64) @ p_masks.T.astype(np.int64)
    return RoomOverlap(gt, pred, overlap, gt_cells, pred_cells)


def room_floor(graph: SceneGraph, room: dict, floor_map: dict[str, str]) -> str | None:
    """The true floor a predicted room's floor stands for (`floor_map`: `match_floors`)."""
    parents = [n for n in graph.g.neighbors(room["id"]) if graph.g.nodes[n]["layer"] == Layer.FLOORS]
    if parents:
        return floor_map.get(parents[0])
    return floor_map.get(f"F{room.get('floor', 0)}")


def _pred_room_mask(room: dict, places: list[dict], X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    poly = room.get("polygon")
    if poly and len(poly) >= 3:
        return shapely.contains_xy(shapely.Polygon(poly), X, Y)
    # A graph without room polygons: the discs of clearance around the room's places.
    mask = np.zeros(len(X), bool)
    for p in places:
        if p.get("room") == room["id"]:
            x, y, _ = p["position"]
            mask |= (X - x) ** 2 + (Y - y) ** 2 <= p.get("clearance", 0.5) ** 2
    return mask
