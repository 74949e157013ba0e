"""Windows: one in each stretch of exterior wall that has room for one."""

from __future__ import annotations

import numpy as np

from scenes.floorplan.geometry import _EPS, _subtract
from scenes.floorplan.plan import DOOR_HEIGHT, STAIR_RUN, FloorLayout, WindowPlan, exterior
from scenes.room_types import SMALL_TYPES
from scenes.spec import ApartmentSpec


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
