"""The navigation environment: the checker, spaces, observations on request, collisions, STOP,
floor changes, step-by-step odometry drift, privileged information and errors."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from scenes import ApartmentSpec, generate
from sensors.noise import noise_preset
from simharness.errors import HarnessError, UsageError
from simharness.sim.actions import FLOOR_DOWN, FLOOR_UP, FORWARD_STEP, MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT
from simharness.sim.nav_env import ENV_ID, OBSERVATIONS, ApartmentNavEnv, register


@pytest.fixture(scope="module")
def scene():
    return generate(ApartmentSpec(seed=1, floors=1, rooms=4))


@pytest.fixture(scope="module")
def env(scene):
    e = ApartmentNavEnv(scene, observations=("pose", "goal"), max_steps=5)
    yield e
    e.close()


@pytest.fixture(scope="module")
def stairs(two_floor):
    """Seed 3's 2-floor apartment, pose and goal only, odometry drift on, privileged for checking."""
    e = ApartmentNavEnv(two_floor, observations=("pose", "camera_pose", "floor", "goal"), noise="drift",
                        noise_seed=4, privileged=True)
    yield e
    e.close()


def _wall_pose(env):
    """(x, y): a free pose 0.3 m from a plain stretch of wall in the first room, facing it is -y."""
    world, room = env.world, env.scene.rooms[0]
    x0, y0, x1, y1 = room.bounds
    for x in np.arange(x0 + 0.3, x1 - 0.3, 0.05):
        free = all(world.collisions(x, y0 + d, 0.0, 0, env.robot) == [] for d in (0.3, 0.55, 0.8))
        if free and any(h.startswith("F0/wall/") for h in world.collisions(x, y0 + 0.05, 0.0, 0, env.robot)):
            return float(x), y0 + 0.3
    raise AssertionError("no free stretch of wall in the test room")


def test_the_gymnasium_checker_passes():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", size=(64, 48))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    # The only complaints are about the unbounded depth and pose boxes, which are unbounded by design.
    assert all("infinity" in str(w.message) for w in caught), [str(w.message) for w in caught]
    env.close()


def test_make_builds_the_default_environment_with_every_observation():
    env = gymnasium.make(ENV_ID)
    obs, info = env.reset(seed=0, options={"goal": "Find a toaster."})
    assert tuple(obs) == OBSERVATIONS == ("rgb", "depth", "pose", "camera_pose", "floor", "intrinsics", "goal")
    assert obs["rgb"].shape == (120, 160, 3) and obs["rgb"].dtype == np.uint8
    assert obs["depth"].shape == (120, 160) and obs["depth"].dtype == np.float32
    assert obs["pose"].shape == (3,) and obs["camera_pose"].shape == (4, 4) and obs["floor"] == 0
    assert np.allclose(obs["intrinsics"], env.unwrapped.intrinsics.K) and obs["goal"] == "Find a toaster."
    assert env.observation_space.contains(obs) and env.action_space == gymnasium.spaces.Discrete(6)
    assert info == {"collided": False, "floor_changed": False, "invalid_action": False}
    assert (obs["depth"] > 0).mean() > 0.9  # inside a closed apartment nearly every pixel sees a surface
    env.close()
    env.close()


def test_a_policy_that_needs_no_images_gets_none_rendered(env):
    obs, info = env.reset(seed=3)
    assert set(obs) == {"pose", "goal"} and env._renderer is None
    assert set(info) == {"collided", "floor_changed", "invalid_action"}  # nothing privileged
    assert set(env.observation_space.spaces) == {"pose", "goal"}


def test_registration_is_guarded_against_a_second_call():
    spec = gymnasium.spec(ENV_ID)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        register()
    assert caught == [] and gymnasium.spec(ENV_ID) is spec
    assert spec.entry_point == "simharness.sim.nav_env:ApartmentNavEnv"


def test_the_same_seed_gives_the_same_start(env):
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    assert np.array_equal(a["pose"], b["pose"])
    c, _ = env.reset(seed=8)
    assert not np.array_equal(a["pose"], c["pose"])
    k, x, y, yaw = env.state
    assert (x, y, yaw) == tuple(c["pose"]) and not env.world.robot_collides(x, y, yaw, k, env.robot)


def test_forward_into_a_wall_collides_turns_and_stop(env):
    x, y = _wall_pose(env)
    obs, _ = env.reset(options={"pose": (x, y, -math.pi / 2)})
    after, reward, terminated, truncated, info = env.step(MOVE_FORWARD)
    assert info["collided"] is True and np.array_equal(after["pose"], obs["pose"])
    assert reward == 0.0 and not terminated and not truncated
    for _ in range(6):  # half a turn: facing away from the wall
        obs, *_ = env.step(TURN_LEFT)
    assert math.isclose(obs["pose"][2], math.pi / 2, abs_tol=1e-9)
    *_, truncated, _ = env.step(TURN_RIGHT)
    assert truncated  # max_steps = 5: truncated, never terminated without STOP
    env.reset(options={"pose": (x, y, math.pi / 2)})
    moved, _, terminated, _, info = env.step(MOVE_FORWARD)
    assert info["collided"] is False and not terminated
    assert np.allclose(moved["pose"], (x, y + FORWARD_STEP, math.pi / 2))
    _, _, terminated, truncated, _ = env.step(STOP)
    assert terminated and not truncated


