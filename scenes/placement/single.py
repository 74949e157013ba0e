"""Placing one item on its own: against a wall, free on the floor, on a support surface, or on a wall."""

from __future__ import annotations

import math

import numpy as np

from scenes.catalog import ObjectCategory, Placement
from scenes.placement.contents import variants
from scenes.placement.occupancy import Occupancy
from scenes.placement.site import CLEAR, TRIES, Placed, Pose, backed, beside, wall_pose, wall_scan

# Free-standing things that stand at any angle; all other furniture is aligned to the walls.
_ANY_YAW = frozenset({"potted plant", "backpack", "teddy bear", "sports ball", "suitcase", "umbrella", "handbag",
                      "box", "skateboard", "tennis racket", "baseball bat"})
# Wall furniture that lines up side by side (a kitchen run, a utility wall).
_LINE_UP = frozenset({"counter", "oven", "refrigerator", "sink", "washing machine", "cabinet"})
# Wall furniture a room is not itself without: where random tries fail, every wall position is tried.
_ESSENTIAL = frozenset({"refrigerator", "oven", "counter", "sink", "toilet", "bathtub", "wardrobe", "washing machine"})
# Wall furniture that prefers a corner.
_CORNER = frozenset({"bathtub", "wardrobe", "refrigerator", "bookshelf", "shelf"})
# Centre above the floor (m) of things hung on walls; a radiator hangs low, toilet paper at hand's height.
HANG_HEIGHT = {"tv": 1.35, "clock": 1.85, "picture": 1.5, "mirror": 1.45, "towel": 1.15, "radiator": 0.45,
               "coat rack": 1.3, "toilet paper": 0.7}
_LOW = 0.1  # the lowest that anything hung on a wall comes to the floor (m): a radiator's gap for cleaning


class SinglePlacer:
    """Places single items in a room: each of an instance's ways of standing in turn, until one fits.

    A way of standing (`Placement.mode`) is ``"wall"`` (back to a wall run; kitchen furniture
    lines up beside its kind, essential furniture is tried at every wall position if random tries
    fail), ``"free"`` (anywhere on the floor), ``"on"`` (on a support surface of a placed piece) or
    ``"wall_mounted"`` (hung on a wall at its category's height).

    Attributes
    ----------
    room : Occupancy
        The room it places into.
    """

    def __init__(self, room: Occupancy) -> None:
        self.room = room

    def place(self, cat: ObjectCategory, rng: np.random.Generator) -> bool:
        """Place one instance of `cat` on its own: its ways of standing in turn until one fits."""
        for pl, item in variants(cat, rng):
            mode = {"wall": self.wall, "free": self.free, "on": self.on, "wall_mounted": self.mounted}[pl.mode]
            if mode(item, pl, rng):
                return True
        return False

    def wall(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        """`item` with its back to a wall run: beside its kind, else at random poses, else (if essential) anywhere."""
        snug = self._lined_up(item) if item.category in _LINE_UP else []
        corner = item.category in _CORNER
        for k in range(len(snug) + TRIES):
            pose = snug[k] if k < len(snug) else wall_pose(self.room.runs, item, rng, corner and k - len(snug) < 4)
            if pose is not None and self.room.try_floor(item, *pose):
                return True
        if item.category in _ESSENTIAL:
            return any(self.room.try_floor(item, *pose) for pose in wall_scan(self.room.runs, item, rng))
        return False

    def _lined_up(self, item: Placed) -> list[Pose]:
        """Poses flush beside wall furniture of a kitchen or utility run, backs to the same wall."""
        out = []
        for other in self.room.placed:
            if other.category in _LINE_UP and other.support == "floor":
                out += [beside(other, item, sgn, CLEAR + 0.005) for sgn in (1.0, -1.0)]
        return [p for p in out if backed(self.room.runs, item, p)]

    def free(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        """`item` anywhere on the floor, square to the walls unless it is a thing that stands at any angle."""
        x0, y0, x1, y1 = self.room.poly.bounds
        half = 0.5 * max(item.extents[0], item.extents[1])
        if x1 - x0 < 2 * half or y1 - y0 < 2 * half:
            return False
        for _ in range(TRIES):
            yaw = float(rng.integers(4)) * math.pi / 2
            if item.category in _ANY_YAW:
                yaw = float(rng.uniform(-math.pi, math.pi))
            cand = (float(rng.uniform(x0 + half, x1 - half)), float(rng.uniform(y0 + half, y1 - half)), yaw)
            if self.room.try_floor(item, *cand):
                return True
        return False

    def on(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        """`item` on a surface of one of its supports (`pl.supports`, the first kind that has room for it)."""
        candidates = self.room.fits_on(item, pl.supports)
        if not candidates:
            return False
        for _ in range(TRIES):
            j, k, surf = candidates[int(rng.integers(len(candidates)))]
            # A TV faces the way its stand does; other small things lie at any right angle.
            turn = 0.0 if item.category == "tv" else float(rng.integers(4)) * math.pi / 2
            w, d = (item.extents[0], item.extents[1]) if turn % math.pi == 0 else (item.extents[1], item.extents[0])
            x0, y0, x1, y1 = surf.rect
            if x1 - x0 < w or y1 - y0 < d:
                continue
            lx, ly = float(rng.uniform(x0 + w / 2, x1 - w / 2)), float(rng.uniform(y0 + d / 2, y1 - d / 2))
            if self.room.set_on(item, j, k, lx, ly, turn):
                return True
        return False

    def mounted(self, item: Placed, pl: Placement, rng: np.random.Generator) -> bool:
        """`item` hung on a wall at about its category's height (`HANG_HEIGHT`)."""
        for _ in range(TRIES):
            pose = wall_pose(self.room.runs, item, rng)
            if pose is None:
                return False
            z_mid = HANG_HEIGHT.get(item.category, 1.6) + float(rng.uniform(-0.1, 0.1))
            z_mid = max(z_mid, item.extents[2] / 2 + _LOW)  # a tall radiator hangs higher
            if self.room.hang(item, *pose, z_mid):
                return True
        return False
