"""The graph agent: search the scene graph for the goal, then drive there on its own map and STOP.

Per episode: the goal's text goes through the LLM port to the graph search (`sg_pipeline.search`,
SayPlan-style). Of the nodes it answers, the agent takes the one it can reach soonest (an object's
box, or a room's polygon; a route's last room), plans on its map (`simharness.agents.planner`),
takes the stairs where the target lies on another floor (the staircase room the graph names), and
drives with the env's actions, learning the obstacles it bumps into and replanning. For an object
it stops where the box is in view (`simharness.agents.goals.ViewModel`), turns to face it and
stops; for a room, once well inside. It gives up (STOP, and says why in its report) when the
search fails, no path leads to the target, or it is blocked over and over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sg_pipeline.search import GraphView, SearchTask, search_many
from simharness.agents.drive import REACHED, Follower, heading_error, turn_towards
from simharness.agents.goals import Target, ViewModel, room_goal, staircase, target_of
from simharness.agents.planner import Planner, PlannerConfig
from simharness.agents.protocol import AgentReport, AgentSetup, Task
from simharness.errors import UsageError
from simharness.sim.actions import FLOOR_DOWN, FLOOR_UP, STOP

#: A step blocked this far ahead of the robot's centre (m) marks an obstacle of this radius there.
_BUMP_AHEAD, _BUMP_RADIUS = 0.3, 0.08
#: Metres inside a room's outline it counts as arrived; deeper in a staircase that refused the stairs.
_INSET, _DEEP = 0.15, 0.6


@dataclass(frozen=True)
class GraphAgentConfig:
    """How the graph agent plans and stops.

    Attributes
    ----------
    clearance : float
        Metres its edge keeps from mapped obstacles beyond its radius and collision margin.
    stop_margin : float
        Metres inside the success distance it stops at (room for its own errors).
    max_collisions : int
        Blocked steps in an episode after which it gives up as stuck.
    unknown_is_free : bool
        Plan through cells its map has as unknown.
    """

    clearance: float = 0.06
    stop_margin: float = 0.15
    max_collisions: int = 25
    unknown_is_free: bool = False

    def __post_init__(self) -> None:
        if not (self.clearance >= 0 and self.stop_margin >= 0 and self.max_collisions >= 1):
            raise UsageError(f"graph agent config {self}: clearance and stop_margin must be >= 0, max_collisions >= 1")


class GraphAgent:
    """A `simharness.agents.protocol.TaskAgent` that acts on a scene graph (see the module docstring)."""

    observations = ("pose", "camera_pose", "goal")

    def __init__(self, setup: AgentSetup, config: GraphAgentConfig = GraphAgentConfig()) -> None:
        self.setup, self.config = setup, config
        self.view = GraphView(setup.graph)
        self.model = ViewModel(setup)
        pc = PlannerConfig(config.clearance, config.unknown_is_free)
        self._base = [Planner(f, setup.robot.radius + setup.margin, pc) for f in setup.map.floors]
        self._goals: dict[tuple, np.ndarray] = {}
        self._task: Task | None = None

    # -- the protocol ---------------------------------------------------------------------------

    def reset(self, task: Task) -> None:
        self._task = task
        self._planners = [p.copy() for p in self._base]
        self._target: Target | None = None
        self._candidates: list[Target] | None = None
        self._follow: Follower | None = None
        self._goal_key: tuple | None = None
        self._collisions = 0
        self._deeper = self._deeper_tried = False
        self._done = False
        result = search_many(self.setup.llm, self.view, [SearchTask("goal", task.text, task.form)],
                             self.setup.search)[0]
        self._report = AgentReport(answer=tuple(result.path if task.form == "path" else result.nodes),
                                   search_failure=result.failure, calls=result.calls,
                                   prompt_tokens=result.prompt_tokens, completion_tokens=result.completion_tokens)
        nodes = result.path[-1:] if task.form == "path" else result.nodes
        if result.failure is None:
            self._candidates = [t for t in (target_of(self.setup.graph, n, self.setup.map) for n in nodes) if t]
        if not self._candidates:
            self._done = True

    def act(self, observation: dict, info: dict) -> int:
        if self._task is None:
            raise UsageError("act() before reset(): reset the agent with its task first")
        if self._done:
            return STOP
        pose = np.asarray(observation["pose"], float)
        floor = self.setup.map.floor_at(float(observation["camera_pose"][2, 3]) - self.setup.robot.camera_height).index
        if self._target is None:
            self._target = self._choose(pose, floor)
            self._report = _replace(self._report, target=self._target.node)
        if info.get("collided"):
            self._bumped(pose, floor)
        if info.get("floor_changed") or info.get("collided"):
            self._follow = None
        if self._done:
            return STOP
        return self._next(pose, floor, info)

    def report(self) -> AgentReport:
        return self._report

    # -- the episode ----------------------------------------------------------------------------

    def _next(self, pose: np.ndarray, floor: int, info: dict) -> int:
        t = self._target
        if floor != t.floor:
            stairs = staircase(self.setup.graph, self.setup.map, floor)
            if stairs is None:
                return self._give_up("no_path")
            # The map's staircase may lie off the true one: when the stairs were refused, deeper in.
            self._deeper = self._deeper or bool(info.get("invalid_action"))
            key = ("stairs", stairs.node, floor, self._deeper)
            goal = self._goal(key, floor, stairs)
            if self._arrived(goal, pose, floor):
                if info.get("invalid_action") and self._deeper_tried:
                    return self._give_up("no_path")
                self._deeper_tried = self._deeper
                return FLOOR_UP if t.floor > floor else FLOOR_DOWN
            return self._drive(pose, floor, key, goal)
        goal = self._goal(("target", t.node), floor, t)
        if self._arrived(goal, pose, floor):
            if t.kind == "object":
                turn = turn_towards(heading_error(pose, t.centre[:2]))
                if turn is not None:
                    return turn
            self._done = True
            return STOP
        return self._drive(pose, floor, ("target", t.node), goal)

    def _drive(self, pose: np.ndarray, floor: int, key: tuple, goal: np.ndarray) -> int:
        for _ in range(2):
            if self._follow is None or self._goal_key != key:
                path = self._planners[floor].plan(pose[:2], goal)
                if path is None:
                    return self._give_up("no_path")
                self._follow, self._goal_key = Follower(path.waypoints), key
            action = self._follow.action(pose)
            if action is not None:
                return action
            self._follow = None  # at the path's end but not arrived (stepped past the goal): plan again
        return self._give_up("stuck")

    def _goal(self, key: tuple, floor: int, target: Target) -> np.ndarray:
        """The goal cells of `target` on map floor `floor` (cached per agent: they depend on the map only)."""
        if key not in self._goals:
            grid = self.setup.map.floor(floor)
            free = ~self._base[floor].blocked
            if target.kind == "room":
                deep = key[0] == "stairs" and key[-1]
                self._goals[key] = room_goal(grid, target, inset=_DEEP if deep else _INSET) & free
            else:
                reach = self._task.success_distance - self.config.stop_margin - _box_slack(self.setup.graph, target)
                self._goals[key] = self.model.goal(grid, target, max(reach, 0.05), free)
        return self._goals[key]

    def _arrived(self, goal: np.ndarray, pose: np.ndarray, floor: int) -> bool:
        """Whether a goal cell's centre lies within `REACHED` of the robot (as a waypoint is passed)."""
        grid = self.setup.map.floor(floor)
        rows, cols = grid.cells(pose[None, :2])
        k = int(math.ceil(REACHED / grid.resolution))
        r0, c0 = max(int(rows[0]) - k, 0), max(int(cols[0]) - k, 0)
        near = np.argwhere(goal[r0:int(rows[0]) + k + 1, c0:int(cols[0]) + k + 1])
        if not len(near):
            return False
        centres = grid.centres(near[:, 0] + r0, near[:, 1] + c0)
        return bool((np.hypot(*(centres - pose[:2]).T) <= REACHED).any())

    def _choose(self, pose: np.ndarray, floor: int) -> Target:
        """The candidate reached soonest: on this floor by path length to its goal cells, else by
        path length to the stairs (then straight-line distance)."""
        best, best_cost = self._candidates[0], math.inf
        for t in self._candidates:
            if t.floor == floor:
                dist = self._planners[floor].distances(pose[:2])
                goal = self._goal(("target", t.node), floor, t)
                cost = float(dist[goal].min()) if dist is not None and goal.any() else math.inf
            else:
                cost = 1e3 + math.dist(pose[:2], t.centre[:2])
            if cost < best_cost:
                best, best_cost = t, cost
        return best

    def _bumped(self, pose: np.ndarray, floor: int) -> None:
        self._collisions += 1
        if self._collisions >= self.config.max_collisions:
            self._give_up("stuck")
            return
        ahead = pose[:2] + _BUMP_AHEAD * np.array([math.cos(pose[2]), math.sin(pose[2])])
        self._planners[floor].block(ahead, _BUMP_RADIUS)

    def _give_up(self, why: str) -> int:
        self._done = True
        self._report = _replace(self._report, gave_up=why)
        return STOP


def _box_slack(graph, target: Target) -> float:
    """How far a box's axis-aligned footprint may reach beyond the object's own (a turned object):
    half the difference of their diagonals."""
    bbox = graph.g.nodes[target.node].get("bbox") or {}
    ext = bbox.get("extents")
    if not ext or target.box is None:
        return 0.0
    return max(0.0, (math.hypot(*(target.box[1] - target.box[0])[:2]) - math.hypot(*ext[:2])) / 2)


def _replace(report: AgentReport, **kw) -> AgentReport:
    from dataclasses import replace

    return replace(report, **kw)
