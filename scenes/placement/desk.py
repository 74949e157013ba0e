"""The desk group: a desk against a wall with its chair drawn up."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from scenes.catalog import category
from scenes.placement.contents import first_variant
from scenes.placement.occupancy import Occupancy
from scenes.placement.site import GROUP_TRIES, Pose, local_to_world, wall_pose, wall_scan


def desk_group(room: Occupancy, n_chairs: int, rng: np.random.Generator) -> int:
    """A desk against a wall with its chair drawn up, facing it; returns the chairs placed (0 or 1)."""
    desk = first_variant(category("desk"), rng)
    chair = first_variant(category("chair"), rng) if n_chairs else None
    if desk is None:
        return 0
    poses = [p for p in (wall_pose(room.runs, desk, rng) for _ in range(GROUP_TRIES)) if p]

    def attempt(pose: Pose) -> Callable[[], int]:
        def run() -> int:
            if not room.try_floor(desk, *pose):
                return 0
            if chair is None:
                return 1
            x, y = local_to_world(desk, 0.0, desk.extents[1] / 2 + 0.04 + chair.extents[1] / 2)
            return 1 + room.try_floor(chair, x, y, desk.yaw + math.pi)
        return run

    got = room.best_of((attempt(p) for p in poses), 1 + (chair is not None)) or \
        room.best_of((attempt(p) for p in wall_scan(room.runs, desk, rng)), 1)
    return max(got - 1, 0)
