"""Appliances and electronics: washing machine, kitchen appliances, TV, treadmill, laptop and its kin."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from scenes.meshes.primitives import (_ALONG_Y, _BLACK, _DARK, _GLOW, _METAL, _RED, RGB, _SCREEN_OFF, _SCREEN_ON,
                                      _WARM_LIGHT, Built, Part, _box, _ellipsoid, _frame, _frustum, _legs, _obox, _rod,
                                      _shell, _tint, _top)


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
