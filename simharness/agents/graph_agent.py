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
import shapely

from sg_pipeline.search import GraphView, SearchTask, search_many
from simharness.agents.drive import REACHED, Follower, heading_error, manoeuvre, turn_towards
from simharness.agents.goals import Target, ViewModel, cell_centres, room_goal, staircase, target_of
from simharness.agents.planner import Planner, PlannerConfig
from simharness.agents.protocol import AgentReport, AgentSetup, Task
from simharness.errors import UsageError
from simharness.sim.actions import (FLOOR_DOWN, FLOOR_UP, FORWARD_STEP, MOVE_FORWARD, STOP, TURN_ANGLE, TURN_LEFT,
                                    TURN_RIGHT)

#: A step blocked this far ahead of the robot's centre (m) marks an obstacle of this radius there:
#: about where its front met something its map lacks.
_BUMP_AHEAD, _BUMP_RADIUS = 0.3, 0.05
#: Metres inside a room's outline its goal cells lie; deeper in a staircase that refused the stairs.
_INSET, _DEEP = 0.1, 0.6
#: Metres inside the success distance its own pose must be to stop at an object.
_ARRIVAL_SLACK = 0.02
#: Paths replanned at a goal without arriving before it gives up as stuck; each goes to goal cells
#: this far away at least (m).
_MAX_REPLANS, _MOVE_ON = 6, 0.3
#: Clearance of the tight planner, the next resort through narrow places (m).
_TIGHT = 0.03
#: Metres along the path ahead a manoeuvre out of a tight spot aims for.
_MANOEUVRE_AHEAD = 0.5


