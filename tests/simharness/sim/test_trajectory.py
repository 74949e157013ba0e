"""Tours: every room entered and seen, no pose colliding, motion within the robot's limits, determinism."""

import dataclasses

import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import Polygon

from sensors.camera import camera
from simharness.errors import HarnessError, UsageError
from simharness.sim.robot import RobotConfig, T_world_camera, base_from_camera, camera_poses
from simharness.sim.trajectory import Trajectory, check_trajectory, plan_tour, plan_tours
from simharness.sim.world import World

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

ROBOT = RobotConfig()
VIEW = camera("femto-bolt", (64, 58))  # low resolution: the visibility check casts rays per pose
STRIDE = 3


@pytest.fixture(scope="module")
def toured(two_floor, generated):
    """(scene, world, tours) for seed 3's two-floor apartment and the default specs of seeds 1-5."""
    out = []
    for scene in [two_floor] + generated.seeds(range(1, 6)):
        world = World(scene)
        out.append((scene, world, plan_tours(scene, world, ROBOT, rng_or_seed=scene.seed)))
    yield out
    for _, world, _ in out:
        world.close()


def _inside(room, base):
    return shapely.contains_xy(Polygon(room.polygon), base[:, 0], base[:, 1])


def sees_floor(world, T, room, elevation):
    """Whether the camera at T sees part of `room`'s floor (ray-cast depth, back-projected)."""
    depth = world.ray_depth(T, VIEW, stride=STRIDE)
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    cam = np.stack([(u * STRIDE - VIEW.cx) / VIEW.fx * z, (v * STRIDE - VIEW.cy) / VIEW.fy * z, z], axis=1)
    pts = cam @ T[:3, :3].T + T[:3, 3]
    on_floor = np.abs(pts[:, 2] - elevation) < 2e-3
    return bool(shapely.contains_xy(Polygon(room.polygon), pts[on_floor, 0], pts[on_floor, 1]).any())


def _room_seen(world, tour, room, elevation):
    """Some pose of `tour` whose camera sees `room`'s floor; poses inside or nearest the room first."""
    x0, y0, x1, y1 = room.bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    order = np.argsort(np.hypot(tour.base[:, 0] - cx, tour.base[:, 1] - cy), kind="stable")
    return any(sees_floor(world, tour.poses[i], room, elevation) for i in order[:400:4])


def test_every_room_of_every_floor_is_entered_and_its_floor_seen(toured):
    for scene, world, tours in toured:
        assert [t.floor_index for t in tours] == [f.index for f in scene.floors]
        for floor, tour in zip(scene.floors, tours):
            rooms = [r for r in scene.rooms if r.floor == floor.id]
            assert sorted(tour.rooms_visited) == sorted(r.id for r in rooms), (scene.seed, floor.id)
            for r in rooms:
                assert _inside(r, tour.base).any(), (scene.seed, r.id, r.label)
                assert _room_seen(world, tour, r, floor.elevation), (scene.seed, r.id, r.label)


def test_the_floor_check_fails_for_a_room_the_tour_never_sees(toured):
    scene, world, tours = toured[0]
    downstairs = max((r for r in scene.rooms if r.floor == "F0" and r.label != "staircase"), key=lambda r: r.area)
    assert _room_seen(world, tours[0], downstairs, 0.0)
    assert not _room_seen(world, tours[1], downstairs, 0.0)  # the upper floor's tour sees its own floor


def test_no_pose_collides(toured):
    for scene, world, tours in toured:
        for tour in tours:
            hits = [i for i, (x, y, yaw) in enumerate(tour.base)
                    if world.robot_collides(x, y, yaw, tour.floor_index, ROBOT)]
            assert hits == [], (scene.seed, tour.floor_index)


def test_motion_respects_the_robots_limits_and_the_fps(toured):
    for scene, _, tours in toured:
        for tour in tours:
            step = np.diff(tour.base, axis=0)
            moved = np.hypot(step[:, 0], step[:, 1])
            turned = np.abs((step[:, 2] + np.pi) % (2 * np.pi) - np.pi)
            assert moved.max() <= ROBOT.speed / ROBOT.fps + 1e-9
            assert turned.max() <= np.radians(ROBOT.turn_rate_deg) / ROBOT.fps + 1e-9
            assert not np.any((moved > 1e-9) & (turned > 1e-9))  # drive or turn, not both
            assert np.allclose(np.diff(tour.timestamps), 1 / ROBOT.fps) and tour.timestamps[0] == 0.0
            assert np.all((-np.pi <= tour.base[:, 2]) & (tour.base[:, 2] < np.pi))


def test_poses_are_the_cameras_of_the_base_poses(toured):
    scene, _, tours = toured[0]
    for floor, tour in zip(scene.floors, tours):
        assert tour.poses.shape == (len(tour), 4, 4) and tour.poses.dtype == np.float64
        assert np.allclose(tour.poses, camera_poses(tour.base, floor.elevation, ROBOT))
        assert np.allclose(tour.poses[:, 2, 3], floor.elevation + ROBOT.camera_height)
        x, y, yaw = tour.base[7]
        assert np.allclose(base_from_camera(tour.poses[7], ROBOT), (x, y, yaw, floor.elevation))


