"""Frontier exploration (Yamauchi, 1997) on the pipeline's own map, and its places variant.

A frontier is a connected set of free cells next to unknown space on the robot's map of the floor
it stands on, cut into pieces. The robot drives to the piece it reaches soonest along its map
(inflated by its radius, the world's margin and a clearance, with a soft margin beyond:
`simharness.agents.costmap`), to the free cell near it that would see the most unknown space
(`simharness.agents.viewpoints`), and turns a full circle there to look around (or, near a spot
it looked around from, turns to face the piece). Before each leg it checks that the piece is
still there (the camera often clears it from afar) and the leg still clear, and chooses again when
not. A piece that does not shrink once visited (a doorway onto space
the camera cannot see into, a gap under furniture), that no path reaches, or toward which the robot
is blocked over and over is blacklisted, so such frontiers never trap it; a blocked step also
teaches the planner an obstacle where the step was refused. Once a floor has no frontier left it
asks the harness to carry it one floor up (then down, to a floor it has not seen), and stops when
there is none. Every choice is made from its own map in raster order, so ties go the same way on
every run.

``frontier-places`` picks its goals among the places of the pipeline's latest graph snapshot: the
place, reached soonest, that has a frontier within `FrontierConfig.place_reach` (places keep
their clearance from obstacles, so they are good spots to look around from); where the snapshot
has none, it falls back to the frontier's own cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from sg_pipeline.graph import Layer
from simharness.agents.exploration import ExplorerReport, ExploreSetup, Observation, own_map
from simharness.agents.maps import FREE, UNKNOWN, FloorGrid
from simharness.agents.costmap import SoftPlanner
from simharness.agents.planner import Planner, PlannerConfig
from simharness.agents.viewpoints import unknown_in_view
from simharness.errors import UsageError
from simharness.sim.commands import BLOCKED, Carry, DriveTo, Stop, Turn

#: A step blocked this far ahead of the robot's centre (m) teaches an obstacle of this radius there.
_BUMP_AHEAD, _BUMP_RADIUS = 0.3, 0.08
#: Metres around the robot a leg is not re-checked in (it may stand nearer an obstacle than its keep-off).
_OWN_SPOT = 0.3
#: Metres of path a frontier no spot sees into counts as farther than one seen into.
_NO_VIEW = 100.0


@dataclass(frozen=True)
class FrontierConfig:
    """How the frontier policies choose and drive.

    Attributes
    ----------
    clearance : float
        Metres the robot's edge keeps from what its map holds as obstacles, beyond its radius and
        the world's collision margin (it drives straight lines exactly, so this is room for what
        the map does not show, not for steering; a door's frame, fattened by a voxel on each side,
        leaves little more).
    soft_clearance : float
        Metres beyond `clearance` its paths keep from obstacles where the room allows
        (`simharness.agents.costmap.SoftPlanner`), and its goals stand at least half of.
    min_cells : int
        Frontiers of fewer cells are left alone (specks at the edge of what the camera saw).
    reach : float
        A goal is a free cell within this many metres of a frontier cell, beyond the robot's keep-off.
    far_reach : float
        The same, for frontiers no goal within `reach` is found for.
    shrink : float
        A visited frontier that keeps more than this share of its cells is blacklisted.
    blacklist_radius : float
        Metres around a blacklisted frontier's cells in which no frontier is chosen again.
    max_blocked : int
        Blocked moves toward one goal after which the goal is blacklisted.
    scan_deg : float
        Degrees the robot turns at a goal it reached, to look around.
    place_reach : float
        ``frontier-places``: metres from a place to a frontier cell for the place to be a goal.
    view_step : float
        Goals are looked for on a lattice of this many metres (each is scored by what it sees).
    min_view : int
        Samples of unknown space a goal sees (`viewpoints.unknown_in_view`) for it to count as a
        view; frontiers that no goal views are visited after all the others.
    blind_radius : float
        Metres around the path it drove within which unknown cells count as free on its map
        (`simharness.agents.exploration.with_trace`: the floor its camera cannot see around itself).
    piece : float
        Frontiers are cut into square pieces of this many metres, each a goal of its own.
    min_gap : float
        Unknown space counts for a frontier only where it is at least about twice this wide (m):
        slits, like the inside of a wall seen with gaps, hide nothing.
    scan_spacing : float
        It looks around (`scan_deg`) at a goal only when it did not within this many metres of it
        before; elsewhere it turns to face the frontier.
    """

    clearance: float = 0.03
    soft_clearance: float = 0.1
    min_cells: int = 8
    reach: float = 0.4
    far_reach: float = 2.0
    shrink: float = 0.5
    blacklist_radius: float = 0.3
    max_blocked: int = 6
    scan_deg: float = 360.0
    place_reach: float = 2.0
    view_step: float = 0.15
    min_view: int = 10
    blind_radius: float = 0.6
    piece: float = 1.0
    min_gap: float = 0.15
    scan_spacing: float = 1.5

    def __post_init__(self) -> None:
        distances = (self.clearance, self.soft_clearance, self.reach, self.far_reach, self.blacklist_radius,
                     self.place_reach, self.blind_radius, self.min_gap, self.scan_spacing)
        if min(distances) < 0 or not self.piece > 0:
            raise UsageError(f"frontier config {self}: its distances (clearance, soft_clearance, reach, far_reach, "
                             "blacklist_radius, place_reach, blind_radius, min_gap, scan_spacing) must be >= 0, "
                             "piece > 0")
        if not (self.min_cells >= 1 and self.max_blocked >= 1 and 0 <= self.shrink <= 1 and self.scan_deg >= 0):
            raise UsageError(f"frontier config {self}: min_cells and max_blocked >= 1, shrink in [0, 1], scan_deg >= 0")


def frontier_cells(grid: FloorGrid, min_gap: int = 0) -> np.ndarray:
    """(ny, nx) bool: free cells with an unknown 4-neighbour (beyond the grid is unknown).

    With `min_gap` only unknown space that holds a disc of that many cells' radius counts: a slit
    of unknown cells, such as the inside of a wall whose surface the camera saw with gaps, has
    nothing behind it to explore."""
    unknown = np.pad(grid.states == UNKNOWN, min_gap + 1, constant_values=True)
    if min_gap:
        r = np.arange(-min_gap, min_gap + 1)
        disc = r[:, None] ** 2 + r[None, :] ** 2 <= min_gap ** 2
        unknown = ndimage.binary_opening(unknown, disc, border_value=1)
    unknown = unknown[min_gap:unknown.shape[0] - min_gap, min_gap:unknown.shape[1] - min_gap]
    near = unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2] | unknown[1:-1, 2:]
    return (grid.states == FREE) & near


@dataclass
class _Goal:
    """The frontier being driven to: its cells (world xy, (k, 2)), and whether it looks around there."""

    cells: np.ndarray
    scanned: bool = False


@dataclass
class _Floor:
    """What the policy keeps per floor it counts: blacklisted points, obstacles it bumped into, and
    the moves blocked since it last reached a goal."""

    scanned: bool = False
    done: bool = False
    blocked: int = 0
    blacklist: list[np.ndarray] = field(default_factory=list)
    learned: list[np.ndarray] = field(default_factory=list)
    trace: list[np.ndarray] = field(default_factory=list)
    scans: list[np.ndarray] = field(default_factory=list)


class FrontierExplorer:
    """The ``frontier`` policy (see the module docstring)."""

    def __init__(self, setup: ExploreSetup, config: FrontierConfig = FrontierConfig()) -> None:
        self.setup, self.config = setup, config
        self.radius = setup.robot.radius + setup.margin
        self._floors: dict[int, _Floor] = {}
        self._queue: list = []
        self._goal: _Goal | None = None
        self._arrived = False
        self._tried: set[tuple[int, bool]] = set()
        self._stopped = "running"
        self.counts = {"goals": 0, "blacklisted": 0, "replans": 0, "blocked": 0, "floor_requests": 0}

    def report(self) -> ExplorerReport:
        return ExplorerReport(self._stopped, dict(self.counts))

    def act(self, obs: Observation):
        here = self._floors.setdefault(obs.floor, _Floor())
        if not here.trace or not np.array_equal(here.trace[-1], obs.pose[:2]):
            here.trace.append(obs.pose[:2].copy())
        if obs.status == BLOCKED:
            self.counts["blocked"] += 1
            ahead = obs.pose[:2] + _BUMP_AHEAD * np.array([math.cos(obs.pose[2]), math.sin(obs.pose[2])])
            here.learned.append(ahead)
            here.blocked += 1
            if self._goal is not None and here.blocked >= self.config.max_blocked:
                self._blacklist(here, self._goal.cells)
                here.blocked = 0
            self._goal = None
            self._queue.clear()
        if obs.floor_change is not None:
            self._queue.clear()
            self._goal = None
        if self._queue:
            if isinstance(self._queue[0], DriveTo) and self._goal is not None and not self._still_good(obs, here):
                self.counts["replans"] += 1
                self._queue.clear()
                self._goal = None
            else:
                return self._next_command(obs)
        return self._decide(obs, here)

    # -- choosing -------------------------------------------------------------------------------

    def _decide(self, obs: Observation, here: _Floor):
        if not here.scanned:
            here.scanned = True
            here.scans.append(obs.pose[:2].copy())
            return Turn(2 * math.pi)
        if here.done:
            return self._next_floor(obs, here)
        grid = self._grid(obs, here)
        if self._goal is not None and self._arrived:
            here.blocked = 0
            if self._remaining(grid, self._goal.cells) > self.config.shrink:
                if not self._goal.scanned and self.config.scan_deg > 0:
                    # Facing it was not enough: look around from here before giving up on it.
                    self._goal.scanned = True
                    here.scans.append(obs.pose[:2].copy())
                    return Turn(math.radians(self.config.scan_deg))
                # Visited and looked around: a frontier still there cannot be seen into from here.
                self._blacklist(here, self._goal.cells)
        self._goal, self._arrived = None, False
        planner = self._planner(grid, here)
        for _ in range(8):
            # A frontier no free cell near it reaches (beyond a doorway the map keeps tight) may be
            # looked at from farther off.
            choice = self._choose(obs, grid, planner, here) or \
                self._choose(obs, grid, planner, here, reach=self.config.far_reach)
            if choice is None:
                return self._next_floor(obs, here)
            cells, goal = choice
            path = planner.plan(obs.pose[:2], goal)
            if path is not None:
                break
            self._blacklist(here, cells)
        else:
            return self._next_floor(obs, here)
        self.counts["goals"] += 1
        self._queue = [DriveTo(float(x), float(y)) for x, y in path.waypoints[1:]]
        end = path.waypoints[-1]
        scan = self.config.scan_deg > 0 and not any(math.dist(end, p) < self.config.scan_spacing for p in here.scans)
        self._goal = _Goal(cells, scan)
        if scan:
            here.scans.append(np.array(end, float))
            self._queue.append(_Scan(math.radians(self.config.scan_deg)))
        else:
            centre = cells.mean(axis=0)
            self._queue.append(_Face(float(centre[0]), float(centre[1])))
        return self._next_command(obs)

    def _next_command(self, obs: Observation):
        command = self._queue.pop(0)
        if isinstance(command, (_Face, _Scan)):
            self._arrived = True
        if isinstance(command, _Scan):
            return Turn(command.angle)
        if isinstance(command, _Face):
            bearing = math.atan2(command.y - obs.pose[1], command.x - obs.pose[0])
            return Turn(float((bearing - obs.pose[2] + math.pi) % (2 * math.pi) - math.pi))
        return command

    def _choose(self, obs: Observation, grid: FloorGrid, planner: Planner, here: _Floor,
                reach: float | None = None) -> tuple[np.ndarray, np.ndarray] | None:
        """(the chosen frontier's cells as world xy (k, 2), its goal mask) or None when none is
        reachable from within `reach` metres of it (default `FrontierConfig.reach`)."""
        labels, sizes = self._frontiers(grid, here)
        dist = planner.distances(obs.pose[:2])
        if dist is None or not len(sizes):
            return None
        res = grid.resolution
        # Goals of a piece: the cells it reaches through free cells (never through a wall), each
        # taken by one piece; of those on a coarse lattice, the one that sees the most unknown.
        reach = self.config.reach if reach is None else reach
        steps = int(math.ceil((planner.keep_off + res / 2 + reach) / res))
        owner = _grow(labels, grid.states == FREE, steps)
        lattice = max(1, int(round(self.config.view_step / res)))
        rows, cols = np.nonzero((owner > 0) & ~planner.blocked & np.isfinite(dist) & (planner.penalty <= 0.5))
        on = (rows % lattice == 0) & (cols % lattice == 0)
        rows, cols = rows[on], cols[on]
        if not len(rows):
            return None
        gain = unknown_in_view(grid, rows, cols)
        piece = owner[rows, cols]
        # Per piece its best view: the most unknown, then the nearest, then raster order.
        order = np.lexsort((dist[rows, cols], -gain, piece))
        first = order[np.r_[True, piece[order][1:] != piece[order][:-1]]]
        # A piece no spot near it sees into (by the map's walls: they may be gaps seen as walls) waits
        # until every one with a view is done; a visit that does not shrink it blacklists it then.
        cost = dist[rows[first], cols[first]] + np.where(gain[first] < self.config.min_view, _NO_VIEW, 0.0)
        k = int(first[np.lexsort((piece[first], cost))[0]])
        goal = np.zeros(grid.shape, bool)
        goal[rows[k], cols[k]] = True
        return grid.centres(*np.nonzero(labels == piece[k])), goal

    def _frontiers(self, grid: FloorGrid, here: _Floor) -> tuple[np.ndarray, np.ndarray]:
        """(labels (ny, nx) int of the frontier pieces, 0 elsewhere; their sizes (n,)).

        Frontiers of at least `min_cells` cells, less the blacklisted cells, cut into pieces of
        `piece` metres square: a long frontier (a room's far side seen through its door) is visited,
        and given up, piece by piece."""
        cells = frontier_cells(grid, self._gap_cells(grid))
        if here.blacklist:
            cells &= ~_near(grid, np.vstack(here.blacklist), self.config.blacklist_radius)
        labels, n = ndimage.label(cells, structure=np.ones((3, 3), bool))
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        labels[sizes[labels] < self.config.min_cells] = 0
        tile = max(1, int(round(self.config.piece / grid.resolution)))
        rows, cols = np.nonzero(labels)
        keys = (labels[rows, cols].astype(np.int64) * (grid.shape[0] // tile + 1) + rows // tile) \
            * (grid.shape[1] // tile + 1) + cols // tile
        _, piece = np.unique(keys, return_inverse=True)
        out = np.zeros(grid.shape, np.int64)
        out[rows, cols] = piece.reshape(-1) + 1
        return out, np.bincount(out.ravel(), minlength=int(out.max()) + 1)[1:]

    def _grid(self, obs: Observation, here: _Floor) -> FloorGrid:
        """The map of the floor it stands on, specks of depth noise and the ground around its own path
        taken as free, and the boxes of objects the map may not show whole (a mat on the floor, a
        round pot) as obstacles."""
        return own_map(obs, self.setup.robot, np.array(here.trace), self.config.blind_radius)

    def _gap_cells(self, grid: FloorGrid) -> int:
        return int(round(self.config.min_gap / grid.resolution))

    def _planner(self, grid: FloorGrid, here: _Floor) -> SoftPlanner:
        planner = SoftPlanner(grid, self.radius, PlannerConfig(self.config.clearance), soft=self.config.soft_clearance)
        for xy in here.learned:
            planner.block(xy, _BUMP_RADIUS)
        return planner

    # -- checking, blacklisting, floors -------------------------------------------------------------

    def _still_good(self, obs: Observation, here: _Floor) -> bool:
        """Whether the goal's frontier is still mostly there on the map as it is now, and the next
        leg still clear of what the map shows now (beyond the robot's own spot)."""
        grid = self._grid(obs, here)
        if self._remaining(grid, self._goal.cells) <= 1 - self.config.shrink:
            return False
        a, leg = obs.pose[:2], self._queue[0]
        b = np.array([leg.x, leg.y])
        n = max(2, int(math.ceil(np.hypot(*(b - a)) / (grid.resolution / 3))) + 1)
        points = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        points = points[np.hypot(*(points - a).T) > _OWN_SPOT]
        return bool(self._planner(grid, here).free(points).all()) if len(points) else True

    def _remaining(self, grid: FloorGrid, cells: np.ndarray) -> float:
        """Share of `cells` (world xy) that still lie on or next to a frontier cell of `grid`."""
        near = ndimage.binary_dilation(frontier_cells(grid, self._gap_cells(grid)), np.ones((3, 3), bool))
        rows, cols = grid.cells(cells)
        inside = grid.inside(rows, cols)
        hit = np.zeros(len(rows), bool)
        hit[inside] = near[rows[inside], cols[inside]]
        return float(hit.mean()) if len(hit) else 0.0

    def _blacklist(self, here: _Floor, cells: np.ndarray) -> None:
        here.blacklist.append(np.asarray(cells, float).reshape(-1, 2))
        self.counts["blacklisted"] += 1

    def _next_floor(self, obs: Observation, here: _Floor):
        """Carried up (then down) to a floor not explored yet; Stop when no floor is left."""
        here.done = True
        self._goal = None
        self._queue.clear()
        for up in (True, False):
            there = obs.floor + (1 if up else -1)
            if (obs.floor, up) in self._tried or (there in self._floors and self._floors[there].done):
                continue
            self._tried.add((obs.floor, up))
            self.counts["floor_requests"] += 1
            return Carry(up=up)
        self._stopped = "no frontier left on any floor it reached"
        return Stop()


@dataclass(frozen=True)
class _Face:
    """Internal to the queue: at the goal, turn to face (x, y) (metres, odometry frame)."""

    x: float
    y: float


@dataclass(frozen=True)
class _Scan:
    """Internal to the queue: at the goal, look around (turn by `angle` radians)."""

    angle: float


def _grow(labels: np.ndarray, passable: np.ndarray, steps: int) -> np.ndarray:
    """`labels` ((ny, nx) int, 0 unlabelled) grown `steps` cells (8-connected) through `passable`
    cells; where two labels meet, the larger takes the cell."""
    out = labels.copy()
    for _ in range(steps):
        grown = ndimage.grey_dilation(out, size=(3, 3))
        take = (out == 0) & passable & (grown > 0)
        if not take.any():
            break
        out[take] = grown[take]
    return out


def _near(grid: FloorGrid, xy: np.ndarray, radius: float) -> np.ndarray:
    """(ny, nx) bool: cells whose centre lies within `radius` metres of a point of `xy` ((k, 2))."""
    mask = np.zeros(grid.shape, bool)
    rows, cols = grid.cells(xy)
    ok = grid.inside(rows, cols)
    mask[rows[ok], cols[ok]] = True
    if not mask.any():
        return mask
    return ndimage.distance_transform_edt(~mask) * grid.resolution <= radius


class PlacesFrontierExplorer(FrontierExplorer):
    """The ``frontier-places`` policy: goals on the places of the latest graph snapshot (see the module docstring)."""

    def _choose(self, obs: Observation, grid: FloorGrid, planner: Planner, here: _Floor,
                reach: float | None = None) -> tuple[np.ndarray, np.ndarray] | None:
        labels, sizes = self._frontiers(grid, here)
        big = np.isin(labels, np.flatnonzero(sizes >= self.config.min_cells) + 1)
        dist = planner.distances(obs.pose[:2])
        places = np.array([p["position"][:2] for p in obs.graph().nodes(Layer.PLACES)
                           if abs(p["position"][2] - grid.elevation) < 0.5]).reshape(-1, 2)
        if dist is not None and big.any() and len(places):
            rows, cols = grid.cells(places)
            ok = grid.inside(rows, cols)
            rows, cols, places = rows[ok], cols[ok], places[ok]
            free = ~planner.blocked[rows, cols] & np.isfinite(dist[rows, cols])
            steps = int(math.ceil(self.config.place_reach / grid.resolution))
            owner = _grow(np.where(big, labels, 0), grid.states == FREE, steps)
            seen = free & (owner[rows, cols] > 0)
            if seen.any():
                cost = np.where(seen, dist[rows, cols], np.inf)
                k = int(np.argmin(cost))
                best = owner[rows[k], cols[k]]
                goal = np.zeros(grid.shape, bool)
                goal[rows[k], cols[k]] = True
                r, c = np.nonzero(labels == best)
                return grid.centres(r, c), goal
        return super()._choose(obs, grid, planner, here, reach)