@dataclass(frozen=True)
class GraphAgentConfig:
    """How the graph agent plans and stops.

    Attributes
    ----------
    clearance : float
        Metres its edge keeps from mapped obstacles beyond its radius and collision margin.
    stop_margin : float
        Metres inside the success distance its goal cells lie (it stops only where its own pose is
        within the distance, so this is room for a map's errors).
    max_collisions : int
        Blocked steps in an episode after which it gives up as stuck.
    unknown_is_free : bool
        Plan through cells its map has as unknown.
    """

    clearance: float = 0.06
    stop_margin: float = 0.02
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
        shared = _shared(setup, config)
        self.view, self.model, self._levels = shared.view, shared.model, shared.levels
        self._base = self._levels[0]
        self._goals, self._needs = shared.goals, shared.needs
        self._task: Task | None = None

    # -- the protocol ---------------------------------------------------------------------------

    def reset(self, task: Task) -> None:
        self._task = task
        self._ladder = [[p.copy() for p in level] for level in self._levels]
        self._planners, self._tight = self._ladder[0], self._ladder[1]
        self._level = 0
        self._target: Target | None = None
        self._candidates: list[Target] | None = None
        self._ranked: list[Target] = []
        self._follow: Follower | None = None
        self._goal_key: tuple | None = None
        self._collisions = self._replans = 0
        self._queue: list[int] = []
        self._moves: list[int] = []
        self._part_of: dict[tuple, int] = {}
        self._visits: dict[tuple, int] = {}
        self._bumps: set[tuple[int, int, int]] = set()
        self._deeper = self._deeper_tried = self._sidestepped = self._settle = False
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
            self._ranked = _rank(self, pose, floor)
            self._target = self._ranked.pop(0)
            self._report = _replace(self._report, target=self._target.node)
        if info.get("collided"):
            self._bumped(pose, floor)
        if info.get("floor_changed") or info.get("collided"):
            self._follow, self._queue, self._moves = None, [], []
        if self._done:
            return STOP
        return self._next(pose, floor, info)

    def report(self) -> AgentReport:
        return self._report

    # -- the episode ----------------------------------------------------------------------------

    def _next(self, pose: np.ndarray, floor: int, info: dict) -> int:
        t = self._target
        if floor != t.floor:
            stairs = self._staircase(floor)
            if stairs is None:
                return self._give_up("no_path")
            # The map's staircase may lie off the true one: when the stairs were refused, deeper in.
            self._deeper = self._deeper or bool(info.get("invalid_action"))
            key = ("stairs", stairs.node, floor, self._deeper)
            goal = self._goal(key, floor, stairs, pose[:2])
            if _arrived(self.setup.map.floor(floor), goal, pose):
                if info.get("invalid_action") and self._deeper_tried:
                    return self._give_up("no_path")
                self._deeper_tried = self._deeper
                return FLOOR_UP if t.floor > floor else FLOOR_DOWN
            return self._drive(pose, floor, key, goal)
        key = ("target", t.node)
        goal = self._goal(key, floor, t, pose[:2])
        if self._stop_here(goal, pose, floor, t):
            turn = turn_towards(heading_error(pose, t.centre[:2])) if t.kind == "object" else None
            if turn is not None:
                return turn
            self._done = True
            return STOP
        if self._queue:
            return self._queue.pop(0)
        return self._drive(pose, floor, key, goal, t)

    def _staircase(self, floor: int) -> Target | None:
        """`goals.staircase` of its graph and map, found once per floor (they depend on those only)."""
        if ("staircase", floor) not in self._goals:
            self._goals[("staircase", floor)] = staircase(self.setup.graph, self.setup.map, floor)
        return self._goals[("staircase", floor)]

    def _stop_here(self, goal: np.ndarray, pose: np.ndarray, floor: int, t: Target) -> bool:
        """Whether the robot stands where it may stop: inside a room; within reach of an object box
        with it in view (facing it, as it will turn to), or settled there."""
        if t.kind == "room":
            return bool(t.region.buffer(-_ARRIVAL_SLACK).covers(shapely.Point(*pose[:2])))
        return self._near_enough(pose, t) and (self._settle or self._viewable(floor, t, pose[:2]))

    def _viewable(self, floor: int, t: Target, xy: np.ndarray) -> bool:
        """Whether the target is in view from `xy` as its goal cells need (where no cell sees it: from
        its room)."""
        key = ("target", t.node)
        self._goal(key, floor, t, xy)
        need = self._needs[(*key, self._part_of[key])]
        if need <= 0:
            return t.space is None or bool(t.space.covers(shapely.Point(*xy)))
        return self.model.sees(self.setup.map.floor(floor), t, xy, need)

    def _drive(self, pose: np.ndarray, floor: int, key: tuple, goal: np.ndarray, target: Target | None = None) -> int:
        if self._moves and self._goal_key == key:
            return self._moves.pop(0)
        # Back at a pose it has stood at twice before: steering for the path's end goes round in a
        # circle (an end it cannot come within REACHED of), so it takes the end as reached.
        spot = (floor, *_bump_key(pose[:2], pose[2]))
        self._visits[spot] = self._visits.get(spot, 0) + 1
        if self._visits[spot] > 2 and self._follow is not None:
            self._follow.next = len(self._follow.waypoints)
        for _ in range(2):
            if self._follow is None or self._goal_key != key:
                far = goal & ~_near_cells(self.setup.map.floor(floor), pose, _MOVE_ON) if self._replans else goal
                path = self._plan(pose, floor, far if far.any() else goal)
                if path is None and key[0] == "target" and self._ranked:
                    # No way to this one: on to the next candidate the search answered.
                    self._target = self._ranked.pop(0)
                    self._report = _replace(self._report, target=self._target.node)
                    self._follow, self._replans = None, 0
                    return self._next(pose, floor, {})
                if path is None:
                    return self._give_up("no_path")
                self._follow, self._goal_key = Follower(path.waypoints), key
            action = self._follow.action(pose)
            if action is not None:
                return self._sidestep(pose, floor, action)
            # At the path's end but not where it may stop: a few steps to a spot that is, else on to
            # another goal cell, a few times.
            self._follow = None
            self._replans += 1
            if target is not None:
                self._queue = self._approach(pose, floor, target) or _wriggle(self, pose, floor, goal, target)
                if self._queue:
                    return self._queue.pop(0)
            if self._replans > _MAX_REPLANS:
                break
        if target is not None and target.kind == "object" and self._near_enough(pose, target):
            # Within reach but nowhere its model sees the target from: it stops here, facing it (its
            # model of what hides what is coarser than the camera).
            self._settle = True
            return self._next(pose, floor, {})
        return self._give_up("stuck")

    def _plan(self, pose: np.ndarray, floor: int, goal: np.ndarray):
        """The path to `goal` with the most clearance there is (too narrow for its clearance: with
        less, down to none but the collision margin); sets the level it planned at."""
        for self._level, level in enumerate(self._ladder):
            path = level[floor].plan(pose[:2], goal)
            if path is not None:
                return path
        return None

    def _sidestep(self, pose: np.ndarray, floor: int, action: int) -> int:
        """`action`, unless it is a step its map says would graze an obstacle (a zigzag off the planned
        line near a door frame): then a turn to the neighbouring heading whose step is clear, if any,
        and that heading's step next (not the turn back the path would ask for)."""
        aim = self._follow.waypoints[min(self._follow.next, len(self._follow.waypoints) - 1)]
        bearing = math.atan2(aim[1] - pose[1], aim[0] - pose[0])

        def off(yaw: float) -> float:
            return abs((bearing - yaw + math.pi) % (2 * math.pi) - math.pi)

        if self._sidestepped and action != MOVE_FORWARD and off(pose[2]) <= 1.5 * TURN_ANGLE + 1e-9 and \
                self._clear_step(pose, floor, pose[2]):
            action = MOVE_FORWARD
        self._sidestepped = False
        if action != MOVE_FORWARD or self._clear_step(pose, floor, pose[2]):
            return action
        for turn, sign in ((TURN_LEFT, 1), (TURN_RIGHT, -1)):
            yaw = pose[2] + sign * TURN_ANGLE
            if off(yaw) <= 1.5 * TURN_ANGLE + 1e-9 and self._clear_step(pose, floor, yaw):
                self._sidestepped = True
                return turn
        # No heading near the path's clears: the few actions that bring it back onto the path ahead.
        moves = manoeuvre(pose, self._follow.ahead(pose, _MANOEUVRE_AHEAD), lambda xy, yaw: self._clear_step(xy, floor, yaw))
        if moves:
            self._moves = moves[1:]
            return moves[0]
        return action

    def _clear_step(self, pose: np.ndarray, floor: int, yaw: float) -> bool:
        """Whether a step at heading `yaw` keeps the robot clear of the obstacles its map has, and is
        none that was refused before."""
        if _bump_key(pose[:2], yaw) in self._bumps:
            return False
        step = FORWARD_STEP * np.array([math.cos(yaw), math.sin(yaw)])
        planner = self._ladder[-1][floor]  # no clearance: the world refuses a step only where it collides
        return bool(planner.free(np.array([pose[:2] + step / 2, pose[:2] + step])).all())

    def _approach(self, pose: np.ndarray, floor: int, t: Target) -> list[int]:
        """The fewest actions (turns, then up to three steps straight) to a spot it may stop at, or []."""
        inside = t.region.buffer(-_ARRIVAL_SLACK) if t.kind == "room" else None
        # A few steps straight need no room for a line's zigzag: clear of the world's collision test
        # as its map has it (and no step refused before), as `_clear_step` tests one.
        planner = self._ladder[-1][floor]
        best = None
        for turns in sorted(range(-6, 6), key=abs):
            yaw = pose[2] + turns * TURN_ANGLE
            step = FORWARD_STEP * np.array([math.cos(yaw), math.sin(yaw)])
            if _bump_key(pose[:2], yaw) in self._bumps:
                continue
            for n in range(1, 4):
                end = pose[:2] + n * step
                if best is not None and (n, abs(turns)) >= best[0]:
                    break
                spot = np.array([*end, yaw])
                arrives = inside.covers(shapely.Point(*end)) if inside is not None else \
                    self._near_enough(spot, t) and self._viewable(floor, t, end)
                if planner.line_free(pose[:2], end) and arrives:
                    best = ((n, abs(turns)), [TURN_LEFT if turns > 0 else TURN_RIGHT] * abs(turns) + [MOVE_FORWARD] * n)
                    break
        return best[1] if best else []

    def _goal(self, key: tuple, floor: int, target: Target, xy: np.ndarray | None = None) -> np.ndarray:
        """The goal cells of `target` on map floor `floor` that a robot at `xy` there can reach (None:
        wherever it may be), cached per agent: they depend on the map only. Where a view is needed, the
        best view it can reach sets the bar, not one in a pocket cut off from it."""
        # The part of the episode's first call, kept: a pose beside a blocked cell centre may snap
        # to a neighbouring part, and the bar its view spots set must not change under it.
        if xy is not None and key not in self._part_of:
            self._part_of[key] = self._levels[-1][floor].part(xy)
        part = self._part_of.get(key, 0) if xy is not None else 0
        ck = (*key, part)
        if ck not in self._goals:
            grid = self.setup.map.floor(floor)
            # Where it may stand at all (paths keep clear where they can), in the part it is in.
            tight = self._levels[-1][floor]
            free = tight.parts == part if part else ~tight.blocked
            if target.kind == "room":
                deep = key[0] == "stairs" and key[-1]
                self._goals[ck] = room_goal(grid, target, inset=_DEEP if deep else _INSET) & free
            else:
                self._goals[ck], self._needs[ck] = self.model.goal(grid, target, max(self._reach(target), 0.05), free)
        return self._goals[ck]

    def _reach(self, target: Target) -> float:
        """Metres from the target's box footprint within which the agent may stop."""
        return self._task.success_distance - self.config.stop_margin - _box_slack(self.setup.graph, target)

    def _near_enough(self, pose: np.ndarray, target: Target) -> bool:
        """Whether its own pose lies within reach of the box: a goal cell may be up to `REACHED` off."""
        lo, hi = target.box[0, :2], target.box[1, :2]
        gap = np.hypot(*np.maximum(np.maximum(lo - pose[:2], pose[:2] - hi), 0.0))
        return bool(gap <= self._reach(target) + self.config.stop_margin - _ARRIVAL_SLACK)

    def _bumped(self, pose: np.ndarray, floor: int) -> None:
        self._collisions += 1
        if self._collisions >= self.config.max_collisions:
            self._give_up("stuck")
            return
        # Its planner learns the obstacle; its tight planner, the last resort through narrow places,
        # only that this step is refused (an obstacle grown there could close a doorway).
        ahead = pose[:2] + _BUMP_AHEAD * np.array([math.cos(pose[2]), math.sin(pose[2])])
        self._planners[floor].block(ahead, _BUMP_RADIUS)
        key = _bump_key(pose[:2], pose[2])
        if key in self._bumps:  # refused twice from here: the tight planner must go round it too
            self._tight[floor].block(ahead, _BUMP_RADIUS)
        self._bumps.add(key)

    def _give_up(self, why: str) -> int:
        self._done = True
        self._report = _replace(self._report, gave_up=why)
        return STOP


