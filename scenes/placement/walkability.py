"""Walkability: the room's floor on a grid, where the robot may stand, and what door zones keep free.

A robot (a disc of `ROBOT_RADIUS`) must still walk from every door into the room once a piece
stands: every door's approach zone reaches the others and most of the free floor.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import LineString, MultiLineString, Polygon, box

from scenes.floorplan import Rect
from scenes.placement.site import ROBOT_RADIUS, RoomSite

GRID = 0.1  # walkability grid cell (m)
WIDE_OPENING = 1.6  # an approach zone this wide (m) is a wide open-plan opening's
PASSAGE = 1.2  # width of the passage kept clear through the middle of a wide opening's zone (m)
OPENING_STRIP = 0.45  # depth of the strip kept clear along a wide opening (m); doorways are checked 0.3 m deep


class WalkGrid:
    """The room's floor as a grid of about `GRID` m cells: where the robot's centre may still stand.

    Attributes
    ----------
    origin : (x, y)
        The grid's lower-left corner, world frame (m): the interior's bounding box corner.
    cell : (dx, dy)
        Size of one cell (m), the bounding box divided into whole cells.
    gx, gy : (ny, nx) float64
        World x and y of every cell's centre (m).
    free : (ny, nx) bool
        Cells the robot's centre may take: inside the room, `ROBOT_RADIUS` off walls, keep-outs
        and everything placed so far.
    doors : list of (ny, nx) bool
        The cells of each door's or opening's approach zone.
    """

    def __init__(self, site: RoomSite, poly: Polygon) -> None:
        x0, y0, x1, y1 = poly.bounds
        nx_, ny_ = max(1, int((x1 - x0) / GRID)), max(1, int((y1 - y0) / GRID))
        self.origin, self.cell = (x0, y0), ((x1 - x0) / nx_, (y1 - y0) / ny_)
        xs = x0 + (np.arange(nx_) + 0.5) * self.cell[0]
        ys = y0 + (np.arange(ny_) + 0.5) * self.cell[1]
        self.gx, self.gy = np.meshgrid(xs, ys)
        # The robot's centre keeps ROBOT_RADIUS off every wall face; across an open edge it walks on.
        walls = LineString(poly.exterior.coords)
        if site.open_edges:
            walls = walls.difference(MultiLineString([list(e) for e in site.open_edges]).buffer(0.02))
        self.free = shapely.contains_xy(poly, self.gx, self.gy)
        if not walls.is_empty:
            self.free &= ~shapely.contains_xy(walls.buffer(ROBOT_RADIUS), self.gx, self.gy)
        for k in site.keepouts:
            self.free &= ~_in_rect(self.gx, self.gy, k, ROBOT_RADIUS)
        self.doors = [_in_rect(self.gx, self.gy, a, 0.0) for a in site.approaches]

    def cells(self, geom: Polygon) -> np.ndarray:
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

    def walkable(self, free: np.ndarray) -> bool:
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

    def block(self, geom: Polygon) -> bool:
        """Take the cells of `geom` off the free floor if the room stays `walkable`; whether it did."""
        free = self.free & ~self.cells(geom)
        if not self.walkable(free):
            return False
        self.free = free
        return True


def approach_zones(a: Rect, poly: Polygon) -> list[Polygon]:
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


def _in_rect(gx: np.ndarray, gy: np.ndarray, r: Rect, grow: float) -> np.ndarray:
    """(ny, nx) bool: the grid centres inside rectangle `r` grown by `grow` m on every side."""
    return (gx > r.x0 - grow) & (gx < r.x1 + grow) & (gy > r.y0 - grow) & (gy < r.y1 + grow)
