"""Rectangles and the wall lines between them: the cell geometry every floor is built from.

A cell is an axis-aligned rectangle between wall centre lines (metres, world frame). Two cells
share a wall line where an edge of one lies on an edge of the other; a union of cells is turned
into one counter-clockwise polygon, listed from the same vertex every time.
"""

from __future__ import annotations

from dataclasses import dataclass

import shapely
from shapely.geometry import box

from scenes.errors import FloorplanError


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
