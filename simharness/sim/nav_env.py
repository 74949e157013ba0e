"""The goal-driven navigation environment: the robot in a furnished apartment, told what to find.

Importing this module registers ``"simharness/ApartmentNav-v0"``: after ``import
simharness.sim.nav_env``, ``gymnasium.make("simharness/ApartmentNav-v0")`` builds an
`ApartmentNavEnv` with its defaults.

Actions (`simharness.sim.actions`, Habitat's and a floor change): STOP ends the episode;
MOVE_FORWARD drives 0.25 m, unless the robot would collide at the step's midpoint or end (the
world's exact test), when it stays where it is and ``info["collided"]`` says so; TURN_LEFT and
TURN_RIGHT turn 30 degrees in place; FLOOR_UP and FLOOR_DOWN take the stairs, valid only while the
robot stands inside a staircase room with a flight that way: it arrives at that flight's landing
on the other floor (the free spot of the staircase room nearest the flight's foot), heading kept;
anywhere else the action does nothing and ``info["invalid_action"]`` says so (`simharness.sim.stairs`).

Observations are what the robot's own sensors give, and a policy chooses which it needs
(`observations`; rendering them is most of a step's cost, so a policy that plans on a map asks for
the pose and the goal only): ``rgb`` (H, W, 3) uint8 and ``depth`` (H, W) float32 metres along the
camera z axis (0 where nothing is seen), both with the noise preset's rgb and depth noise where it
has them; ``pose`` (3,) float64, the robot's (x, y, yaw) in metres and radians, world frame, as its
odometry reports it (drifted step by step, `sensors.noise.OdometryStepper`, where the noise has
odometry drift; exact otherwise); ``camera_pose`` (4, 4) float64, the odometry's ``T_world_camera``;
``floor``, the floor index the robot counts it is on; ``intrinsics`` (3, 3) float64, the camera's
K; ``goal``, the goal's text. Nothing else: no room, no label, no true pose. ``info`` holds
``collided``, ``floor_changed`` and ``invalid_action``, and, only with ``privileged=True`` (for
debugging, never for a policy under test), ``info["privileged"]``: the true ``pose``, ``floor``,
``room`` and ``T_world_camera``. There is no reward: the harness scores an episode when it ends.

Noise streams are the renderer's (`simharness.sim.render_dataset`) for one tour: drift from
``default_rng([noise_seed, 4, 0])``, a frame's depth and rgb noise from ``[noise_seed, 1, i]`` and
``[noise_seed, 2, i]``, where frame i is the i-th observation since reset.
"""

from __future__ import annotations

import math
import string
from typing import Any

import gymnasium
import numpy as np
import shapely
from gymnasium import spaces
from shapely.geometry import Polygon

from scenes.apartment import generate
from scenes.model import Scene
from scenes.spec import ApartmentSpec
from sensors.camera import camera as camera_preset
from sensors.noise import noise_preset
from sensors.render.registry import make_renderer
from simharness.errors import HarnessError, UsageError
from simharness.sim.actions import (ACTIONS, FLOOR_DOWN, FLOOR_UP, FORWARD_STEP, MOVE_FORWARD, STOP, TURN_ANGLE,
                                    TURN_LEFT, TURN_RIGHT)
from simharness.sim.robot import RobotConfig, T_world_camera, base_from_camera, wrap_angle
from simharness.sim.scene_render import render_meshes, room_lights
from simharness.sim.stairs import free_cells, landings
from simharness.sim.world import World

ENV_ID = "simharness/ApartmentNav-v0"
#: Every observation the env can give, in the order of its observation space.
OBSERVATIONS = ("rgb", "depth", "pose", "camera_pose", "floor", "intrinsics", "goal")
#: Characters a goal text may hold, and its length.
GOAL_CHARSET = string.ascii_letters + string.digits + string.punctuation + " "
GOAL_LENGTH = 400


