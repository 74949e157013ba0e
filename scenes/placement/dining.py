"""The dining group: a dining table in the open with its chairs around it; and chairs of no table."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from scenes.catalog import category
from scenes.placement.contents import build_item, draw_look, first_variant
from scenes.placement.occupancy import Occupancy
from scenes.placement.site import (CLEAR, GROUP_TRIES, MAX_HEADING, TRIES, Placed, Pose, footprint, local_to_world,
                                   wall_pose)

CHAIR_KEEP = 0.8  # chairs that do not belong to a dining table keep this far from it (m)


def dining_spare(room: Occupancy, n_chairs: int, rng: np.random.Generator) -> int:
    """Place the dining group; returns its chairs left over, which then stand elsewhere.

    Chairs whose table found no place go with it: a row of chairs along a kitchen wall with
    no table to sit at is no kitchen of a real home.
    """
    got = _dining_group(room, n_chairs, rng)
    return n_chairs - got if any(p.category == "dining table" for p in room.placed) else 0


def _dining_group(room: Occupancy, n_chairs: int, rng: np.random.Generator) -> int:
    """A dining table in the open, aligned to the walls, its chairs around it turned to it.

    Returns the number of chairs placed. Chairs sit square to the table's edges, at most as
    far off its middle as keeps each one facing the table's centre within `MAX_HEADING`.
    """
    table = first_variant(category("dining table"), rng)
    if table is None:
        return 0
    look = draw_look(category("chair"), rng)  # a dining set: chairs alike
    chairs = [build_item(category("chair"), category("chair").placements[0], look, rng) for _ in range(n_chairs)]
    slots = _dining_slots(table, chairs[0]) if chairs else []
    reach = table.extents[1] / 2 + (0.04 + chairs[0].extents[1] + 0.1 if chairs else 0.1)
    spots = room.open_spots(reach, GROUP_TRIES, rng)
    counted = {"chairs": 0}

    def attempt(x: float, y: float, yaw: float, order: list[int]) -> Callable[[], int]:
        def run() -> int:
            counted["chairs"] = 0
            others = [p.footprint for p in room.placed if p.category == "chair"]
            if not room.try_floor(table, x, y, yaw):
                return 0
            if any(table.footprint.distance(f) < CHAIR_KEEP for f in others):
                return 0
            free_slots = list(order)
            for chair in chairs:
                for k in free_slots:
                    lx, ly, turn = slots[k]
                    if room.try_floor(chair, *local_to_world(table, lx, ly), table.yaw + turn):
                        free_slots.remove(k)
                        counted["chairs"] += 1
                        break
            return 1 + counted["chairs"]
        return run

    attempts = [attempt(x, y, float(rng.integers(2)) * math.pi / 2, _slot_order(slots, rng)) for x, y in spots]
    room.best_of(attempts, 1 + len(chairs))
    return counted["chairs"]


def spare_chair(room: Occupancy, rng: np.random.Generator) -> None:
    """A chair that belongs to no table: back to a wall, facing into the room, clear of the dining table."""
    chair = first_variant(category("chair"), rng)
    if chair is None:
        return
    tables = [p.footprint for p in room.placed if p.category == "dining table"]
    for _ in range(TRIES):
        pose = wall_pose(room.runs, chair, rng)
        if pose is None:
            continue
        fp = footprint(*pose, chair.extents)
        if any(fp.distance(t) < CHAIR_KEEP for t in tables):
            continue
        if room.try_floor(chair, *pose):
            return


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
