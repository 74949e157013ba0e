"""Floorplans: a room program laid out as rectilinear rooms with walls, doors, windows and stairs.

The ground floor's rectilinear footprint holds the floors above it: a floor above is as long or
shorter, where it and the floors above it need less (a roof terrace over the rest), with its
staircase at the same end. Rooms stand in bands along x: a south band and, for bigger floors, a
north band, with a corridor between them that the band rooms open onto. The north band may be
shorter than the south one and sit at either end or in the middle, so the footprint is an L or a
T; a one-band flat of one floor steps its rooms' depths. A corridor may grow a leg into the north
band (an L- or T-shaped corridor, the ground floor's entrance hall), and it may stop short of
either end of the floor: beyond its end the rooms of one band take the strip's depth (a room
across the end of the hall) and the other band's rooms there open off them or their neighbours.

Rooms are unions of cells (rectangles between wall centre lines). A small room may be carved out
of a corner of its host (a walk-in closet or an en-suite bathroom off a bedroom, a pantry off a
kitchen), which leaves the host L-shaped; the back corner opens only into the host, the front
corner also onto the corridor. Other small rooms are stacked two deep in one slot, so nothing is a
long strip. Doors: every room with a corridor wall opens onto the corridor, except some that open
off a neighbour instead (a dining room off the kitchen, a study off the living room); the rest join
the floor's doors by a growing tree from the corridor or the most public room; then kitchens,
dining and living rooms side by side get an open-plan opening (no wall at all between them), some
of them open wide onto the corridor or hall, and some neighbours get a second door (loops).
Each of these choices is drawn per room or per neighbouring pair (`_second_door_p`), so floors of
one room count rarely share a door graph. Floors whose rooms would fill the shared bands unevenly
are split over the bands again; rooms never stretch past `OVERSIZE` times their type's largest
area: the rest of a band becomes a hall of the corridor beside the staircase (on a floor below a
longer one; a floor above a longer one is shortened instead). The ground floor
gets an entrance from outside, and rooms get windows in their exterior walls. Multi-floor
buildings get a staircase room at the same place on every floor (the west or the east end of the
south band), so its flights line up.

A room's interior polygon is the union of its cells shrunk by half a wall thickness on walled
sides; on an open-plan side it reaches the boundary line itself. All lengths in metres, world frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from scenes.errors import FloorplanError, SpecError
from scenes.room_types import ROOM_TYPES, SMALL_TYPES, room_type
from scenes.spec import ApartmentSpec

STAIR_WIDTH = 1.0  # width of a flight of steps
STAIR_RUN = 3.5  # horizontal length of a flight
STAIR_BAND_DEPTH = 4.9  # depth a staircase needs: wall + flight + a landing for its door
STAIR_HOLE = 0.6  # share of the flight, from its top, under an opening in the slab above
DOOR_HEIGHT = 2.1
DOOR_MARGIN = 0.12  # clearance between a door opening and the face of a side wall
MIN_PART = 1.4  # narrowest part of an L-shaped host beside the corner carved out of it (cell)
OVERSIZE = 1.5  # a room grows to fill its band up to this many times its type's largest area
NOTCH_MIN = 1.6  # a band this much shorter than the footprint leaves a notch (an L or T outline)

_HUB_ORDER = ("living_room", "lobby", "kitchen", "dining_room", "television_room")
_PUBLIC = frozenset({"living_room", "kitchen", "dining_room", "lobby", "television_room"})
_OPEN_PLAN = frozenset({"living_room", "kitchen", "dining_room"})
_HALLS = frozenset({"lobby", "corridor"})
_ENTRANCE_ORDER = ("lobby", "corridor", "living_room", "kitchen", "dining_room", "television_room")
# Probability that a small room is carved out of a corner of a host room (when one is free).
_CARVE_P = {"closet": 0.85, "pantry_room": 0.8, "storage_room": 0.4, "bathroom": 0.6}
_OFF_NEIGHBOUR = frozenset({"dining_room", "kitchen", "home_office", "television_room", "playroom", "bedroom",
                            "childs_room", "living_room", "utility_room", "exercise_room", "staircase",
                            "bathroom", "closet", "storage_room", "empty_room"})
_FRONT_P = 0.35  # probability that a room carved out of its host takes the corner on the corridor
_PRIVATE_SMALL = frozenset({"bathroom", "closet", "pantry_room", "storage_room", "corridor"})
# Probabilities that a kitchen, dining or living room pair shares one space (no wall), and that
# one of them opens wide onto a hall: together about half of all homes get an open-plan living area.
_OPEN_PLAN_P = 0.22
_WIDE_P = 0.12
# Probability that the corridor stops short of an end of the floor, the narrowest corridor left,
# and the longest side over the shortest of a room that grows across the strip beyond its end.
_CUT_P = 0.8
_CUT_KEEP = 2.4
_CUT_ASPECT = 1.7
_SECOND_DOOR = frozenset({"living_room", "kitchen", "dining_room", "television_room", "home_office", "playroom",
                          "lobby", "utility_room", "exercise_room"})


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
    """A room of a floor layout: its type(s), its cells and, if carved out of another room, its host.

    `corner` says which corner of its host a carved room takes: ``"back"`` (against the exterior
    wall; it opens only into the host) or ``"front"`` (on the corridor side; it also opens onto it).
    """

    type: str
    secondary: str | None
    cells: list[Rect]
    host: int | None = None
    corner: str | None = None

    @property
    def bbox(self) -> Rect:
        return Rect(min(c.x0 for c in self.cells), min(c.y0 for c in self.cells),
                    max(c.x1 for c in self.cells), max(c.y1 for c in self.cells))


@dataclass(frozen=True)
class DoorPlan:
    """A door between rooms ``a`` and ``b`` (indices in the floor's room list; ``b == -1`` is outside).

    `kind` is ``"door"``, ``"opening"`` (open plan: a gap with no wall, `width` the whole gap) or
    ``"entrance"`` (from outside, a closed front door).
    """

    a: int
    b: int
    axis: str  # direction of the wall line: "x" (wall at y = coord) or "y" (wall at x = coord)
    coord: float
    center: float  # position of the opening's centre along the wall line
    width: float
    kind: str = "door"
    open_wall: bool = False  # an opening that removes the whole wall between its rooms


@dataclass(frozen=True)
class WindowPlan:
    """A window in an exterior wall of room `room`: its opening along the wall line and its heights."""

    room: int
    axis: str
    coord: float
    center: float
    width: float
    sill: float  # above the floor (m)
    height: float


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
    windows: list[WindowPlan] = field(default_factory=list)

    @property
    def cells(self) -> list[tuple[int, Rect]]:
        """(room index, cell) of every cell of the floor."""
        return [(i, c) for i, r in enumerate(self.rooms) for c in r.cells]


@dataclass
class Layout:
    """The whole building's floorplan; `width` x `depth` is the footprint's bounding box."""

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
            "outlines": [[[round(x, 4), round(y, 4)] for x, y in outline(f)] for f in self.floors],
        }


# ----------------------------------------------------------------------------------------------
# Geometry of cells

_EPS = 1e-6


def _edges(c: Rect) -> list[tuple[str, float, float, float, int]]:
    """The four edges of a cell: (axis, coord, lo, hi, side of the cell: +1 above/right, -1 below/left)."""
    return [("x", c.y0, c.x0, c.x1, 1), ("x", c.y1, c.x0, c.x1, -1),
            ("y", c.x0, c.y0, c.y1, 1), ("y", c.x1, c.y0, c.y1, -1)]


def shared(a: Rect, b: Rect) -> tuple[str, float, float, float] | None:
    """The wall line two cells share: (axis, coord, lo, hi), or None."""
    for ya, yb in ((a.y1, b.y0), (a.y0, b.y1)):
        if abs(ya - yb) < _EPS:
            lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
            if hi > lo + _EPS:
                return ("x", ya, lo, hi)
    for xa, xb in ((a.x1, b.x0), (a.x0, b.x1)):
        if abs(xa - xb) < _EPS:
            lo, hi = max(a.y0, b.y0), min(a.y1, b.y1)
            if hi > lo + _EPS:
                return ("y", xa, lo, hi)
    return None


def shared_between(floor: FloorLayout, a: int, b: int) -> list[tuple[str, float, float, float]]:
    """Every wall-line interval that rooms a and b share."""
    out = []
    for ca in floor.rooms[a].cells:
        for cb in floor.rooms[b].cells:
            s = shared(ca, cb)
            if s is not None:
                out.append(s)
    return out


def _subtract(ivs: list[tuple[float, float]], cut: tuple[float, float]) -> list[tuple[float, float]]:
    out = []
    for lo, hi in ivs:
        if cut[1] <= lo + _EPS or cut[0] >= hi - _EPS:
            out.append((lo, hi))
            continue
        if cut[0] > lo + _EPS:
            out.append((lo, cut[0]))
        if cut[1] < hi - _EPS:
            out.append((cut[1], hi))
    return out


def exterior(floor: FloorLayout, room: int) -> list[tuple[str, float, float, float, int]]:
    """The parts of the room's cell edges on the footprint's outline: (axis, coord, lo, hi, inward side)."""
    out = []
    others = [c for _, c in floor.cells]
    for cell in floor.rooms[room].cells:
        for axis, coord, lo, hi, side in _edges(cell):
            ivs = [(lo, hi)]
            for o in others:
                if o is cell:
                    continue
                s = shared(cell, o)
                if s is not None and s[0] == axis and abs(s[1] - coord) < _EPS:
                    ivs = _subtract(ivs, (s[2], s[3]))
            out += [(axis, coord, a, b, side) for a, b in ivs if b - a > _EPS]
    return out


def _union(rects: list[Rect]) -> shapely.Geometry:
    return shapely.union_all([box(r.x0, r.y0, r.x1, r.y1) for r in rects if r.w > _EPS and r.h > _EPS])


def _ccw(geom: shapely.Geometry, what: str) -> list[tuple[float, float]]:
    """The vertices of a single simple polygon, counter-clockwise, without repeated or collinear points."""
    geom = shapely.simplify(geom, 1e-9)
    if geom.geom_type != "Polygon" or len(geom.interiors):
        raise FloorplanError(f"{what} is not one simple polygon: {geom.wkt[:200]}")
    poly = shapely.geometry.polygon.orient(geom, 1.0)
    pts = [(float(x), float(y)) for x, y in poly.exterior.coords[:-1]]
    # Start at the lowest-leftmost vertex, so the same shape always lists the same way.
    k = min(range(len(pts)), key=lambda i: (round(pts[i][1], 9), round(pts[i][0], 9)))
    return pts[k:] + pts[:k]


def room_polygon(floor: FloorLayout, room: int, t: float) -> list[tuple[float, float]]:
    """The room's free interior, counter-clockwise: its cells inside the wall faces, joined where no wall stands."""
    r = floor.rooms[room]
    parts = [c.shrink(t / 2) for c in r.cells]
    h = t / 2
    for i, a in enumerate(r.cells):  # where two cells of the room meet there is no wall
        for b in r.cells[i + 1:]:
            s = shared(a, b)
            if s is not None:
                parts.append(_strip(s, s[1] - h, s[1] + h, h))
    for d in floor.doors:  # an open-plan opening: the interior reaches the boundary line
        if d.kind == "opening" and room in (d.a, d.b) and d.width > 0:
            side = side_of(floor, room, d)
            lo, hi = d.center - d.width / 2, d.center + d.width / 2
            if d.open_wall:
                a0, a1 = (d.coord, d.coord + side * h) if side > 0 else (d.coord - h, d.coord)
                parts.append(_strip((d.axis, d.coord, lo - h, hi + h), min(a0, a1), max(a0, a1), h))
    return _ccw(_union(parts), f"room {room} ({r.type}) of floor {floor.index}")


def _strip(s: tuple[str, float, float, float], c0: float, c1: float, h: float) -> Rect:
    axis, _, lo, hi = s
    return Rect(lo + h, c0, hi - h, c1) if axis == "x" else Rect(c0, lo + h, c1, hi - h)


def side_of(floor: FloorLayout, room: int, d: DoorPlan) -> int:
    """+1 when `room` lies above (axis x) or right of (axis y) the door's wall line, else -1."""
    for c in floor.rooms[room].cells:
        for axis, coord, lo, hi, side in _edges(c):
            if axis == d.axis and abs(coord - d.coord) < _EPS and lo - _EPS <= d.center <= hi + _EPS:
                return side
    raise FloorplanError(f"door at {d.axis} = {d.coord:.3f} is not in a wall of room {room}")


def outline(floor: FloorLayout) -> list[tuple[float, float]]:
    """The floor's footprint outline on the wall centre lines, counter-clockwise."""
    return _ccw(_union([c for _, c in floor.cells]), f"the footprint of floor {floor.index}")


# ----------------------------------------------------------------------------------------------
# Layout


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
        (a0, l0), below1 = out[-1][0], out[-1][1:]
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


def _slot_cap(f, s: _Slot, depth: float, t: float) -> float:
    """The widest a slot's rooms may grow in a band of `depth`: `OVERSIZE` times their largest areas."""
    def most(i: int) -> float:
        return OVERSIZE * room_type(f[i][0]).area[1] * (1.25 if f[i][1] is not None else 1.0)

    if s.kind == "stack":  # both rooms span the slot's width, each over its own depth
        return min(most(i) / max(d - t, 0.5) + t for i, d in zip(s.rooms, _stack_depths(f, s, depth, t)))
    if s.kind == "carve":  # the host keeps the band's depth beside its carved corner
        return (most(s.rooms[0]) + s.small_area) / max(depth - t, 0.5) + t
    return most(s.rooms[0]) / max(depth - t, 0.5) + t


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


def _ceil_mm(v: float) -> float:
    """`v` rounded up to whole millimetres (rounding down could squeeze a room below its minimum)."""
    return float(np.ceil(round(v * 1000, 6))) / 1000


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


def _hub(rooms: list[RoomPlan]) -> int:
    for name in ("corridor",) + _HUB_ORDER:
        for i, r in enumerate(rooms):
            if r.type == name:
                return i
    return max(range(len(rooms)), key=lambda i: rooms[i].bbox.area)


def door_interval(floor: FloorLayout, a: int, b: int, spec: ApartmentSpec,
                  width: float | None = None) -> tuple[str, float, float, float] | None:
    """Where the centre of a door (of `width`, default the spec's) between rooms a and b may go:
    (axis, coord, lo, hi) on the longest wall they share that has room, or None."""
    t = spec.wall_thickness
    w = spec.door_width if width is None else width
    best = None
    for axis, coord, lo, hi in shared_between(floor, a, b):
        half = w / 2 + t / 2 + DOOR_MARGIN + 0.05
        lo, hi = lo + half, hi - half
        ok = True
        for i in (a, b):
            r = floor.rooms[i]
            if r.type != "staircase":
                continue
            c = r.bbox
            if axis == "y":
                # Doors on a staircase's side walls must open onto its landing, clear of the flight.
                lo = max(lo, c.y0 + t / 2 + STAIR_RUN + w / 2 + 0.1)
            elif abs(coord - c.y0) < 1e-6:
                ok = False  # the flight fills the staircase's back
        if ok and hi >= lo and (best is None or hi - lo > best[3] - best[2]):
            best = (axis, coord, lo, hi)
    return best


def _doors(floor: FloorLayout, spec: ApartmentSpec, door_need: float, rng: np.random.Generator) -> list[DoorPlan]:
    rooms = floor.rooms
    if len(rooms) == 1:
        return []
    types = [r.type for r in rooms]
    ci = types.index("corridor") if "corridor" in types else None
    joined: dict[tuple[int, int], str] = {}
    _host_doors(floor, spec, ci, joined, rng)
    off = _corridor_doors(floor, spec, ci, joined, rng) if ci is not None else set()
    _join_the_rest(floor, spec, ci, off, joined, rng)
    kinds = _open_plan_and_second_doors(floor, spec, joined, rng)
    return [_door_plan(floor, spec, a, b, kind, rng) for (a, b), kind in kinds.items()]


def _host_doors(floor: FloorLayout, spec: ApartmentSpec, ci: int | None, joined: dict[tuple[int, int], str],
                rng: np.random.Generator) -> None:
    """A door for every carved room: into its host, or (a hall closet) onto the corridor `ci`."""
    rooms = floor.rooms
    for i, r in enumerate(rooms):
        if r.host is not None:
            if (r.corner == "front" and ci is not None and r.type != "bathroom" and rng.random() < 0.5
                    and door_interval(floor, ci, i, spec) is not None):
                joined[(ci, i)] = "door"  # a hall closet: the corner opens onto the corridor, not into its host
                continue
            if door_interval(floor, i, r.host, spec) is None:
                raise FloorplanError(f"floor {floor.index}: no room for a door between {r.type} and its host "
                                     f"{rooms[r.host].type}")
            joined[(i, r.host)] = "door"  # the leaf folds into the host


def _corridor_doors(floor: FloorLayout, spec: ApartmentSpec, ci: int, joined: dict[tuple[int, int], str],
                    rng: np.random.Generator) -> set[int]:
    """Doors onto the corridor `ci`; returns the rooms that open off a neighbour instead."""
    rooms = floor.rooms
    n = len(rooms)
    types = [r.type for r in rooms]
    off: set[int] = set()
    for i, r in enumerate(rooms):
        if i == ci or (r.host is not None and not (r.corner == "front" and r.type == "bathroom")):
            continue
        # Some rooms open only off a neighbour (a dining room off the kitchen, a study off the
        # living room), as in real flats; the tree below then reaches them through it.
        if r.host is None and r.type in _OFF_NEIGHBOUR and rng.random() < 0.6 and any(
                j != ci and rooms[j].host is None and _may_lead(types[j], r.type)
                and door_interval(floor, i, j, spec) is not None for j in range(n) if j != i):
            off.add(i)
            continue
        if door_interval(floor, ci, i, spec) is not None:
            joined[(ci, i)] = "door"
    return off


def _join_the_rest(floor: FloorLayout, spec: ApartmentSpec, ci: int | None, off: set[int],
                   joined: dict[tuple[int, int], str], rng: np.random.Generator) -> None:
    """Doors, one at a time, from the rooms the hub reaches to those it does not, until it reaches all."""
    rooms = floor.rooms
    n = len(rooms)
    types = [r.type for r in rooms]
    hub = _hub(rooms)
    while True:
        comp = _component(hub, n, joined)
        missing = [i for i in range(n) if i not in comp]
        if not missing:
            break
        cands = []
        for u in sorted(comp):
            if rooms[u].host is not None:
                continue  # nothing is reached through a carved room
            for v in missing:
                if rooms[v].host is not None and rooms[v].host != u:
                    continue
                iv = door_interval(floor, u, v, spec)
                if iv is None:
                    continue
                hosts = ROOM_TYPES[types[v]].hosts
                cands.append(((v in off and u == ci, types[u] not in hosts, types[u] not in _PUBLIC), u, v))
        if not cands:
            raise FloorplanError(f"floor {floor.index}: rooms {types} cannot all be joined by doors")
        # A room with a host type among its neighbours opens off one of them; otherwise any
        # neighbour will do, a public one more often (real plans differ in which room leads on).
        best = min(c[0][:2] for c in cands)
        cands = [c for c in cands if c[0][:2] == best]
        w = np.array([2.0 if not c[0][2] else 1.0 for c in cands])
        _, u, v = cands[int(rng.choice(len(cands), p=w / w.sum()))]
        joined[(u, v)] = "door"


def _open_plan_and_second_doors(floor: FloorLayout, spec: ApartmentSpec, joined: dict[tuple[int, int], str],
                                rng: np.random.Generator) -> dict[tuple[int, int], str]:
    """The `joined` pairs, some made wall-free (open plan), with second doors added: pair -> kind."""
    rooms = floor.rooms
    n = len(rooms)
    types = [r.type for r in rooms]
    t = spec.wall_thickness
    kinds: dict[tuple[int, int], str] = dict(joined)
    for a in range(n):
        for b in range(a + 1, n):
            ta, tb = types[a], types[b]
            if rooms[a].host is not None or rooms[b].host is not None:
                continue
            ivs = shared_between(floor, a, b)
            if not ivs:
                continue
            pair = {ta, tb}
            if pair <= _OPEN_PLAN or (len(pair & _OPEN_PLAN) == 1 and "lobby" in pair):
                longest = max(ivs, key=lambda s: s[3] - s[2])
                if longest[3] - longest[2] - t >= 1.8 and rng.random() < _OPEN_PLAN_P:
                    for k in ((a, b), (b, a)):
                        kinds.pop(k, None)
                    kinds[(a, b)] = "wall-free"
                    continue
            if (a, b) in joined or (b, a) in joined:
                continue
            p = _second_door_p(pair)
            if p > 0.0 and rng.random() < p and door_interval(floor, a, b, spec) is not None:
                kinds[(a, b)] = "door"
    return kinds


def _door_plan(floor: FloorLayout, spec: ApartmentSpec, a: int, b: int, kind: str,
               rng: np.random.Generator) -> DoorPlan:
    """The door between rooms `a` and `b`: a wall-free opening, a wide opening, or a door."""
    t = spec.wall_thickness
    types = [r.type for r in floor.rooms]
    if kind == "wall-free":
        axis, coord, lo, hi = max(shared_between(floor, a, b), key=lambda s: s[3] - s[2])
        return DoorPlan(a, b, axis, coord, (lo + hi) / 2, hi - lo - t, "opening", open_wall=True)
    pair = {types[a], types[b]}
    if pair & _HALLS and pair & _OPEN_PLAN and rng.random() < _WIDE_P:
        width = float(rng.uniform(1.4, 2.2))
        iv = door_interval(floor, a, b, spec, width)
        if iv is not None:
            axis, coord, lo, hi = iv
            return DoorPlan(a, b, axis, coord, float(rng.uniform(lo, hi)), width, "opening")
    axis, coord, lo, hi = door_interval(floor, a, b, spec)
    return DoorPlan(a, b, axis, coord, float(rng.uniform(lo, hi)), spec.door_width)


def _may_lead(via: str, room: str) -> bool:
    """Whether a room of type `room` may open only off a neighbour of type `via`."""
    if room == "bathroom":
        return via in ("bedroom", "childs_room")  # an en-suite bathroom
    return via not in ("staircase", "bathroom", "closet", "pantry_room", "storage_room")


def _second_door_p(pair: set[str]) -> float:
    """Probability that two neighbouring rooms not yet joined get a door between them (a loop)."""
    if "bathroom" in pair and pair & {"bedroom", "childs_room"} and len(pair) == 2:
        return 0.5  # an en-suite bathroom that also opens onto the hall, or a shared one
    if "corridor" in pair:
        # A room that opens off a neighbour may still have a door onto the corridor too.
        return 0.4 if not pair & _PRIVATE_SMALL - {"corridor"} else 0.25
    if "staircase" in pair:
        return 0.2 if pair & _PUBLIC else 0.0
    if pair <= _PRIVATE_SMALL:
        return 0.0
    if pair & {"closet", "storage_room", "pantry_room"}:
        return 0.25  # a closet or store room that opens off a room beside it as well
    if "bathroom" in pair:
        return 0.1
    if pair & _SECOND_DOOR:
        return 0.5
    if pair <= {"bedroom", "childs_room"}:
        return 0.2  # connecting bedrooms are rarer
    return 0.35


def _component(start: int, n: int, joined: dict[tuple[int, int], str]) -> set[int]:
    adj: dict[int, set[int]] = {i: set() for i in range(n)}
    for a, b in joined:
        adj[a].add(b)
        adj[b].add(a)
    seen, todo = {start}, [start]
    while todo:
        for v in adj[todo.pop()]:
            if v not in seen:
                seen.add(v)
                todo.append(v)
    return seen


def _entrance(floor: FloorLayout, spec: ApartmentSpec, door_need: float, rng: np.random.Generator) -> DoorPlan:
    """The front door: in an exterior wall of the hall, the corridor or the most public room that has one."""
    t = spec.wall_thickness
    rank = {n: k for k, n in enumerate(_ENTRANCE_ORDER)}
    order = sorted(range(len(floor.rooms)), key=lambda i: (rank.get(floor.rooms[i].type, len(rank)), i))
    half = spec.door_width / 2 + t / 2 + DOOR_MARGIN + 0.05
    for i in order:
        r = floor.rooms[i]
        if r.type == "staircase" or r.host is not None:
            continue
        ivs = [(axis, coord, lo + half, hi - half) for axis, coord, lo, hi, _ in exterior(floor, i)
               if hi - lo >= 2 * half]
        if ivs:
            axis, coord, lo, hi = ivs[int(rng.integers(len(ivs)))]
            return DoorPlan(i, -1, axis, coord, float(rng.uniform(lo, hi)), spec.door_width, "entrance")
    raise FloorplanError(f"floor {floor.index}: no exterior wall has room for an entrance door")


def _windows(floor: FloorLayout, spec: ApartmentSpec, rng: np.random.Generator) -> list[WindowPlan]:
    """One window in each exterior wall stretch of every room that has room for one."""
    t = spec.wall_thickness
    out = []
    entrances = [d for d in floor.doors if d.kind == "entrance"]
    for i, r in enumerate(floor.rooms):
        for axis, coord, lo, hi, _ in exterior(floor, i):
            ivs = [(lo + t / 2 + 0.25, hi - t / 2 - 0.25)]
            for d in entrances:
                if d.axis == axis and abs(d.coord - coord) < _EPS:
                    ivs = _subtract(ivs, (d.center - d.width / 2 - 0.35, d.center + d.width / 2 + 0.35))
            if r.type == "staircase":
                if axis == "x":
                    continue  # its back holds the flight
                c = r.bbox
                ivs = _subtract(ivs, (c.y0 - 1.0, c.y0 + t / 2 + STAIR_RUN + 0.2))
            ivs = [v for v in ivs if v[1] - v[0] >= 0.5]
            if not ivs:
                continue
            a, b = max(ivs, key=lambda v: v[1] - v[0])
            want = float(rng.uniform(0.6, 0.9)) if r.type in SMALL_TYPES else float(rng.uniform(1.0, 1.8))
            w = min(want, b - a)
            center = (a + b) / 2 if b - a - w < 1e-9 else float(rng.uniform(a + w / 2, b - w / 2))
            sill = {"bathroom": 1.3, "kitchen": 1.05, "closet": 1.3, "pantry_room": 1.3}.get(r.type, 0.85)
            out.append(WindowPlan(i, axis, coord, center, w, sill, DOOR_HEIGHT - sill))
    return out
