"""The corridor between the bands: where its strip ends, and the hall it takes beside the stairs.

The corridor may stop short of either end of the floor: beyond its end the rooms of one band take
the strip's depth (a room across the end of the hall) and the other band's rooms there open off
them or their neighbours. Rooms never stretch past `OVERSIZE` times their type's largest area: the
rest of a band becomes a hall of the corridor beside the staircase.
"""

from __future__ import annotations

import numpy as np

from scenes.floorplan.bands import _slot_cap, _slot_min_width, _slot_target, _Slot
from scenes.floorplan.geometry import _EPS, Rect
from scenes.floorplan.plan import OVERSIZE, RoomPlan
from scenes.room_types import room_type
from scenes.spec import ApartmentSpec

# Probability that the corridor stops short of an end of the floor, the narrowest corridor left,
# and the longest side over the shortest of a room that grows across the strip beyond its end.
_CUT_P = 0.8
_CUT_KEEP = 2.4
_CUT_ASPECT = 1.7


def _corridor_strip(rooms: list[RoomPlan], band_y: list[tuple[float, float]], west: float, east: float,
                    cw: float, rng: np.random.Generator) -> Rect:
    """The corridor's strip between the bands; at either end it may stop early (`_CUT_P`), and the
    rooms of one band beyond its end take the strip's depth: they span both bands' wall lines, and
    the rooms of the other band beyond it open off them or off their neighbours, not onto the corridor.

    Only big rooms that stay square-ish (`_CUT_ASPECT`) grow so; the staircase, carved corners,
    stacks and the corridor's own legs never lie beyond an end. Returns the strip."""
    y0, y1 = band_y[0][1], band_y[1][0]
    ends = [west, round(east, 6)]
    for east in (False, True):
        if rng.random() >= _CUT_P:
            continue
        grow: list[tuple[int, int, Rect]] = []
        options = []
        for b in (0, 1):
            front = sorted(((i, k, c) for i, r in enumerate(rooms) for k, c in enumerate(r.cells)
                            if abs((c.y1 if b == 0 else c.y0) - (y0 if b == 0 else y1)) < _EPS),
                           key=lambda e: -e[2].x1 if east else e[2].x0)
            run: list[tuple[int, int, Rect]] = []
            end = ends[1] if east else ends[0]
            for i, k, c in front:
                if abs((c.x1 if east else c.x0) - end) > _EPS or not _may_span(rooms[i], c, cw):
                    break
                run.append((i, k, c))
                end = c.x0 if east else c.x1
                if _clear_beyond(rooms, end, east, b) and (end - ends[0] if east else ends[1] - end) >= _CUT_KEEP:
                    options.append((b, list(run), end))
        if not options:
            continue
        b, grow, end = options[int(rng.integers(len(options)))]
        for i, k, c in grow:
            rooms[i].cells[k] = Rect(c.x0, c.y0, c.x1, y1) if b == 0 else Rect(c.x0, y0, c.x1, c.y1)
        ends[1 if east else 0] = end
    return Rect(ends[0], y0, ends[1], y1)


def _may_span(r: RoomPlan, front: Rect, cw: float) -> bool:
    """Whether room `r` may take the corridor's strip over its cell `front`: it grows neither past
    `_CUT_ASPECT` nor past `OVERSIZE` times its type's largest area (on the wall centre lines)."""
    if r.host is not None or r.type in ("staircase", "corridor"):
        return False
    bb = r.bbox
    w, h = bb.w, bb.h + cw
    most = OVERSIZE * room_type(r.type).area[1] * (1.25 if r.secondary is not None else 1.0)
    return max(w, h) / min(w, h) <= _CUT_ASPECT and sum(c.area for c in r.cells) + front.w * cw <= most


def _clear_beyond(rooms: list[RoomPlan], end: float, east: bool, band: int) -> bool:
    """No corridor leg lies beyond a corridor end at x = `end`, nor the staircase unless the north
    band's rooms take the strip (the stairs then rise from the room in front of them)."""
    fixed = ("corridor",) if band == 1 else ("staircase", "corridor")
    return not any((c.x1 > end + _EPS if east else c.x0 < end - _EPS)
                   for r in rooms if r.type in fixed for c in r.cells)


def _hall(f, band: list[_Slot], free: list[_Slot], widths: list[float], depth: float, spec: ApartmentSpec,
          cw: float, door_need: float, rng: np.random.Generator) -> tuple[list[_Slot], list[float]]:
    """Rooms that would stretch past `OVERSIZE` times their type's largest area leave the rest of
    the band to the corridor: a hall beside the staircase (or at an end of the band).

    A floor with few rooms under a footprint its neighbours need would otherwise hold an 11 m
    bedroom. Returns the band's slots and the widths of its non-stair slots, in order."""
    t = spec.wall_thickness
    caps = []
    for s in free:  # never below what the slot asks for unstretched (its minimum, no strip)
        want = max(_slot_target(f, s, depth, t, cw), _slot_min_width(f, s, depth, spec, door_need, cw))
        caps.append(np.inf if s.kind == "leg" else max(_slot_cap(f, s, depth, t), want))
    over = sum(max(0.0, w - c) for w, c in zip(widths, caps))
    if over <= 1e-9:
        return band, widths
    w = [min(wi, c) for wi, c in zip(widths, caps)]
    legs = [k for k, s in enumerate(free) if s.kind == "leg"]
    if legs:  # the corridor's leg takes it all
        w[legs[0]] += over
        return band, w
    head = [c - wi for wi, c in zip(w, caps)]  # what rooms still under their cap may take
    give = min(over, sum(head))
    if give > 0:
        w = [wi + give * hd / sum(head) for wi, hd in zip(w, head)]
    hall = over - give
    if hall <= 1e-9:
        return band, w
    if hall < max(cw, door_need + 0.05):  # too little for a hall: every room takes a share
        return band, [wi + hall * wi / sum(w) for wi in w]
    ci = next(i for i, (n, _) in enumerate(f) if n == "corridor")
    leg = _Slot("leg", [ci], 0.0)
    stair = [k for k, s in enumerate(band) if s.kind == "stair"]
    if stair:
        at = stair[0] + 1 if stair[0] == 0 else stair[0]
    else:
        at = 0 if rng.random() < 0.5 else len(band)
    band = band[:at] + [leg] + band[at:]
    k = sum(1 for s in band[:at] if s.kind != "stair")
    return band, w[:k] + [hall] + w[k:]
