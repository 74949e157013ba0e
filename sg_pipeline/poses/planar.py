"""Planar pose algebra: a robot's wheel odometry drifts in x, y and heading only.

Poses are `T_world_camera`, (4, 4) float64, OpenCV camera axes, world z up.
"""

from __future__ import annotations

import math

import numpy as np


def heading(T: np.ndarray) -> float:
    """Yaw (radians, about world z) of the camera's optical axis; of its image-up axis where it looks
    straight up or down."""
    forward, up = T[:3, 2], -T[:3, 1]
    axis = up if math.hypot(forward[0], forward[1]) < 1e-6 else forward
    return math.atan2(axis[1], axis[0])


def rot_z(yaw: float) -> np.ndarray:
    """(3, 3) rotation by `yaw` radians about world z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap(angle: float) -> float:
    """`angle` in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def planar(estimate: np.ndarray, given: np.ndarray) -> np.ndarray:
    """The pose with `estimate`'s x, y and heading and `given`'s height, roll and pitch.

    Rotating `given` about world z on the left keeps its roll and pitch (as wheel drift does).
    """
    out = given.copy()
    out[:3, :3] = rot_z(wrap(heading(estimate) - heading(given))) @ given[:3, :3]
    out[:2, 3] = estimate[:2, 3]
    return out


def motion(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(metres, degrees): the translation and rotation angle of `T_a`^-1 `T_b`."""
    d = np.linalg.inv(T_a) @ T_b
    angle = math.acos(float(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1.0, 1.0)))
    return float(np.linalg.norm(d[:3, 3])), math.degrees(angle)


def information(sigma_m: float, sigma_deg: float) -> np.ndarray:
    """(6, 6) diagonal information matrix in Open3D's order (rotation rad, then translation m)."""
    r = 1.0 / math.radians(sigma_deg) ** 2
    t = 1.0 / sigma_m ** 2
    return np.diag([r, r, r, t, t, t])