def _wriggle(agent: GraphAgent, pose: np.ndarray, floor: int, goal: np.ndarray, t: Target) -> list[int]:
    """The actions to a spot it may stop at near the goal cell nearest it, by turns and steps back
    and forth (`manoeuvre`: where the spots are too few for a few steps straight to hit one), or []."""
    grid = agent.setup.map.floor(floor)
    cells = np.argwhere(goal)
    if not len(cells):
        return []
    centres = grid.centres(cells[:, 0], cells[:, 1])
    aim = centres[int(np.argmin(np.hypot(*(centres - pose[:2]).T)))]
    if t.kind == "room":
        inside = t.region.buffer(-_ARRIVAL_SLACK)
        arrived = lambda s: bool(inside.covers(shapely.Point(*s[:2])))  # noqa: E731
    else:
        arrived = lambda s: agent._near_enough(s, t) and agent._viewable(floor, t, s[:2])  # noqa: E731
    return manoeuvre(pose, aim, lambda xy, yaw: agent._clear_step(xy, floor, yaw), reach=0.0,
                     arrived=arrived) or []


def _rank(agent: GraphAgent, pose: np.ndarray, floor: int) -> list[Target]:
    """The candidates, the one reached soonest first: by path length to its goal cells, through
    the staircase rooms the graph names where it lies on another floor (from the staircase room's
    position there)."""
    costs = []
    for i, t in enumerate(agent._candidates):
        costs.append((_cost(agent, pose[:2], floor, t), i, t))
    return [t for _, _, t in sorted(costs, key=lambda c: c[:2])]


