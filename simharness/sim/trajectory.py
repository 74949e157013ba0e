"""Tours through an apartment: one per floor, entering every room through its doors and scanning it.

A tour starts in the floor's hub (the room with the most doors: the corridor where there is one),
visits the rooms nearest-first by path length, and at each room's scan point turns a full circle
in place, which sweeps the camera over every wall of the room. Paths are planned on the floor's
occupancy grid inflated by the robot's radius and the world's collision margin, with Dijkstra on
the 8-connected grid, then shortcut by line of sight, tested exactly against the inflated
obstacle outlines (so a shortcut never grazes a corner that lies between grid cells). Poses are
sampled at the robot's fps, driving at most ``speed / fps`` and turning at most
``turn_rate / fps`` between frames, never both at once. Every pose is checked against the
world's collision test before a tour is returned.

A room's scan point is the reachable cell inside it with the largest clearance, away from its
doors, from which the camera can see the room's floor. Where no cell inside a room gives a view of
its floor (a tiny closet whose walls are nearer than the camera's lowest view ray reaches), the
robot stands in front of the room's door, outside it, and looks in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage, sparse
from scipy.sparse import csgraph
from shapely.geometry import Polygon

from scenes.model import Room, Scene
from simharness.errors import HarnessError, UsageError
from simharness.sim.grid import grid_graph
from simharness.sim.robot import RobotConfig, camera_poses, wrap_angle
from simharness.sim.world import World, first_collision

# Extra inflation of the planning grid over the exact outlines: a step between neighbouring free
# cell centres sags toward an obstacle by at most (cell diagonal / 2)^2 / (2 * radius), ~3 mm.
GRID_SLACK = 0.005
DOOR_KEEPOFF = 0.6  # scan points keep this far from door centres where the room allows (m)
PEEK_RANGE = 1.5  # a robot looking into a room from outside stands within this of its door (m)
# View rays that test whether a scan point sees a room's floor: depressions below the camera's
# optical axis that any RGB-D preset's vertical field of view (58 degrees and up) contains.
_VIEW_OFFSETS_DEG = (-10.0, 0.0, 10.0, 20.0, 25.0)
_VIEW_AZIMUTHS = 72
_SIGHT_BATCH = 16  # sight lines a shortcut tests per call
_QUAD_SEGS = 16  # segments per quarter circle of the buffered obstacle outlines
_SLACK = 1e-9  # relative slack when sizing motion steps, so exact multiples do not add a step


@dataclass(frozen=True)
class Trajectory:
    """A camera trajectory on one floor.

    Attributes
    ----------
    floor_index : int
        The floor it runs on.
    poses : (N, 4, 4) float64
        ``T_world_camera`` of each frame (OpenCV camera axes).
    timestamps : (N,) float64
        Seconds from the start, uniform at the robot's fps.
    base : (N, 3) float64
        Robot base (x, y, yaw) of each frame: metres, radians in [-pi, pi), world.
    rooms_visited : list of str
        Ids of the rooms scanned, in the order they were scanned.
    """

    floor_index: int
    poses: np.ndarray
    timestamps: np.ndarray
    base: np.ndarray
    rooms_visited: list[str]

    def __post_init__(self) -> None:
        n = len(self.timestamps)
        if self.poses.shape != (n, 4, 4) or self.base.shape != (n, 3):
            raise HarnessError(f"trajectory arrays disagree: poses {self.poses.shape}, base {self.base.shape}, "
                               f"{n} timestamps; expected ({n}, 4, 4) and ({n}, 3)")

    def __len__(self) -> int:
        return len(self.timestamps)


def plan_tours(scene: Scene, world: World | None = None, robot: RobotConfig = RobotConfig(), *,
               rng_or_seed: int | np.random.Generator = 0, resolution: float = 0.05) -> list[Trajectory]:
    """One tour per floor of `scene`, in floor order (see `plan_tour`).

    Each floor gets its own random stream spawned from `rng_or_seed`. Without a `world`, one is
    built for the call and closed after it.
    """
    if world is None:
        with World(scene) as w:
            return plan_tours(scene, w, robot, rng_or_seed=rng_or_seed, resolution=resolution)
    streams = np.random.default_rng(rng_or_seed).spawn(len(scene.floors))
    return [plan_tour(scene, world, robot, floor_index=f.index, rng_or_seed=s, resolution=resolution)
            for f, s in zip(sorted(scene.floors, key=lambda f: f.index), streams)]


def plan_tour(scene: Scene, world: World, robot: RobotConfig = RobotConfig(), *, floor_index: int,
              rng_or_seed: int | np.random.Generator = 0, resolution: float = 0.05) -> Trajectory:
    """A tour of floor `floor_index` that enters and scans every room of it.

    Parameters
    ----------
    scene : Scene
    world : World
        The world of `scene`; its collision test checks every pose.
    robot : RobotConfig
        Body, camera mount and motion limits.
    floor_index : int
    rng_or_seed : int or numpy.random.Generator
        Decides the choices without a best answer: the start heading and the direction of each turn.
    resolution : float
        Planning grid cell (m).

    Raises
    ------
    HarnessError
        A room from which no reachable pose sees its floor, or a planned pose that collides.
    """
    rng = np.random.default_rng(rng_or_seed)
    floor = next((f for f in scene.floors if f.index == floor_index), None)
    if floor is None:
        raise UsageError(f"floor_index = {floor_index!r}: the scene has floors {sorted(f.index for f in scene.floors)}")
    rooms = [r for r in scene.rooms if r.floor == floor.id]
    doors = [d for d in scene.doors if d.floor == floor.id]
    keep_off = robot.radius + world.margin
    occupied, origin = world.occupancy(floor_index, resolution, keep_off + GRID_SLACK, robot=robot)
    # Buffered corners are polygons inscribed in their arcs: grown so that they hold the true arcs.
    blocked = world.footprints(floor_index, robot).buffer(keep_off / math.cos(math.pi / (4 * _QUAD_SEGS)),
                                                          quad_segs=_QUAD_SEGS)
    shapely.prepare(blocked)
    grid = _Grid(~occupied, origin, resolution, blocked)
    bare, _ = world.occupancy(floor_index, resolution, 0.0, robot=robot)
    clearance = ndimage.distance_transform_edt(~bare) * resolution
    graph = grid.graph()

    def door_count(r: Room) -> int:
        return sum(r.id in d.rooms for d in doors)

    hub = max(rooms, key=lambda r: (door_count(r), r.label == "corridor"))  # max keeps the first of ties
    view = _Viewer(world, floor.elevation, robot)
    start = _scan_cell(hub, grid, clearance, doors, view, reachable=grid.free.ravel())
    if start is None:
        raise HarnessError(f"floor {floor_index}: the robot (radius {robot.radius} m) finds no free pose in the hub "
                           f"room {hub.id} ({hub.label}) from which it sees the floor")
    _, component = csgraph.connected_components(graph, directed=False)
    reach = component == component[start]  # the cells a path from the start reaches
    order = [hub] + [r for r in rooms if r is not hub]
    cells = [start]
    for r in order[1:]:
        c = _scan_cell(r, grid, clearance, doors, view, reach)
        if c is None:
            raise HarnessError(f"room {r.id} ({r.label}) on floor {floor_index} cannot be reached: no pose reachable "
                               f"from {hub.id} lets a robot of radius {robot.radius} m see its floor")
        cells.append(c)
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=cells, return_predecessors=True)

    motion = Motion(*grid.xy(start), float(rng.uniform(-math.pi, math.pi)), robot)
    motion.turn(float(rng.choice([-1.0, 1.0])) * 2 * math.pi)
    visited, here = [0], 0
    while len(visited) < len(order):
        left = [k for k in range(len(order)) if k not in visited]
        nxt = min(left, key=lambda k: (dist[here, cells[k]], k))
        path = grid.path(pred[here], cells[here], cells[nxt])
        for xy in grid.shortcut(path)[1:]:
            motion.drive_to(*xy)
        motion.turn(float(rng.choice([-1.0, 1.0])) * 2 * math.pi)
        visited.append(nxt)
        here = nxt

    base = np.array(motion.rows)
    traj = Trajectory(floor_index, camera_poses(base, floor.elevation, robot), np.arange(len(base)) / robot.fps, base,
                      [order[k].id for k in visited])
    check_trajectory(world, traj, robot)
    return traj


def check_trajectory(world: World, trajectory: Trajectory, robot: RobotConfig, slack: float = 1e-6) -> None:
    """Raise `HarnessError` naming the first pose that collides or the first step over the limits.

    Every pose is tested with ``world.robot_collides``; consecutive poses may differ by at most
    ``speed / fps`` in xy and ``turn_rate / fps`` in yaw (plus `slack`), and timestamps must
    advance by ``1 / fps``.
    """
    k = trajectory.floor_index
    first = first_collision(world, trajectory.base, k, robot)
    if first is not None:
        i, hits = first
        x, y, _ = trajectory.base[i]
        raise HarnessError(f"trajectory on floor {k}: pose {i} at ({x:.3f}, {y:.3f}) m collides with "
                           f"{', '.join(hits)}")
    step = np.diff(trajectory.base, axis=0)
    moved = np.hypot(step[:, 0], step[:, 1])
    turned = np.abs(wrap_angle(step[:, 2]))
    for name, v, limit in (("moves", moved, robot.step_length), ("turns", turned, robot.step_angle),
                           ("time step", np.abs(np.diff(trajectory.timestamps) - 1 / robot.fps), 0.0)):
        bad = np.flatnonzero(v > limit + slack)
        if len(bad):
            i = int(bad[0])
            raise HarnessError(f"trajectory on floor {k}: pose {i + 1} {name} {v[i]:.6f} from pose {i}; "
                               f"the limit is {limit:.6f}")


class _Grid:
    """A free-space grid: cell (i, j) is centred at ``origin + ((j + 0.5) * res, (i + 0.5) * res)``.

    `blocked` is the exact region the robot's centre must keep out of (the inflated obstacles).
    """

    def __init__(self, free: np.ndarray, origin: np.ndarray, res: float, blocked: shapely.Geometry) -> None:
        self.free, self.origin, self.res, self.blocked = free, origin, res, blocked
        ny, nx = free.shape
        jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
        self.centres = np.stack([origin[0] + (jj.ravel() + 0.5) * res, origin[1] + (ii.ravel() + 0.5) * res], axis=1)

    def xy(self, cell: int) -> tuple[float, float]:
        return float(self.centres[cell, 0]), float(self.centres[cell, 1])

    def graph(self) -> sparse.csr_matrix:
        """8-connected graph of free cells, edge weights in metres; diagonals never cut a corner."""
        return grid_graph(self.free, self.res)

    def path(self, pred: np.ndarray, source: int, target: int) -> np.ndarray:
        """(n, 2) cell centres from `source` to `target` along a Dijkstra predecessor row."""
        cells = [target]
        while cells[-1] != source:
            cells.append(int(pred[cells[-1]]))
        return self.centres[cells[::-1]]

    def shortcut(self, path: np.ndarray) -> list[np.ndarray]:
        """Waypoints of `path` after greedy line-of-sight shortcuts (the first and last kept): from
        each waypoint, the farthest cell before the first one it cannot see straight."""
        out, i = [path[0]], 0
        while i < len(path) - 1:
            j = i + 1
            # The sight lines to the next cells are tested a batch at a time, in one call.
            while j + 1 < len(path):
                ahead = path[j + 1:j + 1 + _SIGHT_BATCH]
                lines = shapely.linestrings(np.stack([np.broadcast_to(path[i], ahead.shape), ahead], axis=1))
                blocked = np.flatnonzero(shapely.intersects(lines, self.blocked))
                if len(blocked):
                    j += int(blocked[0])
                    break
                j += len(ahead)
            out.append(path[j])
            i = j
        return out


class _Viewer:
    """Whether a camera at a cell sees a room's floor, over a full turn, by ray casts."""

    def __init__(self, world: World, elevation: float, robot: RobotConfig) -> None:
        self.world, self.elevation = world, elevation
        self.height = elevation + robot.camera_height
        az = np.linspace(0.0, 2 * math.pi, _VIEW_AZIMUTHS, endpoint=False)
        down = np.radians([-robot.camera_pitch_deg + o for o in _VIEW_OFFSETS_DEG])
        down = down[(down > math.radians(1.0)) & (down < math.pi / 2)]  # rays that reach the floor
        a, d = np.meshgrid(az, down)
        reach = robot.camera_height / np.sin(d) + 0.05
        self.offsets = np.stack([np.cos(a) * np.cos(d) * reach, np.sin(a) * np.cos(d) * reach,
                                 -np.sin(d) * reach], axis=-1).reshape(-1, 3)
        # Where each ray crosses the floor's plane, from the cell. A hit counts as floor within 1 mm of
        # that plane, so within 1 mm / tan(depression) of the crossing horizontally: a ray whose
        # crossing lies farther than that (and a centimetre for rounding) from a room cannot see its
        # floor, and only the others are cast. The answer is the same as casting every ray.
        self.crossings = self.offsets[:, :2] * (robot.camera_height / -self.offsets[:, 2:])
        self.slack = 1e-3 / math.tan(float(d.min())) + 0.01
        self._near: dict[str, shapely.Geometry] = {}  # each room's outline grown by the slack, prepared

    def sees_floor(self, xy: tuple[float, float], room: Room) -> bool:
        near = self._near.get(room.id)
        if near is None:
            near = self._near[room.id] = Polygon(room.polygon).buffer(self.slack)
            shapely.prepare(near)
        ends = self.crossings + xy
        rays = np.flatnonzero(shapely.contains_xy(near, ends[:, 0], ends[:, 1]))
        if not len(rays):
            return False
        origin = np.array([xy[0], xy[1], self.height])
        hit, pos, nrm = self.world.cast_rays(np.broadcast_to(origin, (len(rays), 3)), origin + self.offsets[rays])
        on_floor = hit & (np.abs(pos[:, 2] - self.elevation) < 1e-3) & (nrm[:, 2] > 0.9)
        return bool(on_floor.any() and shapely.contains_xy(Polygon(room.polygon), pos[on_floor, 0],
                                                            pos[on_floor, 1]).any())


