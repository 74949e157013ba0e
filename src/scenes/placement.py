"""Furnishing rooms: which objects a room holds and where each one stands.

Furniture is placed by rejection sampling of 2D footprints inside the room's interior: never over
another footprint, a door's approach zone, an open door leaf or a stairwell, and never so that a
robot (a disc of `ROBOT_RADIUS`) could no longer walk from every door into the room. Small items
stand on the support surfaces that the meshes of tables, shelves and counters expose. Furniture
that belongs together is tried together first: chairs at tables and desks, nightstands beside
beds, a coffee table before the couch. `scenes.collision` then verifies the result in 3D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import Polygon, box

from scenes.catalog import COLORS, ObjectCategory, Placement, category
from scenes.floorplan import Rect
from scenes.meshes import ObjectModel, Surface, build_object
from scenes.room_types import room_type

ROBOT_RADIUS = 0.25  # half-width of the robot that must get from every door into the room (the default robot is 0.22)
GRID = 0.1  # walkability grid cell (m)
GAP = 0.001  # objects float this far above their support, so exact collision checks stay clean
WALL_GAP = 0.01  # furniture stands this far off the wall face
CLEAR = 0.02  # minimum gap between footprints of furniture
TRIES = 40


@dataclass
class RoomSite:
    """What placement needs to know about one room (world frame)."""

    room_id: str
    type: str
    secondary: str | None
    interior: Rect
    elevation: float
    height: float
    keepouts: list[Rect]
    approaches: list[Rect]  # door approach zones: must stay connected to each other
    openings: list[tuple[str, float, float, float]]  # (axis, coord, lo, hi) door openings in its walls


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


def sample_contents(site: RoomSite, clutter: float, rng: np.random.Generator) -> list[str]:
    """The categories a room holds, one entry per instance, from its type's distribution(s)."""
    # A multi-functional room holds much of the furniture of both of its functions.
    share = 1.0 if site.secondary is None else 0.85
    rules = [(r, share) for r in room_type(site.type).objects]
    if site.secondary is not None:
        rules += [(r, share) for r in room_type(site.secondary).objects]
    out: list[str] = []
    for rule, scale in rules:
        p = rule.p * scale * (2.0 * clutter if rule.clutter else 1.0)
        if rng.random() < min(p, 1.0):
            out += [rule.category] * int(rng.integers(rule.count[0], rule.count[1] + 1))
    cap = room_type(site.type).max_objects
    if cap is not None and len(out) > cap:
        keep = np.sort(rng.choice(len(out), size=cap, replace=False))
        out = [out[i] for i in keep]
    return out


def furnish(site: RoomSite, clutter: float, rng: np.random.Generator) -> list[Placed]:
    """Place a room's sampled contents; items that find no valid pose are left out."""
    wanted = sample_contents(site, clutter, rng)
    room = _Room(site)
    # Big floor furniture first, wall-standing before free, then items on supports, then walls.
    order = sorted(range(len(wanted)), key=lambda i: (_rank(category(wanted[i])), -_area(category(wanted[i])), i))
    for i in order:
        room.place(category(wanted[i]), rng)
    return room.placed


# Furniture placed after what it goes with (a nightstand after the bed, a coffee table after the couch).
_FOLLOWERS = ("dining table", "coffee table", "desk", "tv stand", "nightstand")


def _rank(c: ObjectCategory) -> int:
    modes = {p.mode for p in c.placements}
    if c.name in _FOLLOWERS:
        return 1
    if "wall" in modes:
        return 0
    if c.name == "chair":
        return 3  # after the tables and desks it is drawn up to
    if "free" in modes:
        return 4 if "on" in modes else 2
    return 5 if "on" in modes else 6


def _area(c: ObjectCategory) -> float:
    e = c.placements[0].extents
    return e[0] * e[1]


