"""A gymnasium environment: the robot in a furnished apartment, seeing RGB-D through its camera.

Importing this module registers ``"simharness/Apartment-v0"``, so after ``import simharness.sim.env``,
``gymnasium.make("simharness/Apartment-v0")`` builds an `ApartmentEnv` with its defaults.

The robot moves in discrete steps (forward 0.25 m, turn 30 degrees left or right, or stay) on one
floor; a forward step that would collide leaves it where it is and says so in ``info``. There is
no reward: exploring is the user's business, and ``info["room"]`` names the room it is in.
"""

from __future__ import annotations

import math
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
from sensors.render.registry import make_renderer
from simharness.errors import HarnessError, UsageError
from simharness.sim.robot import RobotConfig, T_world_camera, wrap_angle
from simharness.sim.scene_render import render_meshes, room_lights
from simharness.sim.world import World

ENV_ID = "simharness/Apartment-v0"
FORWARD, TURN_LEFT, TURN_RIGHT, STAY = 0, 1, 2, 3
STEP = 0.25  # metres per forward action
TURN = math.radians(30.0)  # radians per turn action
# Start cells keep the robot this much farther from obstacles than its collision test needs, so a
# cell centre rasterised as free is a collision-free pose.
_START_SLACK = 0.005


class ApartmentEnv(gymnasium.Env):
    """The robot in an apartment: RGB-D and pose observations, four discrete actions, no reward.

    Parameters
    ----------
    scene : Scene or None
        The apartment; ``None`` generates a small one (one floor, four rooms) from `spec_seed`.
    spec_seed : int or None
        Seed of the generated apartment (default 0); only without a `scene`.
    renderer : str
        Render backend for `sensors.render.registry.make_renderer`: "tiny", "egl", "osmesa" or "auto".
    camera : str
        Camera preset (`sensors.camera.PRESETS`), resized to `size`.
    size : (int, int)
        Image (width, height) in pixels.
    robot : RobotConfig
        The robot's body and camera mount (its speed limits do not apply: actions are steps).
    max_steps : int
        Steps after which an episode is truncated.
    render_mode : str or None
        ``"rgb_array"``: `render` returns the last RGB image.

    Observations are a dict: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 metres along the
    camera z axis (0 where nothing is seen), ``pose`` (3,) float64 robot (x, y, yaw) in metres and
    radians, world frame. ``info`` holds ``room`` (the id of the room the robot is in, or of the
    nearest room while it stands in a doorway), ``floor`` (its floor index) and ``collided``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, scene: Scene | None = None, *, spec_seed: int | None = None, renderer: str = "tiny",
                 camera: str = "femto-bolt", size: tuple[int, int] = (160, 120), robot: RobotConfig = RobotConfig(),
                 max_steps: int = 500, render_mode: str | None = None) -> None:
        if scene is not None and spec_seed is not None:
            raise UsageError(f"spec_seed = {spec_seed!r} with a scene: give a scene or a spec_seed, not both")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise UsageError(f"render_mode = {render_mode!r}: must be None or one of {self.metadata['render_modes']}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise UsageError(f"max_steps = {max_steps!r}: must be a positive integer")
        self.scene = scene if scene is not None else generate(ApartmentSpec(seed=spec_seed or 0, floors=1, rooms=4))
        self.robot = robot
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": robot.fps}
        self.intrinsics = camera_preset(camera, tuple(size))
        self._world: World | None = World(self.scene)
        try:
            self._renderer = make_renderer(renderer, render_meshes(self.scene), self.intrinsics,
                                           room_lights(self.scene))
        except BaseException:
            self._world.close()  # the renderer's error is the one to see; the world must not leak
            raise
        h, w = self.intrinsics.height, self.intrinsics.width
        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth": spaces.Box(0.0, np.inf, (h, w), np.float32),
            "pose": spaces.Box(-np.inf, np.inf, (3,), np.float64),
        })
        self.action_space = spaces.Discrete(4)
        self._floors = {f.index: f for f in self.scene.floors}
        self._rooms = list(self.scene.rooms)
        self._floor_index = {r.id: next(f.index for f in self.scene.floors if f.id == r.floor) for r in self._rooms}
        self._starts: dict[int, dict[str, np.ndarray]] = {}
        self._state: tuple[int, float, float, float] | None = None
        self._steps = 0
        self._rgb: np.ndarray | None = None

    # -- gymnasium API ------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode at a random free pose in a random room (from the env's `np_random`).

        ``options={"pose": (x, y, yaw), "floor": k}`` starts at that pose instead (floor 0 by
        default); it must be collision-free.
        """
        super().reset(seed=seed)
        options = options or {}
        if "pose" in options:
            x, y, yaw = (float(v) for v in options["pose"])
            k = int(options.get("floor", 0))
            if k not in self._floors:
                raise UsageError(f"reset floor = {k!r}: the scene has floors {sorted(self._floors)}")
            hits = self._live_world().collisions(x, y, yaw, k, self.robot)
            if hits:
                raise UsageError(f"reset pose ({x}, {y}, {yaw}) on floor {k} collides with {', '.join(hits)}; "
                                 "give a free pose")
        else:
            k, x, y, yaw = self._random_start()
        self._state = (k, x, y, wrap_angle(yaw))
        self._steps = 0
        return self._observe(), self._info(False)

    def step(self, action):
        if self._state is None:
            raise HarnessError("step() before reset(): call reset() to start an episode")
        if not self.action_space.contains(action):
            raise UsageError(f"action {action!r}: must be 0 (forward), 1 (turn left), 2 (turn right) or 3 (stay)")
        k, x, y, yaw = self._state
        collided = False
        if action == FORWARD:
            nx, ny = x + STEP * math.cos(yaw), y + STEP * math.sin(yaw)
            world = self._live_world()
            # The end pose and the midpoint: a 0.25 m step cannot skip over an obstacle between them.
            if world.robot_collides((x + nx) / 2, (y + ny) / 2, yaw, k, self.robot) or \
                    world.robot_collides(nx, ny, yaw, k, self.robot):
                collided = True
            else:
                x, y = nx, ny
        elif action == TURN_LEFT:
            yaw = wrap_angle(yaw + TURN)
        elif action == TURN_RIGHT:
            yaw = wrap_angle(yaw - TURN)
        self._state = (k, x, y, yaw)
        self._steps += 1
        return self._observe(), 0.0, False, self._steps >= self.max_steps, self._info(collided)

    def render(self):
        """The last RGB image ((H, W, 3) uint8) with ``render_mode="rgb_array"``, else None."""
        if self.render_mode != "rgb_array" or self._rgb is None:
            return None
        return self._rgb.copy()

    def close(self) -> None:
        """Free the renderer and the world (idempotent)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._world is not None:
            self._world.close()
            self._world = None

    # -- helpers ------------------------------------------------------------------------------

    def _live_world(self) -> World:
        if self._world is None:
            raise HarnessError("the environment is closed; make a new one")
        return self._world

    def _observe(self) -> dict[str, np.ndarray]:
        if self._renderer is None:
            raise HarnessError("the environment is closed; make a new one")
        k, x, y, yaw = self._state
        out = self._renderer.render(T_world_camera(x, y, yaw, self._floors[k].elevation, self.robot))
        self._rgb = np.array(out.rgb, np.uint8)
        return {"rgb": self._rgb.copy(), "depth": np.array(out.depth, np.float32),
                "pose": np.array([x, y, yaw], np.float64)}

    def _info(self, collided: bool) -> dict[str, Any]:
        k, x, y, _ = self._state
        return {"room": self._room_at(k, x, y), "floor": k, "collided": collided}

    def _room_at(self, k: int, x: float, y: float) -> str:
        rooms = [r for r in self._rooms if self._floor_index[r.id] == k]
        point = shapely.Point(x, y)
        # Distance is 0 inside a room, so a robot standing in a doorway gets the nearest room.
        return min(rooms, key=lambda r: Polygon(r.polygon).distance(point)).id

    def _random_start(self) -> tuple[int, float, float, float]:
        """A free pose: a random room (rooms without free space skipped), cell and heading."""
        for i in self.np_random.permutation(len(self._rooms)):
            room = self._rooms[int(i)]
            cells = self._start_cells(room)
            if len(cells):
                x, y = cells[int(self.np_random.integers(len(cells)))]
                return self._floor_index[room.id], float(x), float(y), float(self.np_random.uniform(-math.pi, math.pi))
        raise HarnessError(f"no room of the scene has space for a robot of radius {self.robot.radius} m to start in")

    def _start_cells(self, room) -> np.ndarray:
        """(n, 2) world xy of the free cell centres inside `room` (one grid per floor, cached)."""
        k = self._floor_index[room.id]
        if k not in self._starts:
            world = self._live_world()
            res = 0.05
            occupied, origin = world.occupancy(k, res, self.robot.radius + world.margin + _START_SLACK,
                                               robot=self.robot)
            i, j = np.nonzero(~occupied)
            xy = np.stack([origin[0] + (j + 0.5) * res, origin[1] + (i + 0.5) * res], axis=1)
            self._starts[k] = {r.id: xy[shapely.contains_xy(Polygon(r.polygon), xy[:, 0], xy[:, 1])]
                               for r in self._rooms if self._floor_index[r.id] == k}
        return self._starts[k][room.id]


def register() -> None:
    """Register `ENV_ID` with gymnasium, once (a second call, or a re-import, leaves it as it is)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="simharness.sim.env:ApartmentEnv")


register()
