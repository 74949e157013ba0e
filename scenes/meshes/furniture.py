"""Furniture and bathroom fixtures: beds, seats, tables, storage, toilet, sink and bathtub."""

from __future__ import annotations

from numpy.typing import NDArray

from scenes.meshes.primitives import (_ALONG_Y, _DARK, _INF, _METAL, RGB, _WHITE, Built, Surface, _box, _doors,
                                      _ellipsoid, _frame, _frustum, _legs, _rod, _shell, _tint, _top)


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
