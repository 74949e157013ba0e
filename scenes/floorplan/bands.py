"""A floor's rooms grouped into slots, the slots into bands, and the sizes they need.

Rooms stand in bands along x: a south band and, for bigger floors, a north band, with a corridor
between them that the band rooms open onto. A slot is one stretch of a band: one room, a host with
a small room carved out of one of its corners (a walk-in closet or an en-suite bathroom off a
bedroom, a pantry off a kitchen: the host is left L-shaped), two small rooms stacked two deep (so
nothing is a long strip), the staircase, or a leg of the corridor. The north band may be shorter
than the south one, and a floor above may be shorter than the one below (a roof terrace over the
rest); steps under `NOTCH_MIN` are not taken.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.errors import SpecError
from scenes.floorplan.geometry import Rect
from scenes.floorplan.plan import OVERSIZE, _PUBLIC, STAIR_BAND_DEPTH, RoomPlan
from scenes.room_types import ROOM_TYPES, SMALL_TYPES, room_type
from scenes.spec import ApartmentSpec

MIN_PART = 1.4  # narrowest part of an L-shaped host beside the corner carved out of it (cell)
NOTCH_MIN = 1.6  # a band this much shorter than the footprint leaves a notch (an L or T outline)
# Probability that a small room is carved out of a corner of a host room (when one is free).
_CARVE_P = {"closet": 0.85, "pantry_room": 0.8, "storage_room": 0.4, "bathroom": 0.6}
_FRONT_P = 0.35  # probability that a room carved out of its host takes the corner on the corridor


@dataclass
class _Slot:
    """A stretch of a band: one room, a host with a corner carved out, a stack of two small rooms,
    the staircase, or the corridor's leg. `rooms` lists the host (or the front room) first."""

    kind: str  # "single" | "carve" | "stack" | "stair" | "leg"
    rooms: list[int]
    area: float
    corner: str = "back"  # carve: "back" or "front"
    east: bool = False  # carve: the corner at the slot's east end
    carve: tuple[float, float] = (0.0, 0.0)  # carve: (width along the band, depth) of the carved cell
    split: float = 0.5  # stack: share of the depth for the front room
    small_area: float = 0.0  # carve: target area of the carved room


def _target_area(rt, mixed: bool, rng: np.random.Generator) -> float:
    lo, hi = rt.area
    return float(rng.uniform(lo, hi)) * (1.25 if mixed else 1.0)


