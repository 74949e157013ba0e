"""The renderer contract: meshes and lights in, pixel-aligned rgb, depth and label images out.

`sensors` renders meshes handed to it and knows nothing of scenes; the harness turns a scene
into `RenderMesh` records (one per object, structure merged per floor and category). The pattern
a mesh may carry, `Texture`, lives with the patterns it names in `sensors.render.textures`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from sensors.errors import SensorsError
from sensors.render.textures import Texture


@dataclass(frozen=True)
class RenderMesh:
    """A mesh to draw, already in the world frame.

    Attributes
    ----------
    name : str
        Its name (an object id, or ``"F0/wall"``).
    vertices : (n, 3) float64
        World coordinates, metres.
    faces : (m, 3) int64
        Vertex indices, counter-clockwise seen from outside.
    colors : (n, 4) uint8
        Per-vertex RGBA albedo.
    semantic : int
        Category id written into semantic images (1..65535).
    instance : int
        Instance id written into instance images (0 for structure).
    texture : Texture or None
        The pattern drawn over its colours (texture coordinates come from world positions, by
        planar projection along each face's dominant normal axis), or None for flat colour.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    semantic: int
    instance: int
    texture: Texture | None = None


@dataclass(frozen=True)
class Light:
    """A point light (a ceiling lamp, or daylight just inside a window), world frame.

    Attributes
    ----------
    position : (x, y, z)
        World frame, metres.
    intensity : float
        Relative strength (1 = a room lamp).
    color : (r, g, b)
        Relative tint multiplying the albedo per channel, (1, 1, 1) white; see
        `sensors.render.lighting.color_temperature` for the tint of a colour temperature.
    reach : float or None
        Distance (metres) beyond which it lights nothing, or None for the lighting model's
        `reach`; a shorter reach also makes its shadows cheaper to bake.
    """

    position: tuple[float, float, float]
    intensity: float = 1.0
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    reach: float | None = None


@dataclass
class RenderOutput:
    """What one render gives.

    Attributes
    ----------
    rgb : (H, W, 3) uint8
    depth : (H, W) float32
        Metres along the camera z axis, 0 where nothing was hit within the far plane.
    semantic : (H, W) uint16
    instance : (H, W) uint16
    """

    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray
    instance: np.ndarray


@runtime_checkable
class Renderer(Protocol):
    """A backend. Construct with the meshes, lights and intrinsics; render poses; close."""

    name: str

    def render(self, T_world_camera: np.ndarray) -> RenderOutput:
        """Render from `T_world_camera` ((4, 4) float64, OpenCV camera axes)."""
        ...

    def close(self) -> None:
        ...


def check_meshes(meshes: Sequence[RenderMesh]) -> None:
    """Validate meshes before any backend uploads them (clear errors, not GL crashes)."""
    for m in meshes:
        if m.vertices.ndim != 2 or m.vertices.shape[1] != 3:
            raise SensorsError(f"mesh {m.name!r}: vertices shape {m.vertices.shape}, expected (n, 3)")
        if m.colors.shape != (len(m.vertices), 4) or m.colors.dtype != np.uint8:
            raise SensorsError(f"mesh {m.name!r}: colors {m.colors.shape} {m.colors.dtype}, expected "
                               f"({len(m.vertices)}, 4) uint8")
        if not (0 < m.semantic < 65536 and 0 <= m.instance < 65536):
            raise SensorsError(f"mesh {m.name!r}: semantic {m.semantic} / instance {m.instance} outside uint16 "
                               "(semantic must be >= 1)")
        if m.texture is not None and not isinstance(m.texture, Texture):
            raise SensorsError(f"mesh {m.name!r}: texture is a {type(m.texture).__name__}, expected "
                               "sensors.render.textures.Texture or None")
