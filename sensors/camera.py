"""Pinhole camera intrinsics, with presets of real RGB-D cameras.

Camera axes are OpenCV's: x right, y down, z forward; pixels (u, v) with u along x. Depth is the
z coordinate in the camera frame, in metres. A preset keeps its field of view when resized.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sensors.errors import CameraError, unknown_name_error


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics and the depth range of a camera.

    Attributes
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels (the centre of the top-left pixel is (0, 0)).
    depth_min, depth_max : float
        Range in metres outside which the sensor reports no depth (0).
    name : str
        The preset it came from, or ``"custom"``.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_min: float = 0.1
    depth_max: float = 10.0
    name: str = "custom"

    def __post_init__(self) -> None:
        for f in ("width", "height"):
            v = getattr(self, f)
            if not isinstance(v, (int, np.integer)) or not 8 <= v <= 8192:
                raise CameraError(f"intrinsics {f} = {v!r}: must be an integer in [8, 8192]")
        for f in ("fx", "fy"):
            v = getattr(self, f)
            if not math.isfinite(v) or v <= 0:
                raise CameraError(f"intrinsics {f} = {v!r}: must be a positive focal length in pixels")
        if not 0 <= self.depth_min < self.depth_max:
            raise CameraError(f"intrinsics depth range [{self.depth_min}, {self.depth_max}]: need 0 <= min < max")

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def resized(self, width: int, height: int) -> Intrinsics:
        """The same camera at another resolution (focal lengths and principal point scaled)."""
        sx, sy = width / self.width, height / self.height
        return replace(self, width=int(width), height=int(height), fx=self.fx * sx, fy=self.fy * sy,
                       cx=(self.cx + 0.5) * sx - 0.5, cy=(self.cy + 0.5) * sy - 0.5)

    def to_json(self, depth_scale: float = 1000.0) -> dict:
        """The dataset folder's intrinsics.json document."""
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy, "cx": self.cx,
                "cy": self.cy, "depth_scale": depth_scale, "depth_min": self.depth_min,
                "depth_max": self.depth_max, "camera": self.name}


def _preset(name: str, w: int, h: int, hfov_deg: float, vfov_deg: float, dmin: float, dmax: float) -> Intrinsics:
    fx = (w / 2) / math.tan(math.radians(hfov_deg) / 2)
    fy = (h / 2) / math.tan(math.radians(vfov_deg) / 2)
    return Intrinsics(w, h, fx, fy, (w - 1) / 2, (h - 1) / 2, dmin, dmax, name)


#: Real RGB-D cameras at their native depth resolution (the field of view of their depth camera).
PRESETS: dict[str, Intrinsics] = {
    # Orbbec Femto Bolt, NFOV unbinned depth: 640x576, 75 x 65 degrees, 0.25-5.46 m (the paper's camera).
    "femto-bolt": _preset("femto-bolt", 640, 576, 75.0, 65.0, 0.25, 5.46),
    # Intel RealSense D435: 848x480 depth, 87 x 58 degrees, about 0.3-10 m.
    "realsense-d435": _preset("realsense-d435", 848, 480, 87.0, 58.0, 0.3, 10.0),
    # Azure Kinect DK, NFOV unbinned: 640x576, 75 x 65 degrees, 0.5-3.86 m.
    "azure-kinect": _preset("azure-kinect", 640, 576, 75.0, 65.0, 0.5, 3.86),
}


def camera(name: str, size: tuple[int, int] | None = None) -> Intrinsics:
    """A preset by name, optionally resized to (width, height)."""
    if name not in PRESETS:
        raise unknown_name_error("camera preset", name, PRESETS, CameraError)
    cam = PRESETS[name]
    return cam.resized(*size) if size is not None else cam