def _slots(f: list[tuple[str, str | None]], areas: list[float], corridor: bool, door_need: float, t: float,
           rng: np.random.Generator) -> list[_Slot]:
    """The floor's rooms grouped into slots: carved corners, stacks of small rooms, single rooms."""
    types = [n for n, _ in f]
    carved: dict[int, int] = {}
    baths = types.count("bathroom")
    for i, n in enumerate(types):
        hosts = ROOM_TYPES[n].hosts
        if not hosts or n in ("corridor", "staircase") or rng.random() >= _CARVE_P.get(n, 0.0):
            continue
        free = [j for j, m in enumerate(types) if m in hosts and j not in carved.values() and j not in carved
                and not ROOM_TYPES[m].hosts]
        if free:
            carved[i] = free[int(rng.integers(len(free)))]
    out: list[_Slot] = []
    for i, n in enumerate(types):
        if n == "staircase":
            out.append(_Slot("stair", [i], areas[i]))
    for small, host in carved.items():
        # A front corner also has a corridor wall: the single bathroom opens onto the hall too, and
        # a closet or pantry there is a hall closet that may open onto the corridor instead.
        front = corridor and (types[small] == "bathroom" and baths == 1 or rng.random() < _FRONT_P)
        corner = "front" if front else "back"
        out.append(_Slot("carve", [host, small], areas[host] + areas[small], corner=corner,
                         east=bool(rng.random() < 0.5), small_area=areas[small]))
    left = [i for i, n in enumerate(types) if n not in ("staircase", "corridor") and i not in carved
            and i not in carved.values()]
    small = [i for i in left if types[i] in SMALL_TYPES]
    rng.shuffle(small)
    for a, b in zip(small[::2], small[1::2]):
        front, back = (a, b) if types[a] in ("bathroom", "utility_room") or types[b] not in ("bathroom",) else (b, a)
        out.append(_Slot("stack", [front, back], areas[a] + areas[b], split=areas[front] / (areas[a] + areas[b])))
    paired = set(small[:len(small) // 2 * 2])
    for i in left:
        if i not in paired:
            out.append(_Slot("single", [i], areas[i]))
    if corridor and rng.random() < 0.55 and len(types) >= 5:
        ci = types.index("corridor")
        out.append(_Slot("leg", [ci], 0.0))
    return out


def _bands(f, slots: list[_Slot], two: bool, north_share: float, stair_east: bool,
           rng: np.random.Generator) -> list[list[_Slot]]:
    """Slots split over the south (0) and north (1) band, in order from west to east."""
    stair = [s for s in slots if s.kind == "stair"]
    leg = [s for s in slots if s.kind == "leg"]
    public = [s for s in slots if s.kind in ("single", "carve") and f[s.rooms[0]][0] in _PUBLIC]
    rest = sorted((s for s in slots if s.kind not in ("stair", "leg") and s not in public), key=lambda s: -s.area)
    units = ([public] if public else []) + [[s] for s in rest]
    bands: list[list[list[_Slot]]] = [[], []]
    load = [sum(s.area for s in stair), 0.0]
    share = (1 - north_share, north_share)
    for u in units:
        a = sum(s.area for s in u)
        b = 0 if not two else int((load[1] + a) / share[1] < (load[0] + a) / share[0])
        bands[b].append(u)
        load[b] += a
    if two and not bands[1] and len(bands[0]) > 1:
        bands[1].append(bands[0].pop())
    if two and not bands[0] and len(bands[1]) > 1:
        bands[0].append(bands[1].pop())
    out = []
    for b, units_b in enumerate(bands):
        order = list(units_b)
        rng.shuffle(order)
        flat = [s for u in order for s in (u if rng.random() < 0.5 else u[::-1])]
        if b == 1 and leg and flat:
            flat.insert(int(rng.integers(len(flat) + 1)), leg[0])
        elif b == 1 and leg:
            flat = leg
        if b == 0:
            flat = (flat + stair) if stair_east else (stair + flat)
        out.append(flat)
    if not two:
        out[0] += [s for s in out[1]]
        out[1] = []
    return out


def _slot_min_depth(f, s: _Slot, t: float) -> float:
    types = [f[i][0] for i in s.rooms]
    if s.kind == "stair":
        return STAIR_BAND_DEPTH + t
    if s.kind == "leg":
        return 2.0
    if s.kind == "carve":
        return max(room_type(types[0]).min_side + t, _carve_depth(types[1], t) + 1e-3 + 1.7) + 1e-3
    if s.kind == "stack":
        return sum(max(room_type(n).min_side + t, 1.5) + 1e-3 for n in types) + 1e-3
    return room_type(types[0]).min_side + t + 1e-3


def _carve_depth(small: str, t: float) -> float:
    return max(room_type(small).min_side + t, 1.5)


def _slot_target(f, s: _Slot, depth: float, t: float, cw: float) -> float:
    """The width a slot would like: its area over the band depth, no narrower than a square-ish room."""
    if s.kind == "leg":
        return cw
    if s.kind == "stair":
        return 0.0
    return max(s.area / depth, (depth - t) / 1.6 + t if s.kind != "stack" else 0.0)


def _slot_min_width(f, s: _Slot, depth: float, spec: ApartmentSpec, door_need: float, cw: float) -> float:
    t = spec.wall_thickness
    types = [f[i][0] for i in s.rooms]
    if s.kind == "leg":
        return max(cw, door_need + 0.05)
    if s.kind == "stack":
        d_front = _stack_depths(f, s, depth, t)[0]
        need = door_need
        for n, d in zip(types, (d_front, depth - d_front)):
            rt = room_type(n)
            need = max(need, rt.min_side + t, rt.min_area / max(d - t, 0.5) + t)
        return need + 1e-3
    rt = room_type(types[0])
    need = max(rt.min_side + t, rt.min_area / max(depth - t, 0.5) + t, door_need) + 1e-3
    if s.kind == "carve":
        a, b = _carve_size(f, s, depth, t, door_need)
        host_area = rt.min_area + (a - t) * (b - t) + 0.5
        need = max(need, a + max(MIN_PART, door_need), host_area / max(depth - t, 0.5) + t)
    return need


def _carve_size(f, s: _Slot, depth: float, t: float, door_need: float) -> tuple[float, float]:
    """(width, depth) of the corner cell carved out of a host slot of band depth `depth`."""
    small = room_type(f[s.rooms[1]][0])
    b = float(np.clip(np.sqrt(s.small_area), _carve_depth(small.name, t) + 1e-3, depth - 1.7))
    a = max(small.min_side + t, door_need, small.min_area / max(b - t, 0.5) + t, s.small_area / b) + 1e-3
    return round(a, 3), round(b, 3)


def _stack_depths(f, s: _Slot, depth: float, t: float) -> tuple[float, float]:
    """Depths of the front and back room of a stack (cells)."""
    lo_f = max(room_type(f[s.rooms[0]][0]).min_side + t, 1.5) + 1e-3  # a hair over, after rounding
    lo_b = max(room_type(f[s.rooms[1]][0]).min_side + t, 1.5) + 1e-3
    front = float(np.clip(depth * s.split, lo_f, depth - lo_b))
    return round(front, 3), round(depth - front, 3)


def _slot_cap(f, s: _Slot, depth: float, t: float) -> float:
    """The widest a slot's rooms may grow in a band of `depth`: `OVERSIZE` times their largest areas."""
    def most(i: int) -> float:
        return OVERSIZE * room_type(f[i][0]).area[1] * (1.25 if f[i][1] is not None else 1.0)

    if s.kind == "stack":  # both rooms span the slot's width, each over its own depth
        return min(most(i) / max(d - t, 0.5) + t for i, d in zip(s.rooms, _stack_depths(f, s, depth, t)))
    if s.kind == "carve":  # the host keeps the band's depth beside its carved corner
        return (most(s.rooms[0]) + s.small_area) / max(depth - t, 0.5) + t
    return most(s.rooms[0]) / max(depth - t, 0.5) + t


def _band_depths(spec: ApartmentSpec, program, bands: list[list[list[_Slot]]], nb: int, cw: float,
                 rng: np.random.Generator) -> tuple[list[float], float | None]:
    """Each band's depth (m), and the footprint's width where the spec fixes it (else None).

    `cw` is the corridor's width (0 without one). Raises `SpecError` on ``footprint`` when the
    program's bands do not fit its depth.
    """
    t = spec.wall_thickness
    mins = [max([2.0] + [_slot_min_depth(f, s, t) for f, fb in zip(program, bands) for s in fb[b]])
            for b in range(nb)]
    if spec.footprint is None:
        return [round(max(m, float(rng.uniform(3.8, 5.0))), 6) for m in mins], None
    width, depth = spec.footprint
    avail = depth - cw
    if sum(mins) > avail + 1e-9:
        raise SpecError("footprint", spec.footprint,
                        f"depth {depth:g} m is too shallow: this program needs at least "
                        f"{sum(mins) + cw:.2f} m (bands {', '.join(f'{m:.2f}' for m in mins)} m"
                        f"{f' + corridor {cw:.2f} m' if cw else ''})")
    if nb == 1:
        return [avail], width
    load = [sum(s.area for fb in bands for s in fb[b]) for b in range(2)]
    d0 = float(np.clip(avail * load[0] / max(sum(load), 1e-9), mins[0], avail - mins[1]))
    return [round(d0, 6), round(avail - d0, 6)], width


def _band_lengths(spec: ApartmentSpec, program, bands: list[list[list[_Slot]]], depths: list[float],
                  width: float | None, cw: float, door_need: float) -> tuple[float, float, list[float]]:
    """(staircase width, footprint width, each band's length) (m); `width` None: as the rooms need.

    The staircase keeps one width on every floor; other slots share the rest.
    """
    t = spec.wall_thickness
    nb = len(depths)
    multi = len(program) > 1
    stair_w = max(room_type("staircase").min_side + t + 1e-3, 10.5 / depths[0], door_need + 0.3) if multi else 0.0
    need = [0.0] * nb
    for f, fb in zip(program, bands):
        for b in range(nb):
            fixed = stair_w if any(s.kind == "stair" for s in fb[b]) else 0.0
            free = [s for s in fb[b] if s.kind != "stair"]
            need[b] = max(need[b], fixed + sum(max(_slot_target(f, s, depths[b], t, cw),
                                                   _slot_min_width(f, s, depths[b], spec, door_need, cw))
                                               for s in free))
    if width is None:
        width = _ceil_mm(max(need))
        lengths = [width] * nb
        if nb == 2 and width - need[1] >= NOTCH_MIN:
            lengths[1] = _ceil_mm(need[1])
    else:
        lengths = [float(width)] * nb
    return stair_w, width, lengths


def _spare(f, fb: list[list[_Slot]], lengths: list[float], depths: list[float], stair_w: float,
           spec: ApartmentSpec, door_need: float, cw: float) -> float | None:
    """The largest share of a band's length its rooms leave to grow into; None if they do not fit."""
    t = spec.wall_thickness
    worst = 0.0
    for b, band in enumerate(fb):
        free = [s for s in band if s.kind != "stair"]
        if not free:
            return None
        fixed = stair_w if len(free) < len(band) else 0.0
        mins = [_slot_min_width(f, s, depths[b], spec, door_need, cw) for s in free]
        want = [max(_slot_target(f, s, depths[b], t, cw), m) for s, m in zip(free, mins)]
        if fixed + sum(mins) > lengths[b] + 1e-9:
            return None
        worst = max(worst, (lengths[b] - fixed - sum(want)) / lengths[b])
    return worst


def _floor_spans(program, bands: list[list[list[_Slot]]], depths: list[float], width: float,
                 ground: list[tuple[float, float]], stair_w: float, stair_east: bool, spec: ApartmentSpec,
                 door_need: float, cw: float) -> list[list[tuple[float, float]]]:
    """Per floor and band, (x0, length): the ground floor spans `ground`; a floor above is shorter
    where it and every floor above it need less (a roof terrace over the rest), never reaching past
    the floor below, its staircase at the same end; steps under `NOTCH_MIN` are not taken."""
    t = spec.wall_thickness
    need = []
    for f, fb in zip(program, bands):
        row = []
        for b, band in enumerate(fb):
            fixed = stair_w if any(s.kind == "stair" for s in band) else 0.0
            row.append(fixed + sum(max(_slot_target(f, s, depths[b], t, cw),
                                       _slot_min_width(f, s, depths[b], spec, door_need, cw))
                                   for s in band if s.kind != "stair"))
        need.append(row)
    out = [list(ground)]
    for k in range(1, len(program)):
        above = [max(need[j][b] for j in range(k, len(program))) for b in range(len(ground))]
        (_, l0), below1 = out[-1][0], out[-1][1:]
        w = _ceil_mm(max(above))
        if below1:  # the north band must still find its length over the floor below's
            a1, l1 = below1[0]
            w = max(w, _ceil_mm(width - a1 - l1 + above[1]) if stair_east else _ceil_mm(a1 + above[1]))
        if w > l0 - NOTCH_MIN:
            w = l0
        row = [(round(width - w, 6), w) if stair_east else (0.0, w)]
        if below1:
            lo, hi = max(a1, row[0][0]), min(a1 + l1, row[0][0] + w)
            l1 = _ceil_mm(above[1])
            if hi - lo - l1 < NOTCH_MIN:
                row.append((lo, round(hi - lo, 6)))
            else:
                row.append((round(hi - l1, 6), l1) if stair_east else (lo, l1))
        out.append(row)
    return out


def _ceil_mm(v: float) -> float:
    """`v` rounded up to whole millimetres (rounding down could squeeze a room below its minimum)."""
    return float(np.ceil(round(v * 1000, 6))) / 1000


def _allocate(target: list[float], minimum: list[float], grow: list[float], total: float) -> list[float] | None:
    """Widths near `target`, each at least `minimum`, summing to `total`; None if impossible."""
    if not target:
        return []
    w = np.maximum(np.asarray(target, float), minimum)
    m = np.asarray(minimum, float)
    if m.sum() > total + 1e-9:
        return None
    diff = total - w.sum()
    if diff < 0:
        slack = w - m
        w = w + diff * slack / max(slack.sum(), 1e-12)
    else:
        g = w * np.asarray(grow, float)
        w = w + diff * g / g.sum()
    return [float(v) for v in w]


def _fill(rooms: list[RoomPlan], f, s: _Slot, rect: Rect, front_high: bool, t: float, door_need: float) -> None:
    """Give the rooms of slot `s` their cells inside `rect`; the front (corridor side) is y1 when `front_high`."""
    w, d = rect.w, rect.h

    def at(lo: float, hi: float, size: float, k: float, flip: bool) -> float:
        # The slot's own edges exactly, so that neighbouring cells share their coordinates bit for bit.
        if k <= 0.0 or k >= size:
            return (hi if flip else lo) if k <= 0.0 else (lo if flip else hi)
        return round(hi - k if flip else lo + k, 6)

    def cell(u0: float, v0: float, u1: float, v1: float) -> Rect:
        xs = sorted((at(rect.x0, rect.x1, w, u0, s.east), at(rect.x0, rect.x1, w, u1, s.east)))
        ys = sorted((at(rect.y0, rect.y1, d, v0, not front_high), at(rect.y0, rect.y1, d, v1, not front_high)))
        return Rect(xs[0], ys[0], xs[1], ys[1])

    if s.kind == "leg":
        rooms[s.rooms[0]].cells.append(rect)
    elif s.kind == "carve":
        host, small = s.rooms
        a, b = _carve_size(f, s, d, t, door_need)
        if s.corner == "back":
            rooms[small].cells = [cell(0.0, 0.0, a, b)]
            rooms[host].cells = [cell(0.0, b, w, d), cell(a, 0.0, w, b)]
        else:
            rooms[small].cells = [cell(0.0, d - b, a, d)]
            rooms[host].cells = [cell(0.0, 0.0, w, d - b), cell(a, d - b, w, d)]
        rooms[small].host, rooms[small].corner = host, s.corner
    elif s.kind == "stack":
        front, back = s.rooms
        df, db = _stack_depths(f, s, d, t)
        rooms[front].cells = [cell(0.0, db, w, d)]
        rooms[back].cells = [cell(0.0, 0.0, w, db)]
    else:
        rooms[s.rooms[0]].cells = [rect]
