"""The verification checks, each shown to fail on a deliberately broken scene."""

import copy
import dataclasses

import numpy as np
import pytest
import trimesh

from scenes.collision import collisions, containment, doorway_blockers, fcl_geometry


@pytest.fixture()
def scene(two_floor):
    """The session's 2-floor, 12-room apartment (seed 3), a copy of its own for each test to break."""
    return copy.deepcopy(two_floor)


def _move(scene, obj, T):
    """Replace an object's pose, keeping its aabb consistent with the mesh."""
    v = scene.object_meshes[obj.id].vertices @ T[:3, :3].T + T[:3, 3]
    new = dataclasses.replace(obj, T_world_object=T, aabb=np.array([v.min(axis=0), v.max(axis=0)]))
    scene.objects = tuple(new if o.id == obj.id else o for o in scene.objects)
    return new


def test_clean_scene_has_no_problems(scene):
    assert collisions(scene) == [] and doorway_blockers(scene, 0.12) == [] and containment(scene) == []


def test_overlapping_furniture_is_found(scene):
    floor_items = [o for o in scene.objects if o.support == "floor"]
    a, b = next((a, b) for a in floor_items for b in floor_items if a.room == b.room and a.id < b.id)
    T = b.T_world_object.copy()
    T[:3, 3] = a.T_world_object[:3, 3] + [0.05, 0.0, 0.0]
    T[2, 3] = b.T_world_object[2, 3]
    _move(scene, b, T)
    names = {(p.a, p.b) for p in collisions(scene)}
    assert tuple(sorted((a.id, b.id))) in names


def test_object_through_a_wall_is_found(scene):
    o = next(o for o in scene.objects if o.placement == "wall" and o.category != "bed")
    T = o.T_world_object.copy()
    T[:3, 3] -= T[:3, 1] * o.extents[1] / 2  # pushed back (its front is +y) half its depth: into the wall behind it
    _move(scene, o, T)
    hits = [p for p in collisions(scene) if o.id in (p.a, p.b)]
    assert any("/wall/" in p.a or "/wall/" in p.b for p in hits)
    assert any(p.kind == "outside_room" and p.a == o.id for p in containment(scene))


def test_object_in_a_doorway_is_found(scene):
    door, o = next((d, o) for d in scene.doors for o in scene.objects if o.room in d.rooms and o.support == "floor")
    T = o.T_world_object.copy()
    T[:2, 3] = door.center[:2]
    _move(scene, o, T)
    assert any(p.a == o.id and p.b == door.id for p in doorway_blockers(scene, 0.12))


def test_floating_or_sunken_items_are_found(scene):
    item = next(o for o in scene.objects if o.relation == "on")
    lifted = item.T_world_object.copy()
    lifted[2, 3] += 0.05
    _move(scene, item, lifted)
    assert any(p.kind == "support" and p.a == item.id for p in containment(scene))
    chair = next(o for o in scene.objects if o.support == "floor")
    sunk = chair.T_world_object.copy()
    sunk[2, 3] -= 0.03
    _move(scene, chair, sunk)
    assert any(p.kind == "support" and p.a == chair.id and p.b == "floor" for p in containment(scene))


def test_fcl_geometry_is_the_one_trimesh_makes(two_floor):
    """A Convex for a convex mesh and a BVH for any other, as trimesh's own manager decides."""
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    apart = trimesh.util.concatenate([box, box.copy().apply_translation((5.0, 0.0, 0.0))])
    stray = trimesh.Trimesh(np.vstack([box.vertices, [[9.0, 9.0, 9.0]]]), box.faces, process=False)  # 2 bodies
    holed = trimesh.Trimesh(box.vertices, box.faces[:-1], process=False)  # one body, not watertight
    meshes = [box, apart, stray, holed, *two_floor.object_meshes.values(), *two_floor.structure_meshes.values()]
    ours = [type(fcl_geometry(m)).__name__ for m in meshes]
    theirs = [type(trimesh.collision.CollisionManager()._get_fcl_obj(m.copy())).__name__ for m in meshes]
    assert ours[:4] == ["Convex", "BVHModel", "BVHModel", "BVHModel"]
    assert ours == theirs


def test_wall_item_off_its_wall_is_found_with_its_gap(scene):
    o = next(o for o in scene.objects if o.support == "wall")
    T = o.T_world_object.copy()
    T[:3, 3] += T[:3, 1] * 0.1  # 10 cm out from the wall behind it, into the room
    moved = _move(scene, o, T)
    walls = [w for w in scene.walls if w.floor == scene.room(o.room).floor]
    gap = min(np.linalg.norm(np.maximum(0.0, np.maximum(moved.aabb[0] - np.asarray(w.aabb[1]),
                                                        np.asarray(w.aabb[0]) - moved.aabb[1]))) for w in walls)
    assert 0.08 < gap < 0.12
    found = [p for p in containment(scene) if p.kind == "support" and p.a == o.id]
    assert [(p.b, p.detail) for p in found] == [("wall", f"{gap:.3f} m from the nearest wall")]
