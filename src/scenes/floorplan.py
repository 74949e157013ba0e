"""Floorplans: a room program split into rectilinear rooms with walls, doors and stairs.

Every floor of a building shares one rectangular footprint ``[0, W] x [0, D]``. Rooms stand in
bands along x: a south band and, for bigger floors, a north band with a corridor between them
that every band room opens onto. A small room (closet, pantry, storage) may be carved off the
back of its host and open into it instead. Without a corridor, doors follow a spanning tree of
the room adjacency graph rooted at the most public room. Multi-floor buildings get a staircase
room at the same place on every floor, so its flights line up.

Cells are the rooms' rectangles between wall centre lines; a room's interior is its cell shrunk
by half a wall thickness. All lengths in metres, world frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from scenes.errors import FloorplanError, SpecError
from scenes.room_types import ROOM_TYPES, RoomType, room_type
from scenes.spec import ApartmentSpec

STAIR_WIDTH = 1.0  # width of a flight of steps
STAIR_RUN = 3.5  # horizontal length of a flight
STAIR_BAND_DEPTH = 4.9  # depth a staircase needs: wall + flight + a landing for its door
STAIR_HOLE = 0.6  # share of the flight, from its top, under an opening in the slab above
DOOR_HEIGHT = 2.1
DOOR_MARGIN = 0.12  # clearance between a door opening and the face of a side wall
ATTACHED_DEPTH = 1.35  # depth of a closet carved off the back of its host room (cell, walls included)

_HUB_ORDER = ("living_room", "lobby", "kitchen", "dining_room", "television_room")


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle (xmin, ymin, xmax, ymax) in metres."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def w(self) -> float:
        return self.x1 - self.x0

    @property
    def h(self) -> float:
        return self.y1 - self.y0

    @property
    def area(self) -> float:
        return self.w * self.h

    def shrink(self, d: float) -> Rect:
        return Rect(self.x0 + d, self.y0 + d, self.x1 - d, self.y1 - d)

    def minus(self, hole: Rect) -> list[Rect]:
        """This rectangle less `hole`, as up to four rectangles."""
        if hole.x0 >= self.x1 or hole.x1 <= self.x0 or hole.y0 >= self.y1 or hole.y1 <= self.y0:
            return [self]
        hx0, hx1 = max(hole.x0, self.x0), min(hole.x1, self.x1)
        hy0, hy1 = max(hole.y0, self.y0), min(hole.y1, self.y1)
        parts = [Rect(self.x0, self.y0, self.x1, hy0), Rect(self.x0, hy1, self.x1, self.y1),
                 Rect(self.x0, hy0, hx0, hy1), Rect(hx1, hy0, self.x1, hy1)]
        return [p for p in parts if p.w > 1e-9 and p.h > 1e-9]


@dataclass
class RoomPlan:
    """A room of a floor layout: its type(s), its cell and, if carved off another room, its host."""

    type: str
    secondary: str | None
    cell: Rect
    host: int | None = None


@dataclass(frozen=True)
class DoorPlan:
    """A door between rooms ``a`` and ``b`` (indices in the floor's room list)."""

    a: int
    b: int
    axis: str  # direction of the wall line: "x" (wall at y = coord) or "y" (wall at x = coord)
    coord: float
    center: float  # position of the opening's centre along the wall line
    width: float


@dataclass(frozen=True)
class StairPlan:
    """The staircase geometry of one floor (interior coordinates)."""

    room: int
    flight: Rect | None  # footprint of the flight rising from this floor (its foot at y1), None on the top floor
    hole: Rect | None  # opening in this floor's slab over the flight from the floor below


@dataclass
class FloorLayout:
    index: int
    elevation: float
    rooms: list[RoomPlan]
    doors: list[DoorPlan]
    stair: StairPlan | None = None


@dataclass
class Layout:
    """The whole building's floorplan."""

    width: float
    depth: float
    corridor: bool
    floors: list[FloorLayout] = field(default_factory=list)

    def to_dict(self) -> dict:
        """The plan as written under scene.json's ``plan`` key."""
        return {
            "footprint": [round(self.width, 4), round(self.depth, 4)],
            "corridor": self.corridor,
            "rooms_per_floor": [len(f.rooms) for f in self.floors],
            "outlines": [[[0.0, 0.0], [round(self.width, 4), 0.0], [round(self.width, 4), round(self.depth, 4)],
                          [0.0, round(self.depth, 4)]] for _ in self.floors],
        }


# ----------------------------------------------------------------------------------------------
# Layout


@dataclass
class _Slot:
    """A position in a band: a room, and maybe a small room carved off its back."""

    main: int
    attached: int | None
    area: float


def layout(spec: ApartmentSpec, program: list[list[tuple[str, str | None]]], rng: np.random.Generator) -> Layout:
    """Lay out a sampled program; raises `SpecError` on ``footprint`` when it cannot fit."""
    t = spec.wall_thickness
    multi = len(program) > 1
    corridor = any(name == "corridor" for f in program for name, _ in f)
    areas = [[_target_area(room_type(n), s is not None, rng) for n, s in f] for f in program]
    cw = float(rng.uniform(1.2, 1.5)) + t if corridor else 0.0
    two_bands = corridor or max(len(f) for f in program) > 3

    # Slots per floor and band (0 south, 1 north); the staircase leads the south band.
    slots: list[list[list[_Slot]]] = []
    for f, a in zip(program, areas):
        types = [n for n, _ in f]
        attached = _attachments(types, corridor)
        hosted = set(attached)  # carved rooms ride in their host's slot
        bands: list[list[_Slot]] = [[], []]
        order = [i for i, n in enumerate(types) if n not in ("corridor",) and i not in hosted]
        stair = [i for i in order if types[i] == "staircase"]
        for i in stair:
            bands[0].append(_Slot(i, None, a[i]))
        host_of = {h: c for c, h in attached.items()}
        rest = sorted((i for i in order if i not in stair), key=lambda i: -a[i])
        for i in rest:
            extra = a[host_of[i]] if i in host_of else 0.0
            slot = _Slot(i, host_of.get(i), a[i] + extra)
            if two_bands:
                load = [sum(s.area for s in b) for b in bands]
                bands[int(load[1] < load[0])].append(slot)
            else:
                bands[0].append(slot)
        for b in bands:
            head = [s for s in b if types[s.main] == "staircase"]
            tail = [s for s in b if types[s.main] != "staircase"]
            rng.shuffle(tail)
            b[:] = head + tail
        if two_bands and not bands[1]:
            bands[1].append(bands[0].pop())
        slots.append(bands)

    # Band depths.
    def min_depth(band: int) -> float:
        need = 2.0
        for f, bands in zip(program, slots):
            for s in bands[band]:
                rt = room_type(f[s.main][0])
                need = max(need, rt.min_side + t + 1e-3 + (ATTACHED_DEPTH if s.attached is not None else 0.0))
                if rt.name == "staircase":
                    need = max(need, STAIR_BAND_DEPTH + t)
        return need

    nb = 2 if two_bands else 1
    mins = [min_depth(b) for b in range(nb)]
    if spec.footprint is not None:
        width, depth = spec.footprint
        avail = depth - cw
        if sum(mins) > avail + 1e-9:
            raise SpecError("footprint", spec.footprint,
                            f"depth {depth:g} m is too shallow: this program needs at least "
                            f"{sum(mins) + cw:.2f} m (bands {', '.join(f'{m:.2f}' for m in mins)} m"
                            f"{f' + corridor {cw:.2f} m' if corridor else ''})")
        if nb == 1:
            depths = [avail]
        else:
            load = [sum(s.area for bands in slots for s in bands[b]) for b in range(2)]
            d0 = float(np.clip(avail * load[0] / max(sum(load), 1e-9), mins[0], avail - mins[1]))
            depths = [d0, avail - d0]
    else:
        depths = [max(m, float(rng.uniform(3.8, 5.2))) for m in mins]
        width = None

    # Widths: the staircase keeps one width on every floor; other rooms share the rest.
    stair_w = max(room_type("staircase").min_side + t + 1e-3, 10.5 / depths[0]) if multi else 0.0
    need_min = need_target = 0.0
    for f, bands in zip(program, slots):
        for b, band in enumerate(bands[:nb]):
            fixed = stair_w if any(f[s.main][0] == "staircase" for s in band) else 0.0
            free = [s for s in band if f[s.main][0] != "staircase"]
            need_min = max(need_min, fixed + sum(_slot_min_width(f, s, depths[b], spec) for s in free))
            need_target = max(need_target, fixed + sum(s.area for s in free) / depths[b])
    if width is None:
        width = round(max(need_min, need_target), 3)
    elif need_min > width + 1e-9:
        raise SpecError("footprint", spec.footprint, f"width {width:g} m is too narrow for this program: "
                        f"it needs at least {need_min:.2f} m")
    depth = round(sum(depths) + cw, 3)

    out = Layout(width=float(width), depth=float(depth), corridor=corridor)
    band_y = [(0.0, depths[0])] if nb == 1 else [(0.0, depths[0]), (depths[0] + cw, depth)]
    for fi, (f, bands) in enumerate(zip(program, slots)):
        rooms = [RoomPlan(n, s, Rect(0, 0, 0, 0)) for n, s in f]
        doors: list[DoorPlan] = []
        for b, band in enumerate(bands[:nb]):
            y0, y1 = band_y[b]
            fixed = [s for s in band if f[s.main][0] == "staircase"]
            free = [s for s in band if f[s.main][0] != "staircase"]
            x = 0.0
            for s in fixed:
                rooms[s.main].cell = Rect(x, y0, x + stair_w, y1)
                x += stair_w
            widths = _allocate(
                [s.area / (y1 - y0) for s in free],
                [_slot_min_width(f, s, y1 - y0, spec) for s in free],
                [0.15 if f[s.main][0] in ("closet", "pantry_room", "storage_room", "bathroom") else 1.0 for s in free],
                width - x)
            if widths is None:
                raise SpecError("footprint", spec.footprint, f"floor {fi} cannot fit its rooms "
                                f"{[f[s.main][0] for s in band]} in {width - x:.2f} m")
            for s, w in zip(free, widths):
                cell = Rect(x, y0, x + w, y1)
                if s.attached is not None:
                    # The carved room sits at the back, away from the corridor.
                    if b == 0:
                        rooms[s.attached].cell = Rect(x, y0, x + w, y0 + ATTACHED_DEPTH)
                        cell = Rect(x, y0 + ATTACHED_DEPTH, x + w, y1)
                    else:
                        rooms[s.attached].cell = Rect(x, y1 - ATTACHED_DEPTH, x + w, y1)
                        cell = Rect(x, y0, x + w, y1 - ATTACHED_DEPTH)
                    rooms[s.attached].host = s.main
                rooms[s.main].cell = cell
                x += w
        if corridor:
            ci = next(i for i, (n, _) in enumerate(f) if n == "corridor")
            rooms[ci].cell = Rect(0.0, depths[0], width, depths[0] + cw)
        floor = FloorLayout(fi, fi * (spec.floor_height + spec.slab_thickness), rooms, doors)
        floor.stair = _stairs(floor, fi, len(program), t)
        floor.doors = _doors(floor, corridor, spec, rng)
        out.floors.append(floor)
    return out


def _target_area(rt: RoomType, mixed: bool, rng: np.random.Generator) -> float:
    lo, hi = rt.area
    return float(rng.uniform(lo, hi)) * (1.25 if mixed else 1.0)


def _attachments(types: list[str], corridor: bool) -> dict[int, int]:
    """Small rooms carved off a host: {small room index: host index}."""
    if not corridor:
        return {}
    out: dict[int, int] = {}
    free_rooms = sum(1 for n in types if n not in ("corridor", "staircase"))
    for i, n in enumerate(types):
        hosts = ROOM_TYPES[n].hosts
        if not hosts or free_rooms - len(out) <= 2:
            continue
        for j, m in enumerate(types):
            if m in hosts and j not in out.values() and j not in out:
                out[i] = j
                break
    return out


def _slot_min_width(f: list[tuple[str, str | None]], s: _Slot, band_depth: float, spec: ApartmentSpec) -> float:
    t = spec.wall_thickness
    rt = room_type(f[s.main][0])
    d = band_depth - (ATTACHED_DEPTH if s.attached is not None else 0.0)
    door = spec.door_width + t + 2 * (DOOR_MARGIN + 0.05)  # wide enough for its own door
    need = max(rt.min_side + t, rt.min_area / max(d - t, 0.5) + t, door) + 1e-3  # a hair over, after rounding
    if s.attached is not None:
        at = room_type(f[s.attached][0])
        need = max(need, at.min_side + t, at.min_area / (ATTACHED_DEPTH - t) + t)
    return need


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


def _stairs(floor: FloorLayout, index: int, floors: int, t: float) -> StairPlan | None:
    """Flights alternate between the west and east side of the staircase, so they stack."""
    si = next((i for i, r in enumerate(floor.rooms) if r.type == "staircase"), None)
    if si is None:
        return None
    inner = floor.rooms[si].cell.shrink(t / 2)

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


def _doors(floor: FloorLayout, corridor: bool, spec: ApartmentSpec, rng: np.random.Generator) -> list[DoorPlan]:
    rooms = floor.rooms
    pairs: list[tuple[int, int]] = []
    if len(rooms) == 1:
        return []
    if corridor:
        ci = next(i for i, r in enumerate(rooms) if r.type == "corridor")
        for i, r in enumerate(rooms):
            if i == ci:
                continue
            pairs.append((r.host, i) if r.host is not None else (ci, i))
    else:
        g = nx.Graph()
        g.add_nodes_from(range(len(rooms)))
        for i in range(len(rooms)):
            for j in range(i + 1, len(rooms)):
                if _door_interval(floor, i, j, spec) is not None:
                    shared = _shared(rooms[i].cell, rooms[j].cell)
                    g.add_edge(i, j, weight=-(shared[3] - shared[2]))
        hub = _hub(rooms)
        if not nx.is_connected(g):
            raise FloorplanError(f"floor {floor.index}: rooms {[r.type for r in rooms]} cannot all be joined by doors")
        # A hub-first BFS tree: public rooms open onto each other like a real flat.
        seen = {hub}
        frontier = [hub]
        while frontier:
            nxt = []
            for u in frontier:
                for v in sorted(g.neighbors(u), key=lambda v: (g[u][v]["weight"], v)):
                    if v not in seen:
                        seen.add(v)
                        pairs.append((u, v))
                        nxt.append(v)
            frontier = nxt
    doors = []
    for a, b in pairs:
        iv = _door_interval(floor, a, b, spec)
        if iv is None:
            raise FloorplanError(f"floor {floor.index}: no room for a door between {rooms[a].type} "
                                 f"and {rooms[b].type} (cells {rooms[a].cell}, {rooms[b].cell})")
        axis, coord, lo, hi = iv
        doors.append(DoorPlan(a, b, axis, coord, float(rng.uniform(lo, hi)), spec.door_width))
    return doors


def _hub(rooms: list[RoomPlan]) -> int:
    for name in _HUB_ORDER:
        for i, r in enumerate(rooms):
            if r.type == name:
                return i
    return max(range(len(rooms)), key=lambda i: rooms[i].cell.area)


def _shared(a: Rect, b: Rect) -> tuple[str, float, float, float] | None:
    """The wall line two cells share: (axis, coord, lo, hi), or None."""
    eps = 1e-6
    for ya, yb in ((a.y1, b.y0), (a.y0, b.y1)):
        if abs(ya - yb) < eps:
            lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
            if hi > lo + eps:
                return ("x", ya, lo, hi)
    for xa, xb in ((a.x1, b.x0), (a.x0, b.x1)):
        if abs(xa - xb) < eps:
            lo, hi = max(a.y0, b.y0), min(a.y1, b.y1)
            if hi > lo + eps:
                return ("y", xa, lo, hi)
    return None


def _door_interval(floor: FloorLayout, a: int, b: int, spec: ApartmentSpec) -> tuple[str, float, float, float] | None:
    """Where the centre of a door between rooms a and b may go: (axis, coord, lo, hi), or None."""
    s = _shared(floor.rooms[a].cell, floor.rooms[b].cell)
    if s is None:
        return None
    axis, coord, lo, hi = s
    half = spec.door_width / 2 + spec.wall_thickness / 2 + DOOR_MARGIN + 0.05
    lo, hi = lo + half, hi - half
    for i in (a, b):
        if floor.rooms[i].type == "staircase" and axis == "y":
            # Doors on a staircase's side walls must open onto its landing, clear of the flight.
            landing0 = floor.rooms[i].cell.y0 + spec.wall_thickness / 2 + STAIR_RUN + spec.door_width / 2 + 0.1
            lo = max(lo, landing0)
        if floor.rooms[i].type == "staircase" and axis == "x" and abs(coord - floor.rooms[i].cell.y0) < 1e-6:
            return None  # the flight fills the staircase's back
    return (axis, coord, lo, hi) if hi >= lo else None