def _scan_cell(room: Room, grid: _Grid, clearance: np.ndarray, doors, view: _Viewer,
               reachable: np.ndarray) -> int | None:
    """The cell a robot scans `room` from, or None when no reachable cell sees its floor."""
    c = grid.centres
    ok = grid.free.ravel() & reachable
    inside = np.flatnonzero(ok & shapely.contains_xy(Polygon(room.polygon), c[:, 0], c[:, 1]))
    mine = [d for d in doors if room.id in d.rooms]
    near = np.array([[d.center[0], d.center[1]] for d in mine]).reshape(-1, 2)

    def door_distance(cells: np.ndarray) -> np.ndarray:
        if not len(near):
            return np.full(len(cells), np.inf)
        return np.min(np.linalg.norm(c[cells, None, :] - near[None], axis=2), axis=1)

    # Inside the room: away from doors first, then by clearance (stable sort keeps grid order on ties).
    key = np.lexsort((-clearance.ravel()[inside], door_distance(inside) < DOOR_KEEPOFF))
    for cell in inside[key]:
        if view.sees_floor(grid.xy(int(cell)), room):
            return int(cell)
    # Outside, in front of one of its doors, nearest to the door first.
    outside = np.flatnonzero(ok)
    dd = door_distance(outside)
    outside = outside[dd < PEEK_RANGE]
    for cell in outside[np.argsort(dd[dd < PEEK_RANGE], kind="stable")]:
        if view.sees_floor(grid.xy(int(cell)), room):
            return int(cell)
    return None


