"""Driving a planned path with the navigation env's discrete actions.

The robot turns in 30-degree steps and drives 0.25 m at a time, so it cannot follow a line of any
heading exactly: at each step it aims at the next waypoint, turns when the waypoint lies more than
half a turn step off its heading, and drives otherwise. It stays within a few centimetres of the
line (the planner's clearance keeps that much room), and zigzags at most 1/cos(15 deg) - 1, 3.5%,
longer than the line.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np

from simharness.sim.actions import FORWARD_STEP, MOVE_FORWARD, TURN_ANGLE, TURN_LEFT, TURN_RIGHT

#: A waypoint closer than this is passed (m): half a step and the sideways error of a heading half
#: a turn step off (sqrt(0.125^2 + (0.25 sin 15 deg)^2) = 0.141), so that of two steps either side
#: of it one is near enough.
REACHED = 0.15
#: Poses a manoeuvre search expands at most: the few hundred round a tight spot.
MANOEUVRE_POSES = 1000


def heading_error(pose: np.ndarray, point: np.ndarray) -> float:
    """Radians from the robot's heading to the bearing of `point` ((2,) world), in [-pi, pi)."""
    bearing = math.atan2(point[1] - pose[1], point[0] - pose[0])
    return (bearing - pose[2] + math.pi) % (2 * math.pi) - math.pi


def turn_towards(error: float) -> int | None:
    """TURN_LEFT or TURN_RIGHT to bring a heading `error` (radians) within half a turn step, or
    None when it is within already."""
    if abs(error) <= TURN_ANGLE / 2 + 1e-9:
        return None
    return TURN_LEFT if error > 0 else TURN_RIGHT


class Follower:
    """The actions along one path (world (x, y) waypoints, (k, 2))."""

    def __init__(self, waypoints: np.ndarray) -> None:
        self.waypoints = np.asarray(waypoints, float)
        self.next = 1 if len(self.waypoints) > 1 else 0

    @property
    def finished(self) -> bool:
        """Whether every waypoint is passed."""
        return self.next >= len(self.waypoints)

    def action(self, pose: np.ndarray) -> int | None:
        """The next action from `pose` (x, y, yaw), or None once the path's end is reached.

        A waypoint is passed when the robot is near it, or (but for the last) beyond the line through
        it square to the way there: turning back for one it stepped past would only step past again."""
        while not self.finished and (math.dist(pose[:2], self.waypoints[self.next]) < REACHED or self._beyond(pose)):
            self.next += 1
        if self.finished:
            return None
        turn = turn_towards(heading_error(pose, self.waypoints[self.next]))
        return MOVE_FORWARD if turn is None else turn

    def ahead(self, pose: np.ndarray, metres: float) -> np.ndarray:
        """(2,) world: the point `metres` on along the current leg from the robot's place on it (its
        projection), at most the leg's end."""
        w = self.waypoints
        i = min(self.next, len(w) - 1)
        a, b = w[max(i - 1, 0)], w[i]
        leg = float(np.hypot(*(b - a)))
        if leg < 1e-9:
            return b
        along = float(np.dot(pose[:2] - a, b - a)) / leg
        return a + (b - a) * min(max(along, 0.0) + metres, leg) / leg

    def _beyond(self, pose: np.ndarray) -> bool:
        i = self.next
        if i == 0 or i >= len(self.waypoints) - 1:
            return False
        w, before = self.waypoints[i], self.waypoints[i - 1]
        return float(np.dot(pose[:2] - w, w - before)) > 0


def manoeuvre(pose: np.ndarray, aim: np.ndarray, step_ok: Callable[[np.ndarray, float], bool], *,
              reach: float = REACHED, arrived: Callable[[np.ndarray], bool] | None = None,
              budget: int = MANOEUVRE_POSES) -> list[int] | None:
    """The fewest actions (30-degree turns and 0.25 m steps) that bring the robot from `pose` (x, y,
    yaw) to within `reach` metres of `aim` ((2,) world), or (with `arrived`) to a pose (x, y, yaw)
    it accepts, every step one that `step_ok(xy, yaw)` (from (2,) world xy at heading yaw) allows;
    None when none is found in `budget` poses.

    For a tight spot where steering at a waypoint would collide: A* over the poses the actions reach
    (to 1 cm and a turn step), with the straight-line steps left as its heuristic. The robot's
    lateral position is set only by combinations of steps at several headings, which this finds."""
    def key(x: float, y: float, yaw: float) -> tuple[int, int, int]:
        return round(x / 0.01), round(y / 0.01), round(yaw / TURN_ANGLE) % 12

    def rest(x: float, y: float) -> float:
        return max(0.0, math.hypot(aim[0] - x, aim[1] - y) - reach) / FORWARD_STEP

    x0, y0, yaw0 = (float(v) for v in pose[:3])
    heap = [(rest(x0, y0), 0, 0, (x0, y0, yaw0), ())]
    seen, count = {key(x0, y0, yaw0)}, 1
    for _ in range(budget):
        if not heap:
            return None
        _, cost, _, (x, y, yaw), actions = heapq.heappop(heap)
        if (math.hypot(aim[0] - x, aim[1] - y) < reach) if arrived is None else arrived(np.array([x, y, yaw])):
            return list(actions)
        moves = [(TURN_LEFT, (x, y, yaw + TURN_ANGLE)), (TURN_RIGHT, (x, y, yaw - TURN_ANGLE))]
        if step_ok(np.array([x, y]), yaw):
            moves.append((MOVE_FORWARD, (x + FORWARD_STEP * math.cos(yaw), y + FORWARD_STEP * math.sin(yaw), yaw)))
        for action, state in moves:
            k = key(*state)
            if k not in seen:
                seen.add(k)
                heapq.heappush(heap, (cost + 1 + rest(*state[:2]), cost + 1, count, state, (*actions, action)))
                count += 1
    return None
