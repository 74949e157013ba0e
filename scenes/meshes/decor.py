"""Decor and household things: what hangs on walls, and what halls and bathrooms hold."""

from __future__ import annotations

from numpy.typing import NDArray

from scenes.meshes.primitives import (_BLACK, _BROWN, _METAL, RGB, _WHITE, Built, _box, _ellipsoid, _frame, _frustum,
                                      _legs, _rod, _shell, _tint, _top, _torus)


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