def _cost(agent: GraphAgent, xy: np.ndarray, floor: int, t: Target) -> float:
    """Metres the agent's map puts between `xy` on `floor` and the goal cells of `t` (inf: no way)."""
    total = 0.0
    while floor != t.floor:
        step = 1 if t.floor > floor else -1
        here, there = (agent._staircase(k) for k in (floor, floor + step))
        if here is None or there is None:
            return math.inf
        total += _reach_cost(agent, xy, floor, agent._goal(("stairs", here.node, floor, False), floor, here, xy))
        # On from the free spot of the staircase room there nearest its position (the landing is unknown).
        floor += step
        cells = np.argwhere(agent._goal(("stairs", there.node, floor, False), floor, there))
        if not len(cells):
            return math.inf
        centres = agent.setup.map.floor(floor).centres(cells[:, 0], cells[:, 1])
        xy = centres[int(np.argmin(np.hypot(*(centres - there.centre[:2]).T)))]
    return total + _reach_cost(agent, xy, floor, agent._goal(("target", t.node), floor, t, xy))


def _reach_cost(agent: GraphAgent, xy: np.ndarray, floor: int, goal: np.ndarray) -> float:
    dist = agent._planners[floor].distances(xy)
    return float(dist[goal].min()) if dist is not None and goal.any() else math.inf