class _Room:
    def __init__(self, site: RoomSite) -> None:
        self.site = site
        self.placed: list[Placed] = []
        r = site.interior
        self.poly = box(r.x0, r.y0, r.x1, r.y1)
        self.keep = [box(k.x0, k.y0, k.x1, k.y1) for k in site.keepouts] + \
                    [box(a.x0, a.y0, a.x1, a.y1) for a in site.approaches]
        nx_, ny_ = max(1, int(r.w / GRID)), max(1, int(r.h / GRID))
        xs = r.x0 + (np.arange(nx_) + 0.5) * r.w / nx_
        ys = r.y0 + (np.arange(ny_) + 0.5) * r.h / ny_
        self.gx, self.gy = np.meshgrid(xs, ys)
        margin = np.minimum.reduce([self.gx - r.x0, r.x1 - self.gx, self.gy - r.y0, r.y1 - self.gy])
        self.free = margin > ROBOT_RADIUS
        for k in site.keepouts:
            self.free &= ~_in_rect(self.gx, self.gy, k, ROBOT_RADIUS)
        self.doors = [_in_rect(self.gx, self.gy, a, 0.0) for a in site.approaches]
        self.floor_items: list[int] = []
        self.on_surface: dict[tuple[int, int], list[Polygon]] = {}

    # -- candidates ---------------------------------------------------------------------------

    def place(self, cat: ObjectCategory, rng: np.random.Generator) -> None:
        placements = list(cat.placements)
        weights = np.array([p.weight for p in placements])
        first = int(rng.choice(len(placements), p=weights / weights.sum()))
        tried = [placements[first]] + [p for j, p in enumerate(placements) if j != first]
        color = str(rng.choice(cat.colors))
        secondary = str(rng.choice(cat.secondary))
        state = None
        if cat.states:
            p = np.full(len(cat.states), 0.3 / max(len(cat.states) - 1, 1))
            p[0] = 0.7 if len(cat.states) > 1 else 1.0
            state = str(cat.states[int(rng.choice(len(cat.states), p=p / p.sum()))])
        for pl in tried:
            extents = np.array(pl.extents) * (1.0 + rng.uniform(-cat.jitter, cat.jitter, 3))
            if cat.name == "laptop" and state == "closed":
                extents[2] = 0.02
            model = build_object(cat.name, extents, COLORS[color], COLORS[secondary], state)
            item = Placed(cat.name, pl.mode, model, extents, 0.0, np.zeros(3), "floor", None, color, secondary,
                          state, Polygon())
            ok = {"wall": self._wall, "free": self._free, "on": self._on, "wall_mounted": self._mounted}[pl.mode](
                item, pl, rng)
            if ok:
                return

    def _wall(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        for cand in self._beside_bed(item) + [None] * TRIES:
            if cand is None:
                side = int(rng.integers(4))
                cand = self._against(item, side, float(rng.random()))
            if cand is not None and self._try_floor(item, *cand, support="floor"):
                return True
        return False

    def _against(self, item: Placed, side: int, u: float) -> tuple[float, float, float] | None:
        """Pose with the item's back to wall `side` (0 S, 1 N, 2 W, 3 E) at relative position u."""
        r = self.site.interior
        w, d = item.extents[0], item.extents[1]
        length = r.w if side < 2 else r.h
        if length < w + 2 * WALL_GAP:
            return None
        along = WALL_GAP + w / 2 + u * (length - w - 2 * WALL_GAP)
        off = WALL_GAP + d / 2
        return {0: (r.x0 + along, r.y0 + off, 0.0), 1: (r.x0 + along, r.y1 - off, math.pi),
                2: (r.x0 + off, r.y0 + along, -math.pi / 2), 3: (r.x1 - off, r.y0 + along, math.pi / 2)}[side]

    def _beside_bed(self, item: Placed) -> list[tuple[float, float, float]]:
        if item.category != "nightstand":
            return []
        out = []
        for b in self.placed:
            if b.category == "bed":
                for sgn in (-1.0, 1.0):
                    dx = sgn * (b.extents[0] / 2 + 0.05 + item.extents[0] / 2)
                    back = -b.extents[1] / 2 + item.extents[1] / 2  # backs flush against one wall
                    x, y = _local_to_world(b, dx, back)
                    out.append((x, y, b.yaw))
        return out

    def _free(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        for cand in self._companions(item, rng) + [None] * TRIES:
            if cand is None:
                r = self.site.interior
                yaw = float(rng.integers(4)) * math.pi / 2
                if item.category in ("chair", "potted plant", "backpack", "teddy bear", "sports ball", "suitcase",
                                     "umbrella", "handbag", "box", "skateboard", "tennis racket", "baseball bat"):
                    yaw = float(rng.uniform(-math.pi, math.pi))
                half = 0.5 * math.hypot(item.extents[0], item.extents[1])
                if r.w < 2 * half or r.h < 2 * half:
                    half = 0.5 * max(item.extents[0], item.extents[1])
                    if r.w < 2 * half or r.h < 2 * half:
                        return False
                cand = (float(rng.uniform(r.x0 + half, r.x1 - half)), float(rng.uniform(r.y0 + half, r.y1 - half)), yaw)
            if self._try_floor(item, *cand, support="floor"):
                return True
        return False

    def _companions(self, item: Placed, rng: np.random.Generator) -> list[tuple[float, float, float]]:
        """Poses that pair the item with furniture already placed."""
        out = []
        if item.category == "chair":
            for t in self.placed:
                if t.category == "dining table":
                    slots = []
                    n = max(1, int(t.extents[0] / 0.62))
                    for k in range(n):
                        x = (k + 0.5) * t.extents[0] / n - t.extents[0] / 2
                        for sgn in (-1.0, 1.0):
                            slots.append((x, sgn * (t.extents[1] / 2 + 0.04 + item.extents[1] / 2), 0 if sgn < 0 else math.pi))
                    for sgn in (-1.0, 1.0):
                        slots.append((sgn * (t.extents[0] / 2 + 0.04 + item.extents[1] / 2), 0.0,
                                      -math.pi / 2 if sgn < 0 else math.pi / 2))
                    order = rng.permutation(len(slots))
                    for k in order:
                        lx, ly, yaw = slots[k]
                        x, y = _local_to_world(t, lx, ly)
                        out.append((x, y, t.yaw + yaw))
                if t.category == "desk":
                    x, y = _local_to_world(t, 0.0, t.extents[1] / 2 + 0.04 + item.extents[1] / 2)
                    out.append((x, y, t.yaw + math.pi))
        if item.category == "coffee table":
            for c in self.placed:
                if c.category == "couch":
                    for gap in (0.45, 0.35, 0.6):
                        x, y = _local_to_world(c, 0.0, c.extents[1] / 2 + gap + item.extents[1] / 2)
                        out.append((x, y, c.yaw))
        return out

    def _try_floor(self, item: Placed, x: float, y: float, yaw: float, support: str) -> bool:
        fp = _footprint(x, y, yaw, item.extents)
        if not self.poly.contains(fp):
            return False
        grown = fp.buffer(CLEAR, join_style="mitre")
        if any(grown.intersects(self.placed[j].footprint) for j in self.floor_items):
            return False
        if any(fp.intersects(k) for k in self.keep):
            return False
        blocked = shapely.contains_xy(fp.buffer(ROBOT_RADIUS), self.gx, self.gy)
        free = self.free & ~blocked
        if not self._walkable(free):
            return False
        self.free = free
        item.yaw, item.footprint, item.support = yaw, fp, support
        item.center = np.array([x, y, self.site.elevation + GAP + item.extents[2] / 2])
        self.floor_items.append(len(self.placed))
        self.placed.append(item)
        return True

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

    def _on(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        candidates: list[tuple[int, int, Surface]] = []
        for name in pl.supports:
            for j, s in enumerate(self.placed):
                if s.category != name:
                    continue
                for k, surf in enumerate(s.model.surfaces):
                    rect_w, rect_d = surf.rect[2] - surf.rect[0], surf.rect[3] - surf.rect[1]
                    if surf.clearance >= item.extents[2] + 0.01 and min(rect_w, rect_d) >= min(item.extents[:2]) \
                            and max(rect_w, rect_d) >= max(item.extents[:2]):
                        candidates.append((j, k, surf))
            if candidates:
                break
        if not candidates:
            return False
        for _ in range(TRIES):
            j, k, surf = candidates[int(rng.integers(len(candidates)))]
            sup = self.placed[j]
            turn = float(rng.integers(4)) * math.pi / 2
            w, d = (item.extents[0], item.extents[1]) if turn % math.pi == 0 else (item.extents[1], item.extents[0])
            x0, y0, x1, y1 = surf.rect
            if x1 - x0 < w or y1 - y0 < d:
                continue
            lx, ly = float(rng.uniform(x0 + w / 2, x1 - w / 2)), float(rng.uniform(y0 + d / 2, y1 - d / 2))
            x, y = _local_to_world(sup, lx, ly)
            yaw = sup.yaw + turn
            fp = _footprint(x, y, yaw, item.extents)
            z = sup.center[2] + surf.z + GAP + item.extents[2] / 2
            taken = self.on_surface.setdefault((j, k), [])
            if any(fp.buffer(0.01).intersects(o) for o in taken):
                continue
            taken.append(fp)
            item.yaw, item.footprint, item.support = yaw, fp, f"#{j}"
            item.relation = surf.relation
            item.center = np.array([x, y, z])
            self.placed.append(item)
            return True
        return False

    def _mounted(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        for _ in range(TRIES):
            side = int(rng.integers(4))
            cand = self._against(item, side, float(rng.random()))
            if cand is None:
                continue
            x, y, yaw = cand
            z_mid = {"tv": 1.35, "clock": 1.85}.get(item.category, 1.6) + float(rng.uniform(-0.1, 0.1))
            z = self.site.elevation + z_mid
            if z + item.extents[2] / 2 > self.site.elevation + self.site.height - 0.05:
                continue
            fp = _footprint(x, y, yaw, item.extents)
            lo = np.array([*fp.bounds[:2], z - item.extents[2] / 2])
            hi = np.array([*fp.bounds[2:], z + item.extents[2] / 2])
            if self._above_door(fp, side) or any(fp.intersects(k) for k in self.keep):
                continue  # door leaves fold flat against the wall up to door height
            if any(_boxes_overlap(lo, hi, o) for o in self.placed):
                continue
            item.yaw, item.footprint, item.support = yaw, fp, "wall"
            item.center = np.array([x, y, z])
            self.placed.append(item)
            return True
        return False

    def _above_door(self, fp: Polygon, side: int) -> bool:
        x0, y0, x1, y1 = fp.bounds
        r = self.site.interior
        for axis, coord, lo, hi in self.site.openings:
            if axis == "x" and side in (0, 1) and abs(coord - (r.y0 if side == 0 else r.y1)) < 0.5:
                if x0 < hi + 0.1 and x1 > lo - 0.1:
                    return True
            if axis == "y" and side in (2, 3) and abs(coord - (r.x0 if side == 2 else r.x1)) < 0.5:
                if y0 < hi + 0.1 and y1 > lo - 0.1:
                    return True
        return False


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
