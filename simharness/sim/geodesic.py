"""Geodesic distances on an apartment's ground-truth free space: the shortest way a robot can drive.

The robot's centre must keep ``radius + margin`` from every obstacle box of its floor that
overlaps its height band (the world's collision test): the free space of a floor is the plane
less those footprints grown by that distance. A grown box is a rounded box; each quarter circle
is replaced by `quad_segs` segments of a polygon that circumscribes it (``outside=True``: the
polygon holds the true arc, so the free space is a little smaller than the true one and every
distance an upper bound) or that it circumscribes (``outside=False``: a lower bound). The true
geodesic lies between the two; with the default 8 segments they differ by under 5 mm on the paths
of generated apartments (`tests/simharness/sim/test_geodesic.py` measures it), against the up to 8%
a path along an 8-connected grid adds.

On that polygonal free space the shortest path is exact: a path bends only at the obstacles'
convex corners, so Dijkstra's on the visibility graph of those corners (edges kept only where
they are tangent at both ends) gives it, and the last leg goes to the nearest point of the goal
region it can see in a straight line (the foot of the perpendicular on each edge of the region's
boundary, or a corner of it). Across floors the path takes the stairs as the navigation
environment does (`simharness.sim.stairs`): to the nearest point of the staircase room, then on
from the flight's landing on the next floor; the stairs add no length, as a floor change adds
none to a driven path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import sparse
from scipy.sparse import csgraph
from shapely.geometry import Polygon, box

from simharness.errors import UsageError
from simharness.sim.actions import FLOOR_DOWN, FLOOR_UP
from simharness.sim.robot import RobotConfig
from simharness.sim.stairs import free_cells, landings
from simharness.sim.world import World

#: Segments per quarter circle of a grown obstacle's rounded corners.
QUAD_SEGS = 8
#: Segments shorter than this are moved off their ends before the visibility test (m): an end on
#: an obstacle's boundary touches it without crossing it.
_EPS = 1e-7
#: Nodes whose last legs are tested for visibility together, and legs tested at once.
_CHUNK, _BATCH = 16, 128


@dataclass(frozen=True)
class Zone:
    """A goal region: where the robot's centre counts as arrived.

    Attributes
    ----------
    floor : int
        The floor index it lies on.
    region : shapely geometry
        World (x, y), metres (a polygon, or several).
    """

    floor: int
    region: shapely.Geometry


@dataclass(frozen=True, eq=False)
class GeodesicPath:
    """A shortest path.

    Attributes
    ----------
    length : float
        Metres driven (the stairs count 0).
    legs : tuple of (int, (k, 2) float64)
        Per floor in the order driven, the floor index and the polyline of world (x, y) metres.
    zone : int
        Index of the zone reached (in the sequence given).
    """

    length: float
    legs: tuple[tuple[int, np.ndarray], ...]
    zone: int

    @property
    def end(self) -> tuple[int, np.ndarray]:
        """(floor, (2,) xy) where the path ends, on the boundary of the zone (or at the start inside it)."""
        k, line = self.legs[-1]
        return k, line[-1]


class FloorSpace:
    """The polygonal free space of one floor and its visibility graph (see the module docstring).

    Parameters
    ----------
    footprints : shapely geometry
        The floor outlines (world xy) of the obstacles the robot's body meets.
    keep_off : float
        Metres the robot's centre keeps from them: its radius plus the collision margin.
    quad_segs : int
        Segments per quarter circle of the grown corners.
    outside : bool
        Whether the polygons circumscribe the true arcs (upper-bound distances) or are inscribed in them.
    """

    def __init__(self, footprints: shapely.Geometry, keep_off: float, *, quad_segs: int = QUAD_SEGS,
                 outside: bool = True) -> None:
        if not keep_off > 0 or quad_segs < 1:
            raise UsageError(f"free space keep_off = {keep_off!r} m, quad_segs = {quad_segs!r}: need > 0 and >= 1")
        grow = keep_off / math.cos(math.pi / (4 * quad_segs)) if outside else keep_off
        self.blocked = shapely.make_valid(footprints.buffer(grow, quad_segs=quad_segs))
        # Segments may run along the boundary and end on it: only crossing the interior blocks them.
        self._interior = self.blocked.buffer(-_EPS, quad_segs=1, join_style="mitre")
        shapely.prepare(self.blocked)
        shapely.prepare(self._interior)
        self.vertices, self._prev, self._next = _convex_corners(self.blocked)
        self._graph = self._visibility_graph()
        self._free: np.ndarray | None = None

    def inside(self, xy: np.ndarray) -> np.ndarray:
        """(k,) bool: points (k, 2) that lie in an obstacle (the robot's centre cannot be there)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        return shapely.contains_xy(self.blocked, xy[:, 0], xy[:, 1])

    def visible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(k,) bool: whether each straight segment a[i] -> b[i] ((k, 2) or (2,)) stays in free space."""
        a, b = np.broadcast_arrays(np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2))
        return ~shapely.intersects(self._interior, shapely.linestrings(np.stack([a, b], axis=1)))

    def free_region(self, region: shapely.Geometry) -> shapely.Geometry:
        """The part of `region` where the robot's centre can stand."""
        return shapely.difference(region, self.blocked)

    def shortest(self, start: np.ndarray, region: shapely.Geometry) -> tuple[float, np.ndarray] | None:
        """(length, (k, 2) polyline) of the shortest path from `start` ((2,) world) into `region`, or
        None when it cannot be reached."""
        start = np.asarray(start, float)
        if self.inside(start)[0]:
            return None
        dist, pred = self._from(start)
        leg = self._last_leg(start, dist, shapely.make_valid(self.free_region(region)))
        if leg is None:
            return None
        length, node, end = leg
        return length, np.vstack([self._chain(start, pred, node), end])

    # -- the graph ------------------------------------------------------------------------------

    def _visibility_graph(self) -> sparse.csr_matrix:
        v = self.vertices
        n = len(v)
        if n < 2:
            return sparse.csr_matrix((n, n))
        i, j = np.triu_indices(n, 1)
        keep = self._tangent(i, v[j]) & self._tangent(j, v[i])
        i, j = i[keep], j[keep]
        ok = self.visible(v[i], v[j])
        i, j = i[ok], j[ok]
        w = np.hypot(*(v[i] - v[j]).T)
        return sparse.csr_matrix((np.concatenate([w, w]), (np.concatenate([i, j]), np.concatenate([j, i]))), (n, n))

    def _tangent(self, idx: np.ndarray, other: np.ndarray) -> np.ndarray:
        """Whether the line from corner `idx` to `other` leaves both of the corner's neighbours on one
        side: only then can a shortest path bend there."""
        u = self.vertices[idx]
        d = other - u
        a = _cross(d, self._prev[idx] - u)
        b = _cross(d, self._next[idx] - u)
        return a * b >= -1e-12

    def _from(self, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distances (n + 1,) from `start` to every corner (the start is node n), and predecessors."""
        v, n = self.vertices, len(self.vertices)
        seen = np.zeros(n, bool)
        if n:
            tangent = self._tangent(np.arange(n), np.broadcast_to(start, (n, 2)))
            seen[tangent] = self.visible(np.broadcast_to(start, (int(tangent.sum()), 2)), v[tangent])
        w = np.hypot(*(v[seen] - start).T)
        k = np.flatnonzero(seen)
        extra = sparse.csr_matrix((np.concatenate([w, w]), (np.concatenate([np.full(len(k), n), k]),
                                                             np.concatenate([k, np.full(len(k), n)]))), (n + 1, n + 1))
        graph = sparse.bmat([[self._graph, None], [None, sparse.csr_matrix((1, 1))]], format="csr") + extra
        dist, pred = csgraph.dijkstra(graph, directed=True, indices=n, return_predecessors=True)
        return dist, pred

    def _chain(self, start: np.ndarray, pred: np.ndarray, node: int) -> np.ndarray:
        n = len(self.vertices)
        out = []
        while node != n:
            out.append(self.vertices[node])
            node = int(pred[node])
        return np.array([start] + out[::-1]).reshape(-1, 2)

    def _last_leg(self, start: np.ndarray, dist: np.ndarray, region: shapely.Geometry):
        """(length, node, end point) of the best straight leg from a reached node into `region`.

        Nodes are taken a chunk at a time in the order of a lower bound of their leg (their distance
        plus the straight-line distance to the region), until that bound exceeds the best leg found."""
        region = shapely.intersection(region, self._part(start))  # the part the start can reach at all
        if region.is_empty:
            return None
        if shapely.covers(region, shapely.Point(start)):
            return 0.0, len(self.vertices), start.copy()
        nodes = np.flatnonzero(np.isfinite(dist))
        points = np.vstack([self.vertices, start[None]])[nodes]
        bound = dist[nodes] + shapely.distance(region, shapely.points(points))
        a, b = _boundary_edges(region)
        d = b - a
        dd = np.maximum((d * d).sum(1), 1e-18)
        order = np.argsort(bound, kind="stable")
        best = None
        for s in range(0, len(order), _CHUNK):
            chunk = order[s:s + _CHUNK]
            if best is not None and bound[chunk[0]] >= best[0]:
                break
            p = points[chunk][:, None, :]
            # The foot of the perpendicular from each node on every edge, clamped to the edge.
            feet = a[None] + np.clip(((p - a[None]) * d[None]).sum(2) / dd, 0.0, 1.0)[..., None] * d[None]
            key = dist[nodes[chunk]][:, None] + np.hypot(*(feet - p).transpose(2, 0, 1))
            ni, ei = np.nonzero(key < (best[0] if best else np.inf))
            rank = np.argsort(key[ni, ei], kind="stable")
            ni, ei = ni[rank], ei[rank]
            # In order of length: the first visible leg of a batch is the chunk's best.
            for b in range(0, len(ni), _BATCH):
                sel = slice(b, b + _BATCH)
                ok = self.visible(points[chunk][ni[sel]], feet[ni[sel], ei[sel]])
                if ok.any():
                    f = b + int(np.argmax(ok))
                    best = (float(key[ni[f], ei[f]]), int(nodes[chunk[ni[f]]]), feet[ni[f], ei[f]])
                    break
        return best

    def _part(self, start: np.ndarray) -> shapely.Geometry:
        """The connected part of the free space holding `start`."""
        if self._free is None:
            x0, y0, x1, y1 = self.blocked.bounds
            self._free = shapely.get_parts(shapely.difference(box(x0 - 1, y0 - 1, x1 + 1, y1 + 1), self.blocked))
            shapely.prepare(self._free)
        at = shapely.covers(self._free, shapely.Point(start))
        return self._free[int(np.argmax(at))] if at.any() else shapely.Polygon()


class Geodesic:
    """Shortest paths over every floor of a world's scene, the stairs included (see the module docstring).

    Parameters
    ----------
    world : World
    robot : RobotConfig
    quad_segs : int
    outside : bool
        Upper-bound (circumscribed) or lower-bound (inscribed) polygons.
    """

    def __init__(self, world: World, robot: RobotConfig = RobotConfig(), *, quad_segs: int = QUAD_SEGS,
                 outside: bool = True) -> None:
        self.world, self.robot, self.quad_segs, self.outside = world, robot, quad_segs, outside
        scene = world.scene
        self._floors: dict[int, FloorSpace] = {}
        self._floor_of_room = {r.id: next(f.index for f in scene.floors if f.id == r.floor) for r in scene.rooms}
        cells = {f.index: free_cells(world, f.index, robot) for f in scene.floors}
        self.landings = landings(scene, cells)
        self._stair_rooms = {(self._floor_of_room[room], action): (room, Polygon(scene.room(room).polygon))
                             for room, action in self.landings}

    def floor(self, k: int) -> FloorSpace:
        """The free space of floor `k` (made on first use)."""
        if k not in self._floors:
            keep_off = self.robot.radius + self.world.margin
            self._floors[k] = FloorSpace(self.world.footprints(k, self.robot), keep_off, quad_segs=self.quad_segs,
                                         outside=self.outside)
        return self._floors[k]

    def path(self, floor: int, start: np.ndarray, zones: Sequence[Zone]) -> GeodesicPath | None:
        """The shortest path from `start` ((2,) world xy) on `floor` into the nearest of `zones`, or None."""
        best = None
        for k in sorted({z.floor for z in zones}):
            region = shapely.union_all([z.region for z in zones if z.floor == k])
            legs = self._route(floor, np.asarray(start, float), k, region)
            if legs is not None and (best is None or legs[0] < best[0]):
                best = legs
        if best is None:
            return None
        length, legs = best
        k, end = legs[-1][0], shapely.Point(*legs[-1][1][-1])
        near = [(shapely.distance(z.region, end), i) for i, z in enumerate(zones) if z.floor == k]
        return GeodesicPath(length, tuple(legs), min(near)[1])

    def arrival(self, floor: int, start: np.ndarray, goal_floor: int) -> tuple[float, np.ndarray] | None:
        """(metres driven, (2,) xy) to reach `goal_floor` from (floor, start) by the stairs: the start
        itself on its own floor, the last landing otherwise; None when the stairs cannot be reached."""
        lead = self._stairs(floor, np.asarray(start, float), goal_floor)
        return None if lead is None else (lead[0], lead[2])

    def _stairs(self, floor: int, start: np.ndarray, goal_floor: int):
        """(length, legs, where it arrives) of the stairs legs from (floor, start) to `goal_floor`."""
        legs, total, here, k = [], 0.0, start, floor
        while k != goal_floor:
            action = FLOOR_UP if goal_floor > k else FLOOR_DOWN
            if (k, action) not in self._stair_rooms:
                return None
            room, polygon = self._stair_rooms[(k, action)]
            leg = self.floor(k).shortest(here, polygon)
            if leg is None:
                return None
            total += leg[0]
            legs.append((k, leg[1]))
            k, x, y = self.landings[(room, action)]
            here = np.array([x, y])
        return total, legs, here

    def _route(self, floor: int, start: np.ndarray, goal_floor: int, region: shapely.Geometry):
        """(length, legs) from (floor, start) into `region` on `goal_floor`, by the stairs."""
        lead = self._stairs(floor, start, goal_floor)
        if lead is None:
            return None
        total, legs, here = lead
        leg = self.floor(goal_floor).shortest(here, region)
        if leg is None:
            return None
        return total + leg[0], [*legs, (goal_floor, leg[1])]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _rings(geom: shapely.Geometry):
    """(ring coordinates (m, 2) without the closing point, whether it is an exterior ring) of every polygon."""
    for poly in getattr(geom, "geoms", [geom]):
        if isinstance(poly, Polygon) and not poly.is_empty:
            yield np.asarray(poly.exterior.coords)[:-1], poly.exterior.is_ccw, True
            for ring in poly.interiors:
                yield np.asarray(ring.coords)[:-1], ring.is_ccw, False
        elif hasattr(poly, "geoms"):
            yield from _rings(poly)


def _convex_corners(blocked: shapely.Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(corners, their previous and next ring neighbours), each (n, 2): the obstacles' convex corners,
    where free space is reflex and a shortest path may bend."""
    out = ([], [], [])
    for ring, ccw, exterior in _rings(blocked):
        if len(ring) < 3:
            continue
        prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        turn = _cross(ring - prev, nxt - ring) * (1 if ccw else -1)
        # An exterior ring turns left (counter-clockwise) at a convex corner of its obstacle; a hole's
        # ring bounds free space, so there its obstacle's convex corners are the other turns.
        convex = turn > 1e-12 if exterior else turn < -1e-12
        for lst, arr in zip(out, (ring, prev, nxt)):
            lst.append(arr[convex])
    return tuple(np.concatenate(lst) if lst else np.zeros((0, 2)) for lst in out)


def _boundary_edges(region: shapely.Geometry) -> tuple[np.ndarray, np.ndarray]:
    """(starts, ends), each (m, 2): the edges of every ring of `region`."""
    a, b = [], []
    for ring, _, _ in _rings(region):
        a.append(ring)
        b.append(np.roll(ring, -1, axis=0))
    return (np.concatenate(a), np.concatenate(b)) if a else (np.zeros((0, 2)), np.zeros((0, 2)))