def test_tours_turn_a_full_circle_in_each_room(toured):
    scene, _, tours = toured[0]
    for tour in tours:
        step = np.diff(tour.base, axis=0)
        in_place = np.hypot(step[:, 0], step[:, 1]) < 1e-12
        turn = np.abs((step[:, 2] + np.pi) % (2 * np.pi) - np.pi)
        # Total turn at each stop between drives: a full circle where a room is scanned, at most a
        # half turn (toward the next leg) at every other waypoint.
        stops, total = [], 0.0
        for still, dyaw in zip(in_place, turn):
            if still:
                total += dyaw
            elif total:
                stops.append(total)
                total = 0.0
        stops.append(total)
        assert sum(t >= 2 * np.pi - 1e-6 for t in stops) == len(tour.rooms_visited)


def test_the_same_seed_gives_the_same_tour(two_floor, toured):
    _, world, tours = toured[0]
    again = plan_tour(two_floor, world, ROBOT, floor_index=1, rng_or_seed=np.random.default_rng(3).spawn(2)[1])
    assert np.array_equal(again.poses, tours[1].poses) and again.rooms_visited == tours[1].rooms_visited
    a = plan_tour(two_floor, world, ROBOT, floor_index=0, rng_or_seed=11)
    b = plan_tour(two_floor, world, ROBOT, floor_index=0, rng_or_seed=11)
    c = plan_tour(two_floor, world, ROBOT, floor_index=0, rng_or_seed=12)
    assert np.array_equal(a.poses, b.poses) and np.array_equal(a.timestamps, b.timestamps)
    assert not (a.poses.shape == c.poses.shape and np.array_equal(a.poses, c.poses))


def test_a_pose_moved_into_a_wall_is_caught(two_floor, toured):
    _, world, tours = toured[0]
    tour = tours[0]
    check_trajectory(world, tour, ROBOT)
    wall = next(w for w in two_floor.walls if w.floor == "F0" and w.aabb[1][0] - w.aabb[0][0] > 1.0)
    base = tour.base.copy()
    base[40, :2] = (np.add(wall.aabb[0][:2], wall.aabb[1][:2])) / 2
    broken = dataclasses.replace(tour, base=base, poses=camera_poses(base, 0.0, ROBOT))
    with pytest.raises(HarnessError, match=r"pose 40 at .* collides with F0/wall/"):
        check_trajectory(world, broken, ROBOT)


def test_a_jump_or_a_fast_turn_is_caught(toured):
    _, world, tours = toured[0]
    tour = tours[0]
    step = np.diff(tour.base, axis=0)
    driving = np.flatnonzero(np.hypot(step[:, 0], step[:, 1]) > 1e-9)
    i = int(driving[np.flatnonzero(np.diff(driving) == 1)[0]])  # two drive steps in a row: i -> i+1 -> i+2
    skipped = np.delete(tour.base, i + 1, axis=0)  # drop a frame: pose i+1 is now two steps from pose i
    jump = Trajectory(0, camera_poses(skipped, 0.0, ROBOT), tour.timestamps[:-1], skipped, tour.rooms_visited)
    with pytest.raises(HarnessError, match=f"pose {i + 1} moves"):
        check_trajectory(world, jump, ROBOT)
    fast = tour.base.copy()
    fast[1:, 2] += 0.5  # the first step (the start of the first full turn) turns 0.5 rad too far
    spun = dataclasses.replace(tour, base=fast, poses=camera_poses(fast, 0.0, ROBOT))
    with pytest.raises(HarnessError, match="pose 1 turns"):
        check_trajectory(world, spun, ROBOT)


def test_a_room_seen_only_from_its_doorway_counts(toured):
    """A robot too wide for the doors (0.9 m) scans rooms from their doorways; it enters only rooms
    it reaches through open-plan openings. Checked on the first toured floor it can tour whole."""
    wide = RobotConfig(radius=0.46)
    for scene, world, _ in toured:
        for floor in scene.floors:
            try:
                tour = plan_tour(scene, world, wide, floor_index=floor.index)
            except HarnessError:
                continue  # some room is out of its sight from every pose it reaches
            rooms = [r for r in scene.rooms if r.floor == floor.id]
            narrow_only = [r for r in rooms if r.id != tour.rooms_visited[0]
                           and all(d.kind != "opening" for d in scene.doors if r.id in d.rooms)]
            if len(narrow_only) < 2:
                continue
            assert sorted(tour.rooms_visited) == sorted(r.id for r in rooms)
            for room in narrow_only:
                assert not _inside(room, tour.base).any(), (scene.seed, room.id)
            for rid in tour.rooms_visited[1:]:
                assert _room_seen(world, tour, scene.room(rid), floor.elevation), (scene.seed, rid)
            return
    pytest.fail("the wide robot tours no floor with two rooms behind narrow doors")


