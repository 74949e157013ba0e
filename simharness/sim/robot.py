"""The simulated robot: a wheeled base (a vertical cylinder) carrying one RGB-D camera.

Frames: the base frame has its origin on the floor under the robot's centre, x forward (along the
heading `yaw`, measured counter-clockwise from world +x), y left, z up. The camera sits on the
robot's axis at `camera_height` above the floor, pitched by `camera_pitch_deg` about its own x
axis, with OpenCV axes (x right, y down, z forward). Poses are 4x4 float64 and named frame-first:
``T_world_camera`` maps camera coordinates to world coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from simharness.errors import UsageError

#: Fewest and most frames per second a tour takes (a depth camera gives 30 to 60).
MIN_FPS, MAX_FPS = 0.01, 60.0
#: Least distance (m) and turn (degrees) between two frames of a tour: below them a tour's frames grow
#: without bound (a speed of 1e-9 m/s or 1e9 frames per second filled memory before).
MIN_STEP_M = 1e-3
MIN_TURN_DEG = 0.1


@dataclass(frozen=True)
class RobotConfig:
    """The robot's body, camera mount and motion limits.

    Attributes
    ----------
    radius : float
        Radius of the robot's cylinder in metres (collision and planning).
    height : float
        Height of the robot's cylinder above the floor in metres.
    camera_height : float
        Height of the camera's optical centre above the floor in metres, at most `height`.
    camera_pitch_deg : float
        Camera pitch in degrees about its x axis; negative looks down, in [-90, 90].
    speed : float
        Driving speed in metres per second.
    turn_rate_deg : float
        Turning rate in place in degrees per second.
    fps : float
        Frames (poses) per second along a trajectory, in [0.01, 60]; the robot moves at least 1 mm
        (and turns at least 0.1 degrees) between frames.
    """

    radius: float = 0.22
    height: float = 1.3
    camera_height: float = 1.2
    camera_pitch_deg: float = -15.0
    speed: float = 0.5
    turn_rate_deg: float = 30.0
    fps: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise UsageError(f"robot {f.name} = {v!r}: must be a finite number")
        for name in ("radius", "height", "camera_height", "speed", "turn_rate_deg", "fps"):
            if getattr(self, name) <= 0:
                raise UsageError(f"robot {name} = {getattr(self, name)!r}: must be > 0")
        if self.camera_height > self.height:
            raise UsageError(f"robot camera_height = {self.camera_height!r}: must be at most the robot's "
                             f"height {self.height!r} (the camera is mounted on it)")
        if not -90.0 <= self.camera_pitch_deg <= 90.0:
            raise UsageError(f"robot camera_pitch_deg = {self.camera_pitch_deg!r}: must be in [-90, 90]")
        # Bounds on the frames a tour makes: a frame every millimetre or tenth of a degree at most.
        if not MIN_FPS <= self.fps <= MAX_FPS:
            raise UsageError(f"robot fps = {self.fps!r}: must be in [{MIN_FPS:g}, {MAX_FPS:g}] frames per second")
        if self.step_length < MIN_STEP_M:
            raise UsageError(f"robot speed / fps = {self.speed!r} / {self.fps!r}: the robot must move at least "
                             f"{MIN_STEP_M * 1000:g} mm between frames; raise the speed or lower the fps")
        if math.degrees(self.step_angle) < MIN_TURN_DEG:
            raise UsageError(f"robot turn_rate_deg / fps = {self.turn_rate_deg!r} / {self.fps!r}: the robot must "
                             f"turn at least {MIN_TURN_DEG:g} degrees between frames; raise the turn rate or lower "
                             f"the fps")

    @property
    def step_length(self) -> float:
        """Largest distance driven between two frames (m): ``speed / fps``."""
        return self.speed / self.fps

    @property
    def step_angle(self) -> float:
        """Largest turn between two frames (rad): ``turn_rate / fps``."""
        return math.radians(self.turn_rate_deg) / self.fps


def T_world_base(x: float, y: float, yaw: float, elevation: float) -> np.ndarray:
    """(4, 4) pose of the base frame at (x, y) on a floor at `elevation`, heading `yaw` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (x, y, elevation)
    return T


def T_base_camera(config: RobotConfig) -> np.ndarray:
    """(4, 4) pose of the camera (OpenCV axes) in the base frame."""
    p = math.radians(config.camera_pitch_deg)
    z = np.array([math.cos(p), 0.0, math.sin(p)])  # forward, tilted up for positive pitch
    x = np.array([0.0, -1.0, 0.0])  # right of the heading
    y = np.cross(z, x)  # completes a right-handed frame: down at zero pitch
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = (0.0, 0.0, config.camera_height)
    return T


def T_world_camera(x: float, y: float, yaw: float, elevation: float, config: RobotConfig) -> np.ndarray:
    """(4, 4) float64 camera pose of a robot at (x, y, yaw) on a floor at `elevation` (m, rad)."""
    return T_world_base(x, y, yaw, elevation) @ T_base_camera(config)


def camera_poses(base: np.ndarray, elevation: float, config: RobotConfig) -> np.ndarray:
    """Camera poses of many base poses at once.

    Parameters
    ----------
    base : (N, 3) float
        Rows of (x, y, yaw), metres and radians, world.
    elevation : float
        Floor height of the floor they stand on (m).

    Returns
    -------
    (N, 4, 4) float64
        ``T_world_camera`` of each row.
    """
    base = np.asarray(base, float).reshape(-1, 3)
    c, s = np.cos(base[:, 2]), np.sin(base[:, 2])
    T = np.zeros((len(base), 4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    T[:, 2, 2] = T[:, 3, 3] = 1.0
    T[:, 0, 3], T[:, 1, 3], T[:, 2, 3] = base[:, 0], base[:, 1], elevation
    return T @ T_base_camera(config)


def base_from_camera(T_world_camera: np.ndarray, config: RobotConfig) -> tuple[float, float, float, float]:
    """Inverse of `T_world_camera`: (x, y, yaw, elevation) of the robot carrying that camera."""
    T = np.asarray(T_world_camera, float) @ np.linalg.inv(T_base_camera(config))
    return float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0]), float(T[2, 3])


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Angles in radians wrapped into [-pi, pi): a float for a scalar, else an array."""
    w = (np.asarray(a, float) + math.pi) % (2 * math.pi) - math.pi
    w = np.where(w >= math.pi, w - 2 * math.pi, w)  # a sum that rounds up to 2 pi in the modulo
    return float(w) if w.ndim == 0 else w
