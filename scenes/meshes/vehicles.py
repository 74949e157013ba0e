"""Vehicles: bicycle, motorcycle and car, their fronts towards +y."""

from __future__ import annotations

import math

from numpy.typing import NDArray

from scenes.meshes.primitives import (_ALONG_X, _BLACK, _DARK, _GLASS, _METAL, _RED, RGB, _WARM_LIGHT, Built, Part,
                                      _box, _ellipsoid, _frame, _rod, _torus)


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
