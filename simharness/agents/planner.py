"""Shortest paths for a round robot on one floor of its own map, replanned as it learns obstacles.

The planner grows every obstacle cell of a `FloorGrid` (occupied, and unknown unless told
otherwise) by the robot's radius plus a clearance; the robot's centre may stand in the cells
left. Paths are Dijkstra's on the 8-connected free cells (a diagonal move never cuts the corner
of a blocked cell), to the nearest cell of a goal mask, then shortcut greedily by line of sight
over the same grid. A step the world refuses (a collision the map did not show) is learned with
`Planner.block`, and the next plan goes around it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from simharness.agents.maps import OCCUPIED, UNKNOWN, FloorGrid
from simharness.errors import UsageError
from simharness.sim.grid import grid_graph

#: Points of a path tested ahead at once for a shortcut (a run longer than this is cut there).
_SIGHT = 256
#: Metres by which an exact obstacle distance must exceed the robot's keep-off distance: the
#: collision engine's tolerance, so that a point the planner calls free the world does too.
_EXACT_SLACK = 1e-3


@dataclass(frozen=True)
class PlannerConfig:
    """How an agent plans on its map.

    Attributes
    ----------
    clearance : float
        Metres the robot's edge keeps from obstacles beyond its radius: room for the sideways
        error of driving a line with 30-degree headings and 0.25 m steps.
    unknown_is_free : bool
        Plan through unknown cells too (False: only through cells the map has as free).
    """

    clearance: float = 0.06
    unknown_is_free: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise UsageError(f"planner clearance = {self.clearance!r}: must be >= 0 metres")


@dataclass(frozen=True, eq=False)
class Path:
    """A planned path.

    Attributes
    ----------
    waypoints : (k, 2) float64
        World (x, y) in metres from the start to the goal cell's centre; straight lines between
        them keep the planner's clearance.
    length : float
        Metres along the waypoints.
    goal : (int, int)
        The goal cell (row, column) reached.
    """

    waypoints: np.ndarray
    length: float
    goal: tuple[int, int]


class Planner:
    """Paths on one floor for a robot of `radius` metres (see the module docstring).

    Parameters
    ----------
    grid : FloorGrid
        The floor of the agent's map.
    radius : float
        The robot's radius plus the world's collision margin, metres.
    config : PlannerConfig
    gap : (ny, nx) float64 or None
        Metres from each cell's centre to the nearest obstacle surface, where the map knows them
        exactly (`simharness.agents.maps.AgentMap.gap`): the robot's centre may then stand where
        they exceed `keep_off`, between cell centres too (interpolated), and the map's cells are
        not grown. None: obstacle cells are grown by `keep_off` plus half a cell.
    """

    def __init__(self, grid: FloorGrid, radius: float, config: PlannerConfig = PlannerConfig(), *,
                 gap: np.ndarray | None = None) -> None:
        if not (math.isfinite(radius) and radius > 0):
            raise UsageError(f"planner radius = {radius!r}: must be > 0 metres")
        if gap is not None and np.shape(gap) != grid.shape:
            raise UsageError(f"planner gap is a {np.shape(gap)} array; expected the floor's grid {grid.shape}")
        self.grid, self.radius, self.config = grid, float(radius), config
        bad = grid.states == OCCUPIED
        if not config.unknown_is_free:
            bad |= grid.states == UNKNOWN
        self._obstacles = bad
        self._gap = None if gap is None else np.asarray(gap, np.float64)
        self._learned = np.zeros(grid.shape, bool)
        self._blocked: np.ndarray | None = None
        self._graph: sparse.csr_matrix | None = None
        self._tree: tuple[int, np.ndarray, np.ndarray] | None = None
        self._snap: tuple | None = None
        self._parts: np.ndarray | None = None

    def copy(self) -> Planner:
        """A planner of the same map that learns obstacles of its own (caches are shared until then)."""
        other = Planner.__new__(Planner)
        other.__dict__.update(self.__dict__)
        return other

    @property
    def keep_off(self) -> float:
        """Metres from the robot's centre to any obstacle: radius plus clearance."""
        return self.radius + self.config.clearance

    @property
    def obstacles(self) -> np.ndarray:
        """(ny, nx) bool: the map's obstacle cells and those learned by `block` (a copy)."""
        return self._obstacles.copy()

    @property
    def blocked(self) -> np.ndarray:
        """(ny, nx) bool: cells where the robot's centre may not stand."""
        if self._blocked is None:
            # Cell centres within keep_off of an obstacle cell's centre, plus half a cell: an obstacle
            # cell stands for a surface anywhere up to half a cell from its centre. With exact
            # distances, the map's obstacles by those; learned ones are cells all the same.
            res = self.grid.resolution
            cells = self._obstacles if self._gap is None else self._learned
            gap = ndimage.distance_transform_edt(~cells) * res if cells.any() else np.full(cells.shape, np.inf)
            self._blocked = gap < self.keep_off + res / 2
            if self._gap is not None:
                self._blocked |= self._gap <= self.keep_off + _EXACT_SLACK
        return self._blocked

    def block(self, xy: np.ndarray, radius: float) -> None:
        """Learn an obstacle: every cell whose centre lies within `radius` metres of `xy` ((2,) world)."""
        g = self.grid
        # Only the cells of a box round the disc: a grid may hold a million cells.
        r0, c0 = g.cells(np.asarray(xy, float)[None] - radius)
        r1, c1 = g.cells(np.asarray(xy, float)[None] + radius)
        r0, c0 = max(int(r0[0]), 0), max(int(c0[0]), 0)
        r1, c1 = min(int(r1[0]) + 1, g.shape[0]), min(int(c1[0]) + 1, g.shape[1])
        if r1 <= r0 or c1 <= c0:
            return
        rows, cols = np.mgrid[r0:r1, c0:c1]
        near = np.hypot(*(g.centres(rows.ravel(), cols.ravel()) - np.asarray(xy, float)).T) <= radius
        if not near.any():
            return
        new = np.zeros(g.shape, bool)
        new[r0:r1, c0:c1] = near.reshape(rows.shape)
        self._obstacles = self._obstacles | new
        self._learned = self._learned | new
        if self._blocked is not None:
            # Obstacles only grow: the cells the new ones block are added, a window round them worked out.
            pad = int(math.ceil((self.keep_off + g.resolution / 2) / g.resolution)) + 1
            w0, w1 = max(r0 - pad, 0), min(r1 + pad, g.shape[0])
            v0, v1 = max(c0 - pad, 0), min(c1 + pad, g.shape[1])
            gap = ndimage.distance_transform_edt(~new[w0:w1, v0:v1]) * g.resolution
            blocked = self._blocked.copy()
            blocked[w0:w1, v0:v1] |= gap < self.keep_off + g.resolution / 2
            self._blocked = blocked
        self._graph = self._tree = self._snap = self._parts = None

    def free(self, xy: np.ndarray) -> np.ndarray:
        """(k,) bool: whether the robot's centre may stand at each point of `xy` ((k, 2) metres)."""
        rows, cols = self.grid.cells(xy)
        ok = self.grid.inside(rows, cols)
        out = np.zeros(len(rows), bool)
        out[ok] = ~self.blocked[rows[ok], cols[ok]]
        if self._gap is not None and out.any():
            # Between cell centres too. A distance is 1-Lipschitz: a point far enough from obstacles at
            # its cell's centre is free; the others, by the distance interpolated from the four round it.
            xy = np.asarray(xy, float)
            idx = np.flatnonzero(out)
            off = np.hypot(*(xy[idx] - self.grid.centres(rows[idx], cols[idx])).T)
            idx = idx[self._gap[rows[idx], cols[idx]] - off <= self.keep_off + _EXACT_SLACK]
            if len(idx):
                pts = (xy[idx] - self.grid.origin) / self.grid.resolution - 0.5
                near = ndimage.map_coordinates(self._gap, [pts[:, 1], pts[:, 0]], order=1, mode="nearest")
                out[idx] = near > self.keep_off + _EXACT_SLACK
        return out

    def line_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the robot's centre can drive straight from `a` to `b` ((2,) metres) through free cells."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(2, int(math.ceil(np.hypot(*(b - a)) / (self.grid.resolution / 3))) + 1)
        return bool(self.free(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)).all())

    def distances(self, start: np.ndarray) -> np.ndarray | None:
        """(ny, nx) float64 metres along the grid from `start` ((2,) world) to every cell (inf where
        unreachable), or None when no free cell is near the start."""
        tree = self._search(np.asarray(start, float))
        return None if tree is None else tree[1].reshape(self.grid.shape)

    def plan(self, start: np.ndarray, goal: np.ndarray) -> Path | None:
        """The shortest path from `start` ((2,) world metres) to the nearest cell of `goal` ((ny, nx)
        bool), or None when no goal cell is free and reachable."""
        start = np.asarray(start, float)
        goal = np.asarray(goal, bool)
        if goal.shape != self.grid.shape:
            raise UsageError(f"plan goal is a {goal.shape} mask; expected the floor's grid {self.grid.shape}")
        tree = self._search(start)
        if tree is None:
            return None
        source, dist, pred = tree
        cost = np.where(goal.ravel() & ~self.blocked.ravel(), dist, np.inf)
        target = int(np.argmin(cost))
        if not np.isfinite(cost[target]):
            return None
        cells = [target]
        while cells[-1] != source:
            cells.append(int(pred[cells[-1]]))
        rows, cols = np.divmod(np.array(cells[::-1]), self.grid.shape[1])
        points = self.grid.centres(rows, cols)
        if self.free(start[None])[0] and self.line_free(start, points[0]):
            points = np.vstack([start, points[1:]]) if len(points) > 1 else start[None]
        else:
            points = np.vstack([start, points])  # the start stands too close to an obstacle: out to free space first
        waypoints = np.array(self._shortcut(points))
        length = float(np.hypot(*np.diff(waypoints, axis=0).T).sum()) if len(waypoints) > 1 else 0.0
        return Path(waypoints, length, (int(rows[-1]), int(cols[-1])))

    def _search(self, start: np.ndarray) -> tuple[int, np.ndarray, np.ndarray] | None:
        """(source cell, distances, predecessors) of Dijkstra's from the free cell at or nearest `start`."""
        cell = self._start_cell(start)
        if cell is None:
            return None
        source = cell[0] * self.grid.shape[1] + cell[1]
        if self._tree is None or self._tree[0] != source:
            dist, pred = csgraph.dijkstra(self._free_graph(), directed=False, indices=source, return_predecessors=True)
            self._tree = (source, dist, pred)
        return self._tree

    def _start_cell(self, start: np.ndarray) -> tuple[int, int] | None:
        """The unblocked cell a path from `start` ((2,) world) begins at: its own, or the nearest one
        within 2 x keep_off (a start too close to an obstacle is led out); None if neither."""
        g = self.grid
        rows, cols = g.cells(np.asarray(start, float)[None])
        if not g.inside(rows, cols)[0]:
            return None
        blocked = self.blocked
        r, c = int(rows[0]), int(cols[0])
        if blocked[r, c]:
            if self._snap is None:  # the nearest unblocked cell of every cell, made once per map state
                self._snap = (None,) if blocked.all() else \
                    ndimage.distance_transform_edt(blocked, return_distances=False, return_indices=True)
            if self._snap[0] is None:
                return None
            r, c = int(self._snap[0][r, c]), int(self._snap[1][r, c])
            if math.hypot(*(g.centres(np.array([r]), np.array([c]))[0] - start)) > 2 * self.keep_off:
                return None
        return r, c

    @property
    def parts(self) -> np.ndarray:
        """(ny, nx) int32: the connected parts of the unblocked cells, numbered from 1 (0: blocked).
        Paths join cells 4-connected: a diagonal move never cuts a blocked corner, so its two
        neighbours are unblocked too."""
        if self._parts is None:
            self._parts = ndimage.label(~self.blocked)[0]
        return self._parts

    def part(self, xy: np.ndarray) -> int:
        """The part (`parts`) a path from `xy` ((2,) world) runs in; 0 where no path can start."""
        cell = self._start_cell(np.asarray(xy, float))
        return 0 if cell is None else int(self.parts[cell])

    def _free_graph(self) -> sparse.csr_matrix:
        """8-connected graph of the unblocked cells, edge weights in metres; diagonals never cut a corner."""
        if self._graph is None:
            self._graph = grid_graph(~self.blocked, self.grid.resolution)
        return self._graph

    def _shortcut(self, points: np.ndarray) -> list[np.ndarray]:
        """Greedy line-of-sight shortcuts of a cell path (its first and last points kept): from each
        waypoint on to the farthest of the points after it up to which every one is in sight."""
        out, i = [points[0]], 0
        while i < len(points) - 1:
            ahead = points[i + 1:i + 1 + _SIGHT]
            seen = self._lines_free(points[i], ahead)
            # The first point not in sight ends the run (those before it are, one after another).
            j = i + (int(np.argmin(seen)) if not seen.all() else len(ahead))
            j = max(j, i + 1)
            out.append(points[j])
            i = j
        return out

    def _lines_free(self, a: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """(k,) bool: `line_free` from `a` to each of `ends` ((k, 2)), at once."""
        step = self.grid.resolution / 3
        n = max(2, int(math.ceil(float(np.hypot(*(ends - a).T).max()) / step)) + 1)
        t = np.linspace(0.0, 1.0, n)
        pts = a + t[None, :, None] * (ends - a)[:, None, :]
        return self.free(pts.reshape(-1, 2)).reshape(len(ends), n).all(axis=1)
