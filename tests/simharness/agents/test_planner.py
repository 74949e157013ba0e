"""The agent's map and planner on synthetic floors with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simharness.agents.maps import FREE, OCCUPIED, UNKNOWN, AgentMap, FloorGrid
from simharness.agents.planner import Planner, PlannerConfig
from simharness.errors import UsageError

RES = 0.05
RADIUS = 0.23


def floor(free_boxes, size=(6.0, 6.0), index=0, elevation=0.0, fill=OCCUPIED) -> FloorGrid:
    """A floor of `size` metres, occupied (or `fill`) but for the axis-aligned boxes (x0, y0, x1, y1)."""
    nx, ny = int(round(size[0] / RES)), int(round(size[1] / RES))
    states = np.full((ny, nx), fill, np.int8)
    yc, xc = (np.arange(ny) + 0.5) * RES, (np.arange(nx) + 0.5) * RES
    for x0, y0, x1, y1 in free_boxes:
        states[np.ix_((yc > y0) & (yc < y1), (xc > x0) & (xc < x1))] = FREE
    return FloorGrid(index, elevation, np.zeros(2), RES, states, (0.1, 1.4))


#: An L-shaped corridor 1 m wide: along y = 0.5..1.5 from x = 0.5 to 5, then up x = 4..5 to y = 5.5.
L_CORRIDOR = [(0.5, 0.5, 5.0, 1.5), (4.0, 0.5, 5.0, 5.5)]


def goal_near(grid: FloorGrid, xy, r: float) -> np.ndarray:
    rows, cols = np.indices(grid.shape)
    c = grid.centres(rows.ravel(), cols.ravel())
    return (np.hypot(*(c - np.asarray(xy)).T) <= r).reshape(grid.shape)


def test_a_path_around_the_corner_is_near_the_taut_string():
    grid = floor(L_CORRIDOR)
    planner = Planner(grid, RADIUS, PlannerConfig(clearance=0.05))
    start, end = np.array([1.0, 1.0]), np.array([4.5, 5.0])
    path = planner.plan(start, goal_near(grid, end, 0.05))
    assert path is not None and np.array_equal(path.waypoints[0], start)
    assert np.hypot(*(path.waypoints[-1] - end)) < 0.05
    # The taut string bends once, round the inner corner (4, 1.5) kept off by the planner's margin:
    # through the corner itself it would be shorter, through the corner pushed out diagonally longer.
    keep = RADIUS + 0.05 + RES / 2
    corner = np.array([4.0, 1.5])
    pushed = corner + keep * np.array([1.0, -1.0]) / math.sqrt(2)
    through, taut = (float(np.hypot(*(c - start)) + np.hypot(*(end - c))) for c in (corner, pushed))
    assert through < path.length < taut + 0.1
    assert len(path.waypoints) <= 4
    assert all(planner.line_free(a, b) for a, b in zip(path.waypoints, path.waypoints[1:]))
    # Every waypoint keeps the keep-off from the walls (less half a cell: distances between cell centres).
    walls = np.argwhere(grid.states != FREE)
    for x, y in path.waypoints:
        d = np.hypot(*(grid.centres(walls[:, 0], walls[:, 1]) - (x, y)).T).min()
        assert d >= RADIUS + 0.05 - RES / 2


def test_no_path_through_a_blocked_doorway_and_unknown_is_an_obstacle():
    rooms = [(0.5, 0.5, 2.9, 5.5), (3.1, 0.5, 5.5, 5.5)]
    door = (2.8, 2.5, 3.2, 3.5)
    start, goal = np.array([1.5, 3.0]), np.array([4.5, 3.0])
    open_ = floor(rooms + [door])
    assert Planner(open_, RADIUS).plan(start, goal_near(open_, goal, 0.1)) is not None
    shut = floor(rooms)
    assert Planner(shut, RADIUS).plan(start, goal_near(shut, goal, 0.1)) is None
    # The doorway unknown: blocked unless the planner is told to go through unknown cells.
    unknown = floor(rooms)
    states = unknown.states.copy()
    states[open_.states != shut.states] = UNKNOWN
    unknown = FloorGrid(0, 0.0, np.zeros(2), RES, states)
    assert Planner(unknown, RADIUS).plan(start, goal_near(unknown, goal, 0.1)) is None
    assert Planner(unknown, RADIUS, PlannerConfig(unknown_is_free=True)).plan(start, goal_near(unknown, goal, 0.1))


def test_a_learned_obstacle_is_planned_around():
    grid = floor([(0.5, 0.5, 5.5, 5.5)])
    planner = Planner(grid, RADIUS)
    start, goal = np.array([1.0, 3.0]), np.array([5.0, 3.0])
    straight = planner.plan(start, goal_near(grid, goal, 0.05))
    assert len(straight.waypoints) == 2 and straight.length == pytest.approx(4.0, abs=0.06)
    planner.block(np.array([3.0, 3.0]), 0.5)
    around = planner.plan(start, goal_near(grid, goal, 0.05))
    assert around.length > straight.length + 0.2 and len(around.waypoints) >= 3
    assert not planner.free(np.array([[3.0, 3.0]]))[0]
    assert min(np.hypot(*(w - (3.0, 3.0))) for w in around.waypoints) > 0.5 + planner.keep_off - RES


def test_a_start_too_near_a_wall_drives_out_first_and_the_distances():
    grid = floor([(0.5, 0.5, 5.5, 5.5)])
    planner = Planner(grid, RADIUS)
    start = np.array([0.7, 3.0])  # 0.2 m from the wall: inside the grown obstacle
    assert not planner.free(start[None])[0]
    path = planner.plan(start, goal_near(grid, (3.0, 3.0), 0.05))
    assert np.array_equal(path.waypoints[0], start) and planner.free(path.waypoints[1:]).all()
    dist = planner.distances(np.array([3.0, 3.0]))
    r, c = grid.cells(np.array([[4.0, 3.0]]))
    assert dist[r[0], c[0]] == pytest.approx(1.0, abs=RES)
    assert np.isinf(dist[0, 0])  # inside the wall
    assert planner.plan(np.array([-1.0, 3.0]), goal_near(grid, (3.0, 3.0), 0.05)) is None  # off the map


def test_the_map_type():
    f0, f1 = floor([(0.5, 0.5, 5.5, 5.5)]), floor([(0.5, 0.5, 5.5, 5.5)], index=1, elevation=2.9)
    m = AgentMap((f0, f1), "oracle")
    assert m.floor_at(0.0) is f0 and m.floor_at(1.2) is f0 and m.floor_at(2.75) is f1 and m.floor_at(4.1) is f1
    assert m.floor_at(-0.5) is f0 and m.floor(1) is f1
    with pytest.raises(UsageError, match="floor 2: the map has floors 0..1"):
        m.floor(2)
    with pytest.raises(UsageError, match="source 'truth': must be one of built, oracle"):
        AgentMap((f0,), "truth")
    with pytest.raises(UsageError, match="must be indexed 0, 1, ... by ascending elevation"):
        AgentMap((f1, f0), "built")
    with pytest.raises(UsageError, match="planner radius = 0"):
        Planner(f0, 0)
    with pytest.raises(UsageError, match=r"plan goal is a \(3, 3\) mask"):
        Planner(f0, RADIUS).plan(np.array([1.0, 1.0]), np.zeros((3, 3), bool))
    assert math.isclose(Planner(f0, RADIUS, PlannerConfig(clearance=0.1)).keep_off, RADIUS + 0.1)


def test_driving_a_path_with_discrete_actions_never_turns_back_for_a_passed_waypoint():
    from simharness.agents.drive import REACHED, Follower
    from simharness.sim.actions import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT

    f = Follower(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    assert f.action(np.array([0.0, 0.0, 0.0])) == MOVE_FORWARD and f.next == 1
    assert f.action(np.array([0.5, 0.0, 0.6])) == TURN_RIGHT  # 34 degrees off: turn
    assert f.action(np.array([0.5, 0.0, 0.2])) == MOVE_FORWARD  # within half a turn step: drive
    # Stepped past the corner 0.17 m away (more than REACHED): on to the next waypoint, not back.
    beyond = np.array([1.1, -0.14, 0.0])
    assert math.dist(beyond[:2], (1.0, 0.0)) > REACHED
    assert f.action(beyond) == TURN_LEFT and f.next == 2
    assert f.action(np.array([1.0, 0.9, math.pi / 2])) is None and f.finished  # the end, within REACHED


def test_exact_obstacle_distances_free_a_gap_the_cells_alone_close():
    """A 0.548 m gap in a wall, its edges 1 mm past cell centres: grown from the cells (a surface up
    to half a cell beyond an occupied centre) it is shut to a 0.24 m robot; with the exact distances
    (an oracle map's) it is open, free exactly where the distance exceeds keep_off."""
    import shapely

    walls = shapely.union_all([shapely.box(-1, -1, 7, 7).difference(shapely.box(0.5, 0.5, 5.5, 5.5)),
                               shapely.box(2.7, 0.5, 3.0, 2.726), shapely.box(2.7, 3.274, 3.0, 5.5)])
    rows, cols = np.indices((120, 120))
    c = (np.stack([cols, rows], -1) + 0.5) * RES
    inside = shapely.contains_xy(walls, c[..., 0], c[..., 1])
    grid = FloorGrid(0, 0.0, np.zeros(2), RES, np.where(inside, OCCUPIED, FREE).astype(np.int8), (0.1, 1.4))
    gap = shapely.distance(walls, shapely.points(c[..., 0], c[..., 1]))
    radius = 0.24
    start, goal = np.array([1.5, 3.0]), goal_near(grid, (4.5, 3.0), 0.1)
    assert Planner(grid, radius, PlannerConfig(clearance=0.0)).plan(start, goal) is None  # cells grown shut
    exact = Planner(grid, radius, PlannerConfig(clearance=0.0), gap=gap)
    path = exact.plan(start, goal)
    assert path is not None and abs(path.length - 2.9) < 0.06
    assert np.array_equal(exact.blocked, gap <= radius + 1e-3)
    # Between cell centres too: the middle of the gap is free, a point 1 cm inside keep_off is not.
    assert exact.free(np.array([[2.85, 3.0], [2.85, 2.726 + radius - 0.01]])).tolist() == [True, False]
    assert exact.part(start) == exact.part(np.array([4.5, 3.0])) != 0
    assert Planner(grid, radius, PlannerConfig(clearance=0.03), gap=gap).plan(start, goal) is None  # 0.27 > 0.274 - res
    with pytest.raises(UsageError, match=r"planner gap is a \(2, 2\) array"):
        Planner(grid, radius, gap=np.zeros((2, 2)))


def test_a_manoeuvre_shifts_the_robot_sideways_into_a_passage_it_cannot_steer_into():
    """A passage 4 cm wide for the centre, 5 cm to the robot's side: no heading of its 30-degree set
    drives into it from where it stands, a few steps at two headings do."""
    from simharness.agents.drive import manoeuvre
    from simharness.sim.actions import FORWARD_STEP, MOVE_FORWARD

    def step_ok(xy, yaw):
        end = xy + FORWARD_STEP * np.array([math.cos(yaw), math.sin(yaw)])
        pts = np.array([xy + (end - xy) / 2, end])
        # Free: y > 0.5 (an open hall), or the passage x in [0.03, 0.07] below it.
        return bool(((pts[:, 1] > 0.5) | ((np.abs(pts[:, 0] - 0.05) <= 0.02) & (pts[:, 1] > -2.0))).all())

    pose = np.array([0.0, 0.6, -math.pi / 2])
    assert not step_ok(pose[:2], pose[2])  # straight down: into the passage's wall
    moves = manoeuvre(pose, np.array([0.05, -1.0]), step_ok, reach=0.15)
    assert moves is not None and moves.count(MOVE_FORWARD) >= 6
    x, y, yaw = pose
    for a in moves:  # replay: every step allowed, and it ends within reach of the aim
        if a == MOVE_FORWARD:
            assert step_ok(np.array([x, y]), yaw)
            x, y = x + FORWARD_STEP * math.cos(yaw), y + FORWARD_STEP * math.sin(yaw)
        else:
            yaw += (1 if a == 2 else -1) * math.radians(30)
    assert math.hypot(x - 0.05, y + 1.0) < 0.15
    assert manoeuvre(pose, np.array([0.05, -1.0]), lambda xy, yaw: False, budget=50) is None