def test_an_unreachable_room_is_named(two_floor):
    floor = two_floor.floors[1]
    room = next(r for r in two_floor.rooms if r.floor == floor.id and r.label != "staircase"
                and sum(r.id in d.rooms for d in two_floor.doors) == 1)
    door = next(d for d in two_floor.doors if room.id in d.rooms)  # its only door
    T = np.eye(4)
    T[:3, 3] = (door.center[0], door.center[1], floor.elevation + 1.0)
    block = dataclasses.replace(two_floor.objects[0], id="O999", instance_id=999, room=room.id, support="floor",
                                T_world_object=T, extents=np.array([1.6, 1.6, 2.0]))
    mesh = trimesh.creation.box(extents=(1.6, 1.6, 2.0))
    mesh.visual.vertex_colors = np.full((8, 4), 200, np.uint8)
    walled = dataclasses.replace(two_floor, objects=two_floor.objects + (block,),
                                 object_meshes={**two_floor.object_meshes, "O999": mesh})
    with World(walled) as w, pytest.raises(HarnessError,
                                           match=rf"room {room.id} \({room.label}\) on floor 1 cannot be reached"):
        plan_tour(walled, w, ROBOT, floor_index=1)


def test_bad_floor_index_is_a_usage_error(two_floor, toured):
    _, world, _ = toured[0]
    with pytest.raises(UsageError, match=r"floor_index = 2: the scene has floors \[0, 1\]"):
        plan_tour(two_floor, world, ROBOT, floor_index=2)


def test_trajectory_arrays_must_agree():
    with pytest.raises(HarnessError, match=r"poses \(2, 4, 4\), base \(3, 3\), 2 timestamps"):
        Trajectory(0, np.zeros((2, 4, 4)), np.zeros(2), np.zeros((3, 3)), [])


def test_camera_pose_conventions():
    cfg = RobotConfig(camera_pitch_deg=-30.0)
    T = T_world_camera(1.0, 2.0, np.pi / 2, 3.0, cfg)
    assert np.allclose(T[:3, 3], (1.0, 2.0, 3.0 + cfg.camera_height))
    assert np.allclose(T[:3, 2], (0.0, np.cos(np.radians(30)), -np.sin(np.radians(30))))  # forward, looking down
    assert np.allclose(T[:3, 0], (1.0, 0.0, 0.0))  # right of a robot heading +y is +x
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3)) and np.isclose(np.linalg.det(T[:3, :3]), 1.0)
    assert np.allclose(base_from_camera(T, cfg), (1.0, 2.0, np.pi / 2, 3.0))


@pytest.mark.parametrize("field, value, text", [
    ("radius", 0.0, "robot radius = 0.0: must be > 0"),
    ("camera_height", 1.5, "robot camera_height = 1.5: must be at most the robot's height 1.3"),
    ("camera_pitch_deg", -120.0, r"robot camera_pitch_deg = -120.0: must be in \[-90, 90\]"),
    ("fps", float("nan"), "robot fps = nan: must be a finite number"),
])
def test_robot_config_names_a_bad_field(field, value, text):
    with pytest.raises(UsageError, match=text):
        RobotConfig(**{field: value})


def test_every_apartment_of_seeds_1_to_50_can_be_toured(scenes_1_50):
    """The default robot enters and scans every room of every floor of seeds 1..50, without collision."""
    for scene in scenes_1_50:
        tours = plan_tours(scene)
        visited = sorted(r for t in tours for r in t.rooms_visited)
        assert visited == sorted(r.id for r in scene.rooms), scene.seed


def test_the_floor_test_casts_only_rays_that_can_land_in_the_room_and_answers_as_all_would(scenes_1_50):
    """A scan point's floor test casts only the rays whose floor crossing lies near the room; from every
    point of a 0.5 m lattice over each of the six smallest rooms of seed 4 (closets and bathrooms, too
    small to see from inside) and 1 m around them, it answers what casting every ray answers."""
    from simharness.sim.trajectory import _Viewer

    scene = scenes_1_50[3]
    elevation = {f.id: f.elevation for f in scene.floors}
    answers = {True: 0, False: 0}
    with World(scene) as world:
        for room in sorted(scene.rooms, key=lambda r: Polygon(r.polygon).area)[:6]:
            view, polygon = _Viewer(world, elevation[room.floor], RobotConfig()), Polygon(room.polygon)
            x0, y0, x1, y1 = polygon.buffer(1.0).bounds
            for x in np.arange(x0, x1, 0.5):
                for y in np.arange(y0, y1, 0.5):
                    origin = np.array([x, y, view.height])
                    hit, pos, nrm = world.cast_rays(np.broadcast_to(origin, view.offsets.shape), origin + view.offsets)
                    on = hit & (np.abs(pos[:, 2] - view.elevation) < 1e-3) & (nrm[:, 2] > 0.9)
                    every = bool(on.any() and shapely.contains_xy(polygon, pos[on, 0], pos[on, 1]).any())
                    assert view.sees_floor((x, y), room) == every, (room.id, x, y)
                    answers[every] += 1
    assert answers[True] >= 20 and answers[False] >= 20, answers
