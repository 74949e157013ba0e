"""Small things: clocks, books, toiletries, tableware and food, plants, toys, bags and sports gear."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from scenes.meshes.primitives import (_ALONG_Y, _BLACK, _BROWN, _CREAM, _DARK, _DEEP_GREEN, _GLASS, _GLOW, _GREEN,
                                      _METAL, _ORANGE, _RED, RGB, _SOIL, _UPRIGHT, _WHITE, _YELLOW, Built, Part, _box,
                                      _ellipsoid, _frame, _frustum, _obox, _rod, _rot, _rounded_box, _shell, _tint,
                                      _torus)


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
