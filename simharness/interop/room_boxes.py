"""Rectilinear room polygons as axis-aligned boxes, for evaluators that describe rooms by boxes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely

from simharness.errors import UsageError

#: Coordinates closer than this (m) are the same line: polygons are written to millimetres.
EPS = 1e-6


def rectangles(polygon: Sequence[Sequence[float]], what: str = "polygon") -> list[tuple[float, float, float, float]]:
    """Disjoint axis-aligned rectangles (xmin, ymin, xmax, ymax) whose union is the rectilinear `polygon`.

    The polygon is cut into vertical slabs at its distinct x coordinates; each slab's intervals
    along y are its rectangles, and neighbouring slabs with the same intervals are merged, so a
    rectangle stays one box and an L-shape becomes two.

    Raises
    ------
    UsageError
        For a polygon with an edge that is neither horizontal nor vertical (naming `what`).
    """
    pts = np.asarray(polygon, np.float64).reshape(-1, 2)
    for a, b in zip(pts, np.roll(pts, -1, axis=0)):
        if abs(a[0] - b[0]) > EPS and abs(a[1] - b[1]) > EPS:
            raise UsageError(f"{what} has an edge from {a.tolist()} to {b.tolist()} that is not axis-aligned: "
                             "room boxes need a rectilinear polygon")
    shape = shapely.Polygon(pts)
    xs = np.unique(np.round(pts[:, 0], 9))
    slabs: list[tuple[float, float, tuple[tuple[float, float], ...]]] = []
    for x0, x1 in zip(xs[:-1], xs[1:]):
        mid = (x0 + x1) / 2
        ymin, ymax = pts[:, 1].min() - 1, pts[:, 1].max() + 1
        cut = shape.intersection(shapely.LineString([(mid, ymin), (mid, ymax)]))
        parts = getattr(cut, "geoms", [cut])
        spans = tuple(sorted((round(min(c[1] for c in g.coords), 9), round(max(c[1] for c in g.coords), 9))
                             for g in parts if not g.is_empty and g.length > EPS))
        if slabs and slabs[-1][2] == spans and abs(slabs[-1][1] - x0) < EPS:
            slabs[-1] = (slabs[-1][0], x1, spans)
        elif spans:
            slabs.append((x0, x1, spans))
    return [(float(x0), float(y0), float(x1), float(y1)) for x0, x1, spans in slabs for y0, y1 in spans]