def test_floor_changes_only_in_a_staircase_room(stairs, two_floor):
    (stair,) = two_floor.stairs
    lower, upper = stair.rooms
    k, x, y = stairs._landings[(upper, FLOOR_DOWN)]  # the foot of the flight, on floor 0
    assert k == 0 and stairs.room_at(0, x, y) == lower
    obs, info = stairs.reset(options={"pose": (x, y, 0.3), "floor": 0})
    assert obs["floor"] == 0 and info["privileged"]["room"] == lower
    obs, _, _, _, info = stairs.step(FLOOR_DOWN)  # no flight down from the ground floor
    assert info["invalid_action"] and not info["floor_changed"] and obs["floor"] == 0
    obs, _, _, _, info = stairs.step(FLOOR_UP)
    assert info["floor_changed"] and obs["floor"] == 1 and info["privileged"]["room"] == upper
    kk, ux, uy, uyaw = stairs.state
    assert kk == 1 and uyaw == pytest.approx(0.3) and not stairs.world.robot_collides(ux, uy, uyaw, 1, stairs.robot)
    assert (ux, uy) == stairs._landings[(lower, FLOOR_UP)][1:]
    assert stairs.step(FLOOR_UP)[4]["invalid_action"]  # the top floor has no flight up
    obs, _, _, _, info = stairs.step(FLOOR_DOWN)
    assert info["floor_changed"] and obs["floor"] == 0 and stairs.state[1:3] == (x, y)
    # Outside a staircase room the stairs cannot be taken.
    room = next(r for r in two_floor.rooms if r.floor == "F0" and r.label != "staircase")
    cells = stairs._cells[0]
    cx, cy = next(c for c in cells if stairs.room_at(0, *c) == room.id)
    stairs.reset(options={"pose": (cx, cy, 0.0)})
    assert stairs.step(FLOOR_UP)[4]["invalid_action"]


def test_odometry_drifts_step_by_step_as_the_noise_says(stairs):
    k, x, y = stairs._landings[(stairs.scene.stairs[0].rooms[1], FLOOR_DOWN)]
    obs, info = stairs.reset(options={"pose": (x, y, 1.2), "noise_seed": 11})
    truth = [info["privileged"]["T_world_camera"]]
    odometry = [obs["camera_pose"]]
    assert np.array_equal(obs["pose"], info["privileged"]["pose"])  # the first pose is exact
    for a in [TURN_LEFT] * 3 + [MOVE_FORWARD] * 4 + [FLOOR_UP, TURN_RIGHT, MOVE_FORWARD, FLOOR_DOWN]:
        obs, _, _, _, info = stairs.step(a)
        truth.append(info["privileged"]["T_world_camera"])
        odometry.append(obs["camera_pose"])
    stepper = noise_preset("drift").odometry.stepper(truth[0], np.random.default_rng([11, 4, 0]))
    expect = np.array([stepper.pose] + [stepper.step(T) for T in truth[1:]])
    assert np.array(odometry).tobytes() == expect.tobytes()
    assert np.hypot(*(obs["pose"][:2] - info["privileged"]["pose"][:2])) > 1e-4  # it did drift


def test_render_returns_the_last_rgb_image(scene):
    env = ApartmentNavEnv(scene, size=(32, 24), render_mode="rgb_array", observations=("rgb",))
    obs, _ = env.reset(seed=3)
    assert np.array_equal(env.render(), obs["rgb"])
    env.close()
    with pytest.raises(HarnessError, match="the environment is closed"):
        env.reset(seed=3)
    blind = ApartmentNavEnv(scene, size=(32, 24), render_mode="rgb_array", observations=("pose",))
    blind.reset(seed=3)
    assert blind.render().shape == (24, 32, 3)  # rendered on request
    blind.close()


def test_bad_use_is_named(env, scene):
    with pytest.raises(UsageError, match="spec_seed = 2 with a scene"):
        ApartmentNavEnv(scene, spec_seed=2)
    with pytest.raises(UsageError, match="render_mode = 'human'"):
        ApartmentNavEnv(scene, render_mode="human")
    with pytest.raises(UsageError, match="max_steps = 0"):
        ApartmentNavEnv(scene, max_steps=0)
    with pytest.raises(UsageError, match=r"observations \['room'\]: 'room'; choose from rgb, depth"):
        ApartmentNavEnv(scene, observations=("room",))
    fresh = ApartmentNavEnv(scene, observations=("pose",))
    with pytest.raises(HarnessError, match=r"step\(\) before reset\(\)"):
        fresh.step(STOP)
    fresh.close()
    env.reset(seed=1)
    with pytest.raises(UsageError, match=r"action 6: must be one of 0 \(stop\), 1 \(move_forward\)"):
        env.step(6)
    x, y = _wall_pose(env)
    with pytest.raises(UsageError, match="collides with F0/wall/"):
        env.reset(options={"pose": (x, y - 0.3, 0.0)})
    with pytest.raises(UsageError, match=r"reset options \['room'\]"):
        env.reset(options={"room": "R1"})
    with pytest.raises(UsageError, match="reset goal 'caf.': must be text of at most 400 printable ASCII"):
        env.reset(options={"goal": "caf\xe9"})
