"""The bed group: a bed with its head to a wall, nightstands at its sides."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from scenes.catalog import category
from scenes.placement.contents import first_variant, variants
from scenes.placement.occupancy import Occupancy
from scenes.placement.site import GROUP_TRIES, Pose, backed, beside, wall_pose, wall_scan


def bed_group(room: Occupancy, nightstands: int, rng: np.random.Generator) -> None:
    """A bed with its head against a wall, nightstands at its sides, their backs to the same wall."""
    for _, bed in variants(category("bed"), rng):
        stands = [item for item in (first_variant(category("nightstand"), rng) for _ in range(nightstands)) if item]
        poses = [p for p in (wall_pose(room.runs, bed, rng, corner=k < 2) for k in range(GROUP_TRIES)) if p]

        def attempt(pose: Pose, sides: tuple[float, float]) -> Callable[[], int]:
            def run() -> int:
                if not room.try_floor(bed, *pose):
                    return 0
                got, free_sides = 1, list(sides)
                for item in stands:
                    for sgn in free_sides:
                        side = beside(bed, item, sgn, 0.05)
                        if backed(room.runs, item, side) and room.try_floor(item, *side):
                            got += 1
                            free_sides.remove(sgn)
                            break
                return got
            return run

        sides = [(1.0, -1.0) if rng.random() < 0.5 else (-1.0, 1.0) for _ in poses]
        if room.best_of((attempt(p, s) for p, s in zip(poses, sides)), 1 + len(stands)):
            return
        if room.best_of((attempt(p, (1.0, -1.0)) for p in wall_scan(room.runs, bed, rng)), 1):
            return
