import json
import math

import numpy as np
import pytest

from scenes import ApartmentSpec, generate
from scenes.catalog import CATEGORIES
from scenes.model import Building, Door, Floor, Room, Scene, SceneObject, Wall, Window
from scenes.reference import REFERENCE_CLASSES, reference
from scenes.stats import SceneStats, collect, format_realism, format_stats, gather, realism, realism_json, \
    total_variation


# ----------------------------------------------------------------------------------------------
# Hand-made scenes with known answers


def _rect(x0, y0, x1, y1):
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _room(rid, label, polygon, floor="F0"):
    return Room(rid, floor, label, (label,), tuple(polygon), False, f"A {label}.")


def _door(did, a, b, kind="door", floor="F0", center=(0.0, 0.0, 1.0)):
    return Door(did, (a, b), center, 0.9, 2.1, "x", floor, kind)


def _object(oid, category, room, xy, yaw=0.0, extents=(0.5, 0.5, 0.8)):
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = (*xy, extents[2] / 2)
    e = np.asarray(extents, float)
    corners = np.array([[sx * e[0] / 2, sy * e[1] / 2] for sx in (-1, 1) for sy in (-1, 1)]) @ T[:2, :2].T + xy
    aabb = np.array([[*corners.min(axis=0), 0.0], [*corners.max(axis=0), e[2]]])
    n = int(oid[1:])
    return SceneObject(oid, n, category, room, T, e, aabb, "floor", None, "white", (255, 255, 255), (), False, None,
                       "free")


def _scene(rooms, doors=(), objects=(), outline=None, windows=(), walls=(), floors=1):
    plan = {} if outline is None else {"outlines": [list(map(list, outline))] * floors}
    return Scene(seed=0, spec={"wall_thickness": 0.12}, plan=plan, categories=CATEGORIES,
                 building=Building("B0", "apartment"),
                 floors=tuple(Floor(f"F{i}", i, 2.9 * i, 2.7) for i in range(floors)), rooms=tuple(rooms),
                 doors=tuple(doors), stairs=(), walls=tuple(walls), objects=tuple(objects), windows=tuple(windows))


def _figures(*scenes) -> dict:
    return {f.key: f for f in realism(collect(scenes))}


def _star():
    """A living room with three rooms off it, and the front door."""
    rooms = [_room("R0", "living_room", _rect(0, 0, 4, 4)), _room("R1", "kitchen", _rect(4, 0, 7, 2)),
             _room("R2", "bedroom", _rect(4, 2, 7, 4)), _room("R3", "bathroom", _rect(0, 4, 2, 6))]
    doors = [_door("D0", "R0", "R1"), _door("D1", "R0", "R2"), _door("D2", "R0", "R3"),
             _door("D3", "R0", "outside", "entrance")]
    return _scene(rooms, doors, outline=_rect(0, 0, 7, 6))


def _loop():
    """Four rooms in a ring (a second route round), joined by an open-plan opening kitchen-living."""
    rooms = [_room("R0", "living_room", _rect(0, 0, 3, 3)), _room("R1", "kitchen", _rect(3, 0, 6, 3)),
             _room("R2", "bedroom", _rect(3, 3, 6, 6)), _room("R3", "bathroom", _rect(0, 3, 3, 6))]
    doors = [_door("D0", "R0", "R1", "opening"), _door("D1", "R1", "R2"), _door("D2", "R2", "R3"),
             _door("D3", "R3", "R0"), _door("D4", "R0", "outside", "entrance")]
    return _scene(rooms, doors, outline=_rect(0, 0, 6, 6))


def test_a_star_is_a_pure_star_without_a_loop():
    f = _figures(_star())
    assert f["floors_pure_star"].value == 1.0 and f["floors_pure_star"].passed is False
    assert f["floors_with_loop"].value == 0.0
    assert f["ground_floor_entrance"].value == 1.0 and f["ground_floor_entrance"].passed
    assert f["open_plan"].value == 0.0  # kitchen and living room, but joined by a door
    assert f["bathrooms_ensuite"].value == 0.0


def test_a_loop_has_a_cycle_an_opening_and_an_ensuite():
    f = _figures(_loop())
    assert f["floors_with_loop"].value == 1.0 and f["floors_pure_star"].value == 0.0
    assert f["open_plan"].value == 1.0
    assert f["bathrooms_ensuite"].value == 1.0  # R3 has a door to the bedroom R2


def test_distinct_floor_shapes_ignore_room_types():
    relabelled = _star()
    relabelled.rooms = tuple(_room(r.id, "closet", r.polygon) for r in relabelled.rooms)
    f = _figures(_star(), relabelled, _loop())
    assert f["distinct_floor_shapes"].value == pytest.approx(100 * 2 / 3)
    stats = collect([_star()])
    stats.merge(collect([relabelled, _loop()]))  # merging keeps one graph per class
    assert len(stats.shapes) == 2 and stats.floor_count == 3


