"""Geodesic distances: known answers on synthetic floors, the bound on their error, paths that the
world's collision test accepts, the nearest of several goals, and the stairs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon, box

from simharness.sim.geodesic import FloorSpace, Geodesic, Zone
from simharness.sim.robot import RobotConfig
from simharness.sim.stairs import free_cells
from simharness.sim.world import World

R = 0.23
#: An L-shaped corridor 1 m wide: along y = 0..1 from x = 0 to 4, then up x = 3..4 to y = 4.
L_SHAPE = box(0, 0, 4, 1).union(box(3, 0, 4, 4))
WALLS = box(-0.2, -0.2, 4.2, 4.2).difference(L_SHAPE)


def around_the_corner(a, b, c, r: float) -> float:
    """The exact length from a to b round a disc of radius r at c, on the side away from the angle
    a-c-b (both tangents and the arc between them)."""
    da, db = math.dist(a, c), math.dist(b, c)
    between = math.acos(np.dot(np.subtract(a, c), np.subtract(b, c)) / (da * db))
    arc = 2 * math.pi - between - math.acos(r / da) - math.acos(r / db)
    return math.sqrt(da * da - r * r) + math.sqrt(db * db - r * r) + r * arc


def test_an_l_shaped_corridor_is_longer_than_the_straight_line_and_brackets_the_exact_length():
    start, goal = np.array([0.5, 0.5]), np.array([3.5, 3.5])
    upper = FloorSpace(WALLS, R).shortest(start, Point(goal).buffer(0.05, quad_segs=32))
    lower = FloorSpace(WALLS, R, outside=False).shortest(start, Point(goal).buffer(0.05, quad_segs=32))
    exact = around_the_corner(start, goal, (3.0, 1.0), R) - 0.05
    assert lower[0] <= exact <= upper[0] and upper[0] - lower[0] < 2e-3
    assert upper[0] > math.dist(start, goal) + 0.5  # the straight line goes through the wall
    line = upper[1]
    assert np.array_equal(line[0], start) and math.dist(line[-1], goal) == pytest.approx(0.05, abs=1e-3)
    assert upper[0] == pytest.approx(float(np.hypot(*np.diff(line, axis=0).T).sum()), abs=1e-12)
    assert len(line) >= 3  # it bends round the corner


def test_a_straight_corridor_is_the_straight_line_and_the_goal_boundary_is_reached_exactly():
    corridor = box(-0.2, -0.2, 6.2, 1.2).difference(box(0, 0, 6, 1))
    space = FloorSpace(corridor, R)
    length, line = space.shortest(np.array([0.5, 0.5]), box(4.0, 0.0, 6.0, 1.0))
    assert length == pytest.approx(3.5, abs=1e-9) and line.shape == (2, 2)
    # Already inside: length 0; unreachable behind a wall: None; inside an obstacle: None.
    assert space.shortest(np.array([5.0, 0.5]), box(4.0, 0.0, 6.0, 1.0))[0] == 0.0
    shut = FloorSpace(corridor.union(box(2.9, 0, 3.1, 1)), R)
    assert shut.shortest(np.array([0.5, 0.5]), box(4.0, 0.0, 6.0, 1.0)) is None
    assert space.shortest(np.array([0.1, 0.5]), box(4.0, 0.0, 6.0, 1.0)) is None


def test_the_nearest_of_several_goals_sets_the_distance(world):
    room = box(-0.2, -0.2, 8.2, 8.2).difference(box(0, 0, 8, 8))
    space = FloorSpace(room, R)
    start = np.array([4.0, 4.0])
    goals = [Point(7.0, 7.0).buffer(1.0, quad_segs=16), Point(4.0, 1.5).buffer(1.0, quad_segs=16)]
    assert space.shortest(start, shapely.union_all(goals))[0] == pytest.approx(1.5, abs=2e-3)
    assert space.shortest(start, goals[0])[0] == pytest.approx(math.hypot(3, 3) - 1.0, abs=2e-3)
    # In an apartment, of two instances the nearer sets the distance and is the one reached.
    geo = Geodesic(world)
    start = np.array([4.6, 9.0])
    zones = [Zone(0, Point(2.0, 9.0).buffer(0.5)), Zone(0, Point(4.6, 7.9).buffer(0.5))]
    both, far = geo.path(0, start, zones), geo.path(0, start, zones[:1])
    assert both.zone == 1 and both.length < far.length and both.length == pytest.approx(0.6, abs=0.01)


@pytest.fixture(scope="module")
def world(two_floor):
    w = World(two_floor)
    yield w
    w.close()


def _footprint(o) -> Polygon:
    T = o.T_world_object
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * np.asarray(o.extents) / 2
    return shapely.convex_hull(shapely.MultiPoint((corners @ T[:3, :3].T + T[:3, 3])[:, :2]))


def test_paths_in_an_apartment_keep_clear_of_everything_and_the_error_bound(world, two_floor):
    robot = RobotConfig()
    upper, lower = Geodesic(world, robot), Geodesic(world, robot, outside=False)
    rng = np.random.default_rng(0)
    rooms = [r for r in two_floor.rooms if r.floor == "F0"]
    cells = free_cells(world, 0, robot)
    inside = cells[shapely.contains_xy(shapely.union_all([Polygon(r.polygon) for r in rooms]), *cells.T)]
    floor_of = {r.id: int(r.floor[1:]) for r in two_floor.rooms}
    gaps, lengths = [], 0
    for o in [two_floor.objects[i] for i in rng.choice(len(two_floor.objects), 12, replace=False)]:
        start = inside[rng.integers(len(inside))]
        zone = Zone(floor_of[o.room], _footprint(o).buffer(1.0, quad_segs=16))
        a, b = upper.path(0, start, [zone]), lower.path(0, start, [zone])
        assert a is not None and b is not None, o.id
        assert b.length <= a.length + 1e-9
        gaps.append(a.length - b.length)
        assert [k for k, _ in a.legs] == ([0] if zone.floor == 0 else [0, 1])
        for k, line in a.legs:
            steps = np.diff(line, axis=0)
            for p, d in zip(line, steps):
                for t in np.linspace(0, 1, max(2, int(np.hypot(*d) / 0.05))):
                    assert not world.robot_collides(*(p + t * d), 0.0, k, robot), (o.id, k, p + t * d)
        lengths += a.length
    assert max(gaps) < 5e-3 and lengths > 30  # paths of metres, bracketed to millimetres


def test_the_stairs_join_the_floors(world, two_floor):
    geo = Geodesic(world)
    (stair,) = two_floor.stairs
    lower, upper = stair.rooms
    cells = free_cells(world, 0, RobotConfig())
    start = next(c for c in cells if Polygon(two_floor.room("R1").polygon).contains(Point(*c))
                 and two_floor.room("R1").floor == "F0")
    target = next(r for r in two_floor.rooms if r.floor == "F1" and r.id != upper)
    path = geo.path(0, start, [Zone(1, Polygon(target.polygon))])
    (k0, first), (k1, second) = path.legs
    assert (k0, k1) == (0, 1)
    assert Polygon(two_floor.room(lower).polygon).covers(Point(*first[-1]))  # into the staircase room
    assert tuple(second[0]) == geo.landings[(lower, 4)][1:]  # on from the flight's landing
    legs = sum(float(np.hypot(*np.diff(line, axis=0).T).sum()) for _, line in path.legs)
    assert path.length == pytest.approx(legs, abs=1e-9) and path.end[0] == 1
    # Down is the same way back: from the upper room to a room of the ground floor.
    back = geo.path(1, second[-1], [Zone(0, Polygon(two_floor.room("R1").polygon))])
    assert [k for k, _ in back.legs] == [1, 0]
