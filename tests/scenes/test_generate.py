import dataclasses
import hashlib
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest
import trimesh

from scenes import ApartmentSpec, generate
from scenes.collision import collisions, containment, doorway_blockers
from scenes.io import dumps, glb_bytes
from scenes.room_types import ROOM_TYPES, STANFORD_ROOM_TYPES
from scenes.stats import collect

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together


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


def _exact(x) -> bytes:
    """`x`'s value, exactly, as bytes: records field by field, arrays by dtype, shape and data, meshes
    by their vertex and face arrays, numbers and strings by repr (exact for floats: it round-trips).
    Not pickle: its bytes also say which equal values are one object, which a pool's copy changes."""
    if isinstance(x, np.ndarray):
        return f"{x.dtype}{x.shape}".encode() + x.tobytes()
    if isinstance(x, trimesh.Trimesh):
        return _exact(x.vertices) + _exact(x.faces)
    if dataclasses.is_dataclass(x):
        return type(x).__name__.encode() + _exact([getattr(x, f.name) for f in dataclasses.fields(x)])
    if isinstance(x, dict):
        return b"{" + b",".join(_exact(k) + b":" + _exact(v) for k, v in x.items()) + b"}"
    if isinstance(x, (list, tuple)):
        return b"[" + b",".join(map(_exact, x)) + b"]"
    if isinstance(x, (set, frozenset)):  # in no fixed order: string hashes differ between processes
        return b"{" + b",".join(sorted(map(_exact, x))) + b"}"
    return repr(x).encode()


def _scene_bytes(scene) -> bytes:
    """Everything a scene holds, exactly, with its scene.json and scene.glb bytes."""
    return _exact(scene) + dumps(scene) + glb_bytes(scene)


def test_the_session_cache_holds_what_generate_makes_serially(scenes_1_50):
    # The cache (tests/conftest.py) made seed 1 verified, on a pool of processes; made here unverified,
    # in this process, it is the same scene: so verified scenes serve requests for unverified ones.
    assert _scene_bytes(scenes_1_50[0]) == _scene_bytes(generate(ApartmentSpec(seed=1), check=False))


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
