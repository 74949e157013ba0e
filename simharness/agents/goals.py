"""Targets on the agent's own map: where a graph node is, and where to stop so that it is in view.

An object node gives its box (``bbox.aabb``), a room node its polygon; each is placed on the
map's floor under it. For an object the agent stops within reach of the box's footprint at a spot
from which its camera sees the box: it knows its camera's intrinsics and mount, so it projects
points of the box into the image from each candidate spot (facing the box), and tests the sight
lines against the other boxes of the graph and against the walls of its map (occupied cells under
no box of the graph). A spot where too few of the points are in view, or the box would look too
small, is no place to stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from sg_pipeline.graph import Layer, SceneGraph
from simharness.agents.maps import OCCUPIED, AgentMap, FloorGrid
from simharness.agents.protocol import AgentSetup
from simharness.sim.robot import T_base_camera

#: Points of a box whose sight lines are tested: (x, y, z) in units of its half extents from its centre.
_SAMPLES = np.array([[0, 0, 0.9], [0, 0, 0], [0.5, 0.5, 0.9], [-0.5, -0.5, 0.9], [0.5, -0.5, 0.9], [-0.5, 0.5, 0.9]])
#: A spot sees the box when this many of its points are in view and unoccluded.
_MIN_SEEN = 3
#: The box should look at least this big (pixels at 160x120, scaled with the camera's focal lengths).
_MIN_AREA_PX = 60.0
#: The camera may end up this far off facing the box (half a turn step, radians), so points must lie
#: this far inside the horizontal field of view.
_HEADING_SLACK = math.radians(15.0)
#: Cells of the map within this distance of a graph object's footprint are that object, not a wall (m).
_OBJECT_CELLS = 0.1


@dataclass(frozen=True, eq=False)
class Target:
    """A goal node of the graph placed on the agent's map.

    Attributes
    ----------
    node : str
        Its graph id.
    kind : str
        ``"object"`` or ``"room"``.
    floor : int
        The map floor it lies on.
    region : shapely geometry
        World (x, y): the object's box footprint, or the room's polygon.
    centre : (3,) float64
        World position, metres (the object's box centre; the room's position).
    box : (2, 3) float64 or None
        An object's world box (min, max corners), metres.
    """

    node: str
    kind: str
    floor: int
    region: shapely.Geometry
    centre: np.ndarray
    box: np.ndarray | None = None


def target_of(graph: SceneGraph, node: str, amap: AgentMap) -> Target | None:
    """The `Target` of object or room `node`, None for a node of another layer or without geometry."""
    g = graph.g
    if node not in g.nodes:
        return None
    d = g.nodes[node]
    if d.get("layer") == Layer.OBJECTS:
        aabb = np.asarray((d.get("bbox") or {}).get("aabb") or [d["position"], d["position"]], float)
        footprint = box(aabb[0, 0], aabb[0, 1], max(aabb[1, 0], aabb[0, 0] + 1e-3), max(aabb[1, 1], aabb[0, 1] + 1e-3))
        return Target(node, "object", amap.floor_at(float(aabb[0, 2])).index, footprint, aabb.mean(axis=0), aabb)
    if d.get("layer") == Layer.ROOMS and d.get("polygon"):
        poly = shapely.make_valid(Polygon(d["polygon"]))
        return Target(node, "room", amap.floor_at(_room_elevation(graph, node)).index, poly,
                      np.asarray(d["position"], float))
    return None


def _room_elevation(graph: SceneGraph, room: str) -> float:
    """The elevation of a room's floor: its floor node's, else its own position's height."""
    g = graph.g
    for n in g.neighbors(room):
        if g.nodes[n].get("layer") == Layer.FLOORS and g.nodes[n].get("elevation") is not None:
            return float(g.nodes[n]["elevation"]) + 0.05
    return float(g.nodes[room]["position"][2]) + 0.05


