import json

import numpy as np
import pytest
import trimesh

from scenes import read_scene, write_scene
from scenes.errors import SceneFormatError
from scenes.io import SCHEMA
from scenes.materials import MATERIALS


def test_scene_json_has_the_documented_fields(two_floor, tmp_path):
    write_scene(two_floor, tmp_path)
    doc = json.loads((tmp_path / "scene.json").read_text())
    assert doc["schema"] == SCHEMA
    for key in ("seed", "spec", "categories", "building", "floors", "rooms", "doors", "windows", "objects"):
        assert key in doc
    assert doc["building"] == {"id": "B0", "label": "house"}
    assert [f["elevation"] for f in doc["floors"]] == [0.0, 2.9]
    cat = {c["name"]: c for c in doc["categories"]}
    assert {cat[n]["kind"] for n in ("wall", "floor", "ceiling", "door")} == {"structure"}
    assert cat["chair"]["kind"] == "object" and len(cat) == len({c["id"] for c in doc["categories"]})
    # Ids are append-only: the window (structure) and the wall decor came after the first 62 categories.
    assert cat["window"]["kind"] == "structure" and cat["window"]["id"] == 63
    assert [cat[n]["id"] for n in ("picture", "mirror", "towel")] == [64, 65, 66]
    assert sorted(c["id"] for c in doc["categories"]) == list(range(1, 77))
    assert cat["radiator"]["id"] == 67 and cat["umbrella stand"]["id"] == 76  # halls' and bathrooms' decor after
    room_keys = {"id", "floor", "label", "labels", "polygon", "multifunctional", "description", "floor_material",
                 "wall_material"}
    assert all(room_keys <= set(r) for r in doc["rooms"])
    assert all(r["floor_material"] in MATERIALS and r["wall_material"] in MATERIALS for r in doc["rooms"])
    assert all({"id", "rooms", "center", "width", "kind"} <= set(d) for d in doc["doors"])
    assert {d["kind"] for d in doc["doors"]} <= {"door", "opening", "entrance"}
    assert [d["rooms"][1] for d in doc["doors"] if d["kind"] == "entrance"] == ["outside"]
    assert doc["windows"] and all(set(w) == {"id", "room", "floor", "center", "width", "height", "sill", "axis"}
                                  for w in doc["windows"])
    assert len(doc["plan"]["outlines"]) == len(doc["floors"])
    obj_keys = {"id", "instance_id", "category", "room", "T_world_object", "extents", "aabb", "support", "relation",
                "color", "affordances", "operable", "state", "material"}
    for o in doc["objects"]:
        assert obj_keys <= set(o)
        assert np.asarray(o["T_world_object"]).shape == (4, 4)
        assert np.asarray(o["aabb"]).shape == (2, 3)
        assert o["instance_id"] >= 1
        assert o["support"] in ("floor", "wall") or o["support"].startswith("O")


def test_round_trip(two_floor, tmp_path):
    write_scene(two_floor, tmp_path)
    back = read_scene(tmp_path)
    assert back.rooms == two_floor.rooms
    assert back.doors == two_floor.doors
    assert back.windows == two_floor.windows and back.plan == two_floor.plan
    assert [o.id for o in back.objects] == [o.id for o in two_floor.objects]
    for a, b in zip(back.objects, two_floor.objects):
        assert np.allclose(a.T_world_object, b.T_world_object, atol=1e-6)
        assert (a.category, a.support, a.relation, a.color, a.material) == \
            (b.category, b.support, b.relation, b.color, b.material)
    assert set(back.object_meshes) == {o.id for o in two_floor.objects}
    o = two_floor.objects[0]
    assert np.allclose(back.object_meshes[o.id].vertices, two_floor.object_meshes[o.id].vertices, atol=1e-5)
    assert set(back.structure_meshes) == set(two_floor.structure_meshes)


def test_glb_has_one_node_per_object_and_merged_structure(two_floor, tmp_path):
    write_scene(two_floor, tmp_path)
    glb = trimesh.load(tmp_path / "scene.glb", force="scene")
    nodes = set(glb.graph.nodes_geometry)
    assert {o.id for o in two_floor.objects} <= nodes
    structure = sorted(nodes - {o.id for o in two_floor.objects})
    assert structure == sorted(two_floor.structure_meshes)
    assert {"F0/ceiling", "F0/door", "F0/window", "F0/stairs", "F1/stairs"} <= set(structure)
    # Floors and walls are merged per material, named in the key: "F0/floor/oak_parquet", "F0/wall/sage_paint".
    for cat, field in (("floor", "floor_material"), ("wall", "wall_material")):
        keys = [k for k in structure if two_floor.structure_category(k) == cat]
        used = {k.split("/")[2] for k in keys}
        assert {getattr(r, field) for r in two_floor.rooms} <= used, cat
        assert len(used - {getattr(r, field) for r in two_floor.rooms}) <= 1  # the facade paint
    rooms_per_floor = max(sum(r.floor == f.id for r in two_floor.rooms) for f in two_floor.floors)
    assert len(structure) <= (6 + 2 * rooms_per_floor) * len(two_floor.floors)  # merged: a few meshes per floor
    T, geom = glb.graph["O1"]
    assert np.allclose(T, two_floor.objects[0].T_world_object, atol=1e-6)


def test_writes_are_atomic_and_leave_no_temporaries(two_floor, tmp_path):
    write_scene(two_floor, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.glb", "scene.json"]


def test_bad_files_fail_clearly(tmp_path):
    with pytest.raises(SceneFormatError, match="no scene file"):
        read_scene(tmp_path)
    (tmp_path / "scene.json").write_text("{not json")
    with pytest.raises(SceneFormatError, match="is not JSON"):
        read_scene(tmp_path)
    (tmp_path / "scene.json").write_text(json.dumps({"schema": "other/9"}))
    with pytest.raises(SceneFormatError, match="schema 'other/9' is not 'simharness.scene/1'"):
        read_scene(tmp_path)
