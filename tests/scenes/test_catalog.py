import dataclasses
from collections import Counter

import pytest

from scenes import catalog
from scenes.catalog import CATEGORIES, CATEGORY_IDS, OBJECTS, SUPPORTS, category
from scenes.errors import UnknownNameError
from scenes.meshes import build_object
from scenes.reference import REFERENCE_CLASSES
from scenes.room_types import ROOM_TYPES, STANFORD_ROOM_TYPES, ObjectRule, room_type

COCO_INDOOR = {"bed", "chair", "couch", "dining table", "toilet", "sink", "tv", "laptop", "keyboard", "oven",
               "microwave", "toaster", "refrigerator", "potted plant", "book", "clock", "vase", "bowl", "cup",
               "bottle", "teddy bear", "suitcase", "backpack", "bench"}


def test_catalog_is_consistent():
    catalog.check()
    assert COCO_INDOOR <= set(OBJECTS)
    assert sum(c.coco for c in OBJECTS.values()) >= 35
    assert [c.name for c in CATEGORIES[:4]] == ["wall", "floor", "ceiling", "door"]
    assert [c.id for c in CATEGORIES] == list(range(1, len(CATEGORIES) + 1))
    assert CATEGORY_IDS["chair"] == OBJECTS["chair"].id


def test_category_ids_are_stable():
    # Ids are in dataset files: appending is fine, renumbering is not.
    assert (CATEGORY_IDS["wall"], CATEGORY_IDS["stairs"], CATEGORY_IDS["bed"], CATEGORY_IDS["box"]) == (1, 5, 6, 62)
    later = ("window", "picture", "mirror", "towel", "radiator", "coat rack", "shoe rack", "console table", "keys",
             "waste bin", "laundry basket", "bath mat", "toilet paper", "umbrella stand")
    assert [CATEGORY_IDS[n] for n in later] == list(range(63, 77))


def decor_problems(types) -> list[str]:
    """Decor rules that name a reference class (the calibration would count them) or no category."""
    out = []
    for t in types:
        for rule in t.decor:
            category(rule.category)
            if rule.category in REFERENCE_CLASSES:
                out.append(f"{t.name}: decor {rule.category!r} is a reference class")
            if not (0 < rule.p <= 1 and 1 <= rule.count[0] <= rule.count[1]):
                out.append(f"{t.name}: decor {rule.category!r} has p {rule.p}, count {rule.count}")
    return out


def test_decor_is_none_of_the_reference_classes():
    # Decor comes on top of a room type's cap and its objects: counted, it would move the empty and
    # full rooms of the calibration.
    assert decor_problems(ROOM_TYPES.values()) == []
    assert sum(len(t.decor) for t in ROOM_TYPES.values()) >= 30
    assert {"corridor", "bathroom", "staircase", "lobby"} <= {t.name for t in ROOM_TYPES.values() if t.decor}
    bowl = dataclasses.replace(room_type("corridor"), decor=room_type("corridor").decor + (ObjectRule("bowl", 0.5),))
    assert decor_problems([bowl]) == ["corridor: decor 'bowl' is a reference class"]


def test_every_support_exposes_surfaces():
    for name in sorted(SUPPORTS):
        ext = category(name).placements[0].extents
        model = build_object(name, ext, (200, 200, 200), (50, 50, 50))
        assert model.surfaces, name


def test_operable_items_and_assets():
    assert category("cup").operable and category("book").operable
    assert not category("refrigerator").operable and not category("couch").operable
    assert "sit on" in category("chair").affordances
    assert category("tv").states == ("off", "on")


def test_room_types_cover_stanford_and_reference_known_categories():
    assert len(STANFORD_ROOM_TYPES) == 19
    for t in ROOM_TYPES.values():
        assert t.min_area <= t.area[0] <= t.area[1]
        for rule in t.objects:
            category(rule.category)
            assert 0 < rule.p <= 1 and 1 <= rule.count[0] <= rule.count[1]
        for other in t.hosts + t.mixes:
            room_type(other)
    counts = Counter(r.category for t in ROOM_TYPES.values() for r in t.objects)
    assert counts["chair"] >= 5


def test_unknown_names_suggest():
    with pytest.raises(UnknownNameError, match="Did you mean 'dining table'"):
        category("dinning table")
    with pytest.raises(UnknownNameError, match="Did you mean 'living_room'"):
        room_type("livingroom")
