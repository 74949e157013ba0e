"""Structure meshes: no two faces of different meshes lie in one plane facing the same way where
a camera can see them (the z-fighting of two rooms' paints on a shared wall)."""

from collections import defaultdict

import numpy as np
import pytest
import trimesh

from scenes import ApartmentSpec
from scenes.floorplan import layout
from scenes.program import sample_program
from scenes.structure import _box, _merged, build_structure

_PAINTS = ("white_paint", "cream_paint", "light_grey_paint", "sage_paint", "sky_blue_paint", "terracotta_paint",
           "butter_paint")


def _structure(seed: int, spec: ApartmentSpec | None = None):
    """A building's structure with a different paint in every room next to each other (by index)."""
    spec = spec or ApartmentSpec(seed=seed)
    rng = np.random.default_rng([seed, 0])
    plan = layout(spec, sample_program(spec, rng), rng)
    ids = [[f"R{f.index}_{i}" for i in range(len(f.rooms))] for f in plan.floors]
    finishes = [[("oak_parquet", _PAINTS[i % len(_PAINTS)]) for i in range(len(f.rooms))] for f in plan.floors]
    return build_structure(spec, plan, ids, np.random.default_rng(seed), finishes)


def _boxes(mesh) -> np.ndarray:
    """The axis-aligned boxes a structure mesh is made of, (n, 2, 3): lo and hi corners."""
    v = np.asarray(mesh.vertices).reshape(-1, 8, 3)  # trimesh boxes, concatenated in order
    return np.stack([v.min(axis=1), v.max(axis=1)], axis=1)


def visible_coplanar_overlaps(meshes: dict) -> list[tuple[str, str, tuple]]:
    """(mesh, mesh, point) for each pair of box faces of two different meshes that share a plane and
    a facing and overlap where nothing solid covers them."""
    boxes = {k: _boxes(m) for k, m in meshes.items()}
    solid = np.concatenate(list(boxes.values()))
    faces = defaultdict(list)  # (axis, side, plane) -> [(mesh, lo (2,), hi (2,))]
    for key, bs in boxes.items():
        for lo, hi in bs:
            for ax in range(3):
                rest = [k for k in range(3) if k != ax]
                for side, plane in ((-1, lo[ax]), (1, hi[ax])):
                    faces[(ax, side, round(float(plane), 6))].append((key, lo[rest], hi[rest]))
    out = []
    for (ax, side, plane), fs in faces.items():
        keys = {f[0] for f in fs}
        if len(keys) < 2:
            continue
        rest = [k for k in range(3) if k != ax]
        for i, (ka, la, ha) in enumerate(fs):
            for kb, lb, hb in fs[i + 1:]:
                if ka == kb:
                    continue
                lo, hi = np.maximum(la, lb), np.minimum(ha, hb)
                if np.any(hi - lo < 1e-6):
                    continue
                p = np.zeros(3)
                p[rest] = (lo + hi) / 2
                p[ax] = plane + side * 1e-4  # just in front of the faces
                if not np.any(np.all((solid[:, 0] < p) & (p < solid[:, 1]), axis=1)):
                    out.append((ka, kb, tuple(np.round(p, 4))))
    return out


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6, 7, 8])
def test_no_two_meshes_show_faces_in_one_plane(seed):
    s = _structure(seed)
    assert visible_coplanar_overlaps(s.meshes) == []


def test_no_coplanar_faces_in_a_large_house():
    s = _structure(5, ApartmentSpec(seed=5, floors=3, rooms=24))
    assert visible_coplanar_overlaps(s.meshes) == []


def test_the_overlap_check_finds_a_wall_end_in_the_face_of_a_through_wall():
    # A wall abutting the middle of another, reaching t/2 past its line's end as the walls records
    # do: its end face lies in the face plane of the through wall, with another paint.
    t = 0.12
    import trimesh
    through = trimesh.creation.box(extents=(4.0, t, 2.5))
    through.apply_translation((2.0, 0.0, 1.25))
    abutting = trimesh.creation.box(extents=(t, 2.0 + t / 2, 2.5))
    abutting.apply_translation((2.0, -(2.0 + t / 2) / 2 + t / 2, 1.25))
    assert visible_coplanar_overlaps({"F0/wall/white_paint": through, "F0/wall/sage_paint": abutting}) != []
    stopped = trimesh.creation.box(extents=(t, 2.0 - t / 2, 2.5))
    stopped.apply_translation((2.0, -(2.0 - t / 2) / 2 - t / 2, 1.25))
    assert visible_coplanar_overlaps({"F0/wall/white_paint": through, "F0/wall/sage_paint": stopped}) == []


@pytest.mark.parametrize("corners", [
    [((0.1, -2.3, 0.0), (0.7, 1.9, 2.7))],
    [((0.1, -2.3, 0.0), (0.7, 1.9, 2.7)), ((-0.5 + 4e-9, -0.3, -1.0), (0.5, 0.3, 1.0)),
     ((1.0 / 3, 2.0 / 7, -0.02), (5.0 / 3, 9.0 / 7, 0.0))],
    [((0.1, -2.3, 0.0), (0.7, 1.9, 2.7)), ((2.0, 0.0, 0.0), (2.0 + 1e-9, 1e-9, 1.0))],
], ids=["one", "three", "a-sliver"])
def test_merged_boxes_are_trimesh_boxes_to_the_bit(corners):
    """`_merged` is `trimesh.util.concatenate` of `trimesh.creation.box`es moved to their centres: the
    same vertex bits (a centre within 1e-8 m of the origin is no move to trimesh), faces, normals
    (none cached on a lone box; a sliver's own), colours and metadata; scene.glb's bytes rest on it."""
    rgbs = [(10, 20, 30), (200, 100, 0), (1, 2, 3)]
    theirs = []
    for (lo, hi), rgb in zip(corners, rgbs):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        m = trimesh.creation.box(extents=hi - lo)
        m.apply_translation((lo + hi) / 2)
        m.visual.vertex_colors = np.tile(np.array([*rgb, 255], np.uint8), (len(m.vertices), 1))
        theirs.append(m)
    want = trimesh.util.concatenate(theirs)
    got = _merged([_box(lo, hi, rgb) for (lo, hi), rgb in zip(corners, rgbs)])
    assert got.vertices.tobytes() == want.vertices.tobytes()
    assert got.faces.tobytes() == want.faces.tobytes()
    assert got.visual.vertex_colors.tobytes() == want.visual.vertex_colors.tobytes()
    assert ("face_normals" in got._cache) == ("face_normals" in want._cache) == (len(corners) > 1)
    assert got.face_normals.tobytes() == want.face_normals.tobytes()
    assert (np.abs(want.face_normals).sum(axis=1) < 0.5).any() == (len(corners) == 2)  # a sliver's are none
    assert got.metadata.keys() == want.metadata.keys() == {"shape", "extents"}
    assert got.metadata["extents"].tolist() == want.metadata["extents"].tolist()
