"""Furnishing rooms: which objects a room holds, and where each one stands, arranged by use.

A room's interior is any simple rectilinear polygon (an L-shaped living/dining area as well as a
box). Its walls are the polygon's edges less its door openings and its open-plan edges; furniture
that stands against a wall has its back (-y of its frame, see `scenes.meshes`) to one of them and
its front facing into the room, so every yaw is a multiple of 90 degrees on a rectilinear room
(small free things such as plants and bags excepted).

Furniture is arranged in groups, each tried as a whole at several poses and kept at the first pose
where all of it fits (else at the pose where most of it did): a bed with its head to a wall and
nightstands at its sides; a couch against a wall facing a TV (on a stand or wall-mounted) on the
opposite wall across a coffee table, armchairs at the coffee table's ends; a desk against a wall
with its chair; a dining table in the open with its chairs around it, each turned to the table.
Cabinets, shelves, counters, appliances and bathroom fixtures stand against walls (counters and
kitchen appliances side by side where they can). A piece against a wall stretch with a window
stays below the window's sill. Nothing covers a door's approach zone, an open door leaf or a
stairwell, and a robot (a disc of `ROBOT_RADIUS`) can still walk from every door into the room.
Small items stand on the support surfaces that the meshes of tables, shelves and counters expose.
`scenes.collision` then verifies the result in 3D.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import LineString, MultiLineString, Polygon, box
from shapely.geometry.polygon import orient

from scenes.catalog import COLORS, ObjectCategory, Placement, category
from scenes.errors import ScenesError
from scenes.floorplan import Rect
from scenes.meshes import ObjectModel, Surface, build_object
from scenes.room_types import room_type

ROBOT_RADIUS = 0.25  # half-width of the robot that must get from every door into the room (the default robot is 0.22)
GRID = 0.1  # walkability grid cell (m)
GAP = 0.001  # objects float this far above their support, so exact collision checks stay clean
WALL_GAP = 0.01  # furniture stands this far off the wall face
CLEAR = 0.02  # minimum gap between footprints of furniture
TRIES = 40  # random poses tried per single item
SCAN_STEP = 0.15  # step of the exhaustive scan along the walls after random tries fail (m)
GROUP_TRIES = 16  # poses tried per furniture group
LINE_TOL = 0.3  # a door or window record at most this far from a polygon edge (wall centre line vs face) is in it
DOOR_MARGIN = 0.1  # wall kept free beside a door opening (frame, and a leaf folded flat against the wall)
WINDOW_REACH = 0.3  # how far into the room a window keeps tall furniture off
SILL_GAP = 0.03  # furniture below a window stays this far under its sill
MAX_HEADING = math.radians(25)  # grouped furniture faces its partner's centre at least this well
VIEW = (1.2, 6.0)  # (min, max) free distance from the couch's front to the TV's front (m)
VIEW_BEST = 3.3  # the wall-to-wall distance a couch and its TV are most often found at (m)
CHAIR_KEEP = 0.8  # chairs that do not belong to a dining table keep this far from it (m)
WIDE_OPENING = 1.6  # an approach zone this wide (m) is a wide open-plan opening's
PASSAGE = 1.2  # width of the passage kept clear through the middle of a wide opening's zone (m)
OPENING_STRIP = 0.45  # depth of the strip kept clear along a wide opening (m); doorways are checked 0.3 m deep

# Free-standing things that stand at any angle; all other furniture is aligned to the walls.
_ANY_YAW = frozenset({"potted plant", "backpack", "teddy bear", "sports ball", "suitcase", "umbrella", "handbag",
                      "box", "skateboard", "tennis racket", "baseball bat"})
# Big furniture of which a room holds one at most, whatever its functions ask for.
_SINGLE = frozenset({"bed", "couch", "dining table", "coffee table", "desk", "tv", "tv stand", "bathtub", "toilet",
                     "refrigerator", "oven", "washing machine", "treadmill", "car"})
# Wall furniture that lines up side by side (a kitchen run, a utility wall).
_LINE_UP = frozenset({"counter", "oven", "refrigerator", "sink", "washing machine", "cabinet"})
# Wall furniture a room is not itself without: where random tries fail, every wall position is tried.
_ESSENTIAL = frozenset({"refrigerator", "oven", "counter", "sink", "toilet", "bathtub", "wardrobe", "washing machine"})
# Wall furniture that prefers a corner.
_CORNER = frozenset({"bathtub", "wardrobe", "refrigerator", "bookshelf", "shelf"})

Pose = tuple[float, float, float]  # (x, y, yaw): world centre (m) and yaw about z (rad)


@dataclass
class RoomSite:
    """What placement needs to know about one room (world frame, metres).

    Attributes
    ----------
    interior : Polygon or Rect
        The free interior inside the wall faces: a simple rectilinear shapely Polygon (any
        orientation; counter-clockwise is what scene.json stores), or a Rect, taken as a box.
    keepouts : list of Rect
        Open door leaves, stair flights and stairwells: no furniture, no robot.
    approaches : list of Rect
        The zone in front of each door or opening: no furniture, and they must stay connected.
    openings : list of (axis, coord, lo, hi)
        Doors and open-plan openings in its walls. axis "x": the wall runs along x at y = coord
        (the opening spans x in [lo, hi]); "y": along y at x = coord. coord is the wall's centre
        line, within `LINE_TOL` of the interior's edge.
    open_edges : list of ((x, y), (x, y))
        Boundary segments with no wall (open plan): nothing stands with its back to them.
    windows : list of (axis, coord, lo, hi, sill)
        Windows in its walls, axes as for openings; sill is the sill's height above the floor (m).
        Furniture against that wall stretch stays below the sill.
    """

    room_id: str
    type: str
    secondary: str | None
    interior: Polygon | Rect
    elevation: float
    height: float
    keepouts: list[Rect]
    approaches: list[Rect]
    openings: list[tuple[str, float, float, float]]
    open_edges: list[tuple[tuple[float, float], tuple[float, float]]] = field(default_factory=list)
    windows: list[tuple[str, float, float, float, float]] = field(default_factory=list)


@dataclass
class Placed:
    """A placed object (world frame)."""

    category: str
    mode: str
    model: ObjectModel
    extents: np.ndarray  # (3,) metres
    yaw: float  # radians about z
    center: np.ndarray  # (3,) world centre of its bounding box
    support: str  # "floor" | "wall" | index into the room's list, as "#3" until ids are assigned
    relation: str | None
    color: str
    secondary: str
    state: str | None
    footprint: Polygon

    @property
    def T_world_object(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        T = np.eye(4)
        T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        T[:3, 3] = self.center
        return T

    @property
    def front(self) -> np.ndarray:
        """(2,) unit vector, world frame: the way the object faces (its +y axis)."""
        return np.array([-math.sin(self.yaw), math.cos(self.yaw)])


@dataclass(frozen=True)
class WallRun:
    """A straight stretch of wall face inside a room, without doors or open-plan gaps.

    Attributes
    ----------
    p0 : (2,) float
        Start point on the wall face, world frame (m).
    t : (2,) float
        Unit direction of the run (the interior polygon's edge direction, counter-clockwise).
    n : (2,) float
        Unit normal pointing into the room.
    length : float
        Length of the run (m).
    """

    p0: np.ndarray
    t: np.ndarray
    n: np.ndarray
    length: float

    @property
    def yaw(self) -> float:
        """Yaw of an object whose back is to this wall (its +y along `n`)."""
        return math.atan2(-self.n[0], self.n[1])

    def pose(self, s: float, depth: float) -> Pose:
        """Pose of an object of `depth` whose centre lies `s` m along the run, its back `WALL_GAP` off the face."""
        c = self.p0 + self.t * s + self.n * (WALL_GAP + depth / 2)
        return float(c[0]), float(c[1]), self.yaw

    def along(self, p: np.ndarray) -> float:
        """Distance of point `p` (2,) along the run from its start."""
        return float((np.asarray(p) - self.p0) @ self.t)


def interior_polygon(site: RoomSite) -> Polygon:
    """The site's interior as a counter-clockwise shapely Polygon; a Rect becomes a box."""
    r = site.interior
    poly = box(r.x0, r.y0, r.x1, r.y1) if isinstance(r, Rect) else r
    if not isinstance(poly, Polygon) or poly.is_empty or not poly.is_valid or poly.interiors:
        raise ScenesError(f"room {site.room_id}: interior {poly!r} is not a simple polygon (a Rect or a valid "
                          "shapely Polygon without holes)")
    return orient(poly, 1.0)


def wall_runs(site: RoomSite, poly: Polygon | None = None) -> tuple[list[WallRun], list[tuple[Polygon, float]]]:
    """The room's wall runs, and its windows as (zone in front of the window, sill height).

    A run is an edge of the interior polygon less its door and open-plan openings (each widened
    by `DOOR_MARGIN`) and less its open edges; runs shorter than 0.2 m are left out.
    """
    poly = interior_polygon(site) if poly is None else poly
    pts = np.asarray(poly.exterior.coords, float)
    runs, windows = [], []
    for p, q in zip(pts[:-1], pts[1:]):
        length = float(np.linalg.norm(q - p))
        if length < 1e-9:
            continue
        t = (q - p) / length
        n = np.array([-t[1], t[0]])
        axis = "x" if abs(t[1]) < 1e-9 else "y" if abs(t[0]) < 1e-9 else None
        cuts: list[tuple[float, float]] = []
        if axis is not None:
            k = 0 if axis == "x" else 1  # the world coordinate that runs along the edge
            line = p[1 - k]

            def span(lo: float, hi: float) -> tuple[float, float]:
                a, b = (lo - p[k]) * t[k], (hi - p[k]) * t[k]
                return min(a, b), max(a, b)

            for ax, coord, lo, hi in site.openings:
                if ax == axis and abs(coord - line) <= LINE_TOL:
                    cuts.append(span(lo - DOOR_MARGIN, hi + DOOR_MARGIN))
            for ax, coord, lo, hi, sill in site.windows:
                if ax == axis and abs(coord - line) <= LINE_TOL:
                    a, b = span(lo, hi)
                    a, b = max(a, 0.0), min(b, length)
                    if b > a:
                        e0, e1 = p + t * a, p + t * b
                        zone = Polygon([e0, e1, e1 + n * WINDOW_REACH, e0 + n * WINDOW_REACH])
                        windows.append((zone, float(sill)))
        for a, b in site.open_edges:
            a, b = np.asarray(a, float), np.asarray(b, float)
            if abs((a - p) @ n) <= 0.05 and abs((b - p) @ n) <= 0.05:
                s0, s1 = sorted(((a - p) @ t, (b - p) @ t))
                cuts.append((float(s0), float(s1)))
        lo = 0.0
        # Cuts clipped to the edge: a door further along the same wall line belongs to another edge.
        for a, b in sorted((max(a, 0.0), min(b, length)) for a, b in cuts if b > 0.0 and a < length) \
                + [(length, length)]:
            if a - lo >= 0.2:
                runs.append(WallRun(p + t * lo, t, n, a - lo))
            lo = max(lo, b)
    return runs, windows


def sample_contents(site: RoomSite, clutter: float, rng: np.random.Generator) -> list[str]:
    """The categories a room holds, one entry per instance, from its type's distribution(s).

    A room holds one of each of the big furniture in `_SINGLE` at most (one bed, one dining
    table), even where both of its functions ask for one.
    """
    # A multi-functional room holds much of the furniture of both of its functions.
    share = 1.0 if site.secondary is None else 0.85
    rules = [(r, share) for r in room_type(site.type).objects]
    if site.secondary is not None:
        rules += [(r, share) for r in room_type(site.secondary).objects]
    out: list[str] = []
    for rule, scale in rules:
        if rule.requires is not None and rule.requires not in out:
            continue
        p = rule.p * scale * (2.0 * clutter if rule.clutter else 1.0)
        if rng.random() < min(p, 1.0):
            n = int(rng.integers(rule.count[0], rule.count[1] + 1))
            if rule.category in _SINGLE:
                n = min(n, 1 - out.count(rule.category))
            out += [rule.category] * n
    cap = room_type(site.type).max_objects
    if cap is not None and len(out) > cap:
        keep = np.sort(rng.choice(len(out), size=cap, replace=False))
        out = [out[i] for i in keep]
    lo, hi = room_type(site.type).pictures  # wall decor comes on top of the cap: none of the counted classes
    return out + ["picture"] * int(rng.integers(lo, hi + 1))


def sample_decor(site: RoomSite, rng: np.random.Generator) -> list[str]:
    """The fixtures and household things of a room's type (`RoomType.decor`), one entry per instance."""
    out: list[str] = []
    for rule in room_type(site.type).decor:
        if rng.random() < rule.p:
            out += [rule.category] * int(rng.integers(rule.count[0], rule.count[1] + 1))
    return out


# Centre above the floor (m) of things hung on walls; a radiator hangs low, toilet paper at hand's height.
_HANG_HEIGHT = {"tv": 1.35, "clock": 1.85, "picture": 1.5, "mirror": 1.45, "towel": 1.15, "radiator": 0.45,
                "coat rack": 1.3, "toilet paper": 0.7}
# Things on walls deeper than this (m) stand out into the room: the robot walks round them.
_FLAT = 0.08
_LOW = 0.1  # the lowest that anything hung on a wall comes to the floor (m): a radiator's gap for cleaning


def furnish(site: RoomSite, clutter: float, rng: np.random.Generator) -> list[Placed]:
    """Place a room's sampled contents, arranged by use, then its decor where room is left.

    Items that find no valid pose are left out. Decor is drawn and placed after the furniture, so
    it never takes a wall from the furniture and leaves the furniture's poses as they were.
    """
    room = _Room(site)
    room.arrange(sample_contents(site, clutter, rng), rng)
    room.decorate(sample_decor(site, rng), rng)
    return room.placed


def decorate(site: RoomSite, contents: list[str], decor: list[str], rng: np.random.Generator) -> list[Placed]:
    """`arrange` the contents, then place the decor (`RoomType.decor` categories) where room is left."""
    room = _Room(site)
    room.arrange(contents, rng)
    room.decorate(decor, rng)
    return room.placed


def arrange(site: RoomSite, contents: list[str], rng: np.random.Generator) -> list[Placed]:
    """Place the given categories (one entry per instance) in the room, arranged by use.

    Items that find no valid pose are left out, and so is a TV that cannot face the room's couch.
    """
    room = _Room(site)
    room.arrange(contents, rng)
    return room.placed


def _rank(c: ObjectCategory) -> int:
    modes = {p.mode for p in c.placements}
    if "wall" in modes:
        return 0
    if "free" in modes:
        return 2 if "on" not in modes else 4
    return 5 if "on" in modes else 6


def _area(c: ObjectCategory) -> float:
    e = c.placements[0].extents
    return e[0] * e[1]


@dataclass
class _Lounge:
    """A lounge group's pieces, built before any is placed, and what its attempts share.

    Attributes
    ----------
    couch : Placed
    on_stand, on_wall : Placed or None
        The TV built to stand on its stand (None without a TV or a stand) and to hang on the wall
        (None without a TV).
    base, table : Placed or None
        The TV stand and the coffee table, None where the room has none.
    chairs : list of Placed
        The armchairs.
    gap : float
        Couch front to coffee table (m).
    z_tv : float
        Height of a wall-hung TV's centre over the floor (m).
    chairs_placed : int
        Armchairs that stood in the last attempt run.
    """

    couch: Placed
    on_stand: Placed | None
    on_wall: Placed | None
    base: Placed | None
    table: Placed | None
    chairs: list[Placed]
    gap: float
    z_tv: float
    chairs_placed: int = 0


class _Room:
    def __init__(self, site: RoomSite) -> None:
        self.site = site
        self.placed: list[Placed] = []
        self.poly = interior_polygon(site)
        self.runs, self.windows = wall_runs(site, self.poly)
        self.keep = [box(k.x0, k.y0, k.x1, k.y1) for k in site.keepouts] + \
                    [z for a in site.approaches for z in _approach_zones(a, self.poly)]
        x0, y0, x1, y1 = self.poly.bounds
        nx_, ny_ = max(1, int((x1 - x0) / GRID)), max(1, int((y1 - y0) / GRID))
        self.origin, self.cell = (x0, y0), ((x1 - x0) / nx_, (y1 - y0) / ny_)
        xs = x0 + (np.arange(nx_) + 0.5) * self.cell[0]
        ys = y0 + (np.arange(ny_) + 0.5) * self.cell[1]
        self.gx, self.gy = np.meshgrid(xs, ys)
        # The robot's centre keeps ROBOT_RADIUS off every wall face; across an open edge it walks on.
        walls = LineString(self.poly.exterior.coords)
        if site.open_edges:
            walls = walls.difference(MultiLineString([list(e) for e in site.open_edges]).buffer(0.02))
        self.free = shapely.contains_xy(self.poly, self.gx, self.gy)
        if not walls.is_empty:
            self.free &= ~shapely.contains_xy(walls.buffer(ROBOT_RADIUS), self.gx, self.gy)
        for k in site.keepouts:
            self.free &= ~_in_rect(self.gx, self.gy, k, ROBOT_RADIUS)
        self.doors = [_in_rect(self.gx, self.gy, a, 0.0) for a in site.approaches]
        self.floor_items: list[int] = []
        self.mounted: list[int] = []
        self.on_surface: dict[tuple[int, int], list[Polygon]] = {}

    # -- the arrangement ----------------------------------------------------------------------

    def arrange(self, wanted: list[str], rng: np.random.Generator) -> None:
        """Groups first (the room's main furniture), then walls, the dining table, the rest."""
        todo = Counter(wanted)
        chairs = todo.pop("chair", 0)
        n_desk = min(chairs, 1) if todo["desk"] else 0
        n_dining = min(chairs - n_desk, 6) if todo["dining table"] else 0
        n_lounge = min(chairs - n_desk - n_dining, 2) if todo["couch"] else 0
        spare = chairs - n_desk - n_dining - n_lounge
        if todo.pop("bed", 0):
            n = todo.pop("nightstand", 0)
            self._bed_group(n, rng)
        if todo.pop("couch", 0):
            tv, stand, coffee = todo.pop("tv", 0), todo.pop("tv stand", 0), todo.pop("coffee table", 0)
            spare += n_lounge - self._lounge(tv > 0, stand > 0, coffee > 0, n_lounge, rng)
        if todo.pop("desk", 0):
            spare += n_desk - self._desk_group(n_desk, rng)
        dining = todo.pop("dining table", 0)
        if dining and self.site.type == "dining_room":
            spare += self._dining_spare(n_dining, rng)
            dining = 0
        rest = [c for c in wanted if c in todo]
        order = sorted(range(len(rest)), key=lambda i: (_rank(category(rest[i])), -_area(category(rest[i])), i))
        # A bathroom's toilet and sink before its bathtub, which would otherwise take the best wall.
        walls = sorted((rest[i] for i in order if _rank(category(rest[i])) == 0), key=lambda c: c == "bathtub")
        for name in walls:
            self.place(category(name), rng)
        if dining:
            spare += self._dining_spare(n_dining, rng)
        for i in order:
            if _rank(category(rest[i])) == 2:
                self.place(category(rest[i]), rng)
        for _ in range(spare):
            self._spare_chair(rng)
        for i in order:
            if _rank(category(rest[i])) > 2:
                self.place(category(rest[i]), rng)

    def decorate(self, wanted: list[str], rng: np.random.Generator) -> None:
        """Decor after all else: what stands against walls, then on the floor, on walls, on supports.

        Toilet paper hangs beside the toilet (none without one), a bath mat lies in front of the
        bathtub or the sink where it can, else anywhere it fits.
        """
        order = {0: 0, 2: 1, 6: 2, 5: 3}
        for name in sorted(wanted, key=lambda c: (order[_rank(category(c))], -_area(category(c)), c)):
            if name == "toilet paper":
                self._by_toilet(rng)
            elif name == "bath mat":
                self._bath_mat(rng)
            else:
                self.place(category(name), rng)

    def _by_toilet(self, rng: np.random.Generator) -> bool:
        """Toilet paper on the wall at the toilet's side, at hand's height."""
        toilet = next((p for p in self.placed if p.category == "toilet"), None)
        item = self._first(category("toilet paper"), rng)
        if toilet is None or item is None:
            return False
        for sgn in rng.permutation([1.0, -1.0]):
            pose = _beside(toilet, item, float(sgn), 0.12)
            if self._backed(item, pose) and self._hang(item, *pose, _HANG_HEIGHT["toilet paper"]):
                return True
        return False

    def _bath_mat(self, rng: np.random.Generator) -> bool:
        """A bath mat in front of the bathtub or the sink, else anywhere on the floor it fits."""
        for _, mat in self._variants(category("bath mat"), rng):
            for name in ("bathtub", "sink"):
                for fixture in (p for p in self.placed if p.category == name and p.support == "floor"):
                    x, y = _local_to_world(fixture, 0.0, fixture.extents[1] / 2 + 0.05 + mat.extents[1] / 2)
                    if self._try_floor(mat, x, y, fixture.yaw):
                        return True
            if self._free(mat, category("bath mat").placements[0], rng):
                return True
        return False

    # -- groups -------------------------------------------------------------------------------

    def _best_of(self, attempts: Iterable[Callable[[], int]], full: int) -> int:
        """Run group attempts (each returns how much of its group it placed, < 1: nothing kept).

        The first attempt that places `full` stays; otherwise the best one is placed again (an
        attempt draws no random numbers, so it replays exactly). Returns the count kept.
        """
        best, best_attempt = 0, None
        for attempt in attempts:
            mark = self._mark()
            got = attempt()
            if got >= full:
                return got
            if got > best:
                best, best_attempt = got, attempt
            self._undo(mark)
        if best_attempt is None:
            return 0
        return best_attempt()

    def _mark(self) -> tuple[int, int, int, int, np.ndarray]:
        return len(self.placed), len(self.floor_items), len(self.mounted), len(self.keep), self.free.copy()

    def _undo(self, mark: tuple[int, int, int, int, np.ndarray]) -> None:
        n, nf, nm, nk, free = mark
        del self.placed[n:], self.floor_items[nf:], self.mounted[nm:], self.keep[nk:]
        for key in [k for k in self.on_surface if k[0] >= n]:
            del self.on_surface[key]
        self.free = free

    def _bed_group(self, nightstands: int, rng: np.random.Generator) -> None:
        """A bed with its head against a wall, nightstands at its sides, their backs to the same wall."""
        for _, bed in self._variants(category("bed"), rng):
            stands = [item for item in (self._first(category("nightstand"), rng) for _ in range(nightstands)) if item]
            poses = [p for p in (self._wall_pose(bed, rng, corner=k < 2) for k in range(GROUP_TRIES)) if p]

            def attempt(pose: Pose, sides: tuple[float, float]) -> Callable[[], int]:
                def run() -> int:
                    if not self._try_floor(bed, *pose):
                        return 0
                    got, free_sides = 1, list(sides)
                    for item in stands:
                        for sgn in free_sides:
                            side = _beside(bed, item, sgn, 0.05)
                            if self._backed(item, side) and self._try_floor(item, *side):
                                got += 1
                                free_sides.remove(sgn)
                                break
                    return got
                return run

            sides = [(1.0, -1.0) if rng.random() < 0.5 else (-1.0, 1.0) for _ in poses]
            if self._best_of((attempt(p, s) for p, s in zip(poses, sides)), 1 + len(stands)):
                return
            if self._best_of((attempt(p, (1.0, -1.0)) for p in self._scan(bed, rng)), 1):
                return

    def _lounge(self, tv: bool, stand: bool, coffee: bool, n_chairs: int, rng: np.random.Generator) -> int:
        """A couch facing a TV on the opposite wall across a coffee table; armchairs at the table's ends.

        A TV on its stand is tried first, then on the wall (its stand then stands elsewhere).
        Without a TV pose facing the couch, the TV is left out (the stand then stands against a
        wall elsewhere); where the couch finds no place at all, the others stand on their own.
        Returns the number of armchairs placed.
        """
        couch = self._first(category("couch"), rng, "wall")
        if couch is None:
            return 0
        lg = _Lounge(
            couch,
            on_stand=self._first(category("tv"), rng, "on") if tv and stand else None,
            on_wall=self._first(category("tv"), rng, "wall_mounted") if tv else None,
            base=self._first(category("tv stand"), rng) if stand else None,
            table=self._first(category("coffee table"), rng) if coffee else None,
            chairs=[self._first(category("chair"), rng) for _ in range(n_chairs)],
            gap=float(rng.choice([0.45, 0.4, 0.55])),
            z_tv=1.3 + float(rng.uniform(-0.1, 0.1)))
        if self._lounge_facing(lg, rng) or self._lounge_alone(lg, rng):
            return lg.chairs_placed
        # No couch at all: its companions stand as they would in a room without one.
        for name, wanted in (("tv stand", stand), ("coffee table", coffee), ("tv", tv)):
            if wanted:
                self.place(category(name), rng)
        return 0

    def _lounge_facing(self, lg: _Lounge, rng: np.random.Generator) -> bool:
        """The couch facing its TV (on the stand, else on the wall), or False where no pair of walls lets it."""
        couch = lg.couch
        configs = [(lg.on_stand, lg.base), (lg.on_wall, None)] if lg.on_stand is not None else [(lg.on_wall, lg.base)]
        for screen, stood in configs:
            far = stood if stood is not None else screen
            if far is None:
                continue
            full = 1 + (screen is not None) + (stood is not None) + (lg.table is not None) + len(lg.chairs)
            pairs = [(a, b) for a in self.runs for b in self.runs
                     if float(a.n @ b.n) < -0.99 and self._couch_span(a, b, couch, far) is not None]
            if pairs:
                # A couch looks at a TV a few metres away, not across a whole open-plan floor.
                sep = np.array([float((b.p0 - a.p0) @ a.n) for a, b in pairs])
                weights = np.exp(-(((sep - VIEW_BEST) / 1.0) ** 2)) + 1e-9
                # Most tries near the usual distance, the last ones at any (an odd room may have no such pair).
                picks = np.concatenate([rng.choice(len(pairs), size=GROUP_TRIES, p=weights / weights.sum()),
                                        rng.integers(len(pairs), size=GROUP_TRIES // 2)])
                uv = rng.random((len(picks), 2))
                if self._best_of((self._facing(lg, *pairs[k], float(u), float(v), screen, stood)
                                  for k, (u, v) in zip(picks, uv)), full):
                    if lg.base is not None and stood is None:
                        self.place(category("tv stand"), rng)
                    return True
        return False

    def _facing(self, lg: _Lounge, a: WallRun, b: WallRun, u: float, v: float, screen: Placed | None,
                base: Placed | None) -> Callable[[], int]:
        """An attempt: the couch on run `a` (`u`: where in its span) facing `base`, or else `screen`, on
        run `b` (`v`: where in the stretch that still faces the couch), the TV on its stand or hung."""
        far = base if base is not None else screen

        def run() -> int:
            lg.chairs_placed = 0
            poses = self._facing_poses(lg.couch, a, b, u, v, far)
            if poses is None:
                return 0
            c, f, corridor = poses
            if base is not None and screen is not None and not self._below_sills(
                    _footprint(*f, base.extents), 2 * GAP + base.extents[2] + screen.extents[2]):
                return 0  # the TV on its stand would stand in front of a window
            if not self._try_floor(lg.couch, *c):
                return 0
            if base is not None and not self._try_floor(base, *f):
                return 0
            if screen is not None and not (self._on_support(screen, base) if base is not None
                                           else self._hang(screen, f[0], f[1], f[2], lg.z_tv)):
                return 0
            got = 2 + (base is not None) + self._lounge_members(lg)
            self.keep.append(corridor)
            return got

        return run

    def _facing_poses(self, couch: Placed, a: WallRun, b: WallRun, u: float, v: float,
                      far: Placed) -> tuple[Pose, Pose, Polygon] | None:
        """(couch pose, pose of `far`, the free view between them) for `_facing`, or None where they
        would not face each other within `VIEW` and `MAX_HEADING` or a wall corner stands between them."""
        w_far, d_far = far.extents[0], far.extents[1]
        c_lo, c_hi = self._couch_span(a, b, couch, far)
        s_couch = c_lo + u * (c_hi - c_lo)
        c = a.pose(s_couch, couch.extents[1])
        # The TV anywhere along its wall that still faces the couch (v: where in that stretch).
        reach = math.tan(MAX_HEADING) * (float((b.p0 - a.p0) @ a.n) - couch.extents[1] / 2 - d_far / 2)
        s_proj = b.along(np.array(c[:2]))
        s_lo = max(s_proj - reach, WALL_GAP + w_far / 2)
        s_hi = min(s_proj + reach, b.length - WALL_GAP - w_far / 2)
        if s_hi < s_lo:
            return None
        s_far = s_lo + v * (s_hi - s_lo)
        f = b.pose(s_far, d_far)
        sep = float((np.array(f[:2]) - np.array(c[:2])) @ a.n)
        off = float(abs((np.array(f[:2]) - np.array(c[:2])) @ a.t))
        view = sep - couch.extents[1] / 2 - d_far / 2
        if not VIEW[0] <= view <= VIEW[1] or math.atan2(off, sep) > MAX_HEADING:
            return None
        lo = min(s_couch - couch.extents[0] / 2, a.along(b.p0 + b.t * (s_far - w_far / 2)),
                 a.along(b.p0 + b.t * (s_far + w_far / 2)))
        hi = max(s_couch + couch.extents[0] / 2, a.along(b.p0 + b.t * (s_far - w_far / 2)),
                 a.along(b.p0 + b.t * (s_far + w_far / 2)))
        front = a.p0 + a.n * (WALL_GAP + couch.extents[1])
        span = [front + a.t * lo, front + a.t * hi]
        corridor = Polygon([*span, span[1] + a.n * (view - 0.02), span[0] + a.n * (view - 0.02)])
        if not self.poly.contains(corridor):
            return None  # a wall corner stands between them
        return c, f, corridor

    def _lounge_alone(self, lg: _Lounge, rng: np.random.Generator) -> bool:
        """No TV faces the couch: a couch alone against a wall; its stand goes elsewhere, its TV nowhere."""
        couch = lg.couch
        poses = [p for p in (self._wall_pose(couch, rng) for _ in range(GROUP_TRIES)) if p]

        def alone(pose: Pose) -> Callable[[], int]:
            def run() -> int:
                lg.chairs_placed = 0
                if not self._try_floor(couch, *pose):
                    return 0
                return 1 + self._lounge_members(lg)
            return run

        if self._best_of((alone(p) for p in poses), 1 + (lg.table is not None) + len(lg.chairs)) or \
                self._best_of((alone(p) for p in self._scan(couch, rng)), 1):
            if lg.base is not None:
                self.place(category("tv stand"), rng)
            return True
        return False

    def _lounge_members(self, lg: _Lounge) -> int:
        """Coffee table and armchairs in front of the placed couch; returns how many stood."""
        couch, table = lg.couch, lg.table
        got = 0
        if table is not None:
            x, y = _local_to_world(couch, 0.0, couch.extents[1] / 2 + lg.gap + table.extents[1] / 2)
            if self._try_floor(table, x, y, couch.yaw):
                got += 1
        placed_chairs = 0
        for k, chair in enumerate(lg.chairs):
            sgn = 1.0 if k == 0 else -1.0
            if table is not None and any(p is table for p in self.placed):
                lx = sgn * (table.extents[0] / 2 + 0.3 + chair.extents[1] / 2)
                x, y = _local_to_world(table, lx, 0.0)
                cand = (x, y, table.yaw + sgn * math.pi / 2)
            else:
                cand = _beside(couch, chair, sgn, 0.15)
            if self._try_floor(chair, *cand):
                placed_chairs += 1
        lg.chairs_placed = placed_chairs
        return got + placed_chairs

    @staticmethod
    def _couch_span(a: WallRun, b: WallRun, couch: Placed, far: Placed) -> tuple[float, float] | None:
        """Where along run `a` the couch's centre may lie to face `far` (a TV or its stand) on run `b`."""
        sep = float((b.p0 - a.p0) @ a.n)
        if sep <= 0 or a.length < couch.extents[0] + 2 * WALL_GAP or b.length < far.extents[0] + 2 * WALL_GAP:
            return None
        reach = math.tan(MAX_HEADING) * (sep - couch.extents[1] / 2 - far.extents[1] / 2)
        ends = sorted(a.along(b.p0 + b.t * s) for s in (WALL_GAP + far.extents[0] / 2,
                                                        b.length - WALL_GAP - far.extents[0] / 2))
        lo = max(WALL_GAP + couch.extents[0] / 2, ends[0] - reach)
        hi = min(a.length - WALL_GAP - couch.extents[0] / 2, ends[1] + reach)
        return (lo, hi) if hi >= lo else None

    def _desk_group(self, n_chairs: int, rng: np.random.Generator) -> int:
        """A desk against a wall with its chair drawn up, facing it; returns the chairs placed (0 or 1)."""
        desk = self._first(category("desk"), rng)
        chair = self._first(category("chair"), rng) if n_chairs else None
        if desk is None:
            return 0
        poses = [p for p in (self._wall_pose(desk, rng) for _ in range(GROUP_TRIES)) if p]

        def attempt(pose: Pose) -> Callable[[], int]:
            def run() -> int:
                if not self._try_floor(desk, *pose):
                    return 0
                if chair is None:
                    return 1
                x, y = _local_to_world(desk, 0.0, desk.extents[1] / 2 + 0.04 + chair.extents[1] / 2)
                return 1 + self._try_floor(chair, x, y, desk.yaw + math.pi)
            return run

        got = self._best_of((attempt(p) for p in poses), 1 + (chair is not None)) or \
            self._best_of((attempt(p) for p in self._scan(desk, rng)), 1)
        return max(got - 1, 0)

    def _dining_group(self, n_chairs: int, rng: np.random.Generator) -> int:
        """A dining table in the open, aligned to the walls, its chairs around it turned to it.

        Returns the number of chairs placed. Chairs sit square to the table's edges, at most as
        far off its middle as keeps each one facing the table's centre within `MAX_HEADING`.
        """
        table = self._first(category("dining table"), rng)
        if table is None:
            return 0
        look = self._look(category("chair"), rng)  # a dining set: chairs alike
        chairs = [self._build(category("chair"), category("chair").placements[0], look, rng) for _ in range(n_chairs)]
        slots = _dining_slots(table, chairs[0]) if chairs else []
        reach = table.extents[1] / 2 + (0.04 + chairs[0].extents[1] + 0.1 if chairs else 0.1)
        spots = self._open_spots(reach, GROUP_TRIES, rng)
        counted = {"chairs": 0}

        def attempt(x: float, y: float, yaw: float, order: list[int]) -> Callable[[], int]:
            def run() -> int:
                counted["chairs"] = 0
                others = [p.footprint for p in self.placed if p.category == "chair"]
                if not self._try_floor(table, x, y, yaw):
                    return 0
                if any(table.footprint.distance(f) < CHAIR_KEEP for f in others):
                    return 0
                free_slots = list(order)
                for chair in chairs:
                    for k in free_slots:
                        lx, ly, turn = slots[k]
                        if self._try_floor(chair, *_local_to_world(table, lx, ly), table.yaw + turn):
                            free_slots.remove(k)
                            counted["chairs"] += 1
                            break
                return 1 + counted["chairs"]
            return run

        attempts = [attempt(x, y, float(rng.integers(2)) * math.pi / 2, _slot_order(slots, rng)) for x, y in spots]
        self._best_of(attempts, 1 + len(chairs))
        return counted["chairs"]

    def _dining_spare(self, n_chairs: int, rng: np.random.Generator) -> int:
        """Place the dining group; returns its chairs left over, which then stand elsewhere.

        Chairs whose table found no place go with it: a row of chairs along a kitchen wall with
        no table to sit at is no kitchen of a real home.
        """
        got = self._dining_group(n_chairs, rng)
        return n_chairs - got if any(p.category == "dining table" for p in self.placed) else 0

    def _spare_chair(self, rng: np.random.Generator) -> None:
        """A chair that belongs to no table: back to a wall, facing into the room, clear of the dining table."""
        chair = self._first(category("chair"), rng)
        if chair is None:
            return
        tables = [p.footprint for p in self.placed if p.category == "dining table"]
        for _ in range(TRIES):
            pose = self._wall_pose(chair, rng)
            if pose is None:
                continue
            fp = _footprint(*pose, chair.extents)
            if any(fp.distance(t) < CHAIR_KEEP for t in tables):
                continue
            if self._try_floor(chair, *pose):
                return

    # -- single items -------------------------------------------------------------------------

    def _look(self, cat: ObjectCategory, rng: np.random.Generator) -> tuple[str, str, str | None]:
        """(colour, secondary colour, state) of one instance."""
        color = str(rng.choice(cat.colors))
        secondary = str(rng.choice(cat.secondary))
        state = None
        if cat.states:
            p = np.full(len(cat.states), 0.3 / max(len(cat.states) - 1, 1))
            p[0] = 0.7 if len(cat.states) > 1 else 1.0
            state = str(cat.states[int(rng.choice(len(cat.states), p=p / p.sum()))])
        return color, secondary, state

    def _build(self, cat: ObjectCategory, pl: Placement, look: tuple[str, str, str | None],
               rng: np.random.Generator) -> Placed:
        color, secondary, state = look
        extents = np.array(pl.extents) * (1.0 + rng.uniform(-cat.jitter, cat.jitter, 3))
        if cat.name == "laptop" and state == "closed":
            extents[2] = 0.02
        model = build_object(cat.name, extents, COLORS[color], COLORS[secondary], state)
        return Placed(cat.name, pl.mode, model, extents, 0.0, np.zeros(3), "floor", None, color, secondary, state,
                      Polygon())

    def _variants(self, cat: ObjectCategory, rng: np.random.Generator,
                  mode: str | None = None) -> Iterator[tuple[Placement, Placed]]:
        """One instance in each of its ways of standing (of `mode` only, if given), the weighted pick first."""
        placements = [p for p in cat.placements if mode is None or p.mode == mode]
        if not placements:
            return
        weights = np.array([p.weight for p in placements])
        first = int(rng.choice(len(placements), p=weights / weights.sum()))
        look = self._look(cat, rng)
        for pl in [placements[first]] + [p for j, p in enumerate(placements) if j != first]:
            yield pl, self._build(cat, pl, look, rng)

    def _first(self, cat: ObjectCategory, rng: np.random.Generator, mode: str | None = None) -> Placed | None:
        """One instance in its weighted pick of its ways of standing (of `mode` only, if given)."""
        return next((item for _, item in self._variants(cat, rng, mode)), None)

    def place(self, cat: ObjectCategory, rng: np.random.Generator) -> bool:
        """Place one instance of `cat` on its own: its ways of standing in turn until one fits."""
        for pl, item in self._variants(cat, rng):
            mode = {"wall": self._wall, "free": self._free, "on": self._on, "wall_mounted": self._mounted}[pl.mode]
            if mode(item, pl, rng):
                return True
        return False

    def _wall_pose(self, item: Placed, rng: np.random.Generator, corner: bool = False) -> Pose | None:
        """A random pose with the item's back to a wall run long enough for it (in a corner if asked)."""
        fits = [r for r in self.runs if r.length >= item.extents[0] + 2 * WALL_GAP]
        if not fits:
            return None
        weights = np.array([r.length for r in fits])
        run = fits[int(rng.choice(len(fits), p=weights / weights.sum()))]
        u = float(rng.integers(2)) if corner else float(rng.random())
        return run.pose(WALL_GAP + item.extents[0] / 2 + u * (run.length - item.extents[0] - 2 * WALL_GAP),
                        item.extents[1])

    def _wall(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        snug = self._lined_up(item) if item.category in _LINE_UP else []
        corner = item.category in _CORNER
        for k in range(len(snug) + TRIES):
            pose = snug[k] if k < len(snug) else self._wall_pose(item, rng, corner and k - len(snug) < 4)
            if pose is not None and self._try_floor(item, *pose):
                return True
        if item.category in _ESSENTIAL:
            return any(self._try_floor(item, *pose) for pose in self._scan(item, rng))
        return False

    def _scan(self, item: Placed, rng: np.random.Generator) -> Iterator[Pose]:
        """Every `SCAN_STEP` along every wall run the item fits (runs in random order): where random tries missed."""
        for k in rng.permutation(len(self.runs)):
            run = self.runs[k]
            room = run.length - item.extents[0] - 2 * WALL_GAP
            if room < 0:
                continue
            for s in np.append(np.arange(0.0, room, SCAN_STEP), room):
                yield run.pose(WALL_GAP + item.extents[0] / 2 + float(s), item.extents[1])

    def _lined_up(self, item: Placed) -> list[Pose]:
        """Poses flush beside wall furniture of a kitchen or utility run, backs to the same wall."""
        out = []
        for other in self.placed:
            if other.category in _LINE_UP and other.support == "floor":
                out += [_beside(other, item, sgn, CLEAR + 0.005) for sgn in (1.0, -1.0)]
        return [p for p in out if self._backed(item, p)]

    def _backed(self, item: Placed, pose: Pose) -> bool:
        """Whether the item's whole back, at `pose`, stands against one wall run (not an open edge or a doorway)."""
        x, y, yaw = pose
        front, right = np.array([-math.sin(yaw), math.cos(yaw)]), np.array([math.cos(yaw), math.sin(yaw)])
        back = np.array([x, y]) - front * item.extents[1] / 2
        corners = [back - right * item.extents[0] / 2, back + right * item.extents[0] / 2]
        return any(float(r.n @ front) > 0.99 and all(abs(float((c - r.p0) @ r.n) - WALL_GAP) < 1e-6 and
                                                     -1e-6 <= r.along(c) <= r.length + 1e-6 for c in corners)
                   for r in self.runs)

    def _free(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        x0, y0, x1, y1 = self.poly.bounds
        half = 0.5 * max(item.extents[0], item.extents[1])
        if x1 - x0 < 2 * half or y1 - y0 < 2 * half:
            return False
        for _ in range(TRIES):
            yaw = float(rng.integers(4)) * math.pi / 2
            if item.category in _ANY_YAW:
                yaw = float(rng.uniform(-math.pi, math.pi))
            cand = (float(rng.uniform(x0 + half, x1 - half)), float(rng.uniform(y0 + half, y1 - half)), yaw)
            if self._try_floor(item, *cand):
                return True
        return False

    def _open_spots(self, reach: float, n: int, rng: np.random.Generator) -> list[tuple[float, float]]:
        """`n` points of the floor that furniture may cover, drawn by clearance^4 among those `reach` m clear."""
        room = shapely.contains_xy(self.poly, self.gx, self.gy)
        for geom in self.keep + [self.placed[j].footprint for j in self.floor_items]:
            room &= ~self._cells(geom)
        clearance = ndimage.distance_transform_edt(np.pad(room, 1))[1:-1, 1:-1] * min(self.cell)
        ok = room & (clearance >= reach)
        if not ok.any():
            ok = room
        if not ok.any():
            return []
        w = (clearance[ok] ** 4).astype(float)
        idx = rng.choice(int(ok.sum()), size=n, p=w / w.sum())
        xs, ys = self.gx[ok][idx], self.gy[ok][idx]
        jitter = rng.uniform(-0.5, 0.5, (n, 2)) * self.cell
        return [(float(x + dx), float(y + dy)) for x, y, (dx, dy) in zip(xs, ys, jitter)]

    def _try_floor(self, item: Placed, x: float, y: float, yaw: float, support: str = "floor") -> bool:
        fp = _footprint(x, y, yaw, item.extents)
        if not self.poly.contains(fp):
            return False
        if self.floor_items and shapely.dwithin(fp, [self.placed[j].footprint for j in self.floor_items], CLEAR).any():
            return False
        if self.keep and shapely.intersects(fp, self.keep).any():
            return False
        top = GAP + item.extents[2]
        if not self._below_sills(fp, top):
            return False
        lo = np.array([*fp.bounds[:2], self.site.elevation])
        hi = np.array([*fp.bounds[2:], self.site.elevation + top])
        if any(_boxes_overlap(lo, hi, self.placed[j]) for j in self.mounted):
            return False
        blocked = self._cells(fp.buffer(ROBOT_RADIUS))
        free = self.free & ~blocked
        if not self._walkable(free):
            return False
        self.free = free
        item.yaw, item.footprint, item.support = yaw, fp, support
        item.center = np.array([x, y, self.site.elevation + GAP + item.extents[2] / 2])
        self.floor_items.append(len(self.placed))
        self.placed.append(item)
        return True

    def _below_sills(self, fp: Polygon, top: float) -> bool:
        """Whether a footprint `fp` reaching `top` m above the floor stays below every window it stands at."""
        return not any(top > sill - SILL_GAP and fp.intersects(zone) for zone, sill in self.windows)

    def _cells(self, geom: Polygon) -> np.ndarray:
        """(ny, nx) bool: the grid cells whose centres lie in `geom` (only its bounding window is tested)."""
        out = np.zeros(self.gx.shape, bool)
        bx0, by0, bx1, by1 = geom.bounds
        j0 = max(0, int((bx0 - self.origin[0]) / self.cell[0]))
        j1 = min(out.shape[1], int((bx1 - self.origin[0]) / self.cell[0]) + 1)
        i0 = max(0, int((by0 - self.origin[1]) / self.cell[1]))
        i1 = min(out.shape[0], int((by1 - self.origin[1]) / self.cell[1]) + 1)
        if i1 > i0 and j1 > j0:
            out[i0:i1, j0:j1] = shapely.contains_xy(geom, self.gx[i0:i1, j0:j1], self.gy[i0:i1, j0:j1])
        return out

    def _walkable(self, free: np.ndarray) -> bool:
        """Every door reaches the others and most of the room's free floor."""
        if not self.doors:
            return free.sum() > 0 or not self.free.any()
        labels, _ = ndimage.label(free)
        comps = []
        for zone in self.doors:
            ids = np.unique(labels[zone & free])
            ids = ids[ids > 0]
            if len(ids) == 0:
                return False
            comps.append(set(ids.tolist()))
        common = set.intersection(*comps)
        if not common:
            return False
        reach = np.isin(labels, list(common)).sum()
        return reach >= 0.5 * free.sum()

    def _fits_on(self, item: Placed, names: Iterable[str]) -> list[tuple[int, int, Surface]]:
        """(placed index, surface index, surface) of every surface of the named supports the item fits on."""
        out: list[tuple[int, int, Surface]] = []
        for name in names:
            for j, s in enumerate(self.placed):
                if s.category != name:
                    continue
                for k, surf in enumerate(s.model.surfaces):
                    rect_w, rect_d = surf.rect[2] - surf.rect[0], surf.rect[3] - surf.rect[1]
                    if surf.clearance >= item.extents[2] + 0.01 and min(rect_w, rect_d) >= min(item.extents[:2]) \
                            and max(rect_w, rect_d) >= max(item.extents[:2]):
                        out.append((j, k, surf))
            if out:
                break
        return out

    def _on(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        candidates = self._fits_on(item, pl.supports)
        if not candidates:
            return False
        for _ in range(TRIES):
            j, k, surf = candidates[int(rng.integers(len(candidates)))]
            # A TV faces the way its stand does; other small things lie at any right angle.
            turn = 0.0 if item.category == "tv" else float(rng.integers(4)) * math.pi / 2
            w, d = (item.extents[0], item.extents[1]) if turn % math.pi == 0 else (item.extents[1], item.extents[0])
            x0, y0, x1, y1 = surf.rect
            if x1 - x0 < w or y1 - y0 < d:
                continue
            lx, ly = float(rng.uniform(x0 + w / 2, x1 - w / 2)), float(rng.uniform(y0 + d / 2, y1 - d / 2))
            if self._set_on(item, j, k, lx, ly, turn):
                return True
        return False

    def _on_support(self, item: Placed, support: Placed) -> bool:
        """Stand `item` in the middle of `support`'s first surface it fits on, facing the way the support does."""
        j = next(i for i, p in enumerate(self.placed) if p is support)
        for jj, k, surf in self._fits_on(item, [support.category]):
            x0, y0, x1, y1 = surf.rect
            if jj == j and x1 - x0 >= item.extents[0] and y1 - y0 >= item.extents[1]:
                return self._set_on(item, j, k, (x0 + x1) / 2, (y0 + y1) / 2, 0.0)
        return False

    def _set_on(self, item: Placed, j: int, k: int, lx: float, ly: float, turn: float) -> bool:
        sup, surf = self.placed[j], self.placed[j].model.surfaces[k]
        x, y = _local_to_world(sup, lx, ly)
        yaw = sup.yaw + turn
        fp = _footprint(x, y, yaw, item.extents)
        taken = self.on_surface.setdefault((j, k), [])
        if any(fp.buffer(0.01).intersects(o) for o in taken):
            return False
        z = sup.center[2] + surf.z + GAP + item.extents[2] / 2
        lo = np.array([*fp.bounds[:2], z - item.extents[2] / 2])
        hi = np.array([*fp.bounds[2:], z + item.extents[2] / 2])
        if any(_boxes_overlap(lo, hi, self.placed[m]) for m in self.mounted):
            return False  # a TV or picture already hangs over this spot of the surface
        taken.append(fp)
        item.yaw, item.footprint, item.support = yaw, fp, f"#{j}"
        item.relation = surf.relation
        item.center = np.array([x, y, z])
        self.placed.append(item)
        return True

    def _mounted(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        for _ in range(TRIES):
            pose = self._wall_pose(item, rng)
            if pose is None:
                return False
            z_mid = _HANG_HEIGHT.get(item.category, 1.6) + float(rng.uniform(-0.1, 0.1))
            z_mid = max(z_mid, item.extents[2] / 2 + _LOW)  # a tall radiator hangs higher
            if self._hang(item, *pose, z_mid):
                return True
        return False

    def _hang(self, item: Placed, x: float, y: float, yaw: float, z_mid: float) -> bool:
        """Mount the item on the wall behind pose (x, y, yaw), its centre `z_mid` above the floor."""
        z = self.site.elevation + z_mid
        if z + item.extents[2] / 2 > self.site.elevation + self.site.height - 0.05:
            return False
        fp = _footprint(x, y, yaw, item.extents)
        if not self.poly.contains(fp) or any(fp.intersects(k) for k in self.keep):
            return False
        if not self._below_sills(fp, z_mid + item.extents[2] / 2):
            return False  # only what stays below the sill (a radiator) hangs at a window
        lo = np.array([*fp.bounds[:2], z - item.extents[2] / 2])
        hi = np.array([*fp.bounds[2:], z + item.extents[2] / 2])
        if any(_boxes_overlap(lo, hi, o) for o in self.placed):
            return False
        if item.extents[1] > _FLAT:
            free = self.free & ~self._cells(fp.buffer(ROBOT_RADIUS))
            if not self._walkable(free):
                return False
            self.free = free
        item.yaw, item.footprint, item.support = yaw, fp, "wall"
        item.center = np.array([x, y, z])
        self.mounted.append(len(self.placed))
        self.placed.append(item)
        return True


def _approach_zones(a: Rect, poly: Polygon) -> list[Polygon]:
    """What furniture keeps off in front of a door or opening with approach zone `a`.

    A door's whole zone. A wide open-plan opening keeps a passage of `PASSAGE` m in its middle
    over the zone's depth and a `OPENING_STRIP` m strip along its whole width; the rest of its
    zone is wall that a narrow kitchen needs for its counters and fridge.
    """
    whole = box(a.x0, a.y0, a.x1, a.y1)
    along_x = a.x1 - a.x0 >= a.y1 - a.y0
    width = max(a.x1 - a.x0, a.y1 - a.y0)
    if width < WIDE_OPENING:
        return [whole]
    edges = ([LineString([(a.x0, a.y0), (a.x1, a.y0)]), LineString([(a.x0, a.y1), (a.x1, a.y1)])] if along_x else
             [LineString([(a.x0, a.y0), (a.x0, a.y1)]), LineString([(a.x1, a.y0), (a.x1, a.y1)])])
    ring = LineString(poly.exterior.coords)
    face = min(edges, key=lambda e: e.centroid.distance(ring))  # the side on the opening's wall line
    strip = face.buffer(OPENING_STRIP, cap_style="flat").intersection(whole)
    c = whole.centroid
    half = PASSAGE / 2
    passage = box(c.x - half, a.y0, c.x + half, a.y1) if along_x else box(a.x0, c.y - half, a.x1, c.y + half)
    return [strip, passage]


def _dining_slots(table: Placed, chair: Placed) -> list[Pose]:
    """Chair poses around a dining table, in its frame: (x, y, yaw relative to the table)."""
    w, d = table.extents[0], table.extents[1]
    cw, cd = chair.extents[0], chair.extents[1]
    off = d / 2 + 0.04 + cd / 2
    # Two chairs a side where they fit and both still face the table's centre well enough.
    x2 = min(w / 4, math.tan(MAX_HEADING) * off)
    xs = [-x2, x2] if 2 * x2 >= cw + CLEAR + 0.01 else [0.0]
    slots = [(x, sgn * off, 0.0 if sgn < 0 else math.pi) for x in xs for sgn in (-1.0, 1.0)]
    end = w / 2 + 0.04 + cd / 2
    slots += [(sgn * end, 0.0, -math.pi / 2 if sgn < 0 else math.pi / 2) for sgn in (-1.0, 1.0)]
    return slots


def _slot_order(slots: list[Pose], rng: np.random.Generator) -> list[int]:
    """The order chairs take the slots: opposite pairs along the long sides first, then the ends."""
    sides = [k for k, s in enumerate(slots) if s[2] in (0.0, math.pi)]
    ends = [k for k in range(len(slots)) if k not in sides]
    pairs = [sides[i:i + 2] for i in range(0, len(sides), 2)]
    order = [k for i in rng.permutation(len(pairs)) for k in (pairs[i] if rng.random() < 0.5 else pairs[i][::-1])]
    return order + [ends[i] for i in rng.permutation(len(ends))]


def _beside(anchor: Placed, item: Placed, sgn: float, gap: float) -> Pose:
    """Pose of `item` at the `sgn` side (+1: the anchor's +x) of `anchor`, facing the same way, backs flush."""
    dx = sgn * (anchor.extents[0] / 2 + gap + item.extents[0] / 2)
    x, y = _local_to_world(anchor, dx, -anchor.extents[1] / 2 + item.extents[1] / 2)
    return x, y, anchor.yaw


def _footprint(x: float, y: float, yaw: float, extents: np.ndarray) -> Polygon:
    w, d = extents[0] / 2, extents[1] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    pts = [(x + c * px - s * py, y + s * px + c * py) for px, py in ((-w, -d), (w, -d), (w, d), (-w, d))]
    return Polygon(pts)


def _local_to_world(o: Placed, lx: float, ly: float) -> tuple[float, float]:
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    return float(o.center[0] + c * lx - s * ly), float(o.center[1] + s * lx + c * ly)


def _in_rect(gx: np.ndarray, gy: np.ndarray, r: Rect, grow: float) -> np.ndarray:
    return (gx > r.x0 - grow) & (gx < r.x1 + grow) & (gy > r.y0 - grow) & (gy < r.y1 + grow)


def _boxes_overlap(lo: np.ndarray, hi: np.ndarray, o: Placed) -> bool:
    b = o.footprint.bounds
    olo = np.array([b[0], b[1], o.center[2] - o.extents[2] / 2]) - 0.02
    ohi = np.array([b[2], b[3], o.center[2] + o.extents[2] / 2]) + 0.02
    return bool(np.all(lo < ohi) and np.all(olo < hi))
