"""The Stanford 3DSG loader on small files written in the official .npz layout and as .scn JSON dumps."""

import json

import numpy as np
import pytest

from scenes.errors import SceneFormatError, ScenesError
from scenes.stanford import (StanfordBuilding, StanfordObject, StanfordRoom, UntrustedPickleError, find_buildings,
                             load_building, load_dataset)


def _room(id_, category, floor="A"):
    return {"id": np.int64(id_), "scene_category": category, "floor_number": floor,
            "location": np.array([id_, 2.0 * id_, 1.5]), "size": np.array([3.0, 4.0, 2.5]),
            "volume": np.float64(30.0), "parent_building": np.int64(0)}


def _object(id_, class_, room, **extra):
    return {"class_": class_, "id": np.int64(id_), "parent_room": None if room is None else np.int64(room),
            "location": np.array([0.5, id_, 0.4]), "size": np.array([0.5, 0.5, 0.8]),
            "voxel_coords": np.zeros((4, 3)), "tactile_texture": None, **extra}


def official_output(name="Tiny"):
    """A building in the npz's layout: 3 rooms (one unlabeled, one empty), 5 objects, inserted out of id order."""
    rooms = [_room(2, np.str_("bathroom")), _room(1, "living_room"), _room(3, None, floor=np.str_("B"))]
    objects = [
        _object(4, "chair", 3, action_affordance=["sit on", "move"], material=["wood", None]),
        _object(1, "potted plant", None, action_affordance=["water"], material=["ceramic"]),
        _object(5, "Dining Table ", 9),  # room 9 does not exist; no affordance or material keys
        _object(2, "couch", 1, action_affordance=["sit on", "lie on"], material=["fabric"], floor_area=1.2),
        _object(3, np.str_("tv"), 1, action_affordance=np.array(["turn on", "turn off"]), material=[]),
    ]
    building = {"id": np.int64(0), "floor_area": 140.0, "num_floors": 2, "num_rooms": 3}
    if name is not None:
        building["name"] = name
    return {"building": building, "room": {r["id"]: r for r in rooms}, "object": {o["id"]: o for o in objects}}


def write_npz(path, output):
    np.savez(path, output=np.array(output, dtype=object))
    return path


def _plain(value):
    """`value` with numpy scalars and arrays as JSON types."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value.tolist() if isinstance(value, (np.ndarray, np.generic)) else value


def scn_doc(output):
    """The JSON dump of an npz's output: the same records, as lists."""
    doc = {"rooms": list(output["room"].values()), "objects": list(output["object"].values())}
    if output.get("building"):
        doc["building"] = output["building"]
    return _plain(doc)


def write_scn(path, doc):
    path.write_text(json.dumps(doc))
    return path


def test_the_fixture_matches_the_official_layout(tmp_path):
    output = official_output()
    path = write_npz(tmp_path / "3DSceneGraph_Tiny.npz", output)
    loaded = np.load(path, allow_pickle=True)["output"].item()
    assert set(loaded) == {"building", "room", "object"}
    assert loaded["building"]["name"] == "Tiny"
    assert sorted(loaded["object"]) == [1, 2, 3, 4, 5]
    np.testing.assert_array_equal(loaded["room"][2]["location"], output["room"][2]["location"])


def test_npz_loads_every_field(tmp_path):
    b = load_building(write_npz(tmp_path / "3DSceneGraph_Tiny.npz", official_output()), trust_pickle=True)
    assert isinstance(b, StanfordBuilding) and b.name == "Tiny"
    assert [r.id for r in b.rooms] == [1, 2, 3]
    assert [o.id for o in b.objects] == [1, 2, 3, 4, 5]
    assert b.rooms[1] == StanfordRoom(id=2, label="bathroom", floor="A", location=(2.0, 4.0, 1.5),
                                      size=(3.0, 4.0, 2.5), volume=30.0)
    assert b.rooms[2].label == "" and b.rooms[2].floor == "B"
    assert b.objects[3] == StanfordObject(id=4, category="chair", room=3, location=(0.5, 4.0, 0.4),
                                          size=(0.5, 0.5, 0.8), affordances=("sit on", "move"), materials=("wood",))
    assert b.objects[0].room is None and b.objects[0].category == "potted plant"
    assert b.objects[4].category == "dining table" and b.objects[4].room == 9
    assert b.objects[4].affordances == () and b.objects[4].materials == ()
    assert b.objects[2].affordances == ("turn on", "turn off") and b.objects[2].materials == ()
    for record in b.rooms + b.objects:
        assert type(record.id) is int
        assert all(type(x) is float for x in record.location + record.size)
    assert all(type(r.volume) is float and type(r.label) is str and type(r.floor) is str for r in b.rooms)
    assert all(type(o.category) is str for o in b.objects)
    assert all(o.room is None or type(o.room) is int for o in b.objects)
    assert all(type(s) is str for o in b.objects for s in o.affordances + o.materials)


