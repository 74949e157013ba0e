"""The exploring robot's camera and motion: a tour shot pose by pose writes the render's dataset,
and every command becomes poses at the robot's limits that the world's collision test lets it take."""

import math

import numpy as np
import pytest

from scenes import ApartmentSpec
from scenes.spec import preset
from sensors.camera import camera
from sensors.dataset import DatasetReader
from simharness.sim.commands import BLOCKED, DONE, INVALID, NO_FLOOR, Carry, DriveTo, Follow, Stairs, Turn
from simharness.sim.live import LiveCamera
from simharness.sim.motion import Mover
from simharness.sim.render_dataset import RenderConfig
from simharness.sim.robot import RobotConfig
from simharness.sim.trajectory import Motion, plan_tours
from simharness.sim.world import World

SIZE = (64, 48)
#: Every noise channel: drift (stepped per frame), depth and colour noise, detections.
CONFIG = RenderConfig(renderer="tiny", noise="realistic", seed=1, robot=RobotConfig(fps=0.5))
ROBOT = RobotConfig(fps=1.0)


@pytest.fixture(scope="module")
def tiny(generated):
    return generated.one(preset("tiny", seed=1))


def _files(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_tour_shot_pose_by_pose_writes_the_renders_dataset(tiny, rendered, tmp_path):
    rendered_dir = rendered.get(preset("tiny", seed=1), SIZE, CONFIG)
    with World(tiny) as world:
        tours = plan_tours(tiny, world, CONFIG.robot, rng_or_seed=CONFIG.seed)
        cam = LiveCamera(tiny, tmp_path / "live", camera("femto-bolt", SIZE), CONFIG, "explore:tour", 0)
        seen = []
        for tour in tours:
            for x, y, yaw in tour.base:
                shot = cam.shoot(tour.floor_index, float(x), float(y), float(yaw))
                # The stream gives the pipeline the frame at once, drifted pose and noisy depth as the files will.
                seen.append((cam.stream.frame(shot.frame.index, noisy=True), cam.odometry_pose.copy()))
        cam.close()
    live, render = _files(tmp_path / "live"), _files(rendered_dir)
    assert set(live) == set(render) and len(live) > 100
    differ = sorted(k for k in live if live[k] != render[k])
    assert differ == ["render.json"]  # its settings name how the frames were made, its segments the rooms entered
    disk = DatasetReader(tmp_path / "live")
    for i, (frame, odometry) in enumerate(seen):
        theirs = disk.frame(i, noisy=True)
        assert np.array_equal(frame.depth, theirs.depth) and np.array_equal(frame.T_world_camera, theirs.T_world_camera)
        assert np.allclose(odometry, disk.noisy_poses()[i], atol=1e-5)
    # The drift is in it: the odometry the pipeline reads is not the true pose.
    assert not np.allclose(disk.noisy_poses()[-1], disk.poses[-1], atol=1e-3)


@pytest.fixture(scope="module")
def world(tiny):
    with World(tiny) as w:
        yield w


def _start(tiny, world):
    tour = plan_tours(tiny, world, ROBOT, rng_or_seed=1)[0]
    return (0, *(float(v) for v in tour.base[0]))


def test_turns_and_drives_are_the_tours_motion_bit_for_bit(tiny, world):
    start = _start(tiny, world)
    mover = Mover(tiny, world, ROBOT, start)
    m = Motion(*start[1:], ROBOT)
    m.rows[0] = start[1:]
    turned = mover.execute(Turn(2 * math.pi))
    m.turn(2 * math.pi)
    assert turned.status == DONE and len(turned.poses) == 12  # 30 degrees a frame at 1 frame/s
    target = start[1] + 0.7, start[2]
    driven = mover.execute(DriveTo(*target))
    m.drive_to(*target)
    assert driven.status == DONE and [p[1:] for p in turned.poses + driven.poses] == m.rows[1:]
    assert math.dist(mover.pose[1:3], target) == 0.0


def test_a_drive_into_a_wall_stops_before_the_first_pose_that_collides(tiny, world):
    start = _start(tiny, world)
    mover = Mover(tiny, world, ROBOT, start)
    moved = mover.execute(DriveTo(start[1] + 30.0, start[2]))  # far beyond the apartment's walls
    assert moved.status == BLOCKED and moved.poses
    assert not any(world.robot_collides(x, y, yaw, k, ROBOT) for k, x, y, yaw in moved.poses)
    k, x, y, yaw = mover.pose
    ahead = x + ROBOT.step_length * math.cos(yaw), y + ROBOT.step_length * math.sin(yaw)
    assert world.robot_collides(*ahead, yaw, k, ROBOT) or \
        world.robot_collides((x + ahead[0]) / 2, (y + ahead[1]) / 2, yaw, k, ROBOT)


def test_follow_takes_poses_within_the_step_limits_only(tiny, world):
    start = _start(tiny, world)
    mover = Mover(tiny, world, ROBOT, start)
    x, y, yaw = start[1:]
    step = ROBOT.step_length
    moved = mover.execute(Follow(np.array([[x, y, yaw + 0.5], [x, y, yaw], [x + step * 2, y, yaw]])))
    assert moved.status == INVALID and len(moved.poses) == 2  # a 30-degree turn is the limit; 0.5 rad is within
    assert mover.pose == (0, x, y, yaw)
    assert mover.execute(Carry(up=True)).status == NO_FLOOR  # a one-floor flat


def test_commands_in_the_odometry_frame_move_the_robot_relative_to_where_it_is(tiny, world):
    start = _start(tiny, world)
    # An odometry that believes the robot is 1 m further east than it is, and turned by 0.2 rad.
    mover = Mover(tiny, world, ROBOT, start, odometry=lambda: (start[1] + 1.0, start[2], start[3] + 0.2))
    ahead = start[1] + 1.0 + 0.5 * math.cos(start[3] + 0.2), start[2] + 0.5 * math.sin(start[3] + 0.2)
    moved = mover.execute(DriveTo(*ahead))
    assert moved.status == DONE
    _, x, y, yaw = mover.pose
    assert math.isclose(x, start[1] + 0.5 * math.cos(start[3]), abs_tol=1e-9)
    assert math.isclose(y, start[2] + 0.5 * math.sin(start[3]), abs_tol=1e-9)


def test_stairs_and_carries_between_floors(generated):
    scene = generated.one(ApartmentSpec(seed=3, floors=2, rooms=12))
    with World(scene) as world:
        start = (0, *(float(v) for v in plan_tours(scene, world, ROBOT, rng_or_seed=3)[0].base[0]))
        mover = Mover(scene, world, ROBOT, start)
        assert mover.execute(Stairs(up=True)).status == INVALID  # the tour starts in the hub, not the staircase
        up = mover.execute(Carry(up=True))
        k, x, y, _ = mover.pose
        assert up.status == DONE and up.floor_change == "carried" and k == 1 and up.poses == [mover.pose]
        assert scene.room(mover.room_at(1, x, y)).label == "staircase"
        assert mover.execute(Carry(up=True)).status == NO_FLOOR
        down = mover.execute(Stairs(up=False))  # the landing is in the staircase room: the flight goes down
        assert down.status == DONE and down.floor_change == "stairs" and mover.pose[0] == 0
        assert not world.robot_collides(*mover.pose[1:3], mover.pose[3], 0, ROBOT)
