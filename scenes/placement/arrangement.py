"""Furnishing a room: its contents arranged by use, then its decor where room is left."""

from __future__ import annotations

from collections import Counter

import numpy as np

from scenes.catalog import ObjectCategory, category
from scenes.placement.bed import bed_group
from scenes.placement.contents import first_variant, sample_contents, sample_decor, variants
from scenes.placement.desk import desk_group
from scenes.placement.dining import dining_spare, spare_chair
from scenes.placement.lounge import lounge_group
from scenes.placement.occupancy import Occupancy
from scenes.placement.single import HANG_HEIGHT, SinglePlacer
from scenes.placement.site import Placed, RoomSite, backed, beside, local_to_world


def furnish(site: RoomSite, clutter: float, rng: np.random.Generator) -> list[Placed]:
    """Place a room's sampled contents, arranged by use, then its decor where room is left.

    Items that find no valid pose are left out. Decor is drawn and placed after the furniture, so
    it never takes a wall from the furniture and leaves the furniture's poses as they were.
    """
    furnisher = Furnisher(site)
    furnisher.arrange(sample_contents(site, clutter, rng), rng)
    furnisher.decorate(sample_decor(site, rng), rng)
    return furnisher.room.placed


def decorate(site: RoomSite, contents: list[str], decor: list[str], rng: np.random.Generator) -> list[Placed]:
    """`arrange` the contents, then place the decor (`RoomType.decor` categories) where room is left."""
    furnisher = Furnisher(site)
    furnisher.arrange(contents, rng)
    furnisher.decorate(decor, rng)
    return furnisher.room.placed


def arrange(site: RoomSite, contents: list[str], rng: np.random.Generator) -> list[Placed]:
    """Place the given categories (one entry per instance) in the room, arranged by use.

    Items that find no valid pose are left out, and so is a TV that cannot face the room's couch.
    """
    furnisher = Furnisher(site)
    furnisher.arrange(contents, rng)
    return furnisher.room.placed


class Furnisher:
    """Arranges one room's furniture by use, then places its decor.

    Furniture groups come first (a bed with its nightstands, a couch facing its TV, a desk and its
    chair, a dining table and its chairs), then what stands against walls, the dining table of a
    room that is not a dining room, free-standing furniture, spare chairs, and what stands on
    supports. Decor follows all of it, so it never takes a wall from the furniture.

    Attributes
    ----------
    room : Occupancy
        The room's state; `room.placed` is the result.
    single : SinglePlacer
        Places what stands on its own.
    """

    def __init__(self, site: RoomSite) -> None:
        self.room = Occupancy(site)
        self.single = SinglePlacer(self.room)

    def arrange(self, wanted: list[str], rng: np.random.Generator) -> None:
        """Groups first (the room's main furniture), then walls, the dining table, the rest."""
        todo = Counter(wanted)
        chairs = todo.pop("chair", 0)
        n_desk = min(chairs, 1) if todo["desk"] else 0
        n_dining = min(chairs - n_desk, 6) if todo["dining table"] else 0
        n_lounge = min(chairs - n_desk - n_dining, 2) if todo["couch"] else 0
        spare = chairs - n_desk - n_dining - n_lounge
        if todo.pop("bed", 0):
            n = todo.pop("nightstand", 0)
            bed_group(self.room, n, rng)
        if todo.pop("couch", 0):
            tv, stand, coffee = todo.pop("tv", 0), todo.pop("tv stand", 0), todo.pop("coffee table", 0)
            spare += n_lounge - lounge_group(self.room, self.single, tv > 0, stand > 0, coffee > 0, n_lounge, rng)
        if todo.pop("desk", 0):
            spare += n_desk - desk_group(self.room, n_desk, rng)
        dining = todo.pop("dining table", 0)
        if dining and self.room.site.type == "dining_room":
            spare += dining_spare(self.room, n_dining, rng)
            dining = 0
        rest = [c for c in wanted if c in todo]
        order = sorted(range(len(rest)), key=lambda i: (_rank(category(rest[i])), -_area(category(rest[i])), i))
        # A bathroom's toilet and sink before its bathtub, which would otherwise take the best wall.
        walls = sorted((rest[i] for i in order if _rank(category(rest[i])) == 0), key=lambda c: c == "bathtub")
        for name in walls:
            self.single.place(category(name), rng)
        if dining:
            spare += dining_spare(self.room, n_dining, rng)
        for i in order:
            if _rank(category(rest[i])) == 2:
                self.single.place(category(rest[i]), rng)
        for _ in range(spare):
            spare_chair(self.room, rng)
        for i in order:
            if _rank(category(rest[i])) > 2:
                self.single.place(category(rest[i]), rng)

    def decorate(self, wanted: list[str], rng: np.random.Generator) -> None:
        """Decor after all else: what stands against walls, then on the floor, on walls, on supports.

        Toilet paper hangs beside the toilet (none without one), a bath mat lies in front of the
        bathtub or the sink where it can, else anywhere it fits.
        """
        order = {0: 0, 2: 1, 6: 2, 5: 3}
        for name in sorted(wanted, key=lambda c: (order[_rank(category(c))], -_area(category(c)), c)):
            if name == "toilet paper":
                self._by_toilet(rng)
            elif name == "bath mat":
                self._bath_mat(rng)
            else:
                self.single.place(category(name), rng)

    def _by_toilet(self, rng: np.random.Generator) -> bool:
        """Toilet paper on the wall at the toilet's side, at hand's height."""
        toilet = next((p for p in self.room.placed if p.category == "toilet"), None)
        item = first_variant(category("toilet paper"), rng)
        if toilet is None or item is None:
            return False
        for sgn in rng.permutation([1.0, -1.0]):
            pose = beside(toilet, item, float(sgn), 0.12)
            if backed(self.room.runs, item, pose) and self.room.hang(item, *pose, HANG_HEIGHT["toilet paper"]):
                return True
        return False

    def _bath_mat(self, rng: np.random.Generator) -> bool:
        """A bath mat in front of the bathtub or the sink, else anywhere on the floor it fits."""
        for _, mat in variants(category("bath mat"), rng):
            for name in ("bathtub", "sink"):
                for fixture in (p for p in self.room.placed if p.category == name and p.support == "floor"):
                    x, y = local_to_world(fixture, 0.0, fixture.extents[1] / 2 + 0.05 + mat.extents[1] / 2)
                    if self.room.try_floor(mat, x, y, fixture.yaw):
                        return True
            if self.single.free(mat, category("bath mat").placements[0], rng):
                return True
        return False


def _rank(c: ObjectCategory) -> int:
    """When a category is placed: against walls (0), free (2), free or on a support (4), on one (5), else 6.

    Walls run out first, so what needs one comes first; what stands on a support comes after its support.
    """
    modes = {p.mode for p in c.placements}
    if "wall" in modes:
        return 0
    if "free" in modes:
        return 2 if "on" not in modes else 4
    return 5 if "on" in modes else 6


def _area(c: ObjectCategory) -> float:
    """Footprint (m2) of the category's first way of standing: the bigger piece goes first within its rank."""
    e = c.placements[0].extents
    return e[0] * e[1]
