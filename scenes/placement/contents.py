"""What a room holds: the categories drawn from its type, and each instance's look and mesh."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from shapely.geometry import Polygon

from scenes.catalog import COLORS, ObjectCategory, Placement
from scenes.meshes import build_object
from scenes.placement.site import Placed, RoomSite
from scenes.room_types import room_type

# Big furniture of which a room holds one at most, whatever its functions ask for.
_SINGLE = frozenset({"bed", "couch", "dining table", "coffee table", "desk", "tv", "tv stand", "bathtub", "toilet",
                     "refrigerator", "oven", "washing machine", "treadmill", "car"})


def sample_contents(site: RoomSite, clutter: float, rng: np.random.Generator) -> list[str]:
    """The categories a room holds, one entry per instance, from its type's distribution(s).

    A room holds one of each of the big furniture in `_SINGLE` at most (one bed, one dining
    table), even where both of its functions ask for one.
    """
    # A multi-functional room holds much of the furniture of both of its functions.
    share = 1.0 if site.secondary is None else 0.85
    rules = [(r, share) for r in room_type(site.type).objects]
    if site.secondary is not None:
        rules += [(r, share) for r in room_type(site.secondary).objects]
    out: list[str] = []
    for rule, scale in rules:
        if rule.requires is not None and rule.requires not in out:
            continue
        p = rule.p * scale * (2.0 * clutter if rule.clutter else 1.0)
        if rng.random() < min(p, 1.0):
            n = int(rng.integers(rule.count[0], rule.count[1] + 1))
            if rule.category in _SINGLE:
                n = min(n, 1 - out.count(rule.category))
            out += [rule.category] * n
    cap = room_type(site.type).max_objects
    if cap is not None and len(out) > cap:
        keep = np.sort(rng.choice(len(out), size=cap, replace=False))
        out = [out[i] for i in keep]
    lo, hi = room_type(site.type).pictures  # wall decor comes on top of the cap: none of the counted classes
    return out + ["picture"] * int(rng.integers(lo, hi + 1))


def sample_decor(site: RoomSite, rng: np.random.Generator) -> list[str]:
    """The fixtures and household things of a room's type (`RoomType.decor`), one entry per instance."""
    out: list[str] = []
    for rule in room_type(site.type).decor:
        if rng.random() < rule.p:
            out += [rule.category] * int(rng.integers(rule.count[0], rule.count[1] + 1))
    return out


def draw_look(cat: ObjectCategory, rng: np.random.Generator) -> tuple[str, str, str | None]:
    """(colour, secondary colour, state) of one instance."""
    color = str(rng.choice(cat.colors))
    secondary = str(rng.choice(cat.secondary))
    state = None
    if cat.states:
        p = np.full(len(cat.states), 0.3 / max(len(cat.states) - 1, 1))
        p[0] = 0.7 if len(cat.states) > 1 else 1.0
        state = str(cat.states[int(rng.choice(len(cat.states), p=p / p.sum()))])
    return color, secondary, state


def build_item(cat: ObjectCategory, pl: Placement, look: tuple[str, str, str | None],
               rng: np.random.Generator) -> Placed:
    """One instance of `cat` standing as `pl` says, its extents jittered, its mesh built; not placed yet."""
    color, secondary, state = look
    extents = np.array(pl.extents) * (1.0 + rng.uniform(-cat.jitter, cat.jitter, 3))
    if cat.name == "laptop" and state == "closed":
        extents[2] = 0.02
    model = build_object(cat.name, extents, COLORS[color], COLORS[secondary], state)
    return Placed(cat.name, pl.mode, model, extents, 0.0, np.zeros(3), "floor", None, color, secondary, state,
                  Polygon())


def variants(cat: ObjectCategory, rng: np.random.Generator,
             mode: str | None = None) -> Iterator[tuple[Placement, Placed]]:
    """One instance in each of its ways of standing (of `mode` only, if given), the weighted pick first."""
    placements = [p for p in cat.placements if mode is None or p.mode == mode]
    if not placements:
        return
    weights = np.array([p.weight for p in placements])
    first = int(rng.choice(len(placements), p=weights / weights.sum()))
    look = draw_look(cat, rng)
    for pl in [placements[first]] + [p for j, p in enumerate(placements) if j != first]:
        yield pl, build_item(cat, pl, look, rng)


def first_variant(cat: ObjectCategory, rng: np.random.Generator, mode: str | None = None) -> Placed | None:
    """One instance in its weighted pick of its ways of standing (of `mode` only, if given)."""
    return next((item for _, item in variants(cat, rng, mode)), None)
