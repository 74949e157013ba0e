"""How an exploring robot moves: the poses the world lets it take for each command of its policy.

`Mover` turns each command (`simharness.sim.commands`) into base poses sampled at the robot's fps
as tours are (`simharness.sim.trajectory.Motion`: at most ``speed / fps`` driven or ``turn_rate /
fps`` turned between two frames, never both), and checks every pose with the world's exact
collision test, with the sweep between two poses sampled every `SWEEP_STEP` metres. A move stops
before the first pose that collides (`BLOCKED`: the robot stays at the last free pose), and a
`Follow` before the first pose beyond the step limits (`INVALID`).

Frames: a policy knows where it is only from its odometry, so `Turn`, `DriveTo` and `Follow` are
given in its odometry frame and carried out relative to where it truly is (the odometry's error at
the start of the command moves the whole command with it, as on a robot that drives by its wheel
odometry); without drift the two frames are one and the poses are taken exactly as given. A
command with ``world=True`` gives true world poses: only an oracle knows them (the replayed
ground-truth tour).

Floors: `Stairs` is valid inside a staircase room with a flight that way and arrives at the
flight's landing on the other floor (`simharness.sim.stairs`, as in the navigation env); `Carry`
puts the robot at that landing (or at a given pose) from anywhere on the floor, for policies that
do not find the stairs themselves; `NO_FLOOR` says there is no floor that way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon

from scenes.model import Scene
from simharness.errors import UsageError
from simharness.sim.actions import FLOOR_DOWN, FLOOR_UP
from simharness.sim.commands import BLOCKED, COMMANDS, DONE, INVALID, NO_FLOOR, Carry, DriveTo, Follow, Stairs, Turn
from simharness.sim.robot import RobotConfig, wrap_angle
from simharness.sim.stairs import free_cells, landings
from simharness.sim.trajectory import Motion
from simharness.sim.world import World

#: A move's sweep between two poses is checked every this many metres (a tenth of a wall's thickness
#: would be finer than needed: the robot's 0.44 m body cannot pass a wall between two free poses
#: this close).
SWEEP_STEP = 0.1
#: Slack on the step limits of `Follow` (m, rad): poses planned at the limits pass.
LIMIT_SLACK = 1e-6


@dataclass(frozen=True)
class Moved:
    """What a command did.

    Attributes
    ----------
    status : str
        `DONE`, `BLOCKED` (a pose collided: the robot stopped before it), `INVALID` (stairs outside
        a staircase room, a pose beyond the step limits, a carry to a colliding pose) or `NO_FLOOR`.
    poses : list of (int, float, float, float)
        The true (floor index, x, y, yaw) of each pose taken, one frame each, in order.
    floor_change : str or None
        ``"stairs"`` or ``"carried"`` where the command changed floors.
    """

    status: str
    poses: list[tuple[int, float, float, float]] = field(default_factory=list)
    floor_change: str | None = None


class Mover:
    """The robot's true pose, moved by commands (see the module docstring).

    Parameters
    ----------
    scene : Scene
    world : World
        The world of `scene` (its collision test).
    robot : RobotConfig
    start : (int, float, float, float)
        The true (floor index, x, y, yaw) of the first frame.
    odometry : callable or None
        () -> the odometry's (x, y, yaw) of the latest pose (None: no drift, the true pose).
    """

    def __init__(self, scene: Scene, world: World, robot: RobotConfig, start: tuple[int, float, float, float],
                 odometry: Callable[[], tuple[float, float, float]] | None = None) -> None:
        self.world, self.robot, self.odometry = world, robot, odometry
        self.floors = {f.index for f in scene.floors}
        self._floor_of_room = {r.id: next(f.index for f in scene.floors if f.id == r.floor) for r in scene.rooms}
        self._polygons = {r.id: Polygon(r.polygon) for r in scene.rooms}
        self._landings = landings(scene, {k: free_cells(world, k, robot) for k in self.floors})
        k, x, y, yaw = start
        if world.robot_collides(x, y, yaw, k, robot):
            raise UsageError(f"start pose ({x:.3f}, {y:.3f}, {yaw:.3f}) on floor {k} collides; give a free pose")
        self.floor = k
        self._motion = Motion(x, y, yaw, robot)
        self._motion.rows[0] = (x, y, yaw)  # the given pose exactly (Motion wraps its yaw)

    @property
    def pose(self) -> tuple[int, float, float, float]:
        """The true (floor index, x, y, yaw) now."""
        return (self.floor, *self._motion.rows[-1])

    def room_at(self, k: int, x: float, y: float) -> str | None:
        """The room of floor `k` whose outline holds (x, y) (ground truth), None in a doorway."""
        p = shapely.Point(x, y)
        return next((rid for rid, poly in self._polygons.items() if self._floor_of_room[rid] == k and poly.covers(p)),
                    None)

    def execute(self, command) -> Moved:
        """Carry out `command` (one of `COMMANDS` but `Stop`)."""
        if isinstance(command, (Turn, DriveTo)):
            return self._move(command)
        if isinstance(command, Follow):
            return self._follow(command)
        if isinstance(command, (Stairs, Carry)):
            return self._change_floor(command)
        raise UsageError(f"command {command!r}: a policy gives one of {', '.join(c.__name__ for c in COMMANDS)}")

    # -- moves on a floor ---------------------------------------------------------------------

    def _to_true(self, world: bool) -> Callable[[float, float, float], tuple[float, float, float]]:
        """The map from the command's frame to the world: the odometry's error at this moment undone."""
        if world or self.odometry is None:
            return lambda x, y, yaw: (x, y, yaw)
        ox, oy, oyaw = self.odometry()
        tx, ty, tyaw = self._motion.rows[-1]
        d = tyaw - oyaw
        c, s = math.cos(d), math.sin(d)
        return lambda x, y, yaw: (tx + c * (x - ox) - s * (y - oy), ty + s * (x - ox) + c * (y - oy),
                                  float(wrap_angle(yaw + d)))

    def _move(self, command: Turn | DriveTo) -> Moved:
        m = self._motion
        before = len(m.rows)
        if isinstance(command, Turn):
            m.turn(float(command.angle))
        else:
            x, y, _ = self._to_true(command.world)(float(command.x), float(command.y), 0.0)
            m.drive_to(x, y)
        return self._accept(m.rows[before:], before)

    def _follow(self, command: Follow) -> Moved:
        poses = np.asarray(command.poses, np.float64).reshape(-1, 3)
        to_true = self._to_true(command.world)
        m, before = self._motion, len(self._motion.rows)
        for x, y, yaw in poses.tolist():
            tx, ty, tyaw = to_true(x, y, yaw)
            px, py, pyaw = m.rows[-1]
            if math.hypot(tx - px, ty - py) > self.robot.step_length + LIMIT_SLACK or \
                    abs(wrap_angle(tyaw - pyaw)) > self.robot.step_angle + LIMIT_SLACK:
                moved = self._accept(m.rows[before:], before)
                return Moved(INVALID if moved.status == DONE else moved.status, moved.poses)
            m.rows.append((tx, ty, tyaw))
        return self._accept(m.rows[before:], before)

    def _accept(self, new: list[tuple[float, float, float]], before: int) -> Moved:
        """Keep the new rows up to the first that collides (on its sweep from the one before)."""
        m, k = self._motion, self.floor
        kept = []
        for row in list(new):
            if self._collides(m.rows[before + len(kept) - 1], row, k):
                break
            kept.append(row)
        del m.rows[before + len(kept):]
        status = DONE if len(kept) == len(new) else BLOCKED
        return Moved(status, [(k, *r) for r in kept])

    def _collides(self, a: tuple[float, float, float], b: tuple[float, float, float], k: int) -> bool:
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(1, int(math.ceil(length / SWEEP_STEP)))
        # The sweep from a (free) to b, b itself last; a turn in place sweeps nothing a round body has not covered.
        for t in (np.arange(1, n + 1) / n).tolist():
            if self.world.robot_collides(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), b[2], k, self.robot):
                return True
        return False

    # -- floors -------------------------------------------------------------------------------

    def _change_floor(self, command: Stairs | Carry) -> Moved:
        k, x, y, yaw = self.pose
        action = FLOOR_UP if command.up else FLOOR_DOWN
        there = k + 1 if command.up else k - 1
        if there not in self.floors:
            return Moved(NO_FLOOR)
        if isinstance(command, Stairs):
            landing = self._landings.get((self.room_at(k, x, y), action))
            if landing is None:
                return Moved(INVALID)
            how = "stairs"
        elif command.to is not None:
            tx, ty, tyaw = (float(v) for v in command.to)
            if self.world.robot_collides(tx, ty, tyaw, there, self.robot):
                return Moved(INVALID)
            landing, yaw, how = (there, tx, ty), tyaw, "carried"
        else:
            ways = sorted((room, at) for (room, a), at in self._landings.items()
                          if a == action and self._floor_of_room[room] == k)
            if not ways:
                return Moved(NO_FLOOR)
            landing, how = ways[0][1], "carried"
        k, x, y = landing
        self.floor = k
        self._motion = Motion(x, y, yaw, self.robot)
        self._motion.rows[0] = (x, y, yaw)
        return Moved(DONE, [(k, x, y, yaw)], how)