class Motion:
    """Base poses sampled at the robot's fps; turns in place and straight drives, never both.

    `rows` holds every (x, y, yaw) so far (metres, radians, world), the first the start. Tours are
    made of its `turn` and `drive_to`, and so are an exploring robot's moves, with the same
    arithmetic: a replay of a tour's moves gives its poses bit for bit.
    """

    def __init__(self, x: float, y: float, yaw: float, robot: RobotConfig) -> None:
        self.robot = robot
        self.rows: list[tuple[float, float, float]] = [(x, y, wrap_angle(yaw))]

    def turn(self, angle: float) -> None:
        """Turn by `angle` radians (positive counter-clockwise), any size."""
        x, y, yaw = self.rows[-1]
        n = int(math.ceil(abs(angle) / self.robot.step_angle * (1 - _SLACK)))
        self.rows += [(x, y, wrap_angle(yaw + angle * k / n)) for k in range(1, n + 1)]

    def drive_to(self, x1: float, y1: float) -> None:
        """Turn the short way to face (x1, y1), then drive there."""
        x, y, yaw = self.rows[-1]
        length = math.hypot(x1 - x, y1 - y)
        if length < 1e-9:
            return
        heading = math.atan2(y1 - y, x1 - x)
        self.turn(wrap_angle(heading - yaw))
        heading = self.rows[-1][2]
        n = int(math.ceil(length / self.robot.step_length * (1 - _SLACK)))
        self.rows += [(x + (x1 - x) * k / n, y + (y1 - y) * k / n, heading) for k in range(1, n + 1)]
