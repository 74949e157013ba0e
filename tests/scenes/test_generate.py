import hashlib
import subprocess
import sys
from collections import Counter

import numpy as np

from scenes import ApartmentSpec, generate
from scenes.collision import collisions, containment, doorway_blockers
from scenes.io import dumps, glb_bytes
from scenes.room_types import ROOM_TYPES, STANFORD_ROOM_TYPES
from scenes.stats import collect


def test_same_seed_same_bytes_in_process():
    a, b = generate(ApartmentSpec(seed=11)), generate(ApartmentSpec(seed=11))
    assert dumps(a) == dumps(b)
    assert glb_bytes(a) == glb_bytes(b)
    assert dumps(generate(ApartmentSpec(seed=12))) != dumps(a)


def test_same_seed_same_bytes_across_processes():
    code = ("import hashlib, sys; from scenes import ApartmentSpec, generate; from scenes.io import dumps, glb_bytes;"
            "s = generate(ApartmentSpec(seed=5, floors=2, rooms=10));"
            "print(hashlib.sha256(dumps(s)).hexdigest(), hashlib.sha256(glb_bytes(s)).hexdigest())")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={"PYTHONHASHSEED": str(h), "PATH": ""}).stdout for h in (1, 2)}
    assert len(outs) == 1
    s = generate(ApartmentSpec(seed=5, floors=2, rooms=10))
    here = f"{hashlib.sha256(dumps(s)).hexdigest()} {hashlib.sha256(glb_bytes(s)).hexdigest()}\n"
    assert outs == {here}


def test_distributions_over_seeds_1_to_50(scenes_1_50):
    stats = collect(scenes_1_50)
    assert set(stats.room_types) == set(STANFORD_ROOM_TYPES)
    assert len(stats.categories) >= 35
    assert stats.multifunctional > 0
    # Rooms hold a few things each, halls and stairs stay nearly empty, but for what hangs on the walls.
    decor = {"picture", "mirror", "towel"} | {r.category for t in ROOM_TYPES.values() for r in t.decor}
    by_room = {}
    for s in scenes_1_50:
        for r in s.rooms:
            by_room[(s.seed, r.id)] = (r.label, sum(o.room == r.id and o.category not in decor for o in s.objects))
    furnished = [n for label, n in by_room.values() if label not in ("corridor", "staircase", "closet")]
    assert 3.0 <= np.mean(furnished) <= 8.0
    corridor = [n for label, n in by_room.values() if label == "corridor"]
    assert corridor and max(corridor) <= 2
    assert max(n for label, n in by_room.values() if label == "staircase") <= 1


def test_no_interpenetration_and_clear_doorways_over_50_seeds(scenes_1_50):
    problems = []
    for scene in scenes_1_50:
        problems += [(scene.seed, str(p)) for p in collisions(scene) + doorway_blockers(scene, 0.12)]
    assert problems == []


def test_every_object_in_its_room_and_on_its_support(scenes_1_50):
    problems = []
    relations = Counter()
    for scene in scenes_1_50:
        problems += [(scene.seed, str(p)) for p in containment(scene)]
        ids = {o.id for o in scene.objects}
        for o in scene.objects:
            if o.support in ("floor", "wall"):
                assert o.relation is None
            else:
                assert o.support in ids and o.relation in ("on", "in")
                assert scene.object(o.support).room == o.room
            relations[o.relation] += 1
    assert problems == []
    assert relations["on"] > 100 and relations["in"] > 5


def test_objects_have_consistent_ground_truth(two_floor):
    ids = [o.instance_id for o in two_floor.objects]
    assert ids == list(range(1, len(ids) + 1))
    for o in two_floor.objects:
        assert o.id == f"O{o.instance_id}"
        R = o.T_world_object[:3, :3]
        assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        v = two_floor.world_mesh(o.id).vertices
        assert np.allclose(v.min(axis=0), o.aabb[0]) and np.allclose(v.max(axis=0), o.aabb[1])
        assert np.allclose(two_floor.object_meshes[o.id].extents, o.extents, atol=1e-6)
        assert o.operable in (True, False) and isinstance(o.affordances, tuple)


def test_multifunctional_rooms_list_both_labels(scenes_1_50):
    rooms = [r for s in scenes_1_50 for r in s.rooms if r.multifunctional]
    assert rooms
    for r in rooms:
        assert len(r.labels) == 2 and r.labels[0] == r.label and r.labels[0] != r.labels[1]
        assert "also serves as" in r.description


def test_verification_would_raise_on_a_broken_scene(two_floor, monkeypatch):
    import scenes.apartment as g
    from scenes.collision import Problem
    from scenes.errors import PlacementError

    monkeypatch.setattr(g, "verify", lambda scene, t: [Problem("collision", "O1", "O2")])
    try:
        g.generate(ApartmentSpec(seed=3, floors=2, rooms=12))
    except PlacementError as e:
        assert "collision: O1 / O2" in str(e)
    else:
        raise AssertionError("generate accepted a scene with a collision")
