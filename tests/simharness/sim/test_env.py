"""The gymnasium environment: the checker, spaces, determinism, collisions, truncation and errors."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from scenes import ApartmentSpec, generate
from simharness.sim.env import ENV_ID, FORWARD, STAY, STEP, TURN_LEFT, TURN_RIGHT, ApartmentEnv, register
from simharness.errors import HarnessError, UsageError


@pytest.fixture(scope="module")
def scene():
    return generate(ApartmentSpec(seed=1, floors=1, rooms=4))


@pytest.fixture(scope="module")
def env(scene):
    e = ApartmentEnv(scene, size=(64, 48), max_steps=5)
    yield e
    e.close()


def _wall_pose(env):
    """(x, y): a free pose 0.3 m from a plain stretch of wall in the first room, facing it is -y."""
    world, room = env._world, env.scene.rooms[0]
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


def test_make_builds_the_default_environment():
    env = gymnasium.make(ENV_ID)
    obs, info = env.reset(seed=0)
    assert isinstance(env.unwrapped, ApartmentEnv) and len(env.unwrapped.scene.rooms) == 4
    assert obs["rgb"].shape == (120, 160, 3) and obs["rgb"].dtype == np.uint8
    assert obs["depth"].shape == (120, 160) and obs["depth"].dtype == np.float32
    assert obs["pose"].shape == (3,) and obs["pose"].dtype == np.float64
    assert env.observation_space.contains(obs) and env.action_space == gymnasium.spaces.Discrete(4)
    assert info["room"] in {r.id for r in env.unwrapped.scene.rooms} and info["collided"] is False
    assert (obs["depth"] > 0).mean() > 0.9  # inside a closed apartment nearly every pixel sees a surface
    env.close()
    env.close()


def test_registration_is_guarded_against_a_second_call():
    spec = gymnasium.spec(ENV_ID)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        register()
    assert caught == [] and gymnasium.spec(ENV_ID) is spec
    assert spec.entry_point == "simharness.sim.env:ApartmentEnv"
    with warnings.catch_warnings(record=True) as caught:  # what the guard spares an importer
        warnings.simplefilter("always")
        gymnasium.register(id=ENV_ID, entry_point=spec.entry_point)
    assert any("Overriding environment" in str(w.message) for w in caught)


def test_the_same_seed_gives_the_same_start(env):
    a, info_a = env.reset(seed=7)
    b, info_b = env.reset(seed=7)
    assert all(np.array_equal(a[k], b[k]) for k in a) and info_a == info_b
    c, _ = env.reset(seed=8)
    assert not np.array_equal(a["pose"], c["pose"])
    room = env.scene.room(info_a["room"])
    x0, y0, x1, y1 = room.bounds
    assert x0 < a["pose"][0] < x1 and y0 < a["pose"][1] < y1
    assert not env._world.robot_collides(*a["pose"], 0, env.robot)


def test_forward_into_a_wall_collides_and_does_not_move(env):
    x, y = _wall_pose(env)
    obs, _ = env.reset(options={"pose": (x, y, -math.pi / 2)})
    after, reward, terminated, truncated, info = env.step(FORWARD)
    assert info["collided"] is True and np.array_equal(after["pose"], obs["pose"])
    assert np.array_equal(after["depth"], obs["depth"]) and reward == 0.0 and not terminated and not truncated
    for _ in range(6):  # half a turn: facing away from the wall
        obs, *_ = env.step(TURN_LEFT)
    assert math.isclose(obs["pose"][2], math.pi / 2, abs_tol=1e-9)
    moved, _, _, _, info = env.step(FORWARD)
    assert info["collided"] is False
    assert np.allclose(moved["pose"], (x, y + STEP, math.pi / 2))


def test_turns_stay_and_truncation(env):
    x, y = _wall_pose(env)
    env.reset(options={"pose": (x, y + 0.25, 0.0)})
    obs, *_ = env.step(TURN_RIGHT)
    assert np.allclose(obs["pose"], (x, y + 0.25, -math.radians(30)))
    obs, *_ = env.step(TURN_LEFT)
    still, _, _, truncated, info = env.step(STAY)
    assert np.allclose(still["pose"], (x, y + 0.25, 0.0)) and not truncated and info["room"] == env.scene.rooms[0].id
    env.step(STAY)
    *_, truncated, _ = env.step(STAY)
    assert truncated  # max_steps = 5


def test_render_returns_the_last_rgb_image(scene):
    env = ApartmentEnv(scene, size=(32, 24), render_mode="rgb_array")
    obs, _ = env.reset(seed=3)
    assert np.array_equal(env.render(), obs["rgb"])
    env.close()
    with pytest.raises(HarnessError, match="the environment is closed"):
        env.reset(seed=3)


def test_bad_use_is_named(env, scene):
    with pytest.raises(UsageError, match="spec_seed = 2 with a scene"):
        ApartmentEnv(scene, spec_seed=2)
    with pytest.raises(UsageError, match="render_mode = 'human'"):
        ApartmentEnv(scene, render_mode="human")
    with pytest.raises(UsageError, match="max_steps = 0"):
        ApartmentEnv(scene, max_steps=0)
    fresh = ApartmentEnv(scene, size=(16, 16))
    with pytest.raises(HarnessError, match=r"step\(\) before reset\(\)"):
        fresh.step(STAY)
    fresh.close()
    env.reset(seed=1)
    with pytest.raises(UsageError, match="action 4"):
        env.step(4)
    x, y = _wall_pose(env)
    with pytest.raises(UsageError, match="collides with F0/wall/"):
        env.reset(options={"pose": (x, y - 0.3, 0.0)})
