"""What a room holds so far, and the checks a new piece passes before it is recorded there."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import Polygon, box

from scenes.meshes import Surface
from scenes.placement.site import (CLEAR, GAP, ROBOT_RADIUS, Placed, RoomSite, boxes_overlap, footprint,
                                   interior_polygon, local_to_world, wall_runs)
from scenes.placement.walkability import WalkGrid, approach_zones

SILL_GAP = 0.03  # furniture below a window stays this far under its sill
# Things on walls deeper than this (m) stand out into the room: the robot walks round them.
_FLAT = 0.08

#: What `Occupancy.mark` returns: the lengths of its lists and a copy of the free floor.
Mark = tuple[int, int, int, int, np.ndarray]


class Occupancy:
    """A room's state while it is furnished: what stands where, and what must stay free.

    A piece is recorded only where it passes every check: on the floor (`try_floor`), on a
    support surface (`set_on`, `on_support`) or hung on a wall (`hang`), it stays inside the
    interior, clear of the pieces already there, of the kept zones and below the windows' sills,
    and the robot still walks from every door into the room. `mark` and `undo` take back all that
    was recorded since a mark, which lets a furniture group be tried whole at several poses
    (`best_of`).

    Attributes
    ----------
    site : RoomSite
    poly : Polygon
        The interior, counter-clockwise.
    runs : list of WallRun
        Its wall runs; `windows` the zones in front of its windows with their sill heights (m).
    keep : list of Polygon
        Zones no furniture covers: keep-outs, door approach zones, the view from a couch to its TV.
    grid : WalkGrid
        Where the robot's centre may still stand.
    placed : list of Placed
        Everything recorded so far, in order; `floor_items` and `mounted` index the pieces that
        stand on the floor and that hang on walls, `on_surface` the footprints taken on each
        (placed index, surface index).
    """

    def __init__(self, site: RoomSite) -> None:
        self.site = site
        self.placed: list[Placed] = []
        self.poly = interior_polygon(site)
        self.runs, self.windows = wall_runs(site, self.poly)
        self.keep = [box(k.x0, k.y0, k.x1, k.y1) for k in site.keepouts] + \
                    [z for a in site.approaches for z in approach_zones(a, self.poly)]
        self.grid = WalkGrid(site, self.poly)
        self.floor_items: list[int] = []
        self.mounted: list[int] = []
        self.on_surface: dict[tuple[int, int], list[Polygon]] = {}

    def mark(self) -> Mark:
        """The state to come back to with `undo`."""
        return len(self.placed), len(self.floor_items), len(self.mounted), len(self.keep), self.grid.free.copy()

    def undo(self, mark: Mark) -> None:
        """Take back everything recorded since `mark`."""
        n, nf, nm, nk, free = mark
        del self.placed[n:], self.floor_items[nf:], self.mounted[nm:], self.keep[nk:]
        for key in [k for k in self.on_surface if k[0] >= n]:
            del self.on_surface[key]
        self.grid.free = free

    def best_of(self, attempts: Iterable[Callable[[], int]], full: int) -> int:
        """Run group attempts (each returns how much of its group it placed, < 1: nothing kept).

        The first attempt that places `full` stays; otherwise the best one is placed again (an
        attempt draws no random numbers, so it replays exactly). Returns the count kept.
        """
        best, best_attempt = 0, None
        for attempt in attempts:
            mark = self.mark()
            got = attempt()
            if got >= full:
                return got
            if got > best:
                best, best_attempt = got, attempt
            self.undo(mark)
        if best_attempt is None:
            return 0
        return best_attempt()

    def try_floor(self, item: Placed, x: float, y: float, yaw: float) -> bool:
        """Stand `item` on the floor at (x, y, yaw) if it passes every check; whether it did."""
        fp = footprint(x, y, yaw, item.extents)
        if not self.poly.contains(fp):
            return False
        if self.floor_items and shapely.dwithin(fp, [self.placed[j].footprint for j in self.floor_items], CLEAR).any():
            return False
        if self.keep and shapely.intersects(fp, self.keep).any():
            return False
        top = GAP + item.extents[2]
        if not self.below_sills(fp, top):
            return False
        lo = np.array([*fp.bounds[:2], self.site.elevation])
        hi = np.array([*fp.bounds[2:], self.site.elevation + top])
        if any(boxes_overlap(lo, hi, self.placed[j]) for j in self.mounted):
            return False
        if not self.grid.block(fp.buffer(ROBOT_RADIUS)):
            return False
        item.yaw, item.footprint, item.support = yaw, fp, "floor"
        item.center = np.array([x, y, self.site.elevation + GAP + item.extents[2] / 2])
        self.floor_items.append(len(self.placed))
        self.placed.append(item)
        return True

    def below_sills(self, fp: Polygon, top: float) -> bool:
        """Whether a footprint `fp` reaching `top` m above the floor stays below every window it stands at."""
        return not any(top > sill - SILL_GAP and fp.intersects(zone) for zone, sill in self.windows)

    def fits_on(self, item: Placed, names: Iterable[str]) -> list[tuple[int, int, Surface]]:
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

    def on_support(self, item: Placed, support: Placed) -> bool:
        """Stand `item` in the middle of `support`'s first surface it fits on, facing the way the support does."""
        j = next(i for i, p in enumerate(self.placed) if p is support)
        for jj, k, surf in self.fits_on(item, [support.category]):
            x0, y0, x1, y1 = surf.rect
            if jj == j and x1 - x0 >= item.extents[0] and y1 - y0 >= item.extents[1]:
                return self.set_on(item, j, k, (x0 + x1) / 2, (y0 + y1) / 2, 0.0)
        return False

    def set_on(self, item: Placed, j: int, k: int, lx: float, ly: float, turn: float) -> bool:
        """Stand `item` at (lx, ly) of surface `k` of placed piece `j`, turned by `turn` from it; whether it did."""
        sup, surf = self.placed[j], self.placed[j].model.surfaces[k]
        x, y = local_to_world(sup, lx, ly)
        yaw = sup.yaw + turn
        fp = footprint(x, y, yaw, item.extents)
        taken = self.on_surface.setdefault((j, k), [])
        if any(fp.buffer(0.01).intersects(o) for o in taken):
            return False
        z = sup.center[2] + surf.z + GAP + item.extents[2] / 2
        lo = np.array([*fp.bounds[:2], z - item.extents[2] / 2])
        hi = np.array([*fp.bounds[2:], z + item.extents[2] / 2])
        if any(boxes_overlap(lo, hi, self.placed[m]) for m in self.mounted):
            return False  # a TV or picture already hangs over this spot of the surface
        taken.append(fp)
        item.yaw, item.footprint, item.support = yaw, fp, f"#{j}"
        item.relation = surf.relation
        item.center = np.array([x, y, z])
        self.placed.append(item)
        return True

    def hang(self, item: Placed, x: float, y: float, yaw: float, z_mid: float) -> bool:
        """Mount the item on the wall behind pose (x, y, yaw), its centre `z_mid` above the floor."""
        z = self.site.elevation + z_mid
        if z + item.extents[2] / 2 > self.site.elevation + self.site.height - 0.05:
            return False
        fp = footprint(x, y, yaw, item.extents)
        if not self.poly.contains(fp) or any(fp.intersects(k) for k in self.keep):
            return False
        if not self.below_sills(fp, z_mid + item.extents[2] / 2):
            return False  # only what stays below the sill (a radiator) hangs at a window
        lo = np.array([*fp.bounds[:2], z - item.extents[2] / 2])
        hi = np.array([*fp.bounds[2:], z + item.extents[2] / 2])
        if any(boxes_overlap(lo, hi, o) for o in self.placed):
            return False
        if item.extents[1] > _FLAT and not self.grid.block(fp.buffer(ROBOT_RADIUS)):
            return False
        item.yaw, item.footprint, item.support = yaw, fp, "wall"
        item.center = np.array([x, y, z])
        self.mounted.append(len(self.placed))
        self.placed.append(item)
        return True

    def open_spots(self, reach: float, n: int, rng: np.random.Generator) -> list[tuple[float, float]]:
        """`n` points of the floor that furniture may cover, drawn by clearance^4 among those `reach` m clear."""
        grid = self.grid
        room = shapely.contains_xy(self.poly, grid.gx, grid.gy)
        for geom in self.keep + [self.placed[j].footprint for j in self.floor_items]:
            room &= ~grid.cells(geom)
        clearance = ndimage.distance_transform_edt(np.pad(room, 1))[1:-1, 1:-1] * min(grid.cell)
        ok = room & (clearance >= reach)
        if not ok.any():
            ok = room
        if not ok.any():
            return []
        w = (clearance[ok] ** 4).astype(float)
        idx = rng.choice(int(ok.sum()), size=n, p=w / w.sum())
        xs, ys = grid.gx[ok][idx], grid.gy[ok][idx]
        jitter = rng.uniform(-0.5, 0.5, (n, 2)) * grid.cell
        return [(float(x + dx), float(y + dy)) for x, y, (dx, dy) in zip(xs, ys, jitter)]
