"""The parts every object mesh is built from, and the records a built object comes as.

A part is a (vertices, faces, RGBA) triple in the object frame, made from unit templates built once
from `trimesh.creation` and only ever read, so each part costs a few numpy operations. `_assemble`
concatenates a builder's parts and maps their bounds exactly onto the requested box, surfaces alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle of an object's mesh that other objects can stand on, in the object frame."""

    z: float  # height of the surface in the object frame (m)
    rect: tuple[float, float, float, float]  # (xmin, ymin, xmax, ymax) in the object frame (m): where an item's footprint may lie
    clearance: float  # free height above the surface (m); math.inf for an open top
    relation: str  # "on" or "in" (inside a bookshelf compartment)


@dataclass(frozen=True)
class ObjectModel:
    """A built object: its mesh and the surfaces other objects can stand on."""

    mesh: trimesh.Trimesh  # vertex colours set (RGBA uint8), bounds exactly [-e/2, +e/2]
    surfaces: tuple[Surface, ...]


RGB = tuple[int, int, int]
Part = tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.uint8]]  # vertices, faces, RGBA
Built = tuple[list[Part], list[Surface]]
Builder = Callable[[NDArray[np.float64], RGB, RGB, str | None], Built]

_INF = math.inf

# Fixed colours of parts whose material does not depend on the object's palette.
_WHITE: RGB = (236, 234, 228)
_CREAM: RGB = (238, 228, 200)
_BLACK: RGB = (22, 22, 24)
_DARK: RGB = (52, 52, 56)
_METAL: RGB = (165, 168, 172)
_GLASS: RGB = (190, 208, 222)
_SCREEN_ON: RGB = (172, 198, 218)
_SCREEN_OFF: RGB = (14, 15, 18)
_GLOW: RGB = (236, 96, 32)
_WARM_LIGHT: RGB = (228, 176, 88)
_GREEN: RGB = (62, 132, 56)
_DEEP_GREEN: RGB = (38, 98, 44)
_SOIL: RGB = (72, 52, 36)
_YELLOW: RGB = (232, 204, 64)
_ORANGE: RGB = (236, 138, 30)
_BROWN: RGB = (96, 64, 36)
_RED: RGB = (190, 30, 30)


def _frozen(a: ArrayLike) -> NDArray:
    out = np.array(a)
    out.flags.writeable = False
    return out


_BOX = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
_BOX_V = _frozen(_BOX.vertices + 0.5)  # unit cube [0, 1]^3
_BOX_F = _frozen(_BOX.faces.astype(np.int64))


def _cylinder_template(sections: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    m = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=sections)
    v = m.vertices
    return _frozen(v[:, 0]), _frozen(v[:, 1]), _frozen(v[:, 2] + 0.5), _frozen(m.faces.astype(np.int64))


_CYL = {n: _cylinder_template(n) for n in (4, 8, 12, 16)}  # (unit x, unit y, t in [0, 1], faces)


def _annulus_template() -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    m = trimesh.creation.annulus(r_min=0.5, r_max=1.0, height=1.0, sections=16)
    v = m.vertices
    radius = np.hypot(v[:, 0], v[:, 1])
    return (_frozen(v[:, 0] / radius), _frozen(v[:, 1] / radius), _frozen(v[:, 2] + 0.5),
            _frozen(radius > 0.75), _frozen(m.faces.astype(np.int64)))


_ANNULUS = _annulus_template()  # (unit x, unit y, t in [0, 1], is-outer-wall, faces)
_SPHERE = {s: (_frozen(m.vertices), _frozen(m.faces.astype(np.int64)))
           for s, m in ((s, trimesh.creation.icosphere(subdivisions=s)) for s in (1, 2))}


def _rot(axis: str, angle: float) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) about a world axis by ``angle`` radians (right-handed)."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == "y":
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_ALONG_X = _frozen(_rot("y", math.pi / 2))  # local z -> +x, local y -> +y
_ALONG_Y = _frozen(_rot("x", -math.pi / 2))  # local z -> +y, local y -> -z
_UPRIGHT = _frozen(_rot("x", math.pi / 2))  # local xy plane -> world xz plane (handles, hooks)


def _rgba(rgb: RGB) -> NDArray[np.uint8]:
    return np.array((rgb[0], rgb[1], rgb[2], 255), dtype=np.uint8)


def _tint(rgb: RGB, f: float) -> RGB:
    """Lighten towards white (f > 0) or darken towards black (f < 0) by fraction |f|."""
    c = np.asarray(rgb, float)
    c = c + (255.0 - c) * f if f > 0 else c * (1.0 + f)
    return tuple(int(round(v)) for v in np.clip(c, 0, 255))  # type: ignore[return-value]


