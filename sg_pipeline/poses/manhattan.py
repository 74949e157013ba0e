"""Heading of one floor segment against another from their wall directions.

Nothing a robot senses joins two floors (it is carried up the stairs), so the heading error of
the carry stays in every pose of the next floor. The walls of one building run in the same few
directions on every floor (a Manhattan world: floor plans are rectilinear), so the dominant wall
direction modulo 90 degrees of each floor's map gives the heading difference between floors up to
a quarter turn, far more than the drift of one carry.
"""

from __future__ import annotations

import math

import numpy as np

from sg_pipeline.poses.odometry import FrameData
from sg_pipeline.poses.planar import rot_z

#: A surface whose normal has |z| below this (in the world) is a wall.
_WALL_NZ = 0.2


def wall_direction(data: list[FrameData], poses: np.ndarray) -> tuple[float, float]:
    """(angle in [-pi/4, pi/4), strength in [0, 1]) of the wall normals of `data` seen from (N, 4, 4)
    `poses` (`T_world_camera`), modulo 90 degrees; strength is the resultant length of the normals'
    quadrupled angles (1: every wall runs one of two perpendicular ways)."""
    total, weight = 0j, 0
    for d, T in zip(data, poses):
        n = np.asarray(d.cloud.normals) @ T[:3, :3].T
        n = n[np.abs(n[:, 2]) < _WALL_NZ]
        if len(n):
            total += np.exp(4j * np.arctan2(n[:, 1], n[:, 0])).sum()
            weight += len(n)
    if weight == 0:
        return 0.0, 0.0
    return math.atan2(total.imag, total.real) / 4, abs(total) / weight


def quarter_wrap(angle: float) -> float:
    """`angle` (radians) folded into [-pi/4, pi/4)."""
    return (angle + math.pi / 4) % (math.pi / 2) - math.pi / 4


def rotate_about(poses: np.ndarray, pivot: np.ndarray, angle: float) -> np.ndarray:
    """(N, 4, 4) `poses` turned by `angle` radians about the vertical axis through `pivot` (x, y)."""
    M = np.eye(4)
    M[:3, :3] = rot_z(angle)
    M[:2, 3] = pivot[:2] - M[:2, :2] @ pivot[:2]
    return M @ poses
