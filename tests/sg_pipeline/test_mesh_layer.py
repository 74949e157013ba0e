"""Tests of `sg_pipeline.mesh_layer`: semantic TSDF fusion, the labelled mesh, PLY files, free space.

Synthetic frames of a 4 x 3 x 2.5 m box room are rendered analytically (ray-box intersection);
a small rendered apartment checks accuracy and completeness against the ground-truth meshes.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sensors.camera import Intrinsics
from sensors.frame import Frame
from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.mesh_layer import (FREE, OCCUPIED, UNKNOWN, LabelledMesh, MeshConfig, SemanticTSDF, read_ply,
                                    write_ply)

BOX = np.array([4.0, 3.0, 2.5])
WALL, FLOOR, CEILING = 1, 2, 3


def look(position, yaw_deg: float, pitch_deg: float = -10.0) -> np.ndarray:
    """T_world_camera (OpenCV axes) at `position` looking along yaw (from +x, about +z), pitched down."""
    yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
    forward = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([right, down, forward])
    T[:3, 3] = position
    return T


def box_frame(intr: Intrinsics, T: np.ndarray, index: int = 0) -> tuple[Frame, np.ndarray]:
    """Depth, rgb and labels (wall 1, floor 2, ceiling 3) of the box room [0, BOX] seen from T."""
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], -1) @ T[:3, :3].T
    o = T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_axis = np.where(rays > 0, (BOX - o) / rays, -o / rays)  # (H, W, 3) distance to each axis' wall
    t_axis[~np.isfinite(t_axis) | (t_axis <= 0)] = np.inf
    axis = np.argmin(t_axis, axis=-1)
    depth = np.min(t_axis, axis=-1).astype(np.float32)  # rays have camera z = 1, so t is depth
    labels = np.where(axis < 2, WALL, np.where(rays[..., 2] < 0, FLOOR, CEILING)).astype(np.int32)
    palette = np.array([[0, 0, 0], [200, 50, 50], [50, 200, 50], [50, 50, 200]], np.uint8)
    return Frame(index, float(index), palette[labels], depth, None, None, T, intr.K), labels


def box_distance(p: np.ndarray) -> np.ndarray:
    """(n,) metres from points to the nearest face of the box room."""
    return np.min(np.abs(np.concatenate([p, BOX - p], axis=1)), axis=1)


@pytest.fixture(scope="module")
def intr() -> Intrinsics:
    return Intrinsics(160, 120, 100.0, 100.0, 79.5, 59.5)


@pytest.fixture(scope="module")
def box_tsdf(intr) -> SemanticTSDF:
    tsdf = SemanticTSDF(MeshConfig(), intr, 4)
    for i, (pos, yaw) in enumerate([((1.0, 1.0, 1.2), 0), ((1.0, 1.0, 1.2), 90), ((3.0, 2.0, 1.2), 180),
                                    ((3.0, 2.0, 1.2), 270), ((2.0, 1.5, 1.0), 45), ((2.0, 1.5, 1.0), 225),
                                    ((2.0, 1.5, 1.5), 135), ((2.0, 1.5, 1.5), 315)]):
        frame, labels = box_frame(intr, look(pos, yaw, -25.0), i)
        assert tsdf.integrate(frame, labels)
    return tsdf


def test_box_mesh_lies_on_the_walls(box_tsdf):
    mesh = box_tsdf.mesh()
    assert len(mesh.vertices) > 5000 and len(mesh.faces) > 5000
    d = box_distance(mesh.vertices)
    assert np.mean(d <= MeshConfig().voxel_size) >= 0.95, np.percentile(d, [50, 95, 99])


def test_box_mesh_labels_follow_the_label_image(box_tsdf):
    mesh = box_tsdf.mesh()
    v = mesh.vertices
    near_floor = v[:, 2] < 0.05
    walls = (np.min(np.abs(np.column_stack([v[:, :2], BOX[:2] - v[:, :2]])), axis=1) < 0.05) & \
        (v[:, 2] > 0.3) & (v[:, 2] < 2.2)
    assert near_floor.sum() > 500 and walls.sum() > 500
    assert np.mean(mesh.labels[near_floor] == FLOOR) >= 0.95
    assert np.mean(mesh.labels[walls] == WALL) >= 0.95
    labelled = mesh.labels > 0
    assert np.mean(labelled) >= 0.95
    assert np.all((mesh.label_confidence[labelled] > 0) & (mesh.label_confidence[labelled] <= 1))
    assert np.all(mesh.label_confidence[~labelled] == 0)
    # Colours come from the rgb images: the floor's palette entry.
    assert np.abs(mesh.colors[near_floor].astype(int) - [50, 200, 50]).mean() < 20


def test_label_votes_accumulate(intr):
    # The same view three times, labelled 2, 2 and 3: every voxel has votes 2: 2/3, 3: 1/3.
    tsdf = SemanticTSDF(MeshConfig(), intr, 4)
    T = look((2.0, 1.5, 1.2), 0.0, 0.0)
    frame, labels = box_frame(intr, T)
    for lab in (2, 2, 3):
        tsdf.integrate(frame, np.full_like(labels, lab))
    index, label, conf, weight = tsdf.voxel_labels()
    assert len(index) > 100
    np.testing.assert_array_equal(label, 2)
    np.testing.assert_allclose(conf, 2 / 3, rtol=1e-6)
    np.testing.assert_allclose(weight, 3.0)
    mesh = tsdf.mesh()
    on_wall = np.abs(mesh.vertices[:, 0] - BOX[0]) < 0.05
    assert on_wall.sum() > 100
    np.testing.assert_array_equal(mesh.labels[on_wall], 2)
    np.testing.assert_allclose(mesh.label_confidence[on_wall], 2 / 3, rtol=1e-6)


def test_label_zero_adds_no_evidence_and_min_weight_hides_labels(intr):
    frame, labels = box_frame(intr, look((2.0, 1.5, 1.2), 0.0, 0.0))
    tsdf = SemanticTSDF(MeshConfig(), intr, 4)
    tsdf.integrate(frame, np.zeros_like(labels))
    tsdf.integrate(frame, None)
    assert len(tsdf.voxel_labels()[0]) == 0
    assert np.all(tsdf.mesh().labels == 0) and len(tsdf.mesh().vertices) > 100
    strict = SemanticTSDF(MeshConfig(min_label_weight=2.0), intr, 4)
    strict.integrate(frame, labels)
    assert np.all(strict.mesh().labels == 0)
    strict.integrate(frame, labels)
    assert np.mean(strict.mesh().labels > 0) > 0.9


def test_integrate_stride_skips_frames(intr):
    frame, labels = box_frame(intr, look((2.0, 1.5, 1.2), 0.0))
    tsdf = SemanticTSDF(MeshConfig(integrate_stride=3), intr, 4)
    assert [tsdf.integrate(frame, labels) for _ in range(7)] == [True, False, False, True, False, False, True]
    assert tsdf.frames_integrated == 3
    assert len(tsdf.free_space().camera_poses) == 3


BOX_VIEWS = [((1.0, 1.0, 1.2), 0), ((3.0, 2.0, 1.2), 180), ((2.0, 1.5, 1.0), 45), ((2.0, 1.5, 1.5), 315)]


def test_fusing_on_the_worker_thread_gives_the_same_results(intr):
    """Background fusion equals fusion in the caller, even when the caller reuses its arrays at once."""
    results = []
    for background in (False, True):
        tsdf = SemanticTSDF(MeshConfig(), intr, 4, background=background)
        for i, (pos, yaw) in enumerate(BOX_VIEWS):
            frame, labels = box_frame(intr, look(pos, yaw, -25.0), i)
            tsdf.integrate(frame, labels)
            frame.depth[:], frame.rgb[:], labels[:] = 0.0, 0, 0  # what the thread reads was copied
        mesh, grid = tsdf.mesh(), tsdf.free_space()
        results.append([mesh.vertices, mesh.faces, mesh.colors, mesh.labels, mesh.label_confidence, grid.states,
                        grid.origin, grid.camera_poses, *tsdf.voxel_labels()])
    plain, threaded = results
    assert len(plain[0]) > 3000 and (plain[5] == OCCUPIED).sum() > 1000
    for a, b in zip(plain, threaded):
        assert a.dtype == b.dtype and np.array_equal(a, b)


class _FailingTSDF(SemanticTSDF):
    """Fails to fuse its third frame, as a worker thread's failure would (memory, a bug)."""

    def _update_occupancy(self, vox, origin, rays, length):
        if len(self._poses) >= 3:
            raise MemoryError("no room for the occupancy grid")
        super()._update_occupancy(vox, origin, rays, length)