def staircase(graph: SceneGraph, amap: AgentMap, floor: int) -> Target | None:
    """The staircase room of map floor `floor` as the graph has it: labelled so, or described so."""
    for r in graph.nodes(Layer.ROOMS):
        words = " ".join(str(x) for x in (r.get("label"), *(r.get("labels") or []), r.get("description")) if x)
        if "stair" in words.lower():
            t = target_of(graph, r["id"], amap)
            if t is not None and t.floor == floor:
                return t
    return None


def cell_centres(grid: FloorGrid) -> np.ndarray:
    """(ny * nx, 2) world xy of every cell centre, row by row."""
    rows, cols = np.indices(grid.shape)
    return grid.centres(rows.ravel(), cols.ravel())


def room_goal(grid: FloorGrid, target: Target, inset: float = 0.15) -> np.ndarray:
    """(ny, nx) bool: cells well inside the room (`inset` metres from its outline; the whole room if
    it is too small for that)."""
    c = cell_centres(grid)
    inner = target.region.buffer(-inset)
    area = inner if not inner.is_empty else target.region
    return shapely.contains_xy(area, c[:, 0], c[:, 1]).reshape(grid.shape)


class ViewModel:
    """Where an agent can stop and see an object box, from its graph, map and camera (module docstring)."""

    def __init__(self, setup: AgentSetup) -> None:
        self.setup = setup
        objects = setup.graph.nodes(Layer.OBJECTS)
        self.ids = [o["id"] for o in objects]
        self.boxes = np.array([np.asarray((o.get("bbox") or {}).get("aabb") or [o["position"]] * 2, float)
                               for o in objects]).reshape(-1, 2, 3)
        self._walls: dict[int, np.ndarray] = {}
        T = T_base_camera(setup.robot)
        self._R_bc, self._t_bc = T[:3, :3], T[:3, 3]

    def walls(self, grid: FloorGrid) -> np.ndarray:
        """(ny, nx) bool: occupied cells of `grid` under no object box of the graph (full height)."""
        if grid.index not in self._walls:
            c = cell_centres(grid)
            near = np.zeros(len(c), bool)
            for lo, hi in self.boxes[:, :, :2]:
                lo, hi = lo - _OBJECT_CELLS, hi + _OBJECT_CELLS
                near |= (c[:, 0] >= lo[0]) & (c[:, 0] <= hi[0]) & (c[:, 1] >= lo[1]) & (c[:, 1] <= hi[1])
            self._walls[grid.index] = (grid.states == OCCUPIED) & ~near.reshape(grid.shape)
        return self._walls[grid.index]

    def goal(self, grid: FloorGrid, target: Target, reach: float, free: np.ndarray) -> np.ndarray:
        """(ny, nx) bool: cells within `reach` metres of the box's footprint, free (`free` mask), from
        which the box is in view; if none is, those where it looks biggest among those in view."""
        c = cell_centres(grid)
        lo, hi = target.box[0, :2], target.box[1, :2]
        gap = np.hypot(np.maximum(np.maximum(lo[0] - c[:, 0], c[:, 0] - hi[0]), 0),
                       np.maximum(np.maximum(lo[1] - c[:, 1], c[:, 1] - hi[1]), 0))
        cand = np.flatnonzero((gap <= reach) & free.ravel())
        out = np.zeros(len(c), bool)
        if not len(cand):
            return out.reshape(grid.shape)
        seen, area = self._view(grid, target, c[cand])
        ok = seen >= _MIN_SEEN
        scale = self.setup.intrinsics.fx * self.setup.intrinsics.fy / (104.26 * 94.18)
        big = ok & (area >= _MIN_AREA_PX * scale)
        if big.any():
            out[cand[big]] = True
        elif ok.any():
            out[cand[ok & (area >= 0.5 * area[ok].max())]] = True
        return out.reshape(grid.shape)

    def _view(self, grid: FloorGrid, target: Target, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(points of the box in view and unoccluded, its area in pixels) from each spot `xy` (k, 2)."""
        intr, robot = self.setup.intrinsics, self.setup.robot
        lo, hi = target.box
        centre, half = (lo + hi) / 2, (hi - lo) / 2
        pts = centre + _SAMPLES * half  # (s, 3)
        cam = np.column_stack([xy, np.full(len(xy), grid.elevation + robot.camera_height)])  # (k, 3)
        yaw = np.arctan2(centre[1] - xy[:, 1], centre[0] - xy[:, 0])
        # Camera frame of a robot at each spot facing the box: world -> base (yaw) -> camera (mount).
        d = pts[None] - cam[:, None]  # (k, s, 3)
        cy, sy = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        base = np.stack([cy * d[..., 0] + sy * d[..., 1], -sy * d[..., 0] + cy * d[..., 1], d[..., 2]], -1)
        pc = (base + np.array([0.0, 0.0, robot.camera_height]) - self._t_bc) @ self._R_bc
        z = pc[..., 2]
        u = intr.fx * pc[..., 0] / np.maximum(z, 1e-6) + intr.cx
        v = intr.fy * pc[..., 1] / np.maximum(z, 1e-6) + intr.cy
        slack = intr.fx * math.tan(_HEADING_SLACK)
        in_view = (z > 0.1) & (u >= slack) & (u <= intr.width - 1 - slack) & (v >= 1) & (v <= intr.height - 2)
        clear = self._unoccluded(grid, target, cam, pts)
        size = np.hypot(*(hi - lo)[:2])
        dist = np.maximum(np.hypot(*(centre[:2] - xy).T), 0.2)
        area = (intr.fx * size / dist) * (intr.fy * max(hi[2] - lo[2], 0.02) / dist)
        return (in_view & clear).sum(axis=1), area

    def _unoccluded(self, grid: FloorGrid, target: Target, cam: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """(k, s) bool: sight lines from each camera (k, 3) to each point (s, 3) past boxes and walls."""
        lo, hi = target.box
        reach = np.vstack([cam.min(axis=0), cam.max(axis=0), lo, hi])
        box_lo, box_hi = self.boxes[:, 0], self.boxes[:, 1]
        near = np.all((box_lo[:, :2] <= reach[:, :2].max(axis=0)) & (box_hi[:, :2] >= reach[:, :2].min(axis=0)), axis=1)
        own = np.all(np.isclose(self.boxes, target.box), axis=(1, 2))
        holds = np.all((box_lo[:, None] <= pts[None] + 1e-6) & (box_hi[:, None] >= pts[None] - 1e-6), axis=2)  # (b, s)
        clear = np.ones((len(cam), len(pts)), bool)
        for b in np.flatnonzero(near & ~own):
            hit = _segment_hits_box(cam[:, None], pts[None], box_lo[b], box_hi[b])
            clear &= ~(hit & ~holds[b][None])
        walls = self.walls(grid)
        for t in np.linspace(0.05, 0.95, 19):
            xy = cam[:, None, :2] + t * (pts[None, :, :2] - cam[:, None, :2])
            rows, cols = grid.cells(xy.reshape(-1, 2))
            ok = grid.inside(rows, cols)
            wall = np.zeros(len(rows), bool)
            wall[ok] = walls[rows[ok], cols[ok]]
            clear &= ~wall.reshape(clear.shape)
        return clear


def _segment_hits_box(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether segments a -> b (broadcast (..., 3)) pass through the box [lo, hi] (slab test)."""
    a, b = np.broadcast_arrays(a, b)
    d = b - a
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - a) / d
        t1 = (hi - a) / d
    tmin = np.where(d == 0, np.where((a >= lo) & (a <= hi), -np.inf, np.inf), np.minimum(t0, t1))
    tmax = np.where(d == 0, np.where((a >= lo) & (a <= hi), np.inf, -np.inf), np.maximum(t0, t1))
    enter = np.maximum(tmin.max(axis=-1), 0.0)
    leave = np.minimum(tmax.min(axis=-1), 1.0)
    return enter < leave
