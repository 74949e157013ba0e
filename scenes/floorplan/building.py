"""The building's layout: every floor's bands filled with cells, the corridor, stairs, doors and windows.

The ground floor's footprint holds the floors above it, each with its staircase at the same place
(the west or the east end of the south band), so its flights line up. A one-band flat of one floor
steps its rooms' depths instead.
"""

from __future__ import annotations

import numpy as np

from scenes.errors import FloorplanError, SpecError
from scenes.floorplan.bands import (_allocate, _band_depths, _band_lengths, _bands, _fill, _floor_spans,
                                    _slot_min_depth, _slot_min_width, _slot_target, _slots, _spare, _target_area,
                                    _Slot)
from scenes.floorplan.corridor import _corridor_strip, _hall
from scenes.floorplan.doors import _doors, _entrance
from scenes.floorplan.geometry import Rect
from scenes.floorplan.plan import (DOOR_MARGIN, STAIR_HOLE, STAIR_RUN, STAIR_WIDTH, FloorLayout, Layout, RoomPlan,
                                   StairPlan)
from scenes.floorplan.windows import _windows
from scenes.room_types import SMALL_TYPES, room_type
from scenes.spec import ApartmentSpec


def layout(spec: ApartmentSpec, program: list[list[tuple[str, str | None]]], rng: np.random.Generator) -> Layout:
    """Lay out a sampled program; raises `SpecError` on ``footprint`` when it cannot fit."""
    t = spec.wall_thickness
    multi = len(program) > 1
    corridor = any(name == "corridor" for f in program for name, _ in f)
    areas = [[_target_area(room_type(n), s is not None, rng) for n, s in f] for f in program]
    cw = round(float(rng.uniform(1.25, 1.5)) + t, 6) if corridor else 0.0
    two_bands = corridor or max(len(f) for f in program) > 3
    door_need = spec.door_width + t + 2 * (DOOR_MARGIN + 0.05) + 1e-3
    stair_east = bool(rng.random() < 0.5)
    north_share = 0.5 if rng.random() < 0.35 else float(rng.uniform(0.22, 0.38))
    stepped = not two_bands and not multi and spec.footprint is None

    slots = [_slots(f, a, corridor, door_need, t, rng) for f, a in zip(program, areas)]
    bands = [_bands(f, s, two_bands, north_share, stair_east, rng) for f, s in zip(program, slots)]
    nb = 2 if two_bands else 1
    depths, width = _band_depths(spec, program, bands, nb, cw, rng)
    if stepped:
        return _stepped(spec, program, bands[0][0], areas[0], t, rng)
    stair_w, width, lengths = _band_lengths(spec, program, bands, depths, width, cw, door_need)
    if nb == 2:
        # A floor whose rooms fill the bands unevenly (one huge room where another floor needed the
        # length) is split again in proportion to the bands' areas, where its rooms still fit.
        cap = lengths[1] * depths[1] / (lengths[0] * depths[0] + lengths[1] * depths[1])
        for fi, (f, fs) in enumerate(zip(program, slots)):
            alt = _bands(f, fs, True, cap, stair_east, rng)
            spare = [_spare(f, fb, lengths, depths, stair_w, spec, door_need, cw) for fb in (bands[fi], alt)]
            if spare[1] is not None and (spare[0] is None or spare[1] < spare[0] - 1e-9):
                bands[fi] = alt
    offsets = [0.0] * nb
    if nb == 2 and lengths[1] < width:
        spare = width - lengths[1]
        # The notch lies away from the staircase, whose landing stays on the corridor or a room.
        middle = corridor and rng.random() < 0.4
        offsets[1] = round(spare / 2, 3) if middle else (round(spare, 3) if stair_east else 0.0)
    depth = round(depths[0] + cw + depths[1], 6) if nb == 2 else depths[0]
    spans = _floor_spans(program, bands, depths, float(width), [(o, ln) for o, ln in zip(offsets, lengths)],
                         stair_w, stair_east, spec, door_need, cw) if spec.footprint is None and multi else \
        [[(o, ln) for o, ln in zip(offsets, lengths)]] * len(program)

    out = Layout(width=float(width), depth=float(depth), corridor=corridor)
    band_y = [(0.0, depths[0])] if nb == 1 else [(0.0, depths[0]), (depths[0] + cw, depth)]
    for fi, (f, fb) in enumerate(zip(program, bands)):
        rooms = [RoomPlan(n, s, []) for n, s in f]
        for b in range(nb):
            _fill_band(rooms, f, fi, fb[b], b, band_y[b], spans[fi][b], depths[b], stair_w, spec, cw, door_need,
                       corridor, rng)
        floor = FloorLayout(fi, fi * (spec.floor_height + spec.slab_thickness), rooms, [])
        floor.stair = _stairs(floor, fi, len(program), t)
        if corridor:
            _finish_corridor_floor(floor, f, band_y, spans[fi][0], cw, spec, door_need, rng)
        else:
            _finish(floor, spec, door_need, rng)
        out.floors.append(floor)
    return out


