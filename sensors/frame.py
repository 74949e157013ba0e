"""`Frame`: one pixel-aligned RGB-D observation with its labels and pose."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Frame:
    """One observation.

    Attributes
    ----------
    index : int
        Position in its sequence.
    timestamp : float
        Seconds since the start of the sequence.
    rgb : (H, W, 3) uint8
    depth : (H, W) float32
        Metres along the camera z axis; 0 where invalid.
    semantic : (H, W) uint16 or None
        Category id (0: none).
    instance : (H, W) uint16 or None
        Object instance id (0: no object).
    T_world_camera : (4, 4) float64
        Camera pose, OpenCV axes (x right, y down, z forward).
    K : (3, 3) float64
        Camera matrix.
    """

    index: int
    timestamp: float
    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray | None
    instance: np.ndarray | None
    T_world_camera: np.ndarray
    K: np.ndarray
