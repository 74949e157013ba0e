"""The floorplan's records (rooms, doors, windows, stairs, floors, the building) and their geometry.

What a floor's records say about its walls: the wall lines two rooms share, a room's stretches of
exterior wall, the side of a door's wall line a room lies on, a room's interior polygon and the
floor's footprint outline. A room's interior polygon is the union of its cells shrunk by half a
wall thickness on walled sides; on an open-plan side it reaches the boundary line itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from scenes.errors import FloorplanError
from scenes.floorplan.geometry import _EPS, Rect, _ccw, _edges, _subtract, _union, shared

STAIR_WIDTH = 1.0  # width of a flight of steps
STAIR_RUN = 3.5  # horizontal length of a flight
STAIR_BAND_DEPTH = 4.9  # depth a staircase needs: wall + flight + a landing for its door
STAIR_HOLE = 0.6  # share of the flight, from its top, under an opening in the slab above
DOOR_HEIGHT = 2.1
DOOR_MARGIN = 0.12  # clearance between a door opening and the face of a side wall
OVERSIZE = 1.5  # a room grows to fill its band up to this many times its type's largest area
# The rooms a home shares: they stand together in a band, and the door tree leads on through them.
_PUBLIC = frozenset({"living_room", "kitchen", "dining_room", "lobby", "television_room"})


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
    """One floor: its rooms, the doors and windows in their walls, and its staircase (None without one).

    `index` counts floors from the ground floor (0); `elevation` is the height of its floor level
    above the ground floor's (m). Doors and windows refer to rooms by their index in `rooms`.
    """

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


def shared_between(floor: FloorLayout, a: int, b: int) -> list[tuple[str, float, float, float]]:
    """Every wall-line interval that rooms a and b share."""
    out = []
    for ca in floor.rooms[a].cells:
        for cb in floor.rooms[b].cells:
            s = shared(ca, cb)
            if s is not None:
                out.append(s)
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