def test_objects_in_and_evaluation_rooms(tmp_path):
    b = load_building(write_npz(tmp_path / "3DSceneGraph_Tiny.npz", official_output()), trust_pickle=True)
    assert [o.id for o in b.objects_in(1)] == [2, 3]
    assert b.objects_in(2) == ()
    assert [o.id for o in b.objects_in(9)] == [5]  # kept though room 9 is missing
    # Room 2 is labeled but empty, room 3 has an object but no label.
    assert [r.id for r in b.evaluation_rooms()] == [1]


def test_npz_needs_trust(tmp_path):
    path = write_npz(tmp_path / "3DSceneGraph_Tiny.npz", official_output())
    with pytest.raises(UntrustedPickleError, match="trust_pickle=True") as e:
        load_building(path)
    assert str(path) in str(e.value) and "--trust-pickle" in str(e.value)
    assert isinstance(e.value, ScenesError)
    assert load_building(path, trust_pickle=True).name == "Tiny"


def test_scn_dump_loads_to_the_same_building(tmp_path):
    output = official_output(name=None)
    from_npz = load_building(write_npz(tmp_path / "3DSceneGraph_Tiny.npz", output), trust_pickle=True)
    from_scn = load_building(write_scn(tmp_path / "Tiny.scn", scn_doc(output)))
    from_json = load_building(write_scn(tmp_path / "Other.json", scn_doc(official_output(name="Tiny"))))
    assert from_npz.name == from_scn.name == "Tiny"  # both from the file stem
    assert from_npz == from_scn == from_json


def test_scn_ids_may_be_digit_strings_and_building_is_optional(tmp_path):
    doc = scn_doc(official_output(name=None))
    del doc["building"]
    for record in doc["rooms"] + doc["objects"]:
        record["id"] = str(record["id"])
    doc["objects"][0]["parent_room"] = "3"
    b = load_building(write_scn(tmp_path / "Tiny.scn", doc))
    assert b.name == "Tiny" and [o.id for o in b.objects] == [1, 2, 3, 4, 5] and b.objects[3].room == 3


@pytest.mark.parametrize("given, label", [("Living Room", "living_room"), ("dining-room", "dining_room"),
                                          ("  Childs  Room ", "childs_room"), ("", ""), (None, "")])
def test_labels_are_normalised(tmp_path, given, label):
    doc = scn_doc(official_output())
    doc["rooms"][0]["scene_category"] = given
    assert load_building(write_scn(tmp_path / "Tiny.scn", doc)).rooms[1].label == label


def _without(key):
    def edit(doc):
        del doc[key]
    return edit


def _object_without(key):
    def edit(doc):
        del next(o for o in doc["objects"] if o["id"] == 4)[key]
    return edit


def _set(section, id_, key, value):
    def edit(doc):
        next(r for r in doc[section] if r["id"] == id_)[key] = value
    return edit


@pytest.mark.parametrize("edit, message", [
    (_without("rooms"), "has no 'rooms' section"),
    (_without("objects"), "has no 'objects' section"),
    (_object_without("class_"), "object 4 has no 'class_'"),
    (_object_without("location"), "object 4 has no 'location'"),
    (_set("objects", 4, "class_", " "), "object 4 has 'class_' ' ', not a non-empty string"),
    (_set("objects", 4, "size", [1.0, 2.0]), "object 4 has 'size' [1.0, 2.0], not 3 numbers"),
    (_set("objects", 4, "parent_room", "kitchen"), "object 4 has 'parent_room' 'kitchen', not an integer id"),
    (_set("objects", 4, "material", "wood"), None),  # a bare string is a list of one: no error
    (_set("objects", 4, "material", [3]), "object 4 has 'material' entry 3, not a string"),
    (_set("rooms", 2, "volume", "big"), "room 2 has 'volume' 'big', not a number"),
    (_set("rooms", 2, "scene_category", 7), "room 2 has 'scene_category' 7, not a string or None"),
    (_set("rooms", 2, "id", 1), "room id 1 appears more than once"),
    (_set("rooms", 2, "id", 1.5), "room 1.5 has 'id' 1.5, not an integer id"),
])
def test_malformed_scn_records_name_file_and_record(tmp_path, edit, message):
    doc = scn_doc(official_output())
    edit(doc)
    path = write_scn(tmp_path / "Allensville.scn", doc)
    if message is None:
        assert load_building(path).objects[3].materials == ("wood",)
        return
    with pytest.raises(SceneFormatError) as e:
        load_building(path)
    assert str(e.value).startswith(str(path)) and message in str(e.value)


