"""The ``random`` exploration policy: a seeded baseline that drives to random places of its own map.

On each floor it looks around once, then drives, `RandomConfig.goals` times, to a cell drawn
uniformly from the free cells its map says it can reach, and looks around there; then it asks to
be carried to the next floor up (then down) it has not seen, and stops when there is none. Its
draws come from its own generator, seeded with the setup's seed, so a seed gives one walk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simharness.agents.costmap import SoftPlanner
from simharness.agents.exploration import ExplorerReport, ExploreSetup, Observation, own_map
from simharness.agents.planner import PlannerConfig
from simharness.errors import UsageError
from simharness.sim.commands import BLOCKED, Carry, DriveTo, Stop, Turn

#: The policy's stream of `numpy.random.default_rng([seed, _STREAM])`.
_STREAM = 23


@dataclass(frozen=True)
class RandomConfig:
    """How the random policy walks.

    Attributes
    ----------
    goals : int
        Random goals per floor.
    clearance : float
        Metres the robot's edge keeps from what its map holds as obstacles, beyond radius and margin.
    soft_clearance : float
        Metres more its paths keep where the room allows (`simharness.agents.costmap.SoftPlanner`).
    blind_radius : float
        Metres around its own path within which unknown cells count as free
        (`simharness.agents.exploration.with_trace`).
    scan_deg : float
        Degrees it turns at each goal to look around.
    """

    goals: int = 12
    clearance: float = 0.03
    soft_clearance: float = 0.1
    blind_radius: float = 0.6
    scan_deg: float = 360.0

    def __post_init__(self) -> None:
        if min(self.goals, self.clearance, self.soft_clearance, self.blind_radius, self.scan_deg) < 0:
            raise UsageError(f"random config {self}: goals, clearances, blind_radius and scan_deg must be >= 0")


class RandomExplorer:
    """The ``random`` policy (see the module docstring)."""

    def __init__(self, setup: ExploreSetup, config: RandomConfig = RandomConfig()) -> None:
        self.setup, self.config = setup, config
        self.rng = np.random.default_rng([setup.seed, _STREAM])
        self._goals: dict[int, int] = {}
        self._trace: dict[int, list[np.ndarray]] = {}
        self._queue: list = []
        self._tried: set[tuple[int, bool]] = set()
        self._stopped = "running"
        self.counts = {"goals": 0, "unreachable": 0, "blocked": 0}

    def report(self) -> ExplorerReport:
        return ExplorerReport(self._stopped, dict(self.counts))

    def act(self, obs: Observation):
        trace = self._trace.setdefault(obs.floor, [])
        if not trace or not np.array_equal(trace[-1], obs.pose[:2]):
            trace.append(obs.pose[:2].copy())
        if obs.status == BLOCKED:
            self.counts["blocked"] += 1
            self._queue.clear()
        if obs.floor_change is not None:
            self._queue.clear()
        if self._queue:
            return self._queue.pop(0)
        if obs.floor not in self._goals:
            self._goals[obs.floor] = 0
            return Turn(2 * math.pi)
        while self._goals[obs.floor] < self.config.goals:
            self._goals[obs.floor] += 1
            path = self._random_path(obs)
            if path is None:
                self.counts["unreachable"] += 1
                continue
            self.counts["goals"] += 1
            self._queue = [DriveTo(float(x), float(y)) for x, y in path[1:]]
            if self.config.scan_deg > 0:
                self._queue.append(Turn(math.radians(self.config.scan_deg)))
            if self._queue:
                return self._queue.pop(0)
        for up in (True, False):
            there = obs.floor + (1 if up else -1)
            if (obs.floor, up) in self._tried or self._goals.get(there, 0) >= self.config.goals:
                continue
            self._tried.add((obs.floor, up))
            return Carry(up=up)
        self._stopped = f"{self.config.goals} random goals on every floor it reached"
        return Stop()

    def _random_path(self, obs: Observation) -> np.ndarray | None:
        """Waypoints ((k, 2) odometry xy) to a reachable free cell drawn at random, or None."""
        grid = own_map(obs, self.setup.robot, np.array(self._trace[obs.floor]), self.config.blind_radius)
        planner = SoftPlanner(grid, self.setup.robot.radius + self.setup.margin, PlannerConfig(self.config.clearance),
                              soft=self.config.soft_clearance)
        dist = planner.distances(obs.pose[:2])
        if dist is None:
            return None
        cells = np.flatnonzero(np.isfinite(dist.ravel()) & ~planner.blocked.ravel() & (planner.penalty.ravel() <= 0.5))
        if not len(cells):
            return None
        goal = np.zeros(grid.shape, bool)
        goal.ravel()[cells[int(self.rng.integers(len(cells)))]] = True
        path = planner.plan(obs.pose[:2], goal)
        return None if path is None else path.waypoints
