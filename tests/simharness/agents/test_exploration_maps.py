"""How the built-in exploration policies read their map: specks of depth noise, the ground around
their own path, objects the map does not show whole, and what a spot would see of the unknown."""

import numpy as np

from sg_pipeline.free_map import FloorGrid
from simharness.agents.exploration import SeenObject, despeckle, with_objects, with_trace
from simharness.agents.maps import FREE, OCCUPIED, UNKNOWN
from simharness.agents.viewpoints import unknown_in_view


def room(unknown_east: bool = False) -> FloorGrid:
    """A 4 x 3 m room seen free, walled (5 cm cells, origin at 0); its east wall unknown space instead."""
    states = np.full((70, 90), UNKNOWN, np.int8)
    states[5:65, 5:85] = FREE
    states[4, 4:86] = states[65, 4:86] = states[4:66, 4] = OCCUPIED
    if not unknown_east:
        states[4:66, 85] = OCCUPIED
    return FloorGrid(0, 0.0, np.zeros(2), 0.05, states, (0.1, 1.4))


def test_specks_amid_free_space_go_and_those_on_a_wall_stay():
    g = room()
    states = g.states.copy()
    states[30, 30] = states[40, 40] = states[40, 41] = OCCUPIED  # two specks in the open
    states[5, 50] = OCCUPIED  # a bump on the south wall
    states[20:23, 60] = OCCUPIED  # three cells: no speck
    clean = despeckle(FloorGrid(0, 0.0, np.zeros(2), 0.05, states, g.band))
    assert clean.states[30, 30] == clean.states[40, 40] == clean.states[40, 41] == FREE
    assert clean.states[5, 50] == OCCUPIED and (clean.states[20:23, 60] == OCCUPIED).all()
    assert (clean.states != states).sum() == 3


def test_the_ground_around_the_own_path_is_free():
    g = room()
    states = g.states.copy()
    states[10:30, 10:30] = UNKNOWN  # the floor around the start, unseen
    traced = with_trace(FloorGrid(0, 0.0, np.zeros(2), 0.05, states, g.band), np.array([[1.0, 1.0]]), 0.3)
    rows, cols = np.nonzero(traced.states != states)
    centres = traced.centres(rows, cols)
    # Within the radius of the path, to the half diagonal of the cell the path point falls in.
    assert len(rows) > 100 and np.hypot(*(centres - 1.0).T).max() <= 0.3 + 0.05 * 2 ** 0.5 / 2
    assert (traced.states[rows, cols] == FREE).all()


def test_objects_the_map_does_not_show_whole_are_obstacles():
    g = room()
    states = g.states.copy()
    states[40:44, 40:44] = OCCUPIED  # what the camera saw of a pot's foliage
    grid = FloorGrid(0, 0.0, np.zeros(2), 0.05, states, g.band)
    mat = SeenObject("bath mat", np.array([1.0, 1.0, 0.0]), np.array([1.5, 1.3, 0.02]), frames=3)
    pot = SeenObject("potted plant", np.array([2.0, 2.0, 0.5]), np.array([2.2, 2.2, 0.9]), frames=2)
    ghost = SeenObject("potted plant", np.array([3.0, 1.0, 0.5]), np.array([3.2, 1.2, 0.9]), frames=5)
    picture = SeenObject("picture", np.array([2.0, 0.2, 1.2]), np.array([2.4, 0.25, 1.6]), frames=9)
    once = SeenObject("bath mat", np.array([3.0, 2.0, 0.0]), np.array([3.4, 2.4, 0.02]), frames=1)
    out = with_objects(grid, [mat, pot, ghost, picture, once]).states
    assert (out[20:27, 20:31] == OCCUPIED).all()  # the mat's box as it is
    assert (out[38:46, 38:46] == OCCUPIED).all() and out[35, 35] == out[48, 48] == FREE  # the pot's, 0.1 m more
    assert (out[20:24, 60:64] == FREE).all()  # a box the map has seen free: a spurious detection
    assert out[5, 42] == FREE and (out[40:48, 60:68] == FREE).all()  # a picture; a mat seen once
    assert with_objects(grid, []) is grid


def test_a_spot_sees_the_unknown_its_walls_do_not_hide():
    shut, open_ = room(), room(unknown_east=True)
    rows, cols = np.array([35, 35]), np.array([20, 80])
    assert unknown_in_view(shut, rows, cols).tolist() == [0, 0]
    near_west, near_east = unknown_in_view(open_, rows, cols).tolist()
    assert near_east > near_west > 0  # by the open side it sees more of what lies beyond


def test_a_frontier_seen_through_a_window_does_not_trap_the_robot():
    """A walled room seen whole, and beyond its north wall a patch of free cells seen through a window
    (floor outside, unknown around it): the only frontier, and out of reach. The frontier policy
    looks around, finds nothing to drive to, asks for the floors above and below, and stops."""
    from sensors.camera import camera
    from simharness.agents.exploration import ExploreSetup, Observation
    from simharness.agents.frontier import FrontierExplorer
    from simharness.agents.maps import AgentMap
    from simharness.sim.commands import NO_FLOOR, Carry, DriveTo, Stop, Turn
    from simharness.sim.robot import RobotConfig, T_world_camera

    g = room()
    states = g.states.copy()
    states[67:69, 30:60] = FREE  # outside, beyond the north wall
    grid = FloorGrid(0, 0.0, np.zeros(2), 0.05, states, g.band)
    robot = RobotConfig(fps=1.0)
    pose = np.array([2.0, 1.5, 0.0])
    policy = FrontierExplorer(ExploreSetup(robot, camera("femto-bolt", (160, 120))))

    def observe(status: str) -> Observation:
        return Observation(pose, T_world_camera(*pose, 0.0, robot), 0, 1, status, None,
                           lambda: AgentMap((grid,), "built"), None, lambda: [])

    commands = [policy.act(observe("start")), policy.act(observe("done")), policy.act(observe(NO_FLOOR)),
                policy.act(observe(NO_FLOOR))]
    assert [type(c) for c in commands] == [Turn, Carry, Carry, Stop]
    assert [c.up for c in commands[1:3]] == [True, False]
    assert policy.report().stopped == "no frontier left on any floor it reached"
    # The same room open to the east: that frontier is reached, so the robot drives.
    grid = room(unknown_east=True)
    policy = FrontierExplorer(ExploreSetup(robot, camera("femto-bolt", (160, 120))))
    first, second = policy.act(observe("start")), policy.act(observe("done"))
    assert isinstance(first, Turn) and isinstance(second, (DriveTo, Turn)) and policy.counts["goals"] == 1