class ApartmentNavEnv(gymnasium.Env):
    """The robot in an apartment with a goal (see the module docstring).

    Parameters
    ----------
    scene : Scene or None
        The apartment; ``None`` generates a small one (one floor, four rooms) from `spec_seed`.
    spec_seed : int or None
        Seed of the generated apartment (default 0); only without a `scene`.
    renderer : str
        Render backend (`sensors.render.registry.make_renderer`): "tiny", "egl", "osmesa" or "auto";
        made only when rgb or depth is observed.
    camera : str
        Camera preset (`sensors.camera.PRESETS`), resized to `size`.
    size : (int, int)
        Image (width, height) in pixels.
    robot : RobotConfig
        The robot's body and camera mount (its speed limits do not apply: actions are steps).
    max_steps : int
        Steps after which an episode is truncated.
    observations : tuple of str
        The observations to give, a subset of `OBSERVATIONS` (default all).
    noise : str
        Noise preset or spec (`sensors.noise.noise_preset`): odometry drift, depth and rgb noise.
    noise_seed : int
        Seed of the noise streams; ``reset(options={"noise_seed": n})`` sets it for an episode.
    privileged : bool
        Put the true pose, floor and room into ``info["privileged"]`` (debugging only).
    render_mode : str or None
        ``"rgb_array"``: `render` returns the last RGB image (rendered on request if not observed).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, scene: Scene | None = None, *, spec_seed: int | None = None, renderer: str = "tiny",
                 camera: str = "femto-bolt", size: tuple[int, int] = (160, 120), robot: RobotConfig = RobotConfig(),
                 max_steps: int = 500, observations: tuple[str, ...] = OBSERVATIONS, noise: str = "none",
                 noise_seed: int = 0, privileged: bool = False, render_mode: str | None = None) -> None:
        _check_args(scene, spec_seed, max_steps, observations, render_mode, self.metadata["render_modes"])
        self.scene = scene if scene is not None else generate(ApartmentSpec(seed=spec_seed or 0, floors=1, rooms=4))
        self.robot, self.max_steps, self.render_mode = robot, max_steps, render_mode
        self.observations = tuple(o for o in OBSERVATIONS if o in observations)
        self.noise, self.noise_seed, self.privileged = noise_preset(noise), int(noise_seed), bool(privileged)
        self.metadata = {**self.metadata, "render_fps": robot.fps}
        self.intrinsics = camera_preset(camera, tuple(size))
        self._renderer_kind = renderer
        self._renderer = None
        self._world: World | None = World(self.scene)
        try:
            if {"rgb", "depth"} & set(self.observations):
                self._renderer = self._make_renderer()
            self._floors = {f.index: f for f in self.scene.floors}
            self._floor_of_room = {r.id: next(f.index for f in self.scene.floors if f.id == r.floor)
                                   for r in self.scene.rooms}
            self._polygons = {r.id: Polygon(r.polygon) for r in self.scene.rooms}
            self._cells = {k: free_cells(self._world, k, robot) for k in self._floors}
            self._landings = landings(self.scene, self._cells)
        except BaseException:
            self.close()  # the renderer's (or the scene's) error is the one to see; nothing may leak
            raise
        self.observation_space = spaces.Dict({k: self._space(k) for k in self.observations})
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._state: tuple[int, float, float, float] | None = None
        self._steps = 0
        self._goal = ""
        self._stepper = None
        self._rgb: np.ndarray | None = None

    # -- gymnasium API ------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode at a random free pose in a random room (from the env's `np_random`).

        `options`: ``"pose"`` (x, y, yaw) and ``"floor"`` (default 0) start there instead (it must
        be collision-free); ``"goal"`` is the goal's text (default empty); ``"noise_seed"`` seeds
        this episode's noise.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - {"pose", "floor", "goal", "noise_seed"})
        if unknown:
            raise UsageError(f"reset options {unknown}: known are pose, floor, goal and noise_seed")
        if "pose" in options:
            k, x, y, yaw = self._given_start(options)
        elif "floor" in options:
            raise UsageError("reset option floor goes with a pose: give pose=(x, y, yaw) and floor=k")
        else:
            k, x, y, yaw = self._random_start()
        self._goal = _goal_text(options.get("goal", ""))
        if "noise_seed" in options:
            self.noise_seed = int(options["noise_seed"])
        self._state = (k, x, y, wrap_angle(yaw))
        self._steps = 0
        self._stepper = None
        if self.noise.odometry is not None:
            rng = np.random.default_rng([self.noise_seed, 4, 0])
            self._stepper = self.noise.odometry.stepper(self._camera_pose(), rng)
        return self._observe(), self._info(False, False, False)

    def step(self, action):
        if self._state is None:
            raise HarnessError("step() before reset(): call reset() to start an episode")
        if not self.action_space.contains(action):
            known = ", ".join(f"{i} ({a})" for i, a in enumerate(ACTIONS))
            raise UsageError(f"action {action!r}: must be one of {known}")
        k, x, y, yaw = self._state
        collided = changed = invalid = False
        if action == MOVE_FORWARD:
            nx, ny = x + FORWARD_STEP * math.cos(yaw), y + FORWARD_STEP * math.sin(yaw)
            world = self._live_world()
            # The end pose and the midpoint: a 0.25 m step cannot skip over an obstacle between them.
            if world.robot_collides((x + nx) / 2, (y + ny) / 2, yaw, k, self.robot) or \
                    world.robot_collides(nx, ny, yaw, k, self.robot):
                collided = True
            else:
                x, y = nx, ny
        elif action in (TURN_LEFT, TURN_RIGHT):
            yaw = wrap_angle(yaw + (TURN_ANGLE if action == TURN_LEFT else -TURN_ANGLE))
        elif action in (FLOOR_UP, FLOOR_DOWN):
            landing = self._landings.get((self.room_at(k, x, y), action))
            if landing is None:
                invalid = True
            else:
                (k, x, y), changed = landing, True
        self._state = (k, x, y, yaw)
        self._steps += 1
        if self._stepper is not None:
            self._stepper.step(self._camera_pose())
        obs = self._observe()
        return obs, 0.0, action == STOP, self._steps >= self.max_steps, self._info(collided, changed, invalid)

    def render(self):
        """The last RGB image ((H, W, 3) uint8) with ``render_mode="rgb_array"``, else None."""
        if self.render_mode != "rgb_array" or self._state is None:
            return None
        if self._rgb is None:
            self._rgb = self._render().rgb
        return self._rgb.copy()

    def close(self) -> None:
        """Free the renderer and the world (idempotent)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._world is not None:
            self._world.close()
            self._world = None

    # -- for the harness (never handed to a policy) ---------------------------------------------

    @property
    def state(self) -> tuple[int, float, float, float] | None:
        """The true (floor index, x, y, yaw) in metres and radians, world frame; None before reset.

        Ground truth: for the harness that runs and scores episodes, not for a policy."""
        return self._state

    @property
    def world(self) -> World:
        """The pybullet world of the scene (ground truth: the harness's, not a policy's)."""
        return self._live_world()

    def room_at(self, k: int, x: float, y: float) -> str | None:
        """The id of the room of floor `k` whose polygon holds (x, y), None in a doorway or outside."""
        p = shapely.Point(x, y)
        return next((rid for rid, poly in self._polygons.items()
                     if self._floor_of_room[rid] == k and poly.covers(p)), None)

    # -- helpers ------------------------------------------------------------------------------

    def _space(self, key: str) -> spaces.Space:
        h, w = self.intrinsics.height, self.intrinsics.width
        return {"rgb": lambda: spaces.Box(0, 255, (h, w, 3), np.uint8),
                "depth": lambda: spaces.Box(0.0, np.inf, (h, w), np.float32),
                "pose": lambda: spaces.Box(-np.inf, np.inf, (3,), np.float64),
                "camera_pose": lambda: spaces.Box(-np.inf, np.inf, (4, 4), np.float64),
                "floor": lambda: spaces.Discrete(len(self.scene.floors)),
                "intrinsics": lambda: spaces.Box(-np.inf, np.inf, (3, 3), np.float64),
                "goal": lambda: spaces.Text(GOAL_LENGTH, min_length=0, charset=GOAL_CHARSET)}[key]()

    def _make_renderer(self):
        return make_renderer(self._renderer_kind, render_meshes(self.scene), self.intrinsics, room_lights(self.scene))

    def _live_world(self) -> World:
        if self._world is None:
            raise HarnessError("the environment is closed; make a new one")
        return self._world

    def _camera_pose(self) -> np.ndarray:
        k, x, y, yaw = self._state
        return T_world_camera(x, y, yaw, self._floors[k].elevation, self.robot)

    def _render(self):
        if self._world is None:
            raise HarnessError("the environment is closed; make a new one")
        if self._renderer is None:
            self._renderer = self._make_renderer()
        return self._renderer.render(self._camera_pose())

    def _observe(self) -> dict[str, Any]:
        k, x, y, yaw = self._state
        obs: dict[str, Any] = {}
        self._rgb = None
        if {"rgb", "depth"} & set(self.observations):
            out = self._render()
            frame = self._steps
            self._rgb = np.array(out.rgb, np.uint8)
            if "rgb" in self.observations:
                obs["rgb"] = self._rgb.copy() if self.noise.rgb is None else \
                    self.noise.rgb.apply(self._rgb, np.random.default_rng([self.noise_seed, 2, frame]))
            if "depth" in self.observations:
                depth = np.array(out.depth, np.float32)
                obs["depth"] = depth if self.noise.depth is None else \
                    self.noise.depth.apply(depth, self.intrinsics, np.random.default_rng([self.noise_seed, 1, frame]))
        odometry = self._stepper.pose if self._stepper is not None else self._camera_pose()
        if "pose" in self.observations:
            pose = (x, y, yaw) if self._stepper is None else base_from_camera(odometry, self.robot)[:3]
            obs["pose"] = np.array(pose, np.float64)
        if "camera_pose" in self.observations:
            obs["camera_pose"] = np.array(odometry, np.float64)
        if "floor" in self.observations:
            obs["floor"] = int(k)
        if "intrinsics" in self.observations:
            obs["intrinsics"] = np.array(self.intrinsics.K, np.float64)
        if "goal" in self.observations:
            obs["goal"] = self._goal
        return obs

    def _info(self, collided: bool, changed: bool, invalid: bool) -> dict[str, Any]:
        info: dict[str, Any] = {"collided": collided, "floor_changed": changed, "invalid_action": invalid}
        if self.privileged:
            k, x, y, yaw = self._state
            info["privileged"] = {"pose": np.array([x, y, yaw], np.float64), "floor": k,
                                  "room": self.room_at(k, x, y), "T_world_camera": self._camera_pose()}
        return info

    def _given_start(self, options: dict) -> tuple[int, float, float, float]:
        x, y, yaw = (float(v) for v in options["pose"])
        k = int(options.get("floor", 0))
        if k not in self._floors:
            raise UsageError(f"reset floor = {k!r}: the scene has floors {sorted(self._floors)}")
        hits = self._live_world().collisions(x, y, yaw, k, self.robot)
        if hits:
            raise UsageError(f"reset pose ({x}, {y}, {yaw}) on floor {k} collides with {', '.join(hits)}; "
                             "give a free pose")
        return k, x, y, yaw

    def _random_start(self) -> tuple[int, float, float, float]:
        """A free pose: a random room (rooms without free space skipped), cell and heading."""
        rooms = list(self.scene.rooms)
        for i in self.np_random.permutation(len(rooms)):
            room = rooms[int(i)]
            k = self._floor_of_room[room.id]
            xy = self._cells[k]
            xy = xy[shapely.contains_xy(self._polygons[room.id], xy[:, 0], xy[:, 1])]
            if len(xy):
                x, y = xy[int(self.np_random.integers(len(xy)))]
                return k, float(x), float(y), float(self.np_random.uniform(-math.pi, math.pi))
        raise HarnessError(f"no room of the scene has space for a robot of radius {self.robot.radius} m to start in")


def _check_args(scene, spec_seed, max_steps, observations, render_mode, modes) -> None:
    if scene is not None and spec_seed is not None:
        raise UsageError(f"spec_seed = {spec_seed!r} with a scene: give a scene or a spec_seed, not both")
    if render_mode not in (None, *modes):
        raise UsageError(f"render_mode = {render_mode!r}: must be None or one of {modes}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise UsageError(f"max_steps = {max_steps!r}: must be a positive integer")
    bad = [o for o in observations if o not in OBSERVATIONS]
    if bad or not observations:
        raise UsageError(f"observations {list(observations)}: {'none given' if not bad else repr(bad[0])}; choose "
                         f"from {', '.join(OBSERVATIONS)}")


def _goal_text(goal: Any) -> str:
    if not isinstance(goal, str) or len(goal) > GOAL_LENGTH or any(c not in GOAL_CHARSET for c in goal):
        raise UsageError(f"reset goal {goal!r}: must be text of at most {GOAL_LENGTH} printable ASCII characters")
    return goal


def register() -> None:
    """Register `ENV_ID` with gymnasium, once (a second call, or a re-import, leaves it as it is)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="simharness.sim.nav_env:ApartmentNavEnv")


register()