def test_a_failed_fusion_on_the_worker_thread_is_raised(intr):
    tsdf = _FailingTSDF(MeshConfig(), intr, 4)
    with pytest.raises(MemoryError, match="no room for the occupancy grid"):
        for i, (pos, yaw) in enumerate(BOX_VIEWS):  # raised by a later integrate or by the wait of mesh()
            tsdf.integrate(*box_frame(intr, look(pos, yaw, -25.0), i))
        tsdf.mesh()
    assert not [t for t in threading.enumerate() if t.name.startswith("tsdf")]  # the thread ended


class _HeldTSDF(SemanticTSDF):
    """Fuses a frame only once `release` is set: a frame still fusing when the build waits."""

    release = threading.Event()

    def _fuse(self, *args):
        self.release.wait(30)
        super()._fuse(*args)


def test_a_second_wait_blocks_until_the_first_has_fused_every_frame(intr):
    """The build's mesh thread and its places both wait on the fusion: the second waiter returns only
    once the frames are fused (it found the queue empty and read a grid still being written, before)."""
    _HeldTSDF.release.clear()
    tsdf = _HeldTSDF(MeshConfig(), intr, 4)
    tsdf.integrate(*box_frame(intr, look(*BOX_VIEWS[0], -25.0), 0))
    first = threading.Thread(target=tsdf.wait)
    first.start()
    while tsdf._queued and tsdf._worker is not None:  # until the first waiter holds the queue
        threading.Event().wait(0.001)
    second = threading.Thread(target=tsdf.wait)
    second.start()
    second.join(0.2)
    blocked = second.is_alive()
    _HeldTSDF.release.set()
    first.join(30), second.join(30)
    assert blocked, "the second wait returned while a frame was still fusing"
    assert (tsdf.free_space().states == OCCUPIED).sum() > 0