def _place(v: NDArray, faces: NDArray, rgb: RGB, origin: Sequence[float], rot: NDArray | None) -> Part:
    if rot is not None:
        v = v @ rot.T
    return v + np.asarray(origin, float), faces, _rgba(rgb)


def _box(lo: Sequence[float], hi: Sequence[float], rgb: RGB) -> Part:
    """Axis-aligned box by its corners ``lo`` (3,) and ``hi`` (3,), metres."""
    lo_a = np.asarray(lo, float)
    return lo_a + _BOX_V * (np.asarray(hi, float) - lo_a), _BOX_F, _rgba(rgb)


def _obox(center: Sequence[float], size: Sequence[float], rot: NDArray, rgb: RGB) -> Part:
    """Box of ``size`` (3,) in its local axes, rotated by ``rot`` (3, 3) about ``center``."""
    return _place((_BOX_V - 0.5) * np.asarray(size, float), _BOX_F, rgb, center, rot)


def _frustum(z0: float, z1: float, r0: float, r1: float, rgb: RGB, *, aspect: float = 1.0,
             origin: Sequence[float] = (0.0, 0.0, 0.0), rot: NDArray | None = None,
             sections: int = 16) -> Part:
    """Solid truncated cone along local z from ``z0`` to ``z1`` with radii ``r0`` -> ``r1``.

    ``aspect`` scales the local-y radius (elliptic sections); ``rot`` then ``origin`` place it.
    """
    ux, uy, t, faces = _CYL[sections]
    r = r0 + (r1 - r0) * t
    v = np.column_stack((ux * r, uy * r * aspect, z0 + (z1 - z0) * t))
    return _place(v, faces, rgb, origin, rot)


def _shell(z0: float, z1: float, r_out: tuple[float, float], r_in: tuple[float, float], rgb: RGB, *,
           aspect: float = 1.0, origin: Sequence[float] = (0.0, 0.0, 0.0), rot: NDArray | None = None) -> Part:
    """Open tube wall (no bottom, no lid) along local z; radii given as (at z0, at z1)."""
    ux, uy, t, outer, faces = _ANNULUS
    r = np.where(outer, r_out[0] + (r_out[1] - r_out[0]) * t, r_in[0] + (r_in[1] - r_in[0]) * t)
    v = np.column_stack((ux * r, uy * r * aspect, z0 + (z1 - z0) * t))
    return _place(v, faces, rgb, origin, rot)


def _rod(p0: Sequence[float], p1: Sequence[float], r0: float, rgb: RGB, *, r1: float | None = None,
         aspect: float = 1.0, sections: int = 12) -> Part:
    """Cylinder (or frustum to ``r1``) from point ``p0`` to ``p1``.

    ``aspect`` scales the radius along the second normal, which is vertical for horizontal rods.
    """
    a0, a1 = np.asarray(p0, float), np.asarray(p1, float)
    length = float(np.linalg.norm(a1 - a0))
    u = (a1 - a0) / length
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    a = np.cross(helper, u)
    a /= np.linalg.norm(a)
    rot = np.column_stack((a, np.cross(u, a), u))
    return _frustum(0.0, length, r0, r0 if r1 is None else r1, rgb, aspect=aspect, origin=a0, rot=rot,
                    sections=sections)


def _ellipsoid(center: Sequence[float], radii: Sequence[float], rgb: RGB, subdivisions: int = 1) -> Part:
    v, faces = _SPHERE[subdivisions]
    return v * np.asarray(radii, float) + np.asarray(center, float), faces, _rgba(rgb)


def _torus(center: Sequence[float], radii: tuple[float, float], tube: float, rgb: RGB, *,
           rot: NDArray | None = None, arc: tuple[float, float] = (0.0, 2 * math.pi),
           sections: int = 16, tube_sections: int = 8) -> Part:
    """(Elliptic) torus in the local xy plane with major radii ``radii``; an ``arc`` < 2 pi is an open bend."""
    closed = arc[1] - arc[0] >= 2 * math.pi - 1e-9
    nu = sections if closed else sections + 1
    u = np.linspace(arc[0], arc[1], nu, endpoint=not closed)[:, None]
    w = np.linspace(0.0, 2 * math.pi, tube_sections, endpoint=False)[None, :]
    ring = tube * np.cos(w)
    v = np.stack(((radii[0] + ring) * np.cos(u), (radii[1] + ring) * np.sin(u),
                  np.broadcast_to(tube * np.sin(w), (nu, tube_sections))), axis=-1)
    i = np.arange(nu if closed else nu - 1)[:, None]
    j = np.arange(tube_sections)[None, :]
    a = i * tube_sections + j
    b = ((i + 1) % nu) * tube_sections + j
    c = ((i + 1) % nu) * tube_sections + (j + 1) % tube_sections
    d = i * tube_sections + (j + 1) % tube_sections
    faces = np.concatenate((np.stack((a, b, c), -1).reshape(-1, 3), np.stack((a, c, d), -1).reshape(-1, 3)))
    return _place(v.reshape(-1, 3), faces, rgb, center, rot)