def _fill_band(rooms: list[RoomPlan], f, fi: int, band: list[_Slot], b: int, ys: tuple[float, float],
               span: tuple[float, float], depth: float, stair_w: float, spec: ApartmentSpec, cw: float,
               door_need: float, corridor: bool, rng: np.random.Generator) -> None:
    """Give the rooms of band `b` of floor `fi` (its slots from west to east) their cells over `span` (x0, length)."""
    t = spec.wall_thickness
    (y0, y1), (x0, length) = ys, span
    free = [s for s in band if s.kind != "stair"]
    widths = _allocate(
        [_slot_target(f, s, depth, t, cw) for s in free],
        [_slot_min_width(f, s, depth, spec, door_need, cw) for s in free],
        [0.15 if s.kind in ("stack", "leg") or f[s.rooms[0]][0] in SMALL_TYPES else 1.0 for s in free],
        length - (stair_w if len(free) < len(band) else 0.0))
    if widths is None:
        raise SpecError("footprint", spec.footprint, f"floor {fi} cannot fit its rooms "
                        f"{[f[s.rooms[0]][0] for s in band]} in {length:.2f} m")
    if corridor:
        band, widths = _hall(f, band, free, widths, depth, spec, cw, door_need, rng)
    it = iter(widths)
    edges = [x0]
    for s in band:
        edges.append(round(edges[-1] + (stair_w if s.kind == "stair" else next(it)), 6))
    edges[-1] = round(x0 + length, 6)
    if band and band[-1].kind == "stair":  # the same x on every floor, bit for bit
        edges[-2] = round(x0 + length - stair_w, 6)
    for s, xa, xb in zip(band, edges, edges[1:]):
        _fill(rooms, f, s, Rect(xa, y0, xb, y1), b == 0, t, door_need)


def _finish_corridor_floor(floor: FloorLayout, f, band_y: list[tuple[float, float]], span: tuple[float, float],
                           cw: float, spec: ApartmentSpec, door_need: float, rng: np.random.Generator) -> None:
    """Lay the corridor's strip over the south band's `span` (perhaps stopping short of its ends), then doors."""
    rooms = floor.rooms
    ci = next(i for i, (n, _) in enumerate(f) if n == "corridor")
    uncut = [list(r.cells) for r in rooms]
    x0, length = span
    rooms[ci].cells.insert(0, _corridor_strip(rooms, band_y, x0, x0 + length, cw, rng))
    try:
        _finish(floor, spec, door_need, rng)
    except FloorplanError:
        # A room beyond the corridor's end found no neighbour with room for a door: the corridor
        # runs the floor's whole length, as it always can.
        for r, cells in zip(rooms, uncut):
            r.cells = cells
        rooms[ci].cells.insert(0, Rect(x0, band_y[0][1], round(x0 + length, 6), band_y[1][0]))
        _finish(floor, spec, door_need, rng)


def _stepped(spec: ApartmentSpec, program, band: list[_Slot], areas: list[float], t: float,
             rng: np.random.Generator) -> Layout:
    """A one-floor, one-band flat whose rooms each take their own depth: a stepped footprint."""
    f = program[0]
    door_need = spec.door_width + t + 2 * (DOOR_MARGIN + 0.05) + 1e-3
    rooms = [RoomPlan(n, s, []) for n, s in f]
    x = 0.0
    for s in band:
        need = _slot_min_depth(f, s, t)
        d = max(need, min(5.2, float(np.sqrt(s.area) * rng.uniform(0.95, 1.3))), 2.6)
        w = max(_slot_target(f, s, d, t, 0.0), _slot_min_width(f, s, d, spec, door_need, 0.0))
        _fill(rooms, f, s, Rect(x, 0.0, round(x + w, 3), round(d, 3)), True, t, door_need)
        x = round(x + w, 3)
    floor = FloorLayout(0, 0.0, rooms, [])
    _finish(floor, spec, door_need, rng)
    bb = [c for _, c in floor.cells]
    return Layout(width=max(c.x1 for c in bb), depth=max(c.y1 for c in bb), corridor=False, floors=[floor])


def _finish(floor: FloorLayout, spec: ApartmentSpec, door_need: float, rng: np.random.Generator) -> None:
    floor.doors = _doors(floor, spec, door_need, rng)
    if floor.index == 0:
        floor.doors.append(_entrance(floor, spec, door_need, rng))
    floor.windows = _windows(floor, spec, rng)


def _stairs(floor: FloorLayout, index: int, floors: int, t: float) -> StairPlan | None:
    """Flights alternate between the west and east side of the staircase, so they stack."""
    si = next((i for i, r in enumerate(floor.rooms) if r.type == "staircase"), None)
    if si is None:
        return None
    inner = floor.rooms[si].bbox.shrink(t / 2)

    def strip(k: int) -> Rect:
        if k % 2 == 0:
            return Rect(inner.x0, inner.y0, inner.x0 + STAIR_WIDTH, inner.y0 + STAIR_RUN)
        return Rect(inner.x1 - STAIR_WIDTH, inner.y0, inner.x1, inner.y0 + STAIR_RUN)

    flight = strip(index) if index < floors - 1 else None
    hole = None
    if index > 0:
        below = strip(index - 1)
        hole = Rect(below.x0, below.y0, below.x1, below.y0 + STAIR_HOLE * STAIR_RUN)
    return StairPlan(si, flight, hole)
