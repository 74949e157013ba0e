"""What placement knows of a room and of what it places: sites, placed objects, wall runs, poses.

A room's interior is any simple rectilinear polygon. Its walls are the polygon's edges less its door
openings and its open-plan edges (`wall_runs`); furniture that stands against a wall has its back
(-y of its frame, see `scenes.meshes`) to one of them and its front facing into the room.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Polygon, box
from shapely.geometry.polygon import orient

from scenes.errors import ScenesError
from scenes.floorplan import Rect
from scenes.meshes import ObjectModel

ROBOT_RADIUS = 0.25  # half-width of the robot that must get from every door into the room (the default robot is 0.22)
GAP = 0.001  # objects float this far above their support, so exact collision checks stay clean
WALL_GAP = 0.01  # furniture stands this far off the wall face
CLEAR = 0.02  # minimum gap between footprints of furniture
TRIES = 40  # random poses tried per single item
SCAN_STEP = 0.15  # step of the exhaustive scan along the walls after random tries fail (m)
GROUP_TRIES = 16  # poses tried per furniture group
LINE_TOL = 0.3  # a door or window record at most this far from a polygon edge (wall centre line vs face) is in it
DOOR_MARGIN = 0.1  # wall kept free beside a door opening (frame, and a leaf folded flat against the wall)
WINDOW_REACH = 0.3  # how far into the room a window keeps tall furniture off
MAX_HEADING = math.radians(25)  # grouped furniture faces its partner's centre at least this well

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


def wall_pose(runs: list[WallRun], item: Placed, rng: np.random.Generator, corner: bool = False) -> Pose | None:
    """A random pose with the item's back to a wall run long enough for it (in a corner if asked)."""
    fits = [r for r in runs if r.length >= item.extents[0] + 2 * WALL_GAP]
    if not fits:
        return None
    weights = np.array([r.length for r in fits])
    run = fits[int(rng.choice(len(fits), p=weights / weights.sum()))]
    u = float(rng.integers(2)) if corner else float(rng.random())
    return run.pose(WALL_GAP + item.extents[0] / 2 + u * (run.length - item.extents[0] - 2 * WALL_GAP),
                    item.extents[1])


def wall_scan(runs: list[WallRun], item: Placed, rng: np.random.Generator) -> Iterator[Pose]:
    """Every `SCAN_STEP` along every wall run the item fits (runs in random order): where random tries missed."""
    for k in rng.permutation(len(runs)):
        run = runs[k]
        room = run.length - item.extents[0] - 2 * WALL_GAP
        if room < 0:
            continue
        for s in np.append(np.arange(0.0, room, SCAN_STEP), room):
            yield run.pose(WALL_GAP + item.extents[0] / 2 + float(s), item.extents[1])


def backed(runs: list[WallRun], item: Placed, pose: Pose) -> bool:
    """Whether the item's whole back, at `pose`, stands against one wall run (not an open edge or a doorway)."""
    x, y, yaw = pose
    front, right = np.array([-math.sin(yaw), math.cos(yaw)]), np.array([math.cos(yaw), math.sin(yaw)])
    back = np.array([x, y]) - front * item.extents[1] / 2
    corners = [back - right * item.extents[0] / 2, back + right * item.extents[0] / 2]
    return any(float(r.n @ front) > 0.99 and all(abs(float((c - r.p0) @ r.n) - WALL_GAP) < 1e-6 and
                                                 -1e-6 <= r.along(c) <= r.length + 1e-6 for c in corners)
               for r in runs)


def beside(anchor: Placed, item: Placed, sgn: float, gap: float) -> Pose:
    """Pose of `item` at the `sgn` side (+1: the anchor's +x) of `anchor`, facing the same way, backs flush."""
    dx = sgn * (anchor.extents[0] / 2 + gap + item.extents[0] / 2)
    x, y = local_to_world(anchor, dx, -anchor.extents[1] / 2 + item.extents[1] / 2)
    return x, y, anchor.yaw


def footprint(x: float, y: float, yaw: float, extents: np.ndarray) -> Polygon:
    """The footprint of a box of `extents` (3,) m centred at (x, y) and turned by `yaw`, world frame."""
    w, d = extents[0] / 2, extents[1] / 2
    c, s = math.cos(yaw), math.sin(yaw)
    pts = [(x + c * px - s * py, y + s * px + c * py) for px, py in ((-w, -d), (w, -d), (w, d), (-w, d))]
    return Polygon(pts)


def local_to_world(o: Placed, lx: float, ly: float) -> tuple[float, float]:
    """World (x, y) of the point (lx, ly) of `o`'s frame (m)."""
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    return float(o.center[0] + c * lx - s * ly), float(o.center[1] + s * lx + c * ly)


def boxes_overlap(lo: np.ndarray, hi: np.ndarray, o: Placed) -> bool:
    """Whether the box from `lo` to `hi` ((3,) world, m) comes within 2 cm of `o`'s footprint bounds over its height."""
    b = o.footprint.bounds
    olo = np.array([b[0], b[1], o.center[2] - o.extents[2] / 2]) - 0.02
    ohi = np.array([b[2], b[3], o.center[2] + o.extents[2] / 2]) + 0.02
    return bool(np.all(lo < ohi) and np.all(olo < hi))