def test_free_space_states(box_tsdf):
    grid = box_tsdf.free_space()
    assert grid.states.dtype == np.int8 and grid.voxel_size == 0.05

    def state(p):
        i = np.floor((np.asarray(p) - grid.origin) / grid.voxel_size).astype(int)
        return grid.states[tuple(i)]

    assert state((2.0, 1.5, 1.0)) == FREE
    assert state((2.0, 1.5, 0.5)) == FREE
    # Surfaces lie on voxel boundaries here (x = 4, z = 0): their points land on either side.
    assert OCCUPIED in (state((2.0, 1.5, 0.01)), state((2.0, 1.5, -0.01)))  # the floor
    assert OCCUPIED in (state((3.99, 1.5, 1.0)), state((4.01, 1.5, 1.0)))  # a wall
    assert state((4.3, 1.5, 1.0)) == UNKNOWN  # behind the wall
    inside = box_distance(grid.origin + (np.argwhere(grid.states == OCCUPIED) + 0.5) * grid.voxel_size)
    assert np.mean(inside < 0.08) > 0.97


def test_ply_round_trip_is_exact(box_tsdf, tmp_path):
    mesh = box_tsdf.mesh()
    path = tmp_path / "mesh.ply"
    write_ply(mesh, path)
    back = read_ply(path)
    assert len(back.vertices) == len(mesh.vertices)
    for name in ("vertices", "faces", "colors", "labels", "label_confidence"):
        np.testing.assert_array_equal(getattr(back, name), getattr(mesh, name))
        assert getattr(back, name).dtype == getattr(mesh, name).dtype
    assert b"property int label" in path.read_bytes()[:600]
    assert [p.name for p in tmp_path.iterdir()] == ["mesh.ply"]  # no temporary left behind


def test_ply_guards(tmp_path):
    bad = LabelledMesh(np.zeros((3, 3)), np.array([[0, 1, 5]]), np.zeros((3, 3), np.uint8), np.zeros(3, np.int32),
                       np.zeros(3, np.float32))
    with pytest.raises(PipelineError, match=r"faces index \[0, 5\]"):
        write_ply(bad, tmp_path / "bad.ply")
    (tmp_path / "x.ply").write_bytes(b"not a ply")
    with pytest.raises(PipelineError, match="not a PLY"):
        read_ply(tmp_path / "x.ply")


def test_input_guards(intr):
    frame, labels = box_frame(intr, look((2.0, 1.5, 1.2), 0.0))
    tsdf = SemanticTSDF(MeshConfig(), intr, 4)
    with pytest.raises(PipelineError, match=r"labels span \[1, 7\]"):
        tsdf.integrate(frame, np.where(labels == FLOOR, 7, labels))
    with pytest.raises(PipelineError, match="labels are"):
        tsdf.integrate(frame, labels[:10])
    with pytest.raises(PipelineError, match="expected"):
        tsdf.integrate(Frame(0, 0.0, frame.rgb[:60], frame.depth[:60], None, None, frame.T_world_camera, intr.K))
    with pytest.raises(ConfigError, match="num_labels = 0"):
        SemanticTSDF(MeshConfig(), intr, 0)
    with pytest.raises(ConfigError, match="voxel_size = -1"):
        MeshConfig(voxel_size=-1)
    with pytest.raises(ConfigError, match="integrate_stride = 0"):
        MeshConfig(integrate_stride=0)


