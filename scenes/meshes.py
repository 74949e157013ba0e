"""Procedural low-poly meshes of indoor objects, parametric in their extents.

Every category in :data:`BUILDERS` turns a bounding-box size and two colours into an
:class:`ObjectModel`: a vertex-coloured :class:`trimesh.Trimesh` that looks like the thing,
plus the horizontal :class:`Surface` rectangles other objects may stand on.  Surfaces agree
exactly with the geometry: an item standing 1 mm above a surface, with its footprint inside
the rect and no taller than the clearance, does not touch the mesh (the placement code checks
this with exact mesh-mesh collision).

Object frame: origin at the centre of the bounding box, x = width, y = depth, z up.  The
front of an object (the side a person uses: sofa seat, fridge doors, screen, oven door) faces
+y; wall-standing objects have their back (-y) against the wall.  Mesh bounds are exactly
``[-extents/2, +extents/2]``.

Builders lay parts out with the floor at z = 0 and x/y centred on the origin, touching all six
faces of the box.  A final per-axis affine fit (:func:`_assemble`) maps the parts' bounds onto
the requested box: it is the identity up to round-off for boxy furniture and absorbs the
approximation of round parts (spheres, tori) elsewhere.  Surfaces go through the same map, so
they stay exact.  Nothing here is random: equal inputs give identical arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from scenes.errors import did_you_mean

__all__ = ["Surface", "ObjectModel", "build_object", "BUILDERS", "CATEGORIES"]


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


# --- unit templates -------------------------------------------------------------------------
# Built once from trimesh.creation and only ever read, so each part costs a few numpy ops.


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


# --- part helpers ---------------------------------------------------------------------------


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


# --- furniture --------------------------------------------------------------------------------


def _bed(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    top = 0.58 * h  # mattress top: 0.55 m at the nominal 0.95 m height
    base, leg, hb = 0.37 * h, 0.1 * h, min(0.06, 0.04 * d)
    mx0, mx1, my0, my1 = x0 + 0.03, x1 - 0.03, y0 + hb + 0.01, y1 - 0.03
    band = min(0.5, 0.25 * (my1 - my0))  # pillow band at the head end
    split = my0 + band + 0.15  # the duvet starts just past the pillows
    parts = [_box((x0, y0, 0.0), (x1, y0 + hb, h), s),
             _box((x0, y0 + hb, leg), (x1, y1, base), s),
             *_legs(x0, y0 + hb, x1, y1, leg, 0.06, s),
             _box((mx0, my0, base), (mx1, split, top), _WHITE),
             _box((mx0 - 0.01, split, base), (mx1 + 0.01, my1 + 0.01, top), p)]
    n = 2 if mx1 - mx0 > 1.1 else 1
    pw = (mx1 - mx0 - 0.06 * (n + 1)) / n
    ph = 0.13 * h
    for k in range(n):
        cx = mx0 + 0.06 + pw / 2 + k * (pw + 0.06)
        parts.append(_ellipsoid((cx, my0 + band / 2, top + ph / 2 - 0.01), (pw / 2, band / 2, ph / 2), _WHITE))
    return parts, [Surface(top, (mx0 + 0.03, my0 + band + 0.03, mx1 - 0.03, my1 - 0.03), _INF, "on")]


def _chair(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    seat, t, lw = 0.51 * h, min(0.04, 0.08 * h), min(0.04, 0.1 * w)
    parts = [_box((x0, y0, seat - t), (x1, y1, seat), p),
             _box((x0, y0, seat + 0.4 * (h - seat)), (x1, y0 + lw * 0.7, h), p),
             _box((x0, y0, seat + 0.12 * (h - seat)), (x1, y0 + lw * 0.7, seat + 0.2 * (h - seat)), s)]
    for x in (x0, x1 - lw):
        parts.append(_box((x, y1 - lw, 0.0), (x + lw, y1, seat - t), s))
        parts.append(_box((x, y0, 0.0), (x + lw, y0 + lw, h), s))  # back legs run up as backrest posts
    return parts, []


def _couch(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    leg, base, seat = 0.06 * h, 0.35 * h, 0.53 * h
    aw, bd = 0.1 * w, 0.22 * d
    parts = [*_legs(x0 + 0.03, y0 + 0.03, x1 - 0.03, y1 - 0.03, leg, 0.05, s),
             _box((x0, y0, leg), (x1, y1, base), _tint(p, -0.15)),
             _box((x0, y0, leg), (x0 + aw, y1, 0.62 * h), p),
             _box((x1 - aw, y0, leg), (x1, y1, 0.62 * h), p),
             _box((x0 + aw, y0, leg), (x1 - aw, y0 + bd, h), p)]
    inner = x1 - x0 - 2 * aw
    n = 3 if inner > 1.5 else 2 if inner > 0.8 else 1
    for k in range(n):  # cushions touch each other, so the seat top is one unbroken face
        a = x0 + aw + inner * k / n
        parts.append(_box((a, y0 + bd, base), (a + inner / n, y1, seat), _tint(p, 0.12 * (k % 2))))
    return parts, [Surface(seat, (x0 + aw + 0.02, y0 + bd + 0.02, x1 - aw - 0.02, y1 - 0.02), _INF, "on")]


def _dining_table(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    tt, lw, ins = 0.04, min(0.06, 0.08 * w), 0.05
    lx0, lx1, ly0, ly1 = x0 + ins, x1 - ins, y0 + ins, y1 - ins
    parts = [_box((x0, y0, h - tt), (x1, y1, h), p), *_legs(lx0, ly0, lx1, ly1, h - tt, lw, s),
             _box((lx0, ly0, h - tt - 0.08), (lx1, ly0 + 0.02, h - tt), s),
             _box((lx0, ly1 - 0.02, h - tt - 0.08), (lx1, ly1, h - tt), s)]
    return parts, [_top(h, x0, y0, x1, y1)]


def _bench(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    lt, gap, n = 0.035, 0.008, 3
    pw = (d - gap * (n - 1)) / n
    parts = [_box((x0, y0 + k * (pw + gap), h - lt), (x1, y0 + k * (pw + gap) + pw, h), p) for k in range(n)]
    lx0, lx1 = x0 + 0.06, x1 - 0.11
    for x in (lx0, lx1):
        parts.append(_box((x, y0 + 0.02, h - lt - 0.05), (x + 0.05, y1 - 0.02, h - lt), s))
        parts += [_box((x, y, 0.0), (x + 0.05, y + 0.05, h - lt), s) for y in (y0 + 0.02, y1 - 0.07)]
    parts.append(_box((lx0, -0.02, 0.12 * h), (lx1 + 0.05, 0.02, 0.12 * h + 0.04), s))
    return parts, [_top(h, x0, y0, x1, y1)]


def _desk(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    tt, du = 0.03, min(0.42, 0.35 * w)
    zt = h - tt
    parts = [_box((x0, y0, zt), (x1, y1, h), p),
             _box((x0 + 0.02, y0 + 0.02, 0.0), (x0 + 0.045, y1 - 0.03, zt), s),
             _box((x1 - 0.02 - du, y0 + 0.02, 0.0), (x1 - 0.02, y1 - 0.045, zt), s),
             _box((x0 + 0.045, y0 + 0.03, 0.35 * h), (x1 - 0.02 - du, y0 + 0.05, zt), s)]
    for k in range(3):
        za, zb = 0.02 + k * (zt - 0.025) / 3, 0.02 + (k + 1) * (zt - 0.025) / 3
        parts.append(_box((x1 - 0.015 - du, y1 - 0.045, za + 0.004), (x1 - 0.025, y1 - 0.03, zb - 0.004), p))
        cx, cz = x1 - 0.02 - du / 2, (za + zb) / 2 + 0.25 * (zb - za)
        parts.append(_box((cx - 0.04, y1 - 0.03, cz - 0.007), (cx + 0.04, y1 - 0.018, cz + 0.007), _METAL))
    return parts, [_top(h, x0, y0, x1, y1)]


def _bookshelf(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    t, back, plinth, n = 0.02, 0.01, min(0.07, 0.05 * h), 5
    floor0 = plinth + t
    height = (h - t - floor0 - (n - 1) * t) / n  # free height of each compartment
    floors = [floor0 + k * (height + t) for k in range(n)]
    parts = [_box((x0, y0, 0.0), (x0 + t, y1, h - t), p), _box((x1 - t, y0, 0.0), (x1, y1, h - t), p),
             _box((x0, y0, h - t), (x1, y1, h), p),
             _box((x0 + t, y0, plinth), (x1 - t, y0 + back, h - t), s),
             _box((x0 + t, y0 + back, 0.0), (x1 - t, y1 - 0.015, plinth), _tint(p, -0.25))]
    parts += [_box((x0 + t, y0 + back, f - t), (x1 - t, y1, f), p) for f in floors]
    rect = (x0 + t + 0.01, y0 + back + 0.01, x1 - t - 0.01, y1 - 0.01)
    return parts, [Surface(f, rect, height, "in") for f in floors] + [_top(h, x0, y0, x1, y1, 0.01)]


def _shelf(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    post, bt, n = 0.03, 0.02, 4
    z0 = min(0.1, 0.07 * h)
    tops = [z0 + k * (h - z0) / (n - 1) for k in range(n)]  # the top board is flush with the posts
    parts = _legs(x0, y0, x1, y1, h, post, s)
    parts += [_box((x0, y0, z - bt), (x1, y1, z), p) for z in tops]
    rect = (x0 + post + 0.01, y0 + 0.01, x1 - post - 0.01, y1 - 0.01)  # clear of the corner posts
    clear = [tops[k + 1] - bt - tops[k] for k in range(n - 1)] + [_INF]
    return parts, [Surface(z, rect, c, "on") for z, c in zip(tops, clear)]


def _cabinet(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    parts = [_box((x0, y0, h - 0.02), (x1, y1, h), p),
             _box((x0, y0, 0.06), (x1, y1 - 0.035, h - 0.02), p),
             _box((x0 + 0.02, y0, 0.0), (x1 - 0.02, y1 - 0.06, 0.06), _tint(p, -0.35)),
             *_doors(x0, x1, y1 - 0.035, y1 - 0.015, 0.065, h - 0.025, 2, _tint(p, 0.08), s, 0.015,
                     first_open=state == "open")]
    return parts, [_top(h, x0, y0, x1, y1)]


def _counter(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    wt, plinth = 0.04, 0.1
    n = max(1, round(w / 0.6))
    parts = [_box((x0, y0, h - wt), (x1, y1, h), s),  # worktop overhangs the doors, inside the depth
             _box((x0, y0, plinth), (x1, y1 - 0.04, h - wt), p),
             _box((x0, y0, 0.0), (x1, y1 - 0.1, plinth), _tint(p, -0.4)),
             *_doors(x0, x1, y1 - 0.04, y1 - 0.02, plinth + 0.005, h - wt - 0.005, n, _tint(p, 0.08), _METAL,
                     0.012, vertical=False)]
    return parts, [_top(h, x0, y0, x1, y1)]


def _nightstand(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    leg = min(0.08, 0.15 * h)
    parts = [_box((x0, y0, h - 0.02), (x1, y1, h), p), *_legs(x0, y0, x1, y1 - 0.02, leg, 0.04, s),
             _box((x0, y0, leg), (x1, y1 - 0.02, h - 0.02), p)]
    split = leg + 0.55 * (h - 0.02 - leg)
    for za, zb in ((leg + 0.01, split - 0.005), (split + 0.005, h - 0.03)):
        parts.append(_box((x0 + 0.015, y1 - 0.02, za), (x1 - 0.015, y1 - 0.008, zb), _tint(p, 0.1)))
        parts.append(_rod((0.0, y1 - 0.008, (za + zb) / 2), (0.0, y1, (za + zb) / 2), 0.012, s))
    return parts, [_top(h, x0, y0, x1, y1)]


def _wardrobe(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    parts = [_box((x0, y0, h - 0.03), (x1, y1, h), p),
             _box((x0 + 0.02, y0, 0.0), (x1 - 0.02, y1 - 0.04, 0.08), _tint(p, -0.35)),
             _box((x0, y0, 0.08), (x1, y1 - 0.025, h - 0.03), p),
             *_doors(x0, x1, y1 - 0.025, y1 - 0.012, 0.085, h - 0.035, 2, _tint(p, 0.08), s, 0.012,
                     first_open=state == "open")]
    return parts, []


def _tv_stand(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    t, zt, zb = 0.02, h - 0.03, 0.07
    dx = w / 6  # dividers at +-w/6: doors left and right, open middle with a shelf
    parts = [_box((x0, y0, zt), (x1, y1, h), p),
             _box((x0, y0, 0.0), (x0 + t, y1, zt), p), _box((x1 - t, y0, 0.0), (x1, y1, zt), p),
             _box((x0 + t, y0, zb - t), (x1 - t, y0 + 0.01, zt), _tint(p, -0.3)),
             _box((x0 + t, y0 + 0.01, zb - t), (x1 - t, y1 - 0.02, zb), p),
             _box((-dx + 0.01, y0 + 0.01, (zb + zt) / 2 - 0.008), (dx - 0.01, y1 - 0.02, (zb + zt) / 2 + 0.008), p)]
    for sx in (-1.0, 1.0):
        parts.append(_box((sx * dx - 0.01, y0 + 0.01, zb), (sx * dx + 0.01, y1 - 0.02, zt), p))
        a, b = sorted((sx * (dx + 0.012), sx * (w / 2 - t - 0.002)))
        parts.append(_box((a, y1 - 0.02, zb + 0.003), (b, y1 - 0.005, zt - 0.003), _tint(p, 0.1)))
        kx = sx * (dx + 0.04)
        parts.append(_box((kx - 0.008, y1 - 0.005, (zb + zt) / 2 - 0.008), (kx + 0.008, y1, (zb + zt) / 2 + 0.008), s))
    return parts, [_top(h, x0, y0, x1, y1)]


def _coffee_table(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    ins = 0.03
    parts = [_box((x0, y0, h - 0.03), (x1, y1, h), p),
             *_legs(x0 + ins, y0 + ins, x1 - ins, y1 - ins, h - 0.03, 0.045, s),
             _box((x0 + ins, y0 + ins, 0.2 * h), (x1 - ins, y1 - ins, 0.2 * h + 0.02), p)]
    return parts, [_top(h, x0, y0, x1, y1)]


def _box_category(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    tape, lid = min(0.025, 0.1 * w), 0.002
    if state == "open":  # flaps folded away: a cardboard tray whose floor takes the items instead of the lid
        t, fl = 0.006, 0.006
        parts = [_box((x0, y0, 0.0), (x1, y0 + t, h), p), _box((x0, y1 - t, 0.0), (x1, y1, h), p),
                 _box((x0, y0 + t, 0.0), (x0 + t, y1 - t, h), p), _box((x1 - t, y0 + t, 0.0), (x1, y1 - t, h), p),
                 _box((x0 + t, y0 + t, 0.0), (x1 - t, y1 - t, fl), _tint(p, -0.3))]
        return parts, [Surface(fl, (x0 + t + 0.01, y0 + t + 0.01, x1 - t - 0.01, y1 - t - 0.01), _INF, "in")]
    parts = [_box((x0, y0, 0.0), (x1, y1, h - lid), p),
             _box((x0, y0, h - lid), (-tape, y1, h), _tint(p, 0.05)),
             _box((-tape, y0, h - lid), (tape, y1, h), _tint(p, 0.35)),  # tape over the flap seam
             _box((tape, y0, h - lid), (x1, y1, h), _tint(p, 0.05))]
    return parts, [_top(h, x0, y0, x1, y1)]


# --- bathroom -------------------------------------------------------------------------------


def _toilet(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    td = 0.26 * d  # cistern depth
    rx, ry = 0.48 * w, (d - td) / 2 + 0.02
    cy, asp = y1 - ry, ry / rx
    parts = [_box((x0 + 0.01, y0, 0.52 * h), (x1 - 0.01, y0 + td, 0.96 * h), p),
             _box((x0, y0, 0.96 * h), (x1, y0 + td, h), p),
             _box((-0.35 * rx, y0 + td - 0.01, 0.3 * h), (0.35 * rx, cy - 0.7 * ry, 0.5 * h), p),
             _frustum(0.0, 0.3 * h, 0.45 * rx, 0.6 * rx, p, aspect=0.9 * asp, origin=(0.0, cy - 0.1 * ry, 0.0)),
             _shell(0.28 * h, 0.5 * h, (0.62 * rx, rx), (0.45 * rx, rx - 0.02), p, aspect=asp, origin=(0.0, cy, 0.0)),
             _frustum(0.34 * h, 0.35 * h, 0.58 * rx, 0.58 * rx, (150, 180, 200), aspect=asp, origin=(0.0, cy, 0.0)),
             _shell(0.5 * h, 0.53 * h, (rx, rx), (rx - 0.05, rx - 0.05), s, aspect=asp, origin=(0.0, cy, 0.0))]
    if state == "lid closed":
        parts.append(_frustum(0.53 * h, 0.55 * h, rx, rx, s, aspect=asp, origin=(0.0, cy, 0.0)))
    elif state == "lid open":  # raised against the cistern
        rz = min(ry, 0.23 * h)
        parts.append(_frustum(0.0, 0.02, 0.95 * rx, 0.95 * rx, s, aspect=rz / (0.95 * rx),
                              origin=(0.0, y0 + td, 0.53 * h + rz), rot=_ALONG_Y))
    return parts, []


def _sink(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    ct, slab = 0.87 * h, 0.03  # counter top; the faucet rises above it to the full height
    back = min(0.13, 0.3 * d)  # strip behind the basin that holds the faucet
    bx, by0, by1 = 0.3 * w, y0 + back, y1 - 0.05
    zf = ct - min(0.15, 0.2 * ct)  # basin floor
    fy, fr = y0 + back / 2, 0.025
    parts = [_box((x0 + 0.03, y0, 0.0), (x1 - 0.03, y1 - 0.06, 0.08), _tint(p, -0.35)),
             _box((x0 + 0.01, y0, 0.08), (x1 - 0.01, y1 - 0.03, zf - 0.01), p),
             # cabinet sides around the basin: the basin stays a real hollow down to its floor
             _box((x0 + 0.01, y0, zf - 0.01), (x1 - 0.01, by0, ct - slab), p),
             _box((x0 + 0.01, by1, zf - 0.01), (x1 - 0.01, y1 - 0.03, ct - slab), p),
             _box((x0 + 0.01, by0, zf - 0.01), (-bx, by1, ct - slab), p),
             _box((bx, by0, zf - 0.01), (x1 - 0.01, by1, ct - slab), p),
             _box((x0, y0, ct - slab), (x1, by0, ct), _WHITE), _box((x0, by1, ct - slab), (x1, y1, ct), _WHITE),
             _box((x0, by0, ct - slab), (-bx, by1, ct), _WHITE), _box((bx, by0, ct - slab), (x1, by1, ct), _WHITE),
             _box((-bx, by0, zf - 0.01), (bx, by1, zf), _WHITE),
             _box((-bx, by0, zf), (-bx + 0.006, by1, ct), _WHITE), _box((bx - 0.006, by0, zf), (bx, by1, ct), _WHITE),
             _box((-bx, by0, zf), (bx, by0 + 0.006, ct), _WHITE), _box((-bx, by1 - 0.006, zf), (bx, by1, ct), _WHITE),
             _frustum(zf, zf + 0.002, 0.02, 0.02, _DARK, origin=(0.0, (by0 + by1) / 2, 0.0)),
             *_doors(x0 + 0.012, x1 - 0.012, y1 - 0.03, y1 - 0.012, 0.09, ct - slab - 0.01, 2, _tint(p, 0.08), s, 0.01),
             _frustum(ct, ct + 0.03, fr, 0.8 * fr, _METAL, origin=(0.0, fy, 0.0)),
             _rod((0.0, fy, ct), (0.0, fy, h - 0.012), 0.012, _METAL),
             _rod((0.0, fy - 0.012, h - 0.012), (0.0, by0 + 0.06, h - 0.012), 0.012, _METAL)]
    if state == "tap on":  # a stream of water from the spout into the basin
        parts.append(_rod((0.0, by0 + 0.05, h - 0.024), (0.0, by0 + 0.05, zf), 0.005, (150, 190, 230), sections=8))
    strip = (y0 + 0.02, y0 + back - 0.02)
    return parts, [Surface(ct, (x0 + 0.02, strip[0], -fr - 0.02, strip[1]), _INF, "on"),
                   Surface(ct, (fr + 0.02, strip[0], x1 - 0.02, strip[1]), _INF, "on")]


def _bathtub(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    t, fl = min(0.07, 0.1 * d), min(0.12, 0.22 * h)
    parts = [_box((x0, y0, 0.0), (x1, y0 + t, h), p), _box((x0, y1 - t, 0.0), (x1, y1, h), p),
             _box((x0, y0 + t, 0.0), (x0 + t, y1 - t, h), p), _box((x1 - t, y0 + t, 0.0), (x1, y1 - t, h), p),
             _box((x0 + t, y0 + t, 0.0), (x1 - t, y1 - t, fl), _tint(p, 0.1)),
             _frustum(fl, fl + 0.002, 0.025, 0.025, _METAL, origin=(x0 + t + 0.12, 0.0, 0.0)),
             _rod((x0 + t - 0.01, 0.0, h - 0.08), (x0 + t + 0.12, 0.0, h - 0.08), 0.015, _METAL)]
    if state == "full":
        parts.append(_box((x0 + t, y0 + t, fl), (x1 - t, y1 - t, 0.7 * h), (120, 170, 210)))
    return parts, []


def _washing_machine(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rd, zc = min(0.32 * w, 0.3 * h), 0.45 * h
    glass = (70, 110, 160) if state == "on" else (30, 34, 40)
    parts = [_box((x0, y0, 0.0), (x1, y1 - 0.02, h), p),
             _box((x0 + 0.01, y1 - 0.02, 0.86 * h), (x1 - 0.01, y1 - 0.008, h - 0.01), _tint(p, -0.08)),
             _box((-0.1 * w, y1 - 0.008, 0.9 * h), (0.1 * w, y1 - 0.004, 0.96 * h),
                  (90, 200, 140) if state == "on" else _DARK),
             _rod((0.3 * w, y1 - 0.008, 0.93 * h), (0.3 * w, y1, 0.93 * h), 0.025, _METAL),
             _shell(0.0, 0.02, (rd, rd), (0.78 * rd, 0.78 * rd), _METAL, origin=(0.0, y1 - 0.02, zc), rot=_ALONG_Y),
             _frustum(0.0, 0.012, 0.8 * rd, 0.8 * rd, glass, origin=(0.0, y1 - 0.02, zc), rot=_ALONG_Y)]
    return parts, [_top(h, x0, y0, x1, y1)]


# --- kitchen appliances -----------------------------------------------------------------------


def _refrigerator(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    fz, yd = 0.36 * h, y1 - 0.05  # freezer at the bottom; doors start at yd
    hx = x1 - 0.075
    parts = [_box((x0, y0, 0.0), (x1, yd, h), p),
             _box((x0 + 0.005, yd, 0.02), (x1 - 0.005, y1 - 0.03, fz - 0.006), p),
             _box((x0 + 0.005, yd, fz + 0.006), (x1 - 0.005, y1 - 0.03, h - 0.01), p),
             _box((x0 + 0.005, yd, fz - 0.006), (x1 - 0.005, yd + 0.01, fz + 0.006), _DARK),
             # handles and their standoffs stay within the depth
             _box((hx, y1 - 0.018, fz + 0.1), (hx + 0.02, y1, fz + 0.1 + 0.35 * (h - fz)), s),
             _box((hx, y1 - 0.03, fz + 0.1), (hx + 0.02, y1 - 0.018, fz + 0.13), s),
             _box((hx, y1 - 0.03, fz + 0.07 + 0.35 * (h - fz)), (hx + 0.02, y1 - 0.018, fz + 0.1 + 0.35 * (h - fz)), s),
             _box((x0 + 0.2 * w, y1 - 0.018, fz - 0.08), (x1 - 0.2 * w, y1, fz - 0.06), s),
             _box((x0 + 0.2 * w, y1 - 0.03, fz - 0.08), (x0 + 0.2 * w + 0.02, y1 - 0.018, fz - 0.06), s),
             _box((x1 - 0.2 * w - 0.02, y1 - 0.03, fz - 0.08), (x1 - 0.2 * w, y1 - 0.018, fz - 0.06), s)]
    return parts, []


def _oven(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    on = state == "on"
    burner, window = (_GLOW, _WARM_LIGHT) if on else (_DARK, (28, 28, 32))
    yf = y1 - 0.03  # front face of the body
    parts = [_box((x0, y0, 0.0), (x1, yf, h - 0.02), p),
             _box((x0, y0, h - 0.02), (x1, y1 - 0.01, h - 0.01), s),
             _box((x0, yf, 0.82 * h), (x1, y1 - 0.012, h - 0.02), s),
             _box((x0 + 0.01, yf, 0.12 * h), (x1 - 0.01, y1 - 0.012, 0.8 * h), p),
             _box((x0 + 0.08 * w, y1 - 0.012, 0.25 * h), (x1 - 0.08 * w, y1 - 0.006, 0.66 * h), window),
             _box((x0 + 0.12 * w, y1 - 0.012, 0.73 * h), (x1 - 0.12 * w, y1, 0.75 * h), _METAL),
             _box((x0 + 0.01, yf, 0.02), (x1 - 0.01, y1 - 0.014, 0.1 * h), p)]
    r = 0.13 * min(w, d)
    parts += [_frustum(h - 0.01, h, r, r, burner, origin=(sx * 0.22 * w, y0 + fy * d, 0.0))
              for sx in (-1.0, 1.0) for fy in (0.3, 0.68)]
    parts += [_rod((kx * w, y1 - 0.012, 0.9 * h), (kx * w, y1, 0.9 * h), 0.018, _METAL, sections=8)
              for kx in (-0.36, -0.2, 0.2, 0.36)]
    return parts, []


def _microwave(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    on = state == "on"
    cw, foot = 0.26 * w, 0.012
    xd = x1 - cw  # door / control panel split
    parts = [*_legs(x0 + 0.03, y0 + 0.03, x1 - 0.03, y1 - 0.04, foot, 0.02, _DARK),
             _box((x0, y0, foot), (x1, y1 - 0.012, h), p),
             _box((x0 + 0.008, y1 - 0.012, foot + 0.015), (xd, y1 - 0.004, h - 0.015), s),
             _box((x0 + 0.05 * w, y1 - 0.004, foot + 0.045), (xd - 0.06, y1, h - 0.045), _WARM_LIGHT if on else _BLACK),
             _box((xd - 0.035, y1 - 0.004, foot + 0.04), (xd - 0.015, y1, h - 0.04), _METAL),
             _box((xd + 0.01, y1 - 0.012, foot + 0.015), (x1 - 0.01, y1 - 0.006, h - 0.015), _DARK),
             _box((xd + 0.02, y1 - 0.006, h - 0.07), (x1 - 0.02, y1 - 0.002, h - 0.035), (80, 200, 120) if on else _BLACK)]
    bw = (cw - 0.05) / 2
    parts += [_box((xd + 0.02 + i * (bw + 0.01), y1 - 0.006, h - 0.1 - j * 0.035),
                   (xd + 0.02 + i * (bw + 0.01) + bw, y1 - 0.002, h - 0.08 - j * 0.035), _METAL)
              for i in range(2) for j in range(3)]
    return parts, []


def _toaster(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r = min(0.04, 0.25 * min(d, h))  # radius of the rounded top edges
    yi0, yi1 = y0 + r, y1 - r
    sl, half = 0.3 * w, (yi1 - yi0) / 2
    sw = min(0.028, 0.6 * half)
    slots = [(yc - sw / 2, yc + sw / 2) for yc in (-0.5 * half, 0.5 * half)]
    zt = h - r
    parts = [_box((x0, y0, 0.0), (x1, y1, zt), p),
             _rod((x0, yi0, zt), (x1, yi0, zt), r, p), _rod((x0, yi1, zt), (x1, yi1, zt), r, p),
             _box((x0, yi0, zt), (-sl, yi1, h), p), _box((sl, yi0, zt), (x1, yi1, h), p)]
    edges = [yi0, slots[0][0], slots[0][1], slots[1][0], slots[1][1], yi1]
    parts += [_box((-sl, edges[k], zt), (sl, edges[k + 1], h), p) for k in (0, 2, 4)]
    parts += [_box((-sl, a, zt), (sl, b, zt + 0.002), _GLOW if state == "on" else _BLACK) for a, b in slots]
    parts.append(_box((x1 - 0.06, y1 - 0.001, 0.3 * zt), (x1 - 0.03, y1, 0.6 * zt), s))
    return parts, []


def _tv(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    screen = _SCREEN_ON if state == "on" else _SCREEN_OFF
    parts: list[Part] = []
    if d > 0.1:  # standing tv: thin centred panel on a foot spanning the depth
        pt = min(0.06, 0.35 * d)
        ya, yb, z0 = -pt / 2, pt / 2, 0.1 * h
        parts += [_box((-0.2 * w, y0, 0.0), (0.2 * w, y1, 0.015), s),
                  _box((-0.05 * w, ya - 0.015, 0.015), (0.05 * w, ya + 0.01, z0 + 0.1 * h), s)]
    else:  # wall-mounted bare panel
        ya, yb, z0 = y0, y1, 0.0
    bz = 0.012
    parts += [_box((x0, ya, z0), (x1, yb - 0.004, h), p),
              _box((x0 + bz, yb - 0.004, z0 + bz), (x1 - bz, yb, h - bz), screen)]
    return parts, []


def _treadmill(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    ux = w / 2 - 0.06  # upright centre x
    parts = [_box((x0 + 0.1, y0, 0.0), (x0 + 0.16, y0 + 0.06, 0.03), _BLACK),
             _box((x1 - 0.16, y0, 0.0), (x1 - 0.1, y0 + 0.06, 0.03), _BLACK),
             _box((x0, y1 - 0.2, 0.0), (x0 + 0.12, y1, 0.03), _BLACK),
             _box((x1 - 0.12, y1 - 0.2, 0.0), (x1, y1, 0.03), _BLACK),
             _box((x0 + 0.08, y0, 0.03), (x1 - 0.08, y1 - 0.15, 0.15), s),
             _box((x0 + 0.14, y0 + 0.04, 0.15), (x1 - 0.14, y1 - 0.3, 0.165), _BLACK),
             _box((x0 + 0.08, y0, 0.15), (x0 + 0.14, y1 - 0.3, 0.17), p),
             _box((x1 - 0.14, y0, 0.15), (x1 - 0.08, y1 - 0.3, 0.17), p),
             _box((x0 + 0.08, y1 - 0.3, 0.03), (x1 - 0.08, y1 - 0.04, 0.26), p),
             _box((x0, y1 - 0.3, h - 0.18), (x1, y1 - 0.02, h), p),
             # the runner faces +y, so the console screen faces back towards -y
             _box((-0.2 * w, y1 - 0.31, h - 0.15), (0.2 * w, y1 - 0.3, h - 0.04), _SCREEN_ON if state == "on" else _SCREEN_OFF)]
    for sx in (-1.0, 1.0):
        parts.append(_box((sx * ux - 0.03, y1 - 0.16, 0.03), (sx * ux + 0.03, y1 - 0.06, h - 0.17), s))
        parts.append(_rod((sx * ux, y1 - 0.2, h - 0.2), (sx * ux, y1 - 0.65, h - 0.32), 0.02, _BLACK, sections=8))
    return parts, []


# --- electronics and small items -------------------------------------------------------------------


def _laptop(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    if h < 0.05:  # the caller passes closed extents for a closed laptop
        return [_box((x0, y0, 0.0), (x1, y1, 0.47 * h), p), _box((x0 + 0.004, y0 + 0.004, 0.47 * h),
                (x1 - 0.004, y1 - 0.004, 0.53 * h), _DARK), _box((x0, y0, 0.53 * h), (x1, y1, h), _tint(p, 0.1))], []
    t, tl, tilt = 0.016, 0.007, math.radians(12.0)
    length = (h - t) / math.cos(tilt)
    u = np.array([0.0, -math.sin(tilt), math.cos(tilt)])  # up the lid from the hinge
    n = np.array([0.0, math.cos(tilt), math.sin(tilt)])  # screen normal, towards the user
    hinge = np.array([0.0, y0 + length * math.sin(tilt) + tl * math.cos(tilt), t])
    rot = np.column_stack(((1.0, 0.0, 0.0), n, u))
    yk = hinge[1] + 0.01
    parts = [_box((x0, hinge[1] - 0.01, 0.0), (x1, y1, t), p),
             _box((x0 + 0.02, yk, t), (x1 - 0.02, yk + 0.55 * (y1 - yk), t + 0.001), _DARK),
             _box((-0.15 * w, yk + 0.62 * (y1 - yk), t), (0.15 * w, y1 - 0.015, t + 0.0008), _tint(p, -0.15)),
             _obox(hinge + u * length / 2 - n * tl / 2, (w, tl, length), rot, _tint(p, 0.1)),
             _obox(hinge + u * (length / 2 + 0.005) + n * 0.0008, (w - 0.02, 0.0016, length - 0.03), rot, (40, 55, 80))]
    return parts, []


def _mouse(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    yw = 0.22 * d
    zs = h / 2 * (1.0 + math.sqrt(1.0 - (2 * yw / d) ** 2))  # shell height above the wheel
    parts = [_ellipsoid((0.0, 0.0, h / 2), (w / 2, d / 2, h / 2), p, 2),
             _rod((-0.05 * w, yw, zs - 0.0045), (0.05 * w, yw, zs - 0.0045), 0.0055, _DARK, sections=8)]
    return parts, []


def _remote(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    zb = h - 0.003
    parts = [_box((x0, y0, 0.0), (x1, y1, zb), p),
             _frustum(zb, h, 0.13 * w, 0.13 * w, _RED, origin=(0.22 * w, y1 - 0.06 * d, 0.0), sections=8),
             _frustum(zb, h, 0.3 * w, 0.3 * w, _DARK, origin=(0.0, y1 - 0.22 * d, 0.0), sections=12)]
    parts += [_frustum(zb, h, 0.11 * w, 0.11 * w, s, origin=(sx * 0.22 * w, y1 - (0.38 + 0.09 * k) * d, 0.0), sections=8)
              for k in range(6) for sx in (-1.0, 1.0)]
    return parts, []


def _keyboard(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    zb, m, rows, cols = 0.45 * h, 0.012, 5, 15
    pitch_y, pitch_x = (d - 2 * m) / rows, (w - 2 * m) / cols
    parts = [_box((x0, y0, 0.0), (x1, y1, zb), p)]
    for r in range(rows):
        ya = y0 + m + r * pitch_y
        if r == rows - 1:  # front row (towards the typist): modifiers around a space bar
            spans = [(a, a + 1) for a in range(4)] + [(4, 11)] + [(a, a + 1) for a in range(11, 15)]
        else:
            spans = [(a, a + 1) for a in range(cols)]
        parts += [_box((x0 + m + a * pitch_x + 0.1 * pitch_x, ya + 0.1 * pitch_y, zb),
                       (x0 + m + b * pitch_x - 0.1 * pitch_x, ya + 0.9 * pitch_y, h), s) for a, b in spans]
    return parts, []


def _cell_phone(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    return [_box((x0, y0, 0.0), (x1, y1, 0.85 * h), p),
            _box((x0 + 0.003, y0 + 0.006, 0.85 * h), (x1 - 0.003, y1 - 0.006, h),
                 _SCREEN_ON if state == "ringing" else (25, 28, 36))], []


def _clock_face(cx: float, cz: float, rx: float, rz: float, yb: float, yf: float, p: RGB, s: RGB) -> list[Part]:
    """Round clock disk facing +y between ``yb`` and ``yf``: rim, recessed dial, ticks and hands at 10:10."""
    asp, depth = rz / rx, yf - yb
    yd = yb + 0.7 * depth  # dial face, recessed inside the rim
    parts = [_shell(0.0, depth, (rx, rx), (0.88 * rx, 0.88 * rx), s, aspect=asp, origin=(cx, yb, cz), rot=_ALONG_Y),
             _frustum(0.0, 0.7 * depth, 0.9 * rx, 0.9 * rx, _WHITE, aspect=asp, origin=(cx, yb, cz), rot=_ALONG_Y),
             _rod((cx, yd, cz), (cx, yd + 0.004, cz), 0.05 * min(rx, rz), _BLACK, sections=8)]
    r = min(rx, rz)
    for k in range(12):
        a = k * math.pi / 6  # seen from the front (+y) the viewer's right is -x, so 3 o'clock is at -x
        pos = (cx - 0.78 * rx * math.sin(a), yd + 0.001, cz + 0.78 * rz * math.cos(a))
        parts.append(_obox(pos, (0.025 * r, 0.002, (0.12 if k % 3 == 0 else 0.07) * r), _rot("y", -a), p))
    for a, length, width in ((-math.pi / 3, 0.5 * r, 0.05 * r), (math.pi / 3, 0.72 * r, 0.035 * r)):
        direction = np.array([-math.sin(a), 0.0, math.cos(a)])
        pos = np.array([cx, yd + 0.0025, cz]) + direction * length / 2
        parts.append(_obox(pos, (width, 0.002, length), _rot("y", -a), _BLACK))
    return parts


def _clock(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    if d / h < 0.27:  # thin: a wall clock (nominal d/h 0.17; table clocks are about 0.44)
        return _clock_face(0.0, h / 2, w / 2, h / 2, y0, y1, p, s), []
    bh = 0.14 * h
    rz = (h - bh) / 2
    return [_box((0.8 * x0, y0, 0.0), (0.8 * x1, y1, bh), s),
            *_clock_face(0.0, bh + rz, w / 2, rz, -0.3 * d, 0.3 * d, p, s)], []


def _book(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    c, g = 0.0025, 0.003  # cover thickness, page recess
    if h > w:  # standing upright, spine along the +y face
        return [_box((x0, y0, 0.0), (x0 + c, y1, h), p), _box((x1 - c, y0, 0.0), (x1, y1, h), p),
                _box((x0, y1 - c, 0.0), (x1, y1, h), _tint(p, -0.15)),
                _box((x0 + c, y0 + g, g), (x1 - c, y1 - c, h - g), _CREAM)], []
    if state == "open":  # lying open: the cover underneath, two page blocks either side of the spine
        return [_box((x0, y0, 0.0), (x1, y1, c), p), _box((-0.002, y0, c), (0.002, y1, 0.5 * h), _tint(p, -0.15)),
                _box((x0 + g, y0 + g, c), (-0.002, y1 - g, h), _CREAM),
                _box((0.002, y0 + g, c), (x1 - g, y1 - g, h), _CREAM)], []
    return [_box((x0, y0, 0.0), (x1, y1, c), p), _box((x0, y0, h - c), (x1, y1, h), p),
            _box((x0, y0, 0.0), (x0 + c, y1, h), _tint(p, -0.15)),
            _box((x0 + c, y0 + g, c), (x1 - g, y1 - g, h - c), _CREAM)], []


def _scissors(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    ro = 0.25 * w  # ring outer radius
    tube = min(h / 2, 0.3 * ro)
    xr, yr, zc = w / 2 - ro, y0 + ro, h / 2
    pivot = (0.0, y0 + 0.42 * d)
    parts = [_torus((sx * xr, yr, zc), (ro - tube, ro - tube), tube, p, tube_sections=6) for sx in (-1.0, 1.0)]
    parts.append(_frustum(0.0, h, 0.004, 0.004, _DARK, origin=(pivot[0], pivot[1], 0.0), sections=8))
    for k, sx in enumerate((-1.0, 1.0)):
        z = zc - 0.0015 + 0.003 * k
        for a, b, width in (((sx * xr, yr + ro - tube), pivot, 0.008), (pivot, (-sx * 0.003, y1), 0.009)):
            dx, dy = b[0] - a[0], b[1] - a[1]
            center = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, z)
            parts.append(_obox(center, (width, math.hypot(dx, dy), 0.003), _rot("z", math.atan2(-dx, dy)), _METAL))
    return parts, []


def _hair_drier(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r = d / 2
    zc, nozzle, xh = h - r, 0.25 * w, x0 + 0.35 * w
    return [_rod((x0, 0.0, zc), (x0 + 0.01, 0.0, zc), 0.85 * r, _DARK),
            _rod((x0 + 0.008, 0.0, zc), (x1 - nozzle, 0.0, zc), r, p, sections=16),
            _rod((x1 - nozzle, 0.0, zc), (x1 - 0.002, 0.0, zc), 0.9 * r, s, r1=0.6 * r),
            _rod((x1 - 0.006, 0.0, zc), (x1, 0.0, zc), 0.5 * r, _GLOW if state == "on" else _DARK),
            _rod((xh, 0.0, zc), (xh, 0.0, 0.0), 0.4 * r, p),
            _box((xh - 0.2 * r, 0.4 * r - 0.002, 0.5 * zc), (xh + 0.2 * r, 0.4 * r + 0.001, 0.62 * zc), s)], []


def _toothbrush(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    hz, head = 0.35 * h, 0.045
    return [_rod((0.0, y0, hz), (0.0, y1 - head, hz), w / 2, p, r1=0.3 * w, aspect=hz / (w / 2), sections=8),
            _box((-0.3 * w, y1 - head - 0.002, 0.1 * h), (0.3 * w, y1, 0.5 * h), p),
            _box((-0.25 * w, y1 - head + 0.004, 0.5 * h), (0.25 * w, y1 - 0.004, h), _WHITE),
            _box((-0.25 * w, y1 - head + 0.004, 0.5 * h), (0.25 * w, y1 - head + 0.014, h), s)], []


def _baseball_bat(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r, asp = w / 2, h / w
    # (start, end) along the length as fractions of d, (start, end) radius as fractions of w/2
    profile = (((0.0, 0.02), (0.62, 0.62)), ((0.02, 0.45), (0.32, 0.4)), ((0.45, 0.72), (0.4, 0.92)),
               ((0.72, 0.97), (0.92, 1.0)), ((0.97, 1.0), (1.0, 0.85)))
    return [_rod((0.0, y0 + a * d, h / 2), (0.0, y0 + b * d, h / 2), ra * r, s if k == 1 else p, r1=rb * r,
                 aspect=asp, sections=12) for k, ((a, b), (ra, rb)) in enumerate(profile)], []


# --- tableware and food -----------------------------------------------------------------------


def _round(e: NDArray) -> tuple[float, float, float, float]:
    """(w, d, h, R) of a round object: radius R = w/2, the y radius follows d via aspect d/w."""
    w, d, h = (float(v) for v in e)
    return w, d, h, w / 2


def _bowl(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    t, asp = min(0.005, 0.06 * r), d / w
    return [_shell(0.0, 0.5 * h, (0.5 * r, 0.88 * r), (0.5 * r - t, 0.88 * r - t), p, aspect=asp),
            _shell(0.5 * h, h, (0.88 * r, r), (0.88 * r - t, r - t), p, aspect=asp),
            _frustum(0.0, 0.12 * h, 0.5 * r, 0.5 * r, _tint(p, 0.1), aspect=asp),
            *([_frustum(0.58 * h, 0.6 * h, 0.9 * r - t, 0.9 * r - t, (222, 186, 120), aspect=asp)] if state == "full" else [])], []


def _cup(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rx, ry = min(d / 2, 0.39 * w), d / 2  # body; the rest of the width is the handle towards +x
    xc, t, asp = x0 + rx, min(0.005, 0.1 * rx), ry / rx
    span = w - 2 * rx
    tube = min(0.006, 0.3 * span)
    return [_shell(0.0, h, (rx, rx), (rx - t, rx - t), p, aspect=asp, origin=(xc, 0.0, 0.0)),
            _frustum(0.0, 0.1 * h, rx - t / 2, rx - t / 2, _tint(p, 0.1), aspect=asp, origin=(xc, 0.0, 0.0)),
            *([_frustum(0.78 * h, 0.8 * h, rx - t, rx - t, (92, 56, 30), aspect=asp, origin=(xc, 0.0, 0.0))]
              if state == "full" else []),
            _torus((xc + rx, 0.0, 0.55 * h), (span - tube, 0.28 * h), tube, p, rot=_UPRIGHT,
                   arc=(-math.pi / 2, math.pi / 2), sections=10, tube_sections=6)], []


def _vase(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    t, asp = min(0.006, 0.08 * r), d / w
    profile = ((0.0, 0.5, 0.6, 1.0), (0.5, 0.72, 1.0, 0.42), (0.72, 0.9, 0.42, 0.42), (0.9, 1.0, 0.42, 0.6))
    parts = [_shell(za * h, zb * h, (ra * r, rb * r), (ra * r - t, rb * r - t), p, aspect=asp)
             for za, zb, ra, rb in profile]
    parts.append(_frustum(0.0, 0.02, 0.6 * r, 0.6 * r, _tint(p, -0.2), aspect=asp))
    return parts, []


def _bottle(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    asp = d / w
    body = _tint(p, -0.35) if state == "full" else p  # the liquid darkens the glass
    return [_frustum(0.0, 0.62 * h, 0.985 * r, 0.985 * r, body, aspect=asp),
            _frustum(0.18 * h, 0.48 * h, r, r, s, aspect=asp),
            _frustum(0.62 * h, 0.78 * h, 0.985 * r, 0.32 * r, body, aspect=asp),
            _frustum(0.78 * h, 0.93 * h, 0.3 * r, 0.3 * r, p, aspect=asp),
            _frustum(0.9 * h, h, 0.34 * r, 0.34 * r, _DARK, aspect=asp)], []


def _wine_glass(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    t, asp = 0.0025, d / w
    return [_frustum(0.0, 0.02 * h, 0.85 * r, 0.8 * r, _GLASS, aspect=asp),
            _frustum(0.02 * h, 0.47 * h, 0.11 * r, 0.11 * r, _GLASS, aspect=asp, sections=8),
            _shell(0.45 * h, 0.72 * h, (0.22 * r, r), (0.22 * r - t, r - t), _GLASS, aspect=asp),
            _shell(0.72 * h, h, (r, 0.82 * r), (r - t, 0.82 * r - t), _GLASS, aspect=asp),
            _frustum(0.45 * h, 0.49 * h, 0.22 * r, 0.3 * r, _GLASS, aspect=asp),
            *([_frustum(0.6 * h, 0.62 * h, 0.65 * r - t, 0.65 * r - t, (120, 20, 40), aspect=asp)] if state == "full" else [])], []


def _banana(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rmax = min(h, d) / 2
    skin = (160, 188, 70) if state == "unripe" else _YELLOW
    sag = max(d - 1.3 * rmax, 0.15 * d)  # bend of the centre line in plan
    ts = np.linspace(-1.0, 1.0, 9)
    pts = [(t * (w / 2 - 0.02), sag * (1 - t * t) - sag / 2, h / 2) for t in ts]
    radii = [rmax * (1.0 - 0.7 * t * t) for t in ts]
    parts = [_rod(pts[k], pts[k + 1], radii[k], skin, r1=radii[k + 1], sections=8) for k in range(len(ts) - 1)]
    parts += [_ellipsoid(pts[k], (radii[k],) * 3, skin) for k in range(1, len(ts) - 1)]
    parts.append(_rod(pts[-1], (x1, pts[-1][1] - 0.2 * sag, h / 2), 0.22 * rmax, (110, 120, 50), sections=8))
    parts.append(_ellipsoid(pts[0], (0.33 * rmax,) * 3, _BROWN))
    return parts, []


def _apple(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    return [_ellipsoid((0.0, 0.0, 0.46 * h), (w / 2, d / 2, 0.46 * h), p, 2),
            _rod((0.0, 0.0, 0.86 * h), (0.06 * w, 0.0, h), 0.05 * w, _BROWN, sections=8),
            _ellipsoid((0.14 * w, 0.0, 0.93 * h), (0.12 * w, 0.05 * d, 0.02 * h), _GREEN)], []


def _orange(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    return [_ellipsoid((0.0, 0.0, h / 2), (w / 2, d / 2, h / 2), _ORANGE, 2)], []


def _sports_ball(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    return [_ellipsoid((0.0, 0.0, h / 2), (w / 2, d / 2, h / 2), p, 2)], []


def _cake(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, r = _round(e)
    asp, rc = d / w, 0.078 * h
    parts = [_frustum(0.0, 0.72 * h, r, r, p, aspect=asp), _frustum(0.72 * h, 0.86 * h, r, r, _tint(p, 0.7), aspect=asp)]
    parts += [_ellipsoid((0.7 * r * math.cos(a), 0.7 * r * asp * math.sin(a), 0.86 * h + 0.8 * rc), (rc, rc, rc), _RED)
              for a in np.linspace(0.0, 2 * math.pi, 8, endpoint=False)]
    if state == "sliced":  # cut lines across the icing
        parts += [_obox((0.0, 0.0, 0.86 * h), (0.004, 1.9 * r * min(1.0, asp), 0.002), _rot("z", a), _tint(p, -0.3))
                  for a in np.linspace(0.0, math.pi, 4, endpoint=False)]
    return parts, []


def _potted_plant(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rt, ph = 0.3 * min(w, d), 0.38 * h
    fh = h - ph  # foliage height
    parts = [_frustum(0.0, 0.92 * ph, 0.75 * rt, 0.97 * rt, p),
             _shell(0.88 * ph, ph, (rt, rt), (0.88 * rt, 0.88 * rt), p),
             _frustum(0.92 * ph, 0.95 * ph, 0.87 * rt, 0.87 * rt, _SOIL),
             _ellipsoid((0.0, 0.0, h - 0.22 * fh), (0.32 * w, 0.32 * d, 0.22 * fh), _GREEN)]
    for k in range(8):
        a = k * math.pi / 4
        zc = ph + (0.42 if k % 2 == 0 else 0.6) * fh
        center = ((w / 2 - 0.25 * w) * math.cos(a), (d / 2 - 0.25 * d) * math.sin(a), zc)
        parts.append(_rod((0.0, 0.0, 0.9 * ph), center, 0.01 * min(w, d) + 0.002, _DEEP_GREEN, sections=4))
        parts.append(_ellipsoid(center, (0.25 * w, 0.25 * d, 0.24 * fh), _GREEN if k % 2 else _DEEP_GREEN))
    return parts, []


def _teddy_bear(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    light = _tint(p, 0.3)
    parts = [_ellipsoid((0.0, -0.18 * d, 0.3 * h), (0.3 * w, 0.32 * d, 0.3 * h), p, 2),
             _ellipsoid((0.0, -0.1 * d, 0.7 * h), (0.26 * w, 0.3 * d, 0.2 * h), p, 2),
             _ellipsoid((0.0, 0.22 * d, 0.66 * h), (0.1 * w, 0.1 * d, 0.07 * h), light),
             _ellipsoid((0.0, 0.31 * d, 0.69 * h), (0.03 * w, 0.02 * d, 0.02 * h), _BLACK),
             _ellipsoid((0.0, -0.05 * d, 0.46 * h), (0.2 * w, 0.15 * d, 0.12 * h), light)]
    for sx in (-1.0, 1.0):
        parts += [_ellipsoid((sx * 0.2 * w, -0.1 * d, 0.9 * h), (0.09 * w, 0.05 * d, 0.1 * h), p),
                  _ellipsoid((sx * 0.09 * w, 0.16 * d, 0.76 * h), (0.025 * w, 0.02 * d, 0.025 * h), _BLACK),
                  _ellipsoid((sx * 0.34 * w, -0.05 * d, 0.38 * h), (0.16 * w, 0.1 * d, 0.15 * h), p),
                  _ellipsoid((sx * 0.18 * w, 0.2 * d, 0.1 * h), (0.11 * w, 0.25 * d, 0.1 * h), p),
                  _ellipsoid((sx * 0.18 * w, 0.44 * d, 0.1 * h), (0.08 * w, 0.03 * d, 0.07 * h), light)]
    return parts, []


# --- bags and sports ----------------------------------------------------------------------------


def _backpack(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    hh, rt = 0.08 * h, 0.2 * h  # handle height, rounding of the top
    zt, yb0, yb1 = h - hh - rt, y0 + 0.02, y1 - 0.06
    tube = 0.008
    parts = [_box((x0, yb0, 0.0), (x1, yb1, zt), p),
             _rod((0.0, yb0, zt), (0.0, yb1, zt), w / 2, p, aspect=rt / (w / 2), sections=16),
             _box((x0 + 0.04, yb1, 0.05 * h), (x1 - 0.04, y1, 0.5 * h), s),
             _torus((0.0, (yb0 + yb1) / 2, zt + rt - 0.01), (0.1 * w, hh + 0.01 - tube), tube, s, rot=_UPRIGHT,
                    arc=(0.0, math.pi), sections=8, tube_sections=6)]
    parts += [_box((sx * 0.25 * w - 0.03, y0, 0.15 * h), (sx * 0.25 * w + 0.03, yb0, 0.8 * h), _DARK) for sx in (-1.0, 1.0)]
    if state == "open":  # the unzipped mouth on top
        parts.append(_ellipsoid((0.0, (yb0 + yb1) / 2, zt + rt), (0.35 * w, 0.2 * (yb1 - yb0), 0.01), _BLACK))
    return parts, []


def _handbag(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    bh, tube = 0.6 * h, 0.008
    parts = [_box((x0, y0, 0.0), (x1, y1 - 0.006, bh), p),
             _torus((0.0, 0.0, bh - 0.01), (0.3 * w, h - bh + 0.01 - tube), tube, s, rot=_UPRIGHT,
                    arc=(0.0, math.pi), sections=12, tube_sections=6)]
    if state == "open":  # flap up: the dark mouth of the bag shows on top; a strap keeps the front depth
        parts += [_box((x0 + 0.02, y0 + 0.02, bh), (x1 - 0.02, y1 - 0.026, bh + 0.002), _BLACK),
                  _box((-0.015, y1 - 0.006, 0.5 * bh), (0.015, y1, 0.62 * bh), _METAL)]
    else:
        parts += [_box((x0 + 0.01, y1 - 0.006, 0.45 * bh), (x1 - 0.01, y1 - 0.002, bh), s),
                  _box((-0.015, y1 - 0.002, 0.5 * bh), (0.015, y1, 0.62 * bh), _METAL)]
    return parts, []


def _suitcase(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rw, ww = min(0.03, 0.06 * h), 0.02
    hb, yh = 0.83 * h, y0 + 0.25 * d  # body top, telescopic handle position
    r = min(0.05, 0.2 * d)
    if state == "open":  # unzipped: the two shells part and show the dark lining between them
        ym = (y0 + y1) / 2
        body = [*_rounded_box((x0, y0, 2 * rw), (x1, ym - 0.006, hb), r, p),
                *_rounded_box((x0, ym + 0.006, 2 * rw), (x1, y1 - 0.004, hb), r, p),
                _box((x0 + 0.012, ym - 0.007, 2 * rw + 0.012), (x1 - 0.012, ym + 0.007, hb - 0.012), _BLACK)]
    else:
        body = _rounded_box((x0, y0, 2 * rw), (x1, y1 - 0.004, hb), r, p)
    parts = [*body,
             _box((-0.15 * w, yh - 0.015, h - 0.025), (0.15 * w, yh + 0.015, h), _BLACK)]
    parts += [_box((rx * w - 0.01, y1 - 0.004, 2 * rw + 0.03), (rx * w + 0.01, y1, hb - 0.03), _tint(p, -0.2))
              for rx in (-0.2, 0.0, 0.2)]
    for sx in (-1.0, 1.0):
        parts.append(_rod((sx * 0.12 * w, yh, hb), (sx * 0.12 * w, yh, h - 0.02), 0.008, _METAL, sections=8))
        for sy in (-1.0, 1.0):
            cx, cy = sx * (w / 2 - 0.05), sy * (d / 2 - 0.04)
            parts.append(_rod((cx - ww / 2, cy, rw), (cx + ww / 2, cy, rw), rw, _BLACK, sections=12))
            parts.append(_box((cx - 0.02, cy - 0.02, rw), (cx + 0.02, cy + 0.02, 2 * rw + 0.01), _DARK))
    return parts, []


def _umbrella(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    tube = min(0.007, 0.08 * w)
    hook = 0.3 * w  # radius of the J handle, which overhangs towards +x
    rc = w - 2 * hook - tube  # folded canopy radius
    xs, asp = x0 + rc, (d / 2) / rc
    zc = h - hook - tube
    org = (xs, 0.0, 0.0)
    return [_frustum(0.0, 0.07 * h, 0.003, 0.006, _METAL, origin=org, sections=8),
            _frustum(0.06 * h, 0.55 * h, 0.008, rc, p, aspect=asp, origin=org, sections=8),
            _frustum(0.55 * h, 0.72 * h, rc, 0.012, p, aspect=asp, origin=org, sections=8),
            _frustum(0.7 * h, zc, 0.006, 0.006, _METAL, origin=org, sections=8),
            _torus((xs + hook, 0.0, zc), (hook, hook), tube, s, rot=_UPRIGHT, arc=(0.0, math.pi),
                   sections=10, tube_sections=6)], []


def _tennis_racket(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r, zc, hl = h / 2, h / 2, 0.5 * d
    yc, ra, rb = y1 - hl / 2, w / 2 - h / 2, hl / 2 - h / 2
    yt = yc - hl / 2 - 0.12 * d  # throat meets the handle
    parts = [_torus((0.0, yc, zc), (ra, rb), r, p, sections=20),
             _frustum(zc - 0.001, zc + 0.001, ra, ra, _WHITE, aspect=rb / ra, origin=(0.0, yc, 0.0)),
             _box((-0.016, y0, zc - 0.45 * h), (0.016, yt + 0.01, zc + 0.45 * h), s)]
    parts += [_rod((sx * 0.35 * ra, yc - 0.937 * rb, zc), (0.0, yt, zc), 0.8 * r, p, sections=8) for sx in (-1.0, 1.0)]
    return parts, []


def _skateboard(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    th, kick, tilt = 0.012, 0.13 * d, 0.3
    zd = h - th - kick * math.sin(tilt)  # underside of the flat deck; kicktails rise to the top
    yk = d / 2 - kick * math.cos(tilt)
    rw, ww = min(0.028, 0.3 * h), 0.032
    parts = [_box((x0, -yk, zd), (x1, yk, zd + th), p)]
    for sy in (-1.0, 1.0):
        center = (0.0, sy * (yk + kick / 2 * math.cos(tilt)), zd + th / 2 + kick / 2 * math.sin(tilt))
        parts.append(_obox(center, (w, kick, th), _rot("x", sy * tilt), p))
        ty = sy * 0.3 * d
        parts.append(_box((-0.15 * w, ty - 0.02, 0.6 * rw), (0.15 * w, ty + 0.02, zd), _METAL))
        parts.append(_rod((-0.4 * w, ty, rw), (0.4 * w, ty, rw), 0.004, _METAL, sections=8))
        parts += [_rod((sx * (0.45 * w - ww), ty, rw), (sx * 0.45 * w, ty, rw), rw, s, sections=12) for sx in (-1.0, 1.0)]
    return parts, []


# --- vehicles ----------------------------------------------------------------------------------


def _spoked_wheel(cy: float, r_out: float, tube: float, hub: float, spokes: int) -> list[Part]:
    """Wheel with its axle along x at (0, cy, r_out): tyre torus, hub and spokes."""
    zc, rim = r_out, r_out - 2 * tube
    parts = [_torus((0.0, cy, zc), (r_out - tube, r_out - tube), tube, _BLACK, rot=_ALONG_X),
             _rod((-hub, cy, zc), (hub, cy, zc), 0.12 * r_out, _METAL, sections=8)]
    for k in range(spokes):
        a = k * math.pi / spokes
        dy, dz = rim * math.cos(a), rim * math.sin(a)
        parts.append(_rod((0.0, cy - dy, zc - dz), (0.0, cy + dy, zc + dz), 0.004, _METAL, sections=4))
    return parts


def _bicycle(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rw = min(0.33 * h, 0.23 * d)
    yr, yf = y0 + rw, y1 - rw
    span = yf - yr
    rear, front = (0.0, yr, rw), (0.0, yf, rw)
    bb = (0.0, yr + 0.42 * span, 0.85 * rw)
    seat = (0.0, yr + 0.28 * span, 0.78 * h)
    head_top, head_bot = (0.0, yf - 0.2 * span, 0.78 * h), (0.0, yf - 0.16 * span, 0.62 * h)
    bar = (yf - 0.24 * span, h - 0.012)
    parts = [*_spoked_wheel(yr, rw, 0.018, 0.05, 4), *_spoked_wheel(yf, rw, 0.018, 0.05, 4)]
    for a, b in ((bb, seat), (seat, head_top), (bb, head_bot), (head_bot, head_top), (bb, rear), (seat, rear),
                 (head_bot, front)):
        parts.append(_rod(a, b, 0.017, p, sections=8))
    parts += [_rod(head_top, (0.0, bar[0], bar[1]), 0.014, _METAL, sections=8),
              _rod((x0, bar[0], bar[1]), (x1, bar[0], bar[1]), 0.012, _METAL, sections=8),
              _rod((x0, bar[0], bar[1]), (x0 + 0.1, bar[0], bar[1]), 0.015, _BLACK, sections=8),
              _rod((x1 - 0.1, bar[0], bar[1]), (x1, bar[0], bar[1]), 0.015, _BLACK, sections=8),
              _rod(seat, (0.0, seat[1] - 0.01, 0.86 * h), 0.012, _METAL, sections=8),
              _ellipsoid((0.0, seat[1], 0.88 * h), (0.07, 0.13, 0.025), s),
              _rod((-0.02, bb[1], bb[2]), (0.02, bb[1], bb[2]), 0.09, _METAL, sections=16),
              _box((-0.12, bb[1] - 0.1, bb[2] - 0.01), (-0.05, bb[1] - 0.06, bb[2] + 0.01), _DARK),
              _box((0.05, bb[1] + 0.06, bb[2] - 0.01), (0.12, bb[1] + 0.1, bb[2] + 0.01), _DARK)]
    return parts, []


def _motorcycle(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rw = min(0.32 * h, 0.19 * d)
    tube = 0.24 * rw
    yr, yf = y0 + rw, y1 - rw
    span = yf - yr
    fork_top = yf - 0.15 * span
    yh = yf - 0.2 * span
    parts = []
    for cy in (yr, yf):
        parts += [_torus((0.0, cy, rw), (rw - tube, rw - tube), tube, _BLACK, rot=_ALONG_X),
                  _rod((-0.7 * tube, cy, rw), (0.7 * tube, cy, rw), rw - 1.5 * tube, _METAL, sections=16)]
    parts += [_box((-0.18 * w, yr + 0.3 * span, 0.2 * h), (0.18 * w, yr + 0.65 * span, 0.5 * h), _DARK),
              _ellipsoid((0.0, yr + 0.62 * span, 0.66 * h), (0.16 * w, 0.2 * span, 0.1 * h), p),
              _box((-0.13 * w, yr + 0.15 * span, 0.58 * h), (0.13 * w, yr + 0.48 * span, 0.64 * h), _BLACK),
              _box((-0.12 * w, yr - 0.1 * span, 0.5 * h), (0.12 * w, yr + 0.2 * span, 0.6 * h), p),
              _ellipsoid((0.0, fork_top + 0.02, 0.72 * h), (0.08, 0.05, 0.07), _WARM_LIGHT),
              _rod((x0, yh, h - 0.015), (x1, yh, h - 0.015), 0.015, _METAL, sections=8),
              _rod((0.2 * w, yr + 0.4 * span, 0.25 * h), (0.2 * w, yr - 0.05 * span, 0.35 * h), 0.04, _METAL, sections=8)]
    for sx in (-1.0, 1.0):
        parts += [_rod((sx * 0.1 * w, yr + 0.3 * span, 0.3 * h), (sx * 0.1 * w, yr, rw), 0.025, _METAL, sections=8),
                  _rod((sx * 0.1 * w, yf, rw), (sx * 0.1 * w, fork_top, 0.75 * h), 0.025, _METAL, sections=8),
                  _rod((sx * 0.1 * w, fork_top, 0.75 * h), (sx * 0.1 * w, yh, h - 0.015), 0.02, _METAL, sections=8),
                  _rod((sx * (w / 2 - 0.12), yh, h - 0.015), (sx * w / 2, yh, h - 0.015), 0.02, _BLACK, sections=8)]
    return parts, []


def _car(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rw, ww = min(0.23 * h, 0.08 * d), min(0.2, 0.12 * w)
    zb, zs = 0.45 * rw, 0.5 * h  # body underside, shoulder line
    cx0, cx1, cy0, cy1 = x0 + 0.12 * w, x1 - 0.12 * w, -0.32 * d, 0.12 * d  # cabin, set back from the +y front
    gz0, gz1 = zs + 0.06 * h, h - 0.05 * h
    parts = [_box((x0 + 0.04, y0 + 0.05, zb), (x1 - 0.04, y1 - 0.05, zs), p),
             _box((cx0, cy0, zs), (cx1, cy1, h), p),
             _box((x0 + 0.08, y1 - 0.05, zb), (x1 - 0.08, y1, 0.3 * h), s),
             _box((x0 + 0.08, y0, zb), (x1 - 0.08, y0 + 0.05, 0.3 * h), s),
             _box((cx0 + 0.04, cy1, gz0), (cx1 - 0.04, cy1 + 0.012, gz1), _GLASS),
             _box((cx0 + 0.04, cy0 - 0.012, gz0), (cx1 - 0.04, cy0, gz1), _GLASS),
             _box((cx0 - 0.012, cy0 + 0.1, gz0), (cx0, cy1 - 0.1, gz1), _GLASS),
             _box((cx1, cy0 + 0.1, gz0), (cx1 + 0.012, cy1 - 0.1, gz1), _GLASS)]
    for sx in (-1.0, 1.0):
        a, b = sorted((sx * (w / 2 - 0.1), sx * (w / 2 - 0.35)))
        parts.append(_box((a, y1 - 0.06, 0.33 * h), (b, y1 - 0.045, 0.4 * h), _WARM_LIGHT))
        parts.append(_box((a, y0 + 0.045, 0.33 * h), (b, y0 + 0.06, 0.4 * h), _RED))
        for cy in (y0 + 0.19 * d, y1 - 0.19 * d):
            xa, xb = sorted((sx * (w / 2 - ww), sx * (w / 2 - 0.01)))
            parts.append(_rod((xa, cy, rw), (xb, cy, rw), rw, _BLACK, sections=16))
            hx = sorted((sx * (w / 2 - 0.01), sx * w / 2))
            parts.append(_rod((hx[0], cy, rw), (hx[1], cy, rw), 0.6 * rw, _METAL, sections=12))
    return parts, []


def _picture(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A framed picture hung on a wall: frame of colour `s`, a canvas of `p` with two blocks of paint."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    b = min(0.04, 0.12 * min(w, h))  # frame width
    yc = y0 + 0.6 * d  # the canvas lies behind the frame's front face
    parts = [_box((x0, y0, 0.0), (x1, y1, b), s), _box((x0, y0, h - b), (x1, y1, h), s),
             _box((x0, y0, b), (x0 + b, y1, h - b), s), _box((x1 - b, y0, b), (x1, y1, h - b), s),
             _box((x0 + b, y0, b), (x1 - b, yc, h - b), p)]
    iw, ih = w - 2 * b, h - 2 * b
    for fx0, fz0, fx1, fz1, f in ((0.1, 0.15, 0.55, 0.6, -0.35), (0.45, 0.45, 0.9, 0.85, 0.3)):
        parts.append(_box((x0 + b + fx0 * iw, yc, b + fz0 * ih), (x0 + b + fx1 * iw, yc + 0.002, b + fz1 * ih),
                          _tint(p, f)))
    return parts, []


def _mirror(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A wall mirror: a frame of colour `s` round a pale glass plate (drawn matte: no reflections)."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    b = min(0.03, 0.08 * min(w, h))
    yc = y0 + 0.7 * d
    return [_box((x0, y0, 0.0), (x1, y1, b), s), _box((x0, y0, h - b), (x1, y1, h), s),
            _box((x0, y0, b), (x0 + b, y1, h - b), s), _box((x1 - b, y0, b), (x1, y1, h - b), s),
            _box((x0 + b, y0, b), (x1 - b, yc, h - b), _tint(p, 0.1))], []


def _towel(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A towel folded over a rail on the wall: the rail (colour `s`) across the top, the cloth hanging below."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r = 0.012
    parts = [_box((x0, y0, h - 0.05), (x0 + 0.02, y0 + 0.05, h - 0.02), s),
             _box((x1 - 0.02, y0, h - 0.05), (x1, y0 + 0.05, h - 0.02), s),
             _box((x0, y0 + 0.05 - r, h - 2 * r), (x1, y0 + 0.05 + r, h), s)]
    cx0, cx1 = x0 + 0.06 * w, x1 - 0.06 * w
    parts += [_box((cx0, y0 + 0.02, 0.0), (cx1, y0 + 0.038, h - 2 * r), p),
              _box((cx0, y0 + 0.062, 0.12 * h), (cx1, y1, h - 2 * r), _tint(p, -0.08))]
    return parts, []


# --- halls, bathrooms and bare walls ------------------------------------------------------------


def _radiator(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A panel radiator on two wall brackets: vertical ribs in front of the panel, a valve at one end."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    yp = y0 + 0.35 * d  # the panel's back; brackets fill the gap to the wall
    parts = [_box((x0 + 0.1 * w, y0, 0.3 * h), (x0 + 0.1 * w + 0.03, yp, 0.7 * h), s),
             _box((x1 - 0.1 * w - 0.03, y0, 0.3 * h), (x1 - 0.1 * w, yp, 0.7 * h), s),
             _box((x0 + 0.04, yp, 0.0), (x1 - 0.04, yp + 0.3 * d, h), p),
             _box((x0, yp + 0.05 * d, 0.02 * h), (x0 + 0.04, yp + 0.25 * d, 0.15 * h), _METAL),  # valve
             _box((x1 - 0.04, yp + 0.05 * d, 0.85 * h), (x1, yp + 0.25 * d, 0.98 * h), _METAL)]  # bleed screw
    n = max(3, int((w - 0.08) / 0.05))
    pitch = (w - 0.08) / n
    ribs = [x0 + 0.04 + (k + 0.3) * pitch for k in range(n)]
    parts += [_box((x, yp + 0.3 * d, 0.04 * h), (x + 0.4 * pitch, y1, 0.96 * h), _tint(p, -0.06)) for x in ribs]
    return parts, []


def _coat_rack(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A hook rail on the wall (colour `s`) with coats of `p` and its shades hanging from it."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rail = 0.08
    parts = [_box((x0, y0, h - rail), (x1, y0 + 0.025, h), s)]
    n = max(2, min(4, int(w / 0.25)))
    pitch = w / n
    for k in range(n):
        cx = x0 + (k + 0.5) * pitch
        parts.append(_box((cx - 0.01, y0 + 0.025, h - 0.6 * rail), (cx + 0.01, y0 + 0.08, h - 0.4 * rail), _METAL))
        cw = min(0.9 * pitch, 0.45)
        length = (0.55 + 0.35 * ((k * 7) % 3) / 2) * (h - rail)  # coats of three lengths, in a fixed pattern
        colour = _tint(p, (-0.3, 0.0, 0.25, -0.15)[k % 4])
        parts += [_box((cx - cw / 2, y0 + 0.03, h - rail - length), (cx + cw / 2, y1, h - 0.7 * rail), colour),
                  _box((cx - 0.35 * cw, y0 + 0.05, h - 0.7 * rail), (cx + 0.35 * cw, y1 - 0.05 * d, h - 0.45 * rail),
                       _tint(colour, -0.2))]  # collar over the hook
    return parts, []


def _shoe_rack(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A low rack of two slatted shelves, pairs of shoes on each (their colours fixed per slot)."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    post, bt = 0.025, 0.015
    parts = _legs(x0, y0, x1, y1, h, post, p)
    levels = (0.08 * h, 0.55 * h)
    parts += [_box((x0 + post, y0, z - bt), (x1 - post, y1, z), p) for z in levels]
    parts.append(_box((x0, y0, h - bt), (x1, y1, h), p))
    shoes = (_BLACK, _BROWN, (150, 40, 40), _WHITE, (40, 60, 120))
    pair = 0.22
    n = max(1, int((w - 2 * post) / pair))
    for lv, z in enumerate(levels):
        top = min(0.12, (levels[1] - bt - levels[0]) * 0.8) if lv == 0 else min(0.12, (h - bt - z) * 0.8)
        for k in range(n):
            cx = x0 + post + (k + 0.5) * (w - 2 * post) / n
            c = shoes[(k + 2 * lv) % len(shoes)]
            for sx in (-0.05, 0.05):
                parts.append(_box((cx + sx - 0.04, y0 + 0.12 * d, z), (cx + sx + 0.04, y1 - 0.05 * d, z + top), c))
    return parts, [_top(h, x0, y0, x1, y1)]


def _console_table(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A narrow hall table on slim legs with a drawer under its top and a low shelf."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    parts = [_box((x0, y0, h - 0.03), (x1, y1, h), p), *_legs(x0 + 0.02, y0 + 0.02, x1 - 0.02, y1 - 0.02, h - 0.03,
                                                              0.035, p),
             _box((x0 + 0.06, y0 + 0.02, h - 0.14), (x1 - 0.06, y1 - 0.02, h - 0.03), _tint(p, 0.08)),
             _box((-0.04, y1 - 0.02, h - 0.095), (0.04, y1 - 0.005, h - 0.08), s),
             _box((x0 + 0.055, y0 + 0.02, 0.15 * h), (x1 - 0.055, y1 - 0.02, 0.15 * h + 0.02), p)]
    return parts, [_top(h, x0, y0, x1, y1)]


def _keys(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A bunch of keys lying flat: a ring, two keys of metal and a fob of colour `p`."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r = 0.2 * w
    return [_torus((x0 + r + 0.002, 0.0, h / 2), (r, r), min(0.002, h / 2), _METAL, sections=10, tube_sections=4),
            _box((x0 + 2 * r, -0.25 * d, 0.0), (x1 - 0.25 * w, -0.05 * d, 0.6 * h), _METAL),
            _box((x0 + 2 * r, 0.1 * d, 0.0), (x1, 0.3 * d, 0.6 * h), (196, 164, 80)),
            _box((x0, y0, 0.0), (x0 + 1.6 * r, y0 + 0.3 * d, h), p)], []


def _waste_bin(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A round pedal bin: a tapered body of colour `p`, a lid and a pedal of `s`."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r, asp = w / 2, d / w
    return [_frustum(0.0, 0.92 * h, 0.85 * r, r, p, aspect=asp),
            _frustum(0.92 * h, h, r, 0.9 * r, s, aspect=asp),
            _box((-0.04, 0.9 * y1, 0.0), (0.04, y1, 0.03), s)], []


def _laundry_basket(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A woven basket with clothes heaped in it: an open wall of `p`, rim bands, cloth showing at the top."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r, asp = w / 2, d / w
    t = 0.012
    parts = [_shell(0.0, 0.9 * h, (0.9 * r, r), (0.9 * r - t, r - t), p, aspect=asp),
             _frustum(0.0, 0.02, 0.9 * r - t, 0.9 * r - t, p, aspect=asp),
             _shell(0.9 * h, h, (r, r), (r - t, r - t), _tint(p, -0.25), aspect=asp),
             _ellipsoid((-0.2 * w, 0.0, 0.8 * h), (0.3 * w, 0.3 * d, 0.12 * h), s),
             _ellipsoid((0.2 * w, 0.05 * d, 0.78 * h), (0.25 * w, 0.3 * d, 0.1 * h), _tint(s, 0.4))]
    return parts, []


def _bath_mat(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A flat mat on the floor with a border of a darker shade."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    b = 0.06 * min(w, d)
    return [_box((x0, y0, 0.0), (x1, y1, 0.8 * h), _tint(p, -0.2)),
            _box((x0 + b, y0 + b, 0.8 * h), (x1 - b, y1 - b, h), p)], []


def _toilet_paper(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A roll of paper on a wall holder: a back plate and arm of colour `s`, the roll along x."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    rr = min(0.5 * h, 0.5 * (d - 0.015))
    zc = h - rr
    return [_box((x0, y0, zc - 0.02), (x0 + 0.03, y0 + 0.015, zc + 0.02), s),
            _box((x0 + 0.03, y0, zc - 0.006), (x1, y0 + 0.015, zc + 0.006), s),
            _rod((x0 + 0.035, y1 - rr, zc), (x1, y1 - rr, zc), rr, p, sections=16),
            _box((x0 + 0.035, y1 - 0.004, 0.0), (x1 - 0.01, y1, zc), p)], []


def _umbrella_stand(e: NDArray, p: RGB, s: RGB, state: str | None) -> Built:
    """A tall open pot of colour `p` with two closed umbrellas (one of `s`) standing in it."""
    w, d, h, x0, x1, y0, y1 = _frame(e)
    r, asp = w / 2, d / w
    pot = 0.55 * h
    t = 0.008
    parts = [_shell(0.0, pot, (0.9 * r, r), (0.9 * r - t, r - t), p, aspect=asp),
             _frustum(0.0, 0.02, 0.9 * r - t, 0.9 * r - t, p, aspect=asp)]
    for cx, colour in ((-0.35 * r, s), (0.35 * r, _BLACK)):
        parts += [_frustum(0.02, 0.8 * h, 0.01, 0.25 * r, colour, origin=(cx, 0.0, 0.0), sections=8),
                  _rod((cx, 0.0, 0.8 * h), (cx, 0.0, h), 0.008, _METAL, sections=8)]
    return parts, []


# --- registry ----------------------------------------------------------------------------------

BUILDERS: dict[str, Builder] = {
    "bed": _bed, "chair": _chair, "couch": _couch, "dining table": _dining_table, "toilet": _toilet,
    "sink": _sink, "tv": _tv, "laptop": _laptop, "mouse": _mouse, "remote": _remote, "keyboard": _keyboard,
    "cell phone": _cell_phone, "microwave": _microwave, "oven": _oven, "toaster": _toaster,
    "refrigerator": _refrigerator, "potted plant": _potted_plant, "book": _book, "clock": _clock,
    "vase": _vase, "scissors": _scissors, "teddy bear": _teddy_bear, "hair drier": _hair_drier,
    "toothbrush": _toothbrush, "bowl": _bowl, "cup": _cup, "bottle": _bottle, "wine glass": _wine_glass,
    "banana": _banana, "apple": _apple, "orange": _orange, "cake": _cake, "backpack": _backpack,
    "umbrella": _umbrella, "handbag": _handbag, "suitcase": _suitcase, "sports ball": _sports_ball,
    "tennis racket": _tennis_racket, "skateboard": _skateboard, "bicycle": _bicycle,
    "motorcycle": _motorcycle, "car": _car, "bench": _bench, "baseball bat": _baseball_bat, "desk": _desk,
    "bookshelf": _bookshelf, "shelf": _shelf, "cabinet": _cabinet, "counter": _counter,
    "nightstand": _nightstand, "wardrobe": _wardrobe, "tv stand": _tv_stand, "coffee table": _coffee_table,
    "washing machine": _washing_machine, "bathtub": _bathtub, "treadmill": _treadmill, "box": _box_category,
    "picture": _picture, "mirror": _mirror, "towel": _towel, "radiator": _radiator, "coat rack": _coat_rack,
    "shoe rack": _shoe_rack, "console table": _console_table, "keys": _keys, "waste bin": _waste_bin,
    "laundry basket": _laundry_basket, "bath mat": _bath_mat, "toilet paper": _toilet_paper,
    "umbrella stand": _umbrella_stand,
}
CATEGORIES: tuple[str, ...] = tuple(sorted(BUILDERS))

# Appearance states a category accepts besides None (the object catalog draws from these); all other
# categories accept only None.  "closed" umbrellas and "parked" cars look like None.
_ON_OFF, _OPEN_CLOSED, _FILL = ("on", "off"), ("closed", "open"), ("empty", "full")
_STATES: dict[str, tuple[str, ...]] = {
    "tv": _ON_OFF, "microwave": _ON_OFF, "oven": _ON_OFF, "toaster": _ON_OFF, "washing machine": _ON_OFF,
    "treadmill": _ON_OFF, "hair drier": _ON_OFF, "laptop": _OPEN_CLOSED, "book": _OPEN_CLOSED,
    "backpack": _OPEN_CLOSED, "handbag": _OPEN_CLOSED, "suitcase": _OPEN_CLOSED, "cabinet": _OPEN_CLOSED,
    "wardrobe": _OPEN_CLOSED, "bowl": _FILL, "cup": _FILL, "wine glass": _FILL, "bottle": _FILL,
    "toilet": ("lid closed", "lid open"), "sink": ("tap off", "tap on"), "cell phone": ("locked", "ringing"),
    "banana": ("ripe", "unripe"), "cake": ("whole", "sliced"), "umbrella": ("closed",), "car": ("parked",),
    "bathtub": _FILL, "box": _OPEN_CLOSED,
}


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


def build_object(category: str, extents: ArrayLike, primary: ArrayLike, secondary: ArrayLike,
                 state: str | None = None) -> ObjectModel:
    """Build the mesh and support surfaces of one object.

    Parameters
    ----------
    category : str
        One of :data:`CATEGORIES`.
    extents : array_like, shape (3,)
        Full lengths of the bounding box (width x, depth y, height z), metres, all > 0.
    primary : array_like, shape (3,)
        RGB (0-255) of the main body / upholstery / paint.
    secondary : array_like, shape (3,)
        RGB (0-255) of legs / frame / trim.
    state : str or None
        Appearance state, one of the category's states in ``_STATES`` (e.g. "on"/"off" for a tv,
        "empty"/"full" for a cup); categories without states accept only None.  It never changes the
        extents.  A laptop's open/closed form follows its extents (closed when h < 0.05 m); an "open"
        box offers an "in" surface on its floor instead of its lid.

    Returns
    -------
    ObjectModel
        ``mesh`` with vertex colours (n, 4) uint8 and bounds exactly ``[-e/2, +e/2]`` in the object
        frame (front towards +y), and ``surfaces`` in the same frame.

    Raises
    ------
    ValueError
        For an unknown category (with a suggestion), an invalid state, or malformed extents/colours.
    """
    builder = BUILDERS.get(category)
    if builder is None:
        raise ValueError(f"unknown object category {category!r}; known: {', '.join(CATEGORIES)}."
                         f"{did_you_mean(category, CATEGORIES)}")
    if state is not None and state not in _STATES.get(category, ()):
        raise ValueError(f"invalid state {state!r} for {category!r}; allowed: {_STATES.get(category, ())} or None")
    e = np.asarray(extents, dtype=float)
    if e.shape != (3,) or not np.all(np.isfinite(e)) or np.any(e <= 0):
        raise ValueError(f"extents must be 3 positive finite lengths, got {extents!r}")
    colours = []
    for name, c in (("primary", primary), ("secondary", secondary)):
        a = np.asarray(c)
        if a.shape != (3,) or np.any(a < 0) or np.any(a > 255):
            raise ValueError(f"{name} must be an RGB triple in 0..255, got {c!r}")
        colours.append(tuple(int(v) for v in a))
    parts, surfaces = builder(e, colours[0], colours[1], state)
    return _assemble(parts, surfaces, e)