def test_an_l_shaped_room_and_floor_are_not_rectangles():
    ell = ((0, 0), (6, 0), (6, 3), (3, 3), (3, 6), (0, 6))
    scene = _scene([_room("R0", "living_room", ell), _room("R1", "kitchen", _rect(3.1, 3.1, 6, 6))], outline=ell)
    f = _figures(scene)
    assert f["rooms_non_rectangular"].value == 0.5
    assert f["floors_non_rectangular"].value == 1.0
    almost = _scene([_room("R0", "bedroom", ((0, 0), (4, 0), (4, 3.99), (3.9, 3.99), (3.9, 4), (0, 4)))])
    assert _figures(almost)["rooms_non_rectangular"].value == 0.0  # off its box by less than 1%
    assert f["room_aspect_median"].value == pytest.approx(1.0)
    assert _figures(_scene([_room("R0", "corridor", _rect(0, 0, 6, 1.5))]))["room_aspect_median"].value == 4.0


def test_windows_count_only_rooms_with_an_exterior_wall():
    t2 = 0.06  # half a wall: interiors lie that far inside the outline
    rooms = [_room("R0", "bedroom", _rect(t2, t2, 4 - t2, 4 - t2)),
             _room("R1", "bathroom", _rect(4 + t2, t2, 8 - t2, 4 - t2)),
             _room("R2", "closet", _rect(2, 5, 3, 6))]  # R2 stands clear of the outline
    outline = ((0, 0), (8, 0), (8, 8), (0, 8))
    windows = [Window("W0", "R0", "F0", (2.0, 0.0, 1.5), 1.2, 1.2, 0.9, "x")]
    f = _figures(_scene(rooms, outline=outline, windows=windows))
    assert f["exterior_rooms_with_window"].value == 0.5  # R0 of R0, R1
    assert f["exterior_rooms_with_window"].detail == "1 of 2 rooms"


def test_figures_without_their_records_are_not_available():
    scene = _scene([_room("R0", "bedroom", _rect(0, 0, 3, 3))])  # no plan outlines
    f = _figures(scene)
    assert f["floors_non_rectangular"].value is None and f["floors_non_rectangular"].passed is None
    assert f["exterior_rooms_with_window"].value is None
    assert "n/a" in format_realism(list(f.values()))


def test_total_variation_of_known_distributions():
    assert total_variation({"a": 0.5, "b": 0.5}, {"a": 1.0}) == pytest.approx(0.5)
    assert total_variation({"a": 0.2, "b": 0.3, "c": 0.5}, {"a": 0.5, "b": 0.3, "d": 0.2}) == pytest.approx(0.5)
    assert total_variation(reference().room_type_shares, reference().room_type_shares) == 0.0


def test_objects_count_only_the_reference_classes():
    assert "desk" not in REFERENCE_CLASSES and "chair" in REFERENCE_CLASSES and len(REFERENCE_CLASSES) == 35
    desks = [_object(f"O{i + 1}", "desk", "R0", (0.5 + 0.1 * i, 1.0)) for i in range(10)]
    chairs = [_object(f"O{i + 11}", "chair", "R1", (4.5 + 0.1 * i, 1.0)) for i in range(10)]
    scene = _scene([_room("R0", "home_office", _rect(0, 0, 4, 4)), _room("R1", "dining_room", _rect(4, 0, 8, 4))],
                   objects=desks + chairs)
    f = _figures(scene)
    assert f["empty_rooms"].value == 0.5 and f["full_rooms"].value == 0.5  # ten desks count as nothing


def test_dining_chairs_must_face_their_table():
    room = _room("R0", "dining_room", _rect(0, 0, 4, 4))
    table = _object("O1", "dining table", "R0", (2.0, 2.0), extents=(1.6, 0.9, 0.75))
    # Fronts face +y of the object frame: yaw 0 faces +y, pi faces -y.
    south = _object("O2", "chair", "R0", (2.0, 1.2), yaw=0.0)
    north = _object("O3", "chair", "R0", (2.0, 2.8), yaw=math.pi)
    far = _object("O4", "chair", "R0", (0.3, 3.7), yaw=0.0)  # a chair by the wall, not of the group
    f = _figures(_scene([room], objects=[table, south, north, far]))
    assert f["dining_chairs_off"].value == 0 and f["dining_chairs_off"].detail == "of 2 dining chairs"
    flipped = _object("O3", "chair", "R0", (2.0, 2.8), yaw=0.0)  # turned its back on the table
    f = _figures(_scene([room], objects=[table, south, flipped, far]))
    assert f["dining_chairs_off"].value == 1 and f["dining_chairs_off"].passed is False