def test_malformed_files(tmp_path):
    bad_json = tmp_path / "Broken.scn"
    bad_json.write_text('{"rooms": [')
    with pytest.raises(SceneFormatError, match="Broken.scn is not JSON"):
        load_building(bad_json)
    top_list = write_scn(tmp_path / "List.json", [])
    with pytest.raises(SceneFormatError, match="List.json: top level is a list"):
        load_building(top_list)
    not_record = write_scn(tmp_path / "Rec.scn", {"rooms": [3], "objects": []})
    with pytest.raises(SceneFormatError, match="Rec.scn: room at index 0 is a int, not an object"):
        load_building(not_record)
    suffix = r"Tiny.ply: suffix '.ply' is not a building file; valid: .npz, .scn, .json"
    with pytest.raises(SceneFormatError, match=suffix):
        load_building(tmp_path / "Tiny.ply")
    with pytest.raises(SceneFormatError, match="no building file at .*Missing.scn"):
        load_building(tmp_path / "Missing.scn")


def test_malformed_npz(tmp_path):
    garbage = tmp_path / "3DSceneGraph_Garbage.npz"
    garbage.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(SceneFormatError, match="3DSceneGraph_Garbage.npz is not a readable .npz archive"):
        load_building(garbage, trust_pickle=True)
    with open(tmp_path / "3DSceneGraph_Npy.npz", "wb") as f:
        np.save(f, np.zeros(3))
    with pytest.raises(SceneFormatError, match="3DSceneGraph_Npy.npz is not an .npz archive: it holds a ndarray"):
        load_building(tmp_path / "3DSceneGraph_Npy.npz", trust_pickle=True)
    other = tmp_path / "3DSceneGraph_Other.npz"
    np.savez(other, points=np.zeros(3))
    no_output = r"3DSceneGraph_Other.npz has no 'output' array; it holds \['points'\]"
    with pytest.raises(SceneFormatError, match=no_output):
        load_building(other, trust_pickle=True)
    no_rooms = official_output()
    del no_rooms["room"]
    with pytest.raises(SceneFormatError, match="3DSceneGraph_NoRooms.npz has no 'room' section"):
        load_building(write_npz(tmp_path / "3DSceneGraph_NoRooms.npz", no_rooms), trust_pickle=True)
    mismatch = official_output()
    mismatch["object"][np.int64(4)]["id"] = np.int64(40)
    with pytest.raises(SceneFormatError, match="3DSceneGraph_Mismatch.npz: object 4 has 'id' 40, which differs"):
        load_building(write_npz(tmp_path / "3DSceneGraph_Mismatch.npz", mismatch), trust_pickle=True)
    flat = official_output()
    flat["room"][np.int64(3)]["size"] = np.array([3.0, 4.0])
    with pytest.raises(SceneFormatError, match=r"3DSceneGraph_Flat.npz: room 3 has 'size' \[3.0, 4.0\], not 3 numbers"):
        load_building(write_npz(tmp_path / "3DSceneGraph_Flat.npz", flat), trust_pickle=True)


def test_find_and_load_a_dataset(tmp_path):
    tiny = tmp_path / "tiny"
    tiny.mkdir()
    write_npz(tiny / "3DSceneGraph_Zed.npz", official_output(name="Alpha"))
    write_scn(tiny / "Beta.scn", scn_doc(official_output(name=None)))
    (tiny / "README.txt").write_text("not a building")
    (tmp_path / "a" / "b").mkdir(parents=True)
    write_scn(tmp_path / "a" / "b" / "Deep.scn", scn_doc(official_output()))  # two levels down: not looked at
    assert find_buildings(tmp_path) == [tiny / "3DSceneGraph_Zed.npz", tiny / "Beta.scn"]
    assert [b.name for b in load_dataset(tmp_path, trust_pickle=True)] == ["Alpha", "Beta"]
    with pytest.raises(UntrustedPickleError, match="3DSceneGraph_Zed.npz"):
        load_dataset(tmp_path)


def test_find_buildings_reports_empty_and_missing_directories(tmp_path):
    with pytest.raises(SceneFormatError) as e:
        find_buildings(tmp_path)
    patterns = "*.npz, *.scn, *.json, */*.npz, */*.scn, */*.json"
    assert str(e.value) == f"no building files in {tmp_path}: looked for {patterns}"
    with pytest.raises(SceneFormatError, match="nowhere is not a directory"):
        find_buildings(tmp_path / "nowhere")
