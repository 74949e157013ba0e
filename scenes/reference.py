"""The reference homes: aggregate statistics of the Stanford 3D Scene Graph data, shipped as a file.

`data/stanford-3dsg-stats.json` holds the tiny split's verified annotations (35 buildings, 727
rooms, 2339 objects): room-type shares, objects per room, which rooms each object class stands in.
Its objects are 35 COCO-like classes only; it annotates no furniture such as desks, shelves or
counters, so object figures compared with it count only those classes (`REFERENCE_CLASSES`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources


@dataclass(frozen=True)
class Reference:
    """The statistics the generator is calibrated against.

    Attributes
    ----------
    source : str
        Where the numbers come from.
    room_type_shares : dict of str to float
        Share of all rooms per room type (the 19 types; they sum to 1).
    empty_share : float
        Share of rooms holding no object of `object_classes`.
    full_share : float
        Share of rooms holding 10 or more objects of `object_classes`.
    objects_per_room : float
        Mean number of objects per room.
    aspect_median : float
        Median of a room's bounding-box long side over its short side.
    object_classes : tuple of str
        The annotated object classes, most frequent first.
    rooms_with : dict of str to int
        Per object class (found in at least 8 rooms): how many rooms hold it.
    room_given_object : dict of str to dict of str to float
        Per object class: share of the rooms holding it by room type (its top 4 types).
    floors_per_building : dict of int to int
        Buildings by their number of floors.
    rooms_per_building : float
        Mean rooms per building.
    """

    source: str
    room_type_shares: dict[str, float]
    empty_share: float
    full_share: float
    objects_per_room: float
    aspect_median: float
    object_classes: tuple[str, ...]
    rooms_with: dict[str, int]
    room_given_object: dict[str, dict[str, float]]
    floors_per_building: dict[int, int]
    rooms_per_building: float

    def top_objects(self, n: int = 12) -> list[str]:
        """The `n` object classes found in the most rooms, most first (ties by name)."""
        return sorted(self.rooms_with, key=lambda c: (-self.rooms_with[c], c))[:n]

    def top_rooms(self, category: str) -> frozenset[str]:
        """The room type(s) holding `category` most often (several when the reference ties)."""
        shares = self.room_given_object[category]
        best = max(shares.values())
        return frozenset(t for t, p in shares.items() if p >= best - 1e-9)


@cache
def reference() -> Reference:
    """The Stanford 3D Scene Graph statistics, read once from the package data."""
    text = resources.files("scenes").joinpath("data/stanford-3dsg-stats.json").read_text(encoding="utf-8")
    d = json.loads(text)
    return Reference(
        source=d["source"],
        room_type_shares={t: v["share"] for t, v in d["room_types"].items()},
        empty_share=d["objects_per_room"]["empty_share"],
        full_share=d["objects_per_room"]["share_with_10_or_more"],
        objects_per_room=d["objects_per_room"]["mean"],
        aspect_median=d["room_aspect_ratio_bbox"]["median"],
        object_classes=tuple(d["object_class_shares"]),
        rooms_with={c: v["rooms_with_it"] for c, v in d["p_room_given_object"].items()},
        room_given_object={c: {t: p for t, p in v.items() if t != "rooms_with_it"}
                           for c, v in d["p_room_given_object"].items()},
        floors_per_building={int(k): v for k, v in d["floors_per_building"].items()},
        rooms_per_building=d["rooms_per_building_mean"],
    )


#: The object classes the reference annotates: the only ones its object figures count.
REFERENCE_CLASSES: frozenset[str] = frozenset(reference().object_classes)