# --- a rendered apartment ---------------------------------------------------------------------


def sample_triangles(vertices: np.ndarray, faces: np.ndarray, per_m2: float, rng) -> np.ndarray:
    """Area-weighted random points on a triangle mesh, about `per_m2` per square metre."""
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    n = rng.poisson(area * per_m2)
    idx = np.repeat(np.arange(len(faces)), n)
    r1, r2 = np.sqrt(rng.random(len(idx))), rng.random(len(idx))
    t = tri[idx]
    return (1 - r1)[:, None] * t[:, 0] + (r1 * (1 - r2))[:, None] * t[:, 1] + (r1 * r2)[:, None] * t[:, 2]


@pytest.fixture(scope="module")
def apartment(generated, dataset_folder):
    from scenes import ApartmentSpec

    # The session's dataset (tests/conftest.py): test_places renders the same one.
    spec = ApartmentSpec(seed=1, floors=1, rooms=3)
    return generated.one(spec), dataset_folder(spec, (160, 120))


def test_apartment_mesh_accuracy_and_completeness(apartment, ground_truth_meshes, capsys):
    from sensors.dataset import DatasetReader

    scene, root = apartment
    reader = DatasetReader(root)
    num_labels = max(c.id for c in scene.categories) + 1
    tsdf = SemanticTSDF(MeshConfig(), reader.intrinsics, num_labels)
    seen = []
    for i in range(len(reader)):
        f = reader.frame(i)
        tsdf.integrate(f, reader.labels(i).semantic.astype(np.int32))
        # The seen true surface: every 4th pixel's depth point, world frame.
        v, u = np.mgrid[0:f.depth.shape[0]:4, 0:f.depth.shape[1]:4]
        d = f.depth[v, u]
        ok = (d > 0) & (d <= MeshConfig().depth_max)
        cam = np.stack([(u - f.K[0, 2]) / f.K[0, 0], (v - f.K[1, 2]) / f.K[1, 1], np.ones(u.shape)], -1)[ok] * d[ok, None]
        seen.append(cam @ f.T_world_camera[:3, :3].T + f.T_world_camera[:3, 3])
    mesh = tsdf.mesh()
    rng = np.random.default_rng(0)
    samples = [sample_triangles(m.vertices, m.faces, 10000.0, rng) for m in ground_truth_meshes(scene)]
    gt_tree = cKDTree(np.vstack(samples))
    accuracy, nearest = gt_tree.query(mesh.vertices)
    surface = np.vstack([sample_triangles(mesh.vertices, mesh.faces, 10000.0, rng), mesh.vertices])
    seen = np.vstack(seen)
    completeness = cKDTree(surface).query(seen)[0]
    acc, comp = np.mean(accuracy <= 0.05), np.mean(completeness <= 0.05)
    # Vertex labels against the category of the nearest ground-truth mesh.
    ids = np.concatenate([np.full(len(s), m.semantic) for m, s in zip(ground_truth_meshes(scene), samples)])
    labelled = mesh.labels > 0
    label_ok = np.mean(mesh.labels[labelled] == ids[nearest][labelled])
    with capsys.disabled():
        print(f"\napartment mesh: {len(mesh.vertices)} vertices; {100 * acc:.1f}% within 5 cm of the true surface "
              f"(median {100 * np.median(accuracy):.1f} cm); {100 * comp:.1f}% of {len(seen)} seen surface points "
              f"within 5 cm of the mesh; {100 * np.mean(labelled):.1f}% labelled, {100 * label_ok:.1f}% of them "
              f"with the nearest true surface's category")
    assert acc >= 0.90
    assert comp >= 0.90
    assert label_ok >= 0.85


def test_occupancy_counts_once_per_frame_and_clamps_only_where_it_could_overflow():
    from sg_pipeline.mesh_layer import _Occupancy

    occ = _Occupancy(np.zeros(3, np.int64), np.zeros((2, 2, 2), np.uint16), np.zeros((2, 2, 2), np.uint16))
    # A voxel sampled twice in one frame counts once.
    occ.count(occ.misses, np.array([0, 0, 3]), frames=1)
    assert occ.misses.reshape(-1).tolist() == [1, 0, 0, 1, 0, 0, 0, 0]
    # Past 65534 frames a count may reach the uint16 limit: it stays there instead of wrapping to 0.
    occ.misses.reshape(-1)[0] = np.iinfo(np.uint16).max
    occ.count(occ.misses, np.array([0, 0, 3]), frames=70_000)
    assert occ.misses.reshape(-1)[[0, 3]].tolist() == [np.iinfo(np.uint16).max, 2]