def test_tvs_must_face_the_couch_and_beds_touch_a_wall():
    room = _room("R0", "living_room", _rect(0, 0, 5, 5))
    couch = _object("O1", "couch", "R0", (2.5, 0.6), extents=(2.0, 0.9, 0.85))
    tv = _object("O2", "tv", "R0", (2.5, 4.5), yaw=math.pi)
    f = _figures(_scene([room], objects=[couch, tv]))
    assert f["tvs_off"].value == 0
    sideways = _object("O2", "tv", "R0", (2.5, 4.5), yaw=math.pi / 2)
    assert _figures(_scene([room], objects=[couch, sideways]))["tvs_off"].value == 1

    wall = Wall("F0", ((-0.12, -0.06, 0.0), (5.12, 0.0, 2.7)))  # the south wall, face at y = 0
    against = _object("O3", "bed", "R0", (2.5, 1.015), extents=(1.6, 2.0, 0.9))  # head end 15 mm off the wall
    f = _figures(_scene([room], objects=[against], walls=[wall]))
    assert f["beds_off_wall"].value == 0 and f["beds_off_wall"].detail == "of 1 beds"
    adrift = _object("O3", "bed", "R0", (2.5, 1.3), extents=(1.6, 2.0, 0.9))
    assert _figures(_scene([room], objects=[adrift], walls=[wall]))["beds_off_wall"].value == 1


def test_realism_json_holds_every_figure():
    stats = collect([_star(), _loop()])
    data = json.loads(json.dumps(realism_json(stats, realism(stats))))
    keys = [f["key"] for f in data["figures"]]
    assert len(keys) == 18 and len(set(keys)) == 18
    assert {"room_type_tvd", "empty_rooms", "full_rooms", "top_object_rooms", "floors_with_loop",
            "beds_off_wall"} <= set(keys)
    assert data["scenes"] == 2 and data["rooms"] == 8
    assert data["room_type_shares"]["bathroom"] == {"generated": 0.25, "reference": 0.1692}
    assert len(data["top_object_rooms"]) == 12


# ----------------------------------------------------------------------------------------------
# Generated homes


def test_stats_count_rooms_and_objects(two_floor):
    stats = collect([two_floor, two_floor])
    assert stats.scenes == 2
    assert stats.rooms == 2 * len(two_floor.rooms)
    assert sum(stats.categories.values()) == 2 * len(two_floor.objects)
    assert stats.room_types["staircase"] == 4
    text = format_stats(stats)
    assert "room type" in text and "P(room|object)" in text and "staircase" in text


def test_indicative_objects_point_to_their_rooms(scenes_1_50):
    rows = {cat: (room, p) for cat, room, p, n in collect(scenes_1_50).indicative(top=60)}
    assert rows["toilet"][0] == "bathroom" and rows["toilet"][1] > 0.9
    assert rows["refrigerator"][0] == "kitchen"
    assert rows["bed"][0] in ("bedroom", "childs_room")


@pytest.fixture(scope="module")
def calibration(generated):
    """Seeds 1-80 of the default spec, unverified (statistics only), counted as --stats counts them.

    `gather` generates each spec and merges its scene's counts in order; the same merge over the
    session's scenes of those specs gives the same statistics without generating them again.
    """
    stats = SceneStats()
    for scene in generated.seeds(range(1, 81), check=False):
        stats.merge(collect([scene]))
    return stats


def test_generated_homes_are_calibrated_to_the_reference(calibration):
    f = {x.key: x for x in realism(calibration)}
    assert f["room_type_tvd"].value <= 0.10
    assert abs(f["empty_rooms"].value - reference().empty_share) <= 0.05
    assert abs(f["full_rooms"].value - reference().full_share) <= 0.05
    assert f["top_object_rooms"].value >= 10, f["top_object_rooms"].detail
    assert all(f[k].passed for k in ("room_type_tvd", "empty_rooms", "full_rooms", "top_object_rooms"))


def test_gather_on_two_processes_matches_one(calibration):
    specs = [ApartmentSpec(seed=s) for s in range(1, 9)]
    one, two = gather(specs), gather(specs, jobs=2)
    assert realism_json(one, realism(one)) == realism_json(two, realism(two))
    assert one.counted_per_room == two.counted_per_room


def test_a_spec_that_cannot_generate_is_a_row_of_the_table():
    specs = [ApartmentSpec(seed=1, floors=1, rooms=8, footprint=(3.0, 3.0)), ApartmentSpec(seed=2, floors=1, rooms=3)]
    stats = gather(specs, jobs=2)  # the error crosses the process boundary as text
    assert stats.scenes == 1 and [seed for seed, _ in stats.failed] == [1]
    row = {f.key: f for f in realism(stats)}["failed_seeds"]
    assert row.value == 1 and row.passed is False and row.detail.startswith("seed 1: spec field 'footprint'")