def _rounded_box(lo: Sequence[float], hi: Sequence[float], r: float, rgb: RGB) -> list[Part]:
    """Box with vertical edges rounded to radius ``r``."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    parts = [_box((x0 + r, y0, z0), (x1 - r, y1, z1), rgb), _box((x0, y0 + r, z0), (x1, y1 - r, z1), rgb)]
    parts += [_frustum(z0, z1, r, r, rgb, origin=(cx, cy, 0.0), sections=12)
              for cx in (x0 + r, x1 - r) for cy in (y0 + r, y1 - r)]
    return parts


def _frame(e: NDArray) -> tuple[float, float, float, float, float, float, float]:
    """(w, d, h, xmin, xmax, ymin, ymax) of extents ``e``; builders work with the floor at z = 0."""
    w, d, h = (float(v) for v in e)
    return w, d, h, -w / 2, w / 2, -d / 2, d / 2


def _top(z: float, x0: float, y0: float, x1: float, y1: float, inset: float = 0.02) -> Surface:
    """Open-topped "on" surface over the rectangle, inset from its edges."""
    return Surface(z, (x0 + inset, y0 + inset, x1 - inset, y1 - inset), _INF, "on")


def _legs(x0: float, y0: float, x1: float, y1: float, z1: float, size: float, rgb: RGB) -> list[Part]:
    """Four square legs of ``size`` standing on the floor in the corners of the rectangle."""
    return [_box((x, y, 0.0), (x + size, y + size, z1), rgb) for x in (x0, x1 - size) for y in (y0, y1 - size)]


def _doors(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, n: int, rgb: RGB,
           handle: RGB, handle_depth: float, vertical: bool = True, first_open: bool = False) -> list[Part]:
    """``n`` door panels side by side in x over [y0, y1], each with a bar handle in front up to y1 + handle_depth.

    With ``first_open`` the first door is drawn open: a swung door would leave the bounding box, so its
    opening shows as the dark inside of the carcass instead.
    """
    parts: list[Part] = []
    width = (x1 - x0) / n
    for k in range(n):
        a, b = x0 + k * width + 0.003, x0 + (k + 1) * width - 0.003
        if first_open and k == 0:
            parts.append(_box((a, y0, z0), (b, y0 + 0.002, z1), _BLACK))
            continue
        parts.append(_box((a, y0, z0), (b, y1, z1), rgb))
        if vertical:  # handles sit next to the meeting edge of a door pair, or on the free edge
            hx = b - 0.04 if (k % 2 == 0) else a + 0.025
            lo, hi = (hx, y1, z1 - 0.28 * (z1 - z0)), (hx + 0.015, y1 + handle_depth, z1 - 0.06 * (z1 - z0))
        else:
            cx, hz = (a + b) / 2, z1 - 0.035
            lo, hi = (cx - 0.3 * width, y1, hz - 0.008), (cx + 0.3 * width, y1 + handle_depth, hz + 0.008)
        parts.append(_box(lo, hi, handle))
    return parts


def _assemble(parts: list[Part], surfaces: list[Surface], extents: NDArray[np.float64]) -> ObjectModel:
    """Concatenate parts and map their bounds exactly onto [-e/2, +e/2], surfaces alike."""
    counts = np.array([len(v) for v, _, _ in parts])
    offsets = np.concatenate(([0], np.cumsum(counts)[:-1]))
    vertices = np.concatenate([v for v, _, _ in parts])
    faces = np.concatenate([f + o for (_, f, _), o in zip(parts, offsets)])
    colors = np.repeat(np.stack([c for _, _, c in parts]), counts, axis=0)
    lo = vertices.min(axis=0)
    scale = extents / (vertices.max(axis=0) - lo)
    half = extents / 2
    vertices = (vertices - lo) * scale - half
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, vertex_colors=colors, process=False)

    def fit(sf: Surface) -> Surface:
        x0, y0, x1, y1 = sf.rect
        rect = ((x0 - lo[0]) * scale[0] - half[0], (y0 - lo[1]) * scale[1] - half[1],
                (x1 - lo[0]) * scale[0] - half[0], (y1 - lo[1]) * scale[1] - half[1])
        return Surface(float((sf.z - lo[2]) * scale[2] - half[2]), tuple(float(v) for v in rect),  # type: ignore[arg-type]
                       float(sf.clearance * scale[2]), sf.relation)

    return ObjectModel(mesh=mesh, surfaces=tuple(fit(sf) for sf in surfaces))