def _arrived(grid, goal: np.ndarray, pose: np.ndarray) -> bool:
    """Whether a goal cell's centre lies within `REACHED` of the robot (as a waypoint is passed)."""
    rows, cols = grid.cells(pose[None, :2])
    k = int(math.ceil(REACHED / grid.resolution))
    r0, c0 = max(int(rows[0]) - k, 0), max(int(cols[0]) - k, 0)
    near = np.argwhere(goal[r0:int(rows[0]) + k + 1, c0:int(cols[0]) + k + 1])
    if not len(near):
        return False
    centres = grid.centres(near[:, 0] + r0, near[:, 1] + c0)
    return bool((np.hypot(*(centres - pose[:2]).T) <= REACHED).any())


@dataclass
class _Shared:
    """What agents of one graph on one map share (their arms differ in the LLM only): the search
    view, the view model, the planners of the map's floors and the goal cells found."""

    graph: object
    view: GraphView
    model: ViewModel
    levels: list[list[Planner]]
    goals: dict
    needs: dict


def _shared(setup: AgentSetup, config: GraphAgentConfig) -> _Shared:
    """The `_Shared` of `setup`'s graph and map (kept on the map, so it lives as long as the map)."""
    cache = getattr(setup.map, "_agent_cache", None)
    if cache is None:
        cache = {}
        object.__setattr__(setup.map, "_agent_cache", cache)
    key = (id(setup.graph), setup.robot, setup.margin, setup.intrinsics, config)
    if key not in cache:
        radius = setup.robot.radius + setup.margin
        # Its own clearance; then a cell's worth (a cell of the map stands for a surface up to a cell
        # beyond its centre, half of which the planner allows for); then none but the collision margin.
        levels = [[Planner(f, radius, PlannerConfig(c, config.unknown_is_free), gap=setup.map.gap(f.index))
                   for f in setup.map.floors] for c in (config.clearance, _TIGHT, 0.0)]
        # It holds the graph, so the graph's id cannot be reused while the entry lives.
        cache[key] = _Shared(setup.graph, GraphView(setup.graph), ViewModel(setup), levels, {}, {})
    return cache[key]


def _bump_key(xy: np.ndarray, yaw: float) -> tuple[int, int, int]:
    """A refused step, by where it started (to 5 cm) and its heading (to a turn step)."""
    return int(round(xy[0] / 0.05)), int(round(xy[1] / 0.05)), int(round(yaw / TURN_ANGLE)) % 12


def _near_cells(grid, pose: np.ndarray, radius: float) -> np.ndarray:
    """(ny, nx) bool: cells whose centres lie within `radius` metres of the pose."""
    return (np.hypot(*(cell_centres(grid) - pose[:2]).T) <= radius).reshape(grid.shape)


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
