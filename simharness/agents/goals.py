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

import itertools
import math
import weakref
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from sg_pipeline.graph import Layer, SceneGraph
from simharness.agents.maps import OCCUPIED, AgentMap, FloorGrid
from simharness.agents.protocol import AgentSetup
from simharness.sim.robot import T_base_camera

#: Points of a box whose sight lines are tested: (x, y, z) in units of its half extents from its
#: centre, a 3 x 3 x 4 lattice through it, up to its top.
_SAMPLES = np.array(list(itertools.product((-0.6, 0.0, 0.6), (-0.6, 0.0, 0.6), (-0.6, 0.0, 0.6, 0.95))))
#: A spot sees the box when this many of its points are in view and unoccluded.
_MIN_SEEN = 3
#: The part of the box in view should look at least this big (pixels at 160x120, scaled with the
#: camera's focal lengths): its apparent size times the share of its points seen.
_MIN_AREA_PX = 60.0
#: The camera may end up this far off facing the box (half a turn step, radians), so points must lie
#: this far inside the horizontal field of view.
_HEADING_SLACK = math.radians(15.0)
#: A room's polygon grows by this much to hold its doorways (m): about a wall's thickness.
_DOORWAY = 0.15
#: View spots are tried on a lattice of this pitch (m), a whole number of cells.
_LATTICE = 0.1
#: Cells of the map within this distance of a graph object's footprint are that object, not a wall (m):
#: the half cell by which a footprint's cells may overhang it.
_OBJECT_CELLS = 0.03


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
    space : shapely geometry or None
        Where to look at an object from: its room's polygon grown to hold the room's doorways (None
        where the graph gives it no room): across a wall it is near, but out of sight.
    """

    node: str
    kind: str
    floor: int
    region: shapely.Geometry
    centre: np.ndarray
    box: np.ndarray | None = None
    space: shapely.Geometry | None = None


def target_of(graph: SceneGraph, node: str, amap: AgentMap) -> Target | None:
    """The `Target` of object or room `node`, None for a node of another layer or without geometry."""
    g = graph.g
    if node not in g.nodes:
        return None
    d = g.nodes[node]
    if d.get("layer") == Layer.OBJECTS:
        aabb = np.asarray((d.get("bbox") or {}).get("aabb") or [d["position"], d["position"]], float)
        footprint = box(aabb[0, 0], aabb[0, 1], max(aabb[1, 0], aabb[0, 0] + 1e-3), max(aabb[1, 1], aabb[0, 1] + 1e-3))
        rooms = [g.nodes[n] for n in g.neighbors(node) if g.nodes[n].get("layer") == Layer.ROOMS
                 and g.edges[node, n].get("kind") == "parent" and g.nodes[n].get("polygon")]
        space = shapely.make_valid(Polygon(rooms[0]["polygon"])).buffer(_DOORWAY, join_style="mitre") if rooms else None
        return Target(node, "object", amap.floor_at(float(aabb[0, 2])).index, footprint, aabb.mean(axis=0), aabb, space)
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
    """(ny * nx, 2) world xy of every cell centre, row by row (made once per grid; read only)."""
    if grid not in _CENTRES:
        rows, cols = np.indices(grid.shape)
        centres = grid.centres(rows.ravel(), cols.ravel())
        centres.flags.writeable = False
        _CENTRES[grid] = centres
    return _CENTRES[grid]


#: Cell centres by grid, for as long as the grid lives.
_CENTRES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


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
        """(ny, nx) bool: occupied cells of `grid` under no object box of the graph on its floor (full
        height); with the map's exact obstacle distances, also every cell an obstacle comes within half
        a cell of its centre."""
        if grid.index not in self._walls:
            c = cell_centres(grid)
            near = np.zeros(len(c), bool)
            here = [self.setup.map.floor_at(float(lo[2])).index == grid.index for lo in self.boxes[:, 0]]
            for lo, hi in self.boxes[here][:, :, :2]:
                lo, hi = lo - _OBJECT_CELLS, hi + _OBJECT_CELLS
                near |= (c[:, 0] >= lo[0]) & (c[:, 0] <= hi[0]) & (c[:, 1] >= lo[1]) & (c[:, 1] <= hi[1])
            walls = grid.states == OCCUPIED
            gap = self.setup.map.gap(grid.index) if grid is self.setup.map.floors[grid.index] else None
            if gap is not None:
                # A map that knows its surfaces exactly: every cell a surface reaches into the inner
                # half of, not only those whose centre it covers (a sight line grazing a door jamb is
                # cut by it; the whole cell would hide views the camera has).
                walls = walls | (gap <= grid.resolution / 2)
            self._walls[grid.index] = walls & ~near.reshape(grid.shape)
        return self._walls[grid.index]

    def goal(self, grid: FloorGrid, target: Target, reach: float, free: np.ndarray) -> tuple[np.ndarray, float]:
        """(goal cells, the apparent size they need): cells within `reach` metres of the box's
        footprint, free (`free` mask), from which the box is in view and looks at least
        `_MIN_AREA_PX` big; if none does, those where it looks at least half as big as it can; if it
        is in view from none, every cell within reach (need 0: it stops there unseeing)."""
        c = cell_centres(grid)
        lo, hi = target.box[0, :2], target.box[1, :2]
        gap = np.hypot(np.maximum(np.maximum(lo[0] - c[:, 0], c[:, 0] - hi[0]), 0),
                       np.maximum(np.maximum(lo[1] - c[:, 1], c[:, 1] - hi[1]), 0))
        rows, cols = np.divmod(np.arange(len(c)), grid.shape[1])
        pitch = max(1, int(round(_LATTICE / grid.resolution)))
        lattice = (rows % pitch == 0) & (cols % pitch == 0)  # arrival allows more than the pitch
        inside = shapely.contains_xy(target.space, c[:, 0], c[:, 1]) if target.space is not None else True
        cand = np.flatnonzero((gap <= reach) & free.ravel() & lattice & inside)
        out = np.zeros(len(c), bool)
        need = _MIN_AREA_PX * self._scale
        if len(cand):
            area = self._seen_area(grid, target, c[cand])
            if not (area >= need).any():
                need = 0.5 * float(area.max())
            out[cand[area >= need]] = True
        return out.reshape(grid.shape), need

    def sees(self, grid: FloorGrid, target: Target, xy: np.ndarray, need: float) -> bool:
        """Whether the box is in view from the spot `xy` ((2,) world) and looks at least `need` pixels big."""
        return bool(self._seen_area(grid, target, np.asarray(xy, float)[None])[0] >= max(need, 1e-9))

    @property
    def _scale(self) -> float:
        return self.setup.intrinsics.fx * self.setup.intrinsics.fy / (104.26 * 94.18)

    def _seen_area(self, grid: FloorGrid, target: Target, xy: np.ndarray) -> np.ndarray:
        """(k,) the apparent size in pixels of the part of the box in view from each spot (0 where too
        few of its points are in view)."""
        seen, area = self._view(grid, target, xy)
        return np.where(seen >= _MIN_SEEN, area * seen / len(_SAMPLES), 0.0)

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
        # Walls stand full height: only the sight lines' floor plans matter, one per column of points.
        walls = self.walls(grid)
        cols, col_of = np.unique(np.round(pts[:, :2], 9), axis=0, return_inverse=True)
        span = np.hypot(*(cols[None] - cam[:, None, :2]).transpose(2, 0, 1)).max()
        blocked = np.zeros((len(cam), len(cols)), bool)
        for t in np.linspace(0.0, 1.0, max(2, int(np.ceil(span / (grid.resolution / 2))) + 1))[1:-1]:
            xy = cam[:, None, :2] + t * (cols[None] - cam[:, None, :2])
            rows, cc = grid.cells(xy.reshape(-1, 2))
            ok = grid.inside(rows, cc)
            wall = np.zeros(len(rows), bool)
            wall[ok] = walls[rows[ok], cc[ok]]
            blocked |= wall.reshape(blocked.shape)
        return clear & ~blocked[:, col_of.ravel()]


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
