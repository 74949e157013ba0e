"""The scene.json and scene.glb check: every fault is named by its file and field, every generated scene passes."""

import copy
import json
import os

import numpy as np
import pytest
import trimesh

from scenes import read_scene
from scenes.errors import SceneFormatError
from scenes import io as scene_io
from scenes.io import dumps, glb_bytes, write_scene
from scenes.spec import preset


@pytest.fixture(scope="module")
def tiny(generated):
    return generated.one(preset("tiny", seed=3))


@pytest.fixture
def folder(tiny, tmp_path):
    write_scene(tiny, tmp_path)
    return tmp_path


def _doc(folder):
    return json.loads((folder / "scene.json").read_text())


def _set(path, value):
    """A change that puts `value` at `path` (keys and indices) of the document."""
    def change(doc):
        at = doc
        for key in path[:-1]:
            at = at[key]
        at[path[-1]] = value
        return doc
    return change


def _drop(key):
    def change(doc):
        del doc[key]
        return doc
    return change


#: A change to scene.json, and what the error says (after the file's name).
FAULTS = {
    "no rooms": (_drop("rooms"), "rooms: missing; expected a list of records"),
    "a list": (lambda d: [d], "holds a JSON list, not a scene object"),
    "NaN polygon": (_set(("rooms", 1, "polygon", 2, 0), float("nan")), "rooms[1].polygon[2][0]: nan is not a finite number"),
    "unknown category": (_set(("objects", 2, "category"), "unicorn"),
                         "objects[2].category: 'unicorn' is no object category of the scene's categories"),
    "room R999": (_set(("objects", 5, "room"), "R999"), "objects[5].room: 'R999' is no room of the scene"),
    "no floors": (_set(("floors",), []), "floors: empty; a scene has at least one"),
    "inf aabb": (_set(("objects", 2, "aabb", 1, 0), float("inf")), "objects[2].aabb[1][0]: inf is not a finite number"),
    "aabb upside down": (_set(("objects", 0, "aabb"), [[1, 1, 1], [0, 0, 0]]), "objects[0].aabb: [[1, 1, 1], [0, 0, 0]]: max"),
    "room of no floor": (_set(("rooms", 0, "floor"), "F7"), "rooms[0].floor: 'F7' is no floor of the scene"),
    "door to nowhere": (_set(("doors", 0, "rooms", 1), "R42"), "doors[0].rooms[1]: 'R42' is no room (or 'outside')"),
    "instance id 0": (_set(("objects", 0, "instance_id"), 0), "objects[0].instance_id: 0 is not an integer >= 1"),
    "twice the same id": (lambda d: {**d, "objects": d["objects"] + [d["objects"][0]]}, "appears twice"),
    "huge elevation": (_set(("floors", 0, "elevation"), 1e300), "floors[0].elevation: 1e+300 is out of range"),
    "a flat room": (_set(("rooms", 0, "polygon"), [[0, 0], [1, 1], [2, 2]]), "rooms[0].polygon: encloses no area"),
    "support on itself": (lambda d: _set(("objects", 0, "support"), d["objects"][0]["id"])(d),
                          "objects[0].support: 'O1' is no other object"),
    "no schema": (_drop("schema"), "schema None is not 'simharness.scene/1'"),
}


@pytest.mark.parametrize("fault", FAULTS)
def test_a_broken_scene_json_is_refused_naming_the_field(folder, fault):
    change, message = FAULTS[fault]
    (folder / "scene.json").write_text(json.dumps(change(_doc(folder))))
    with pytest.raises(SceneFormatError) as e:
        read_scene(folder)
    assert str(e.value).startswith(str(folder / "scene.json")) and message in str(e.value), str(e.value)
    with pytest.raises(SceneFormatError, match="scene.json"):
        scene_io.read_scene_doc(folder)  # the document's reader (the ground-truth graph's) checks the same


def test_generated_scenes_pass_the_check(generated, two_floor):
    from scenes.validate import validate_scene

    for scene in [two_floor, *generated.get([preset(p, seed=5) for p in ("tiny", "small")])]:
        validate_scene(json.loads(dumps(scene)))


def test_unknown_fields_are_ignored(folder, tiny):
    doc = _doc(folder)
    doc["extra"] = {"added": "later"}
    doc["rooms"][0]["ceiling"] = "vaulted"
    (folder / "scene.json").write_text(json.dumps(doc))
    assert [r.id for r in read_scene(folder).rooms] == [r.id for r in tiny.rooms]


def test_bytes_that_are_no_scene_json_are_refused(folder, tmp_path):
    json_path = folder / "scene.json"
    json_path.write_bytes(b"\xff\xfe\x00 garbage")
    with pytest.raises(SceneFormatError, match="scene.json is not JSON"):
        read_scene(folder)
    with pytest.raises(SceneFormatError, match="scene.glb is a scene.glb .binary glTF, the meshes.; give the scene.json"):
        read_scene(folder / "scene.glb")
    json_path.unlink()
    os.symlink("/dev/zero", json_path)  # read until memory ran out before
    with pytest.raises(SceneFormatError, match="scene.json is a device, pipe or socket, not a scene file"):
        read_scene(folder)


def test_a_damaged_or_missing_scene_glb_is_refused(folder, tiny):
    glb = folder / "scene.glb"
    data = glb.read_bytes()
    glb.write_bytes(data[:5000])
    with pytest.raises(SceneFormatError, match="scene.glb is not a readable binary glTF"):
        read_scene(folder)
    glb.write_bytes(b"glTF" + bytes(range(200)))
    with pytest.raises(SceneFormatError, match="scene.glb is not a readable binary glTF"):
        read_scene(folder)
    glb.unlink()
    with pytest.raises(SceneFormatError, match="no scene.glb .* at .*scene.glb"):
        read_scene(folder)
    assert len(read_scene(folder, meshes=False).objects) == len(tiny.objects)  # the records alone need no meshes


def test_meshes_must_cover_every_object_and_be_finite(folder, tiny):
    other = copy.copy(tiny)
    other.object_meshes = {k: v for k, v in tiny.object_meshes.items() if k != tiny.objects[1].id}
    other.objects = tuple(o for o in tiny.objects if o.id != tiny.objects[1].id)
    (folder / "scene.glb").write_bytes(glb_bytes(other))
    with pytest.raises(SceneFormatError, match=f"scene.glb: no mesh for object {tiny.objects[1].id} of scene.json"):
        read_scene(folder)
    broken = copy.copy(tiny)
    mesh = tiny.object_meshes[tiny.objects[0].id].copy()
    mesh.vertices = np.where(np.arange(len(mesh.vertices))[:, None] == 0, np.inf, mesh.vertices)
    broken.object_meshes = {**tiny.object_meshes, tiny.objects[0].id: mesh}
    (folder / "scene.glb").write_bytes(glb_bytes(broken))
    with pytest.raises(SceneFormatError, match=f"mesh '{tiny.objects[0].id}' has vertices that are not finite"):
        read_scene(folder)
    assert isinstance(trimesh.load(folder / "scene.glb", force="scene"), trimesh.Scene)  # a valid glTF, bad content
