"""Dataset folders: writer/reader round trip, stable bytes, and every reader guard failing on a broken folder."""

from __future__ import annotations

import math
import os
import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sensors.camera import Intrinsics
from sensors.dataset import DatasetReader, DatasetWriter, depth_to_units, read_categories
from sensors.detector import Detection, detect, detector_preset
from sensors.png import png_bytes
from sensors.tum import matrix_to_quaternion, quaternion_to_matrix
from sensors.errors import DatasetError
from sensors.frame import Frame

CAM = Intrinsics(32, 24, fx=30.0, fy=30.0, cx=15.5, cy=11.5, depth_min=0.2, depth_max=6.0, name="test")
N = 3


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def make_frames(seed: int = 0) -> list[Frame]:
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(N):
        depth = rng.uniform(0.5, 4.0, (CAM.height, CAM.width)).astype(np.float32)
        depth[0, :4] = 0.0
        instance = np.zeros((CAM.height, CAM.width), np.uint16)
        instance[5:15, 5:15] = 7 + i
        instance[2:6, 20:30] = 300
        semantic = np.where(instance > 0, 12, 1).astype(np.uint16)
        T = np.eye(4)
        T[:3, :3] = random_rotation(rng)
        T[:3, 3] = rng.uniform(-5, 5, 3)
        frames.append(Frame(i, 0.1 * i + 0.05, rng.integers(0, 256, (CAM.height, CAM.width, 3), dtype=np.uint8),
                            depth, semantic, instance, T, CAM.K))
    return frames


def write_dataset(root: Path, frames: list[Frame], *, noisy: bool = False, threads: int = 0) -> None:
    writer = DatasetWriter(root, CAM, threads=threads)
    for f in frames:
        writer.write(f)
        if noisy:
            writer.write_noisy(f.index, depth=f.depth + 0.01, rgb=255 - f.rgb)
            writer.write_detections(f.index, detect(f.semantic, f.instance, detector_preset("perfect"),
                                                    np.random.default_rng(f.index), categories=[12], ignore=[1]))
    poses = np.array([f.T_world_camera for f in frames])
    shifted = poses.copy()
    shifted[:, 0, 3] += 1.0
    writer.close(poses, np.array([f.timestamp for f in frames]), noisy_poses=shifted if noisy else None)


@pytest.fixture
def dataset(tmp_path) -> Path:
    root = tmp_path / "ds"
    write_dataset(root, make_frames())
    return root


def test_round_trip(tmp_path):
    frames = make_frames()
    root = tmp_path / "ds"
    write_dataset(root, frames, noisy=True)
    ds = DatasetReader(root)
    assert len(ds) == N and ds.intrinsics == CAM and ds.depth_scale == 1000.0
    assert ds.poses.shape == (N, 4, 4) and ds.timestamps.shape == (N,)
    for f, g in zip(frames, ds):
        assert g.index == f.index and g.timestamp == pytest.approx(f.timestamp, abs=1e-6)
        assert np.array_equal(g.rgb, f.rgb) and g.rgb.dtype == np.uint8
        assert g.depth.dtype == np.float32 and np.abs(g.depth - f.depth).max() <= 0.0005 + 1e-7
        assert (g.depth[0, :4] == 0).all()
        # A frame read back is sensor data only: the truth comes on request.
        assert g.semantic is None and g.instance is None
        truth = ds.labels(f.index)
        assert truth.index == f.index
        assert np.array_equal(truth.semantic, f.semantic) and truth.semantic.dtype == np.uint16
        assert np.array_equal(truth.instance, f.instance) and truth.instance.dtype == np.uint16
        assert np.abs(g.T_world_camera - f.T_world_camera).max() < 1e-6
        assert np.array_equal(g.K, CAM.K)
    # One image at a time, as scoring and the LLM's crops read them.
    assert np.array_equal(ds.rgb(2), frames[2].rgb) and np.array_equal(ds.rgb(2, noisy=True), 255 - frames[2].rgb)
    assert np.array_equal(ds.label(2, "instance"), frames[2].instance)
    assert np.array_equal(ds.label(2, "semantic"), frames[2].semantic)
    with pytest.raises(DatasetError, match="label kind 'depth': expected one of semantic, instance"):
        ds.label(0, "depth")
    noisy = ds.frame(1, noisy=True)
    assert np.array_equal(noisy.rgb, 255 - frames[1].rgb)
    assert np.abs(noisy.depth - (frames[1].depth + 0.01)).max() <= 0.0005 + 1e-6
    assert noisy.T_world_camera[0, 3] == pytest.approx(frames[1].T_world_camera[0, 3] + 1.0, abs=1e-6)
    assert ds.noisy_poses().shape == (N, 4, 4)
    dets = ds.detections(2)
    assert [d.category for d in dets] == [12, 12]
    assert sorted(int(d.mask.sum()) for d in dets) == [40, 100]
    assert ds.has("detections") and ds.has("poses_noisy.txt") and not ds.has("scene.json")
    assert (root / "intrinsics.json").read_text().count('"depth_scale": 1000,') == 1


def test_real_robot_data_without_labels(tmp_path):
    frames = make_frames()
    for f in frames:
        f.semantic = f.instance = None
    write_dataset(tmp_path / "robot", frames)
    assert not (tmp_path / "robot" / "semantic").exists()
    ds = DatasetReader(tmp_path / "robot")
    assert ds.frame(0).semantic is None and ds.frame(0).instance is None and not ds.has("semantic")
    assert ds.label(0, "instance") is None and ds.rgb(0, noisy=True).shape == (CAM.height, CAM.width, 3)
    with pytest.raises(DatasetError, match=r"robot: no semantic/ images \(real robot data has no ground truth\)"):
        ds.labels(0)
    with pytest.raises(DatasetError, match="missing poses_noisy.txt"):
        ds.noisy_poses()
    with pytest.raises(DatasetError, match="missing detections file detections/000000.json"):
        ds.detections(0)
    for read in (ds.frame, ds.rgb, lambda i: ds.label(i, "instance"), ds.labels):
        with pytest.raises(IndexError, match=r"frame 3: the dataset has 3 frames \(0..2\)"):
            read(3)


def test_categories_and_detector_classes(tmp_path):
    root = tmp_path / "ds"
    write_dataset(root, make_frames(), noisy=True)
    (root / "categories.json").write_text('{"categories": [{"id": 1, "name": "wall", "kind": "structure"}, '
                                          '{"id": 12, "name": "chair", "kind": "object"}]}')
    cats = DatasetReader(root).categories()
    assert cats == read_categories(root)
    assert cats.names == {1: "wall", 12: "chair"} and cats.objects == {12} and cats.object_names == ["chair"]
    (root / "categories.json").write_text('{"categories": [{"id": 1, "name": "wall"}]}')
    with pytest.raises(DatasetError, match=r"categories.json entry 0 .* kind 'object' or 'structure'"):
        read_categories(root)
    (root / "categories.json").unlink()
    with pytest.raises(DatasetError, match=r"missing .*categories.json: the label map of the semantic ids"):
        read_categories(root)
    writer = DatasetWriter(root, CAM)
    with pytest.raises(DatasetError, match=r"detector class 3: '': need an integer id and a non-empty name"):
        writer.write_detector_classes({3: ""})
    writer.write_detector_classes({12: "chair", 3: "table"})
    assert (root / "detections" / "classes.json").read_text() == (
        '{\n "classes": [\n  {\n   "id": 3,\n   "name": "table"\n  },\n  {\n   "id": 12,\n   "name": "chair"\n'
        '  }\n ]\n}\n')
    # The class file sits beside the frame files without counting as one.
    ds = DatasetReader(root)
    assert ds.detector_classes() == {3: "table", 12: "chair"}
    (root / "detections" / "classes.json").write_text('{"classes": [{"id": 3, "name": "a"}, {"id": 3, "name": "b"}]}')
    with pytest.raises(DatasetError, match=r"classes.json entry 1 = .*: need a new integer id and a non-empty name"):
        ds.detector_classes()
    (root / "detections" / "classes.json").unlink()
    with pytest.raises(DatasetError, match=r"missing .*classes.json: the detector's class names"):
        ds.detector_classes()


def test_output_bytes_are_identical_and_resume_rewrites_them(tmp_path):
    write_dataset(tmp_path / "a", make_frames(), noisy=True)
    write_dataset(tmp_path / "b", make_frames(), noisy=True)
    files_a = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    assert len(files_a) == 3 + N * 8  # intrinsics, poses, poses_noisy; 8 images per frame
    for rel in files_a:
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel
    before = (tmp_path / "a" / "rgb" / "000001.png").read_bytes()
    DatasetWriter(tmp_path / "a", CAM).write(make_frames()[1])
    assert (tmp_path / "a" / "rgb" / "000001.png").read_bytes() == before
    assert not [p for p in (tmp_path / "a").rglob(".*")]  # no temporary files left behind
    with pytest.raises(DatasetError, match="holds other intrinsics than 'test' at 64x48"):
        DatasetWriter(tmp_path / "a", CAM.resized(64, 48))


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("threads", [1, 3])
def test_writer_threads_write_the_same_bytes(tmp_path, threads):
    write_dataset(tmp_path / "plain", make_frames(), noisy=True)
    write_dataset(tmp_path / "threads", make_frames(), noisy=True, threads=threads)
    plain, threaded = _files(tmp_path / "plain"), _files(tmp_path / "threads")
    assert len(plain) == 3 + N * 8 and plain == threaded


def test_writer_threads_own_their_copy_of_the_images(tmp_path):
    """The caller may reuse its buffers once `write` returns: the files hold what was handed over."""
    frames = make_frames()
    writer = DatasetWriter(tmp_path / "ds", CAM, threads=2)
    for f in frames:
        writer.write(f)
        f.rgb[:] = 0
        f.instance[:] = 1
    writer.flush()
    for f, g in zip(make_frames(), frames):
        stem = f"{f.index:06d}.png"
        assert np.array_equal(np.array(Image.open(tmp_path / "ds" / "rgb" / stem)), f.rgb)
        assert np.array_equal(np.array(Image.open(tmp_path / "ds" / "instance" / stem)), f.instance)
        assert not g.rgb.any()


@pytest.mark.parametrize("threads", [0, 2])
def test_a_failed_file_of_a_writer_thread_is_raised(tmp_path, threads):
    frames = make_frames()
    poses, stamps = np.array([f.T_world_camera for f in frames]), np.array([f.timestamp for f in frames])
    # Raised by a later write or by close, whichever comes after the thread failed: never lost.
    with pytest.raises(FileNotFoundError) as failed:
        with DatasetWriter(tmp_path / "ds", CAM, threads=threads) as writer:
            writer.write(frames[0])
            writer.flush()
            shutil.rmtree(tmp_path / "ds" / "depth")  # the folder goes while the writer still writes into it
            for f in frames[1:]:
                writer.write(f)
            writer.close(poses, stamps)
    # The error names the file being written, not its temporary name.
    assert failed.value.filename.endswith("/ds/depth/000001.png") and not (tmp_path / "ds" / "poses.txt").exists()
    assert not [t for t in threading.enumerate() if t.name.startswith("png-writer")]  # its threads ended
    assert not [p for p in (tmp_path / "ds").rglob(".*")]  # no temporary file left behind


def test_writer_thread_count_is_checked(tmp_path):
    for bad in (-1, 1.5, True):
        with pytest.raises(DatasetError, match=rf"threads = {bad!r}: must be an integer >= 0"):
            DatasetWriter(tmp_path / "w", CAM, threads=bad)


def test_depth_encoding():
    depth = np.array([[0.0, 1.2344, 1.2346, np.nan], [np.inf, -1.0, 65.535, 65.6]], np.float32)
    assert depth_to_units(depth).tolist() == [[0, 1234, 1235, 0], [0, 0, 65535, 0]]


def test_quaternions():
    rng = np.random.default_rng(0)
    flips = [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]), np.eye(3)]
    for R in [random_rotation(rng) for _ in range(50)] + flips:
        q = matrix_to_quaternion(R)
        assert q[3] >= 0 and np.linalg.norm(q) == pytest.approx(1.0)
        assert np.allclose(quaternion_to_matrix(q), R, atol=1e-12)
    c = math.sqrt(0.5)
    assert np.allclose(matrix_to_quaternion(np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])), [0, 0, c, c])


def test_writer_guards(tmp_path):
    writer = DatasetWriter(tmp_path / "w", CAM)
    f = make_frames()[0]
    with pytest.raises(DatasetError, match=r"frame 0 rgb is uint8 \(24, 32\); expected uint8 \(24, 32, 3\)"):
        writer.write(Frame(0, 0.0, f.rgb[..., 0], f.depth, None, None, f.T_world_camera, CAM.K))
    with pytest.raises(DatasetError, match=r"frame 0 semantic is int64 .*expected uint16"):
        writer.write(Frame(0, 0.0, f.rgb, f.depth, f.semantic.astype(np.int64), None, f.T_world_camera, CAM.K))
    with pytest.raises(DatasetError, match=r"frame index -1: must be an integer in \[0, 999999\]"):
        writer.write_noisy(-1, rgb=f.rgb)
    writer.write(f)
    with pytest.raises(DatasetError, match="2 poses but rgb/000001.png was never written"):
        writer.close(np.array([np.eye(4)] * 2), np.array([0.0, 0.1]))
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(DatasetError, match=r"poses\[0\]: rotation is not orthonormal"):
        writer.close(bad[None], np.array([0.0]))
    with pytest.raises(DatasetError, match=r"timestamps are \(2,\); expected 1 finite numbers"):
        writer.close(np.eye(4)[None], np.array([0.0, 1.0]))


# Reader guards: each breaks a good folder one way and checks the message.

def edit_line(path: Path, line: int, new: str | None) -> None:
    lines = path.read_text().splitlines()
    if new is None:
        del lines[line - 1]
    else:
        lines[line - 1] = new
    path.write_text("\n".join(lines) + "\n")


def test_missing_or_bad_intrinsics(dataset):
    (dataset / "intrinsics.json").unlink()
    with pytest.raises(DatasetError, match="missing intrinsics.json in"):
        DatasetReader(dataset)
    (dataset / "intrinsics.json").write_text('{"width": 32, "height": 24, "fy": 30, "cx": 15.5, "cy": 11.5, '
                                             '"depth_scale": 1000}')
    with pytest.raises(DatasetError, match="intrinsics.json: missing key 'fx' "
                                           r"\(needs width, height, fx, fy, cx, cy, depth_scale\)"):
        DatasetReader(dataset)
    (dataset / "intrinsics.json").write_text('{"width": 32, "height": 24, "fx": "30", "fy": 30, "cx": 15.5, '
                                             '"cy": 11.5, "depth_scale": 1000}')
    with pytest.raises(DatasetError, match="intrinsics.json: 'fx' = '30' is not a finite number"):
        DatasetReader(dataset)
    (dataset / "intrinsics.json").write_text('{"width": 32, "height": 24, "fx": -3, "fy": 30, "cx": 15.5, '
                                             '"cy": 11.5, "depth_scale": 1000}')
    with pytest.raises(DatasetError, match="intrinsics.json: intrinsics fx = -3: must be a positive focal length"):
        DatasetReader(dataset)
    (dataset / "intrinsics.json").write_text("{oops")
    with pytest.raises(DatasetError, match="intrinsics.json is not JSON"):
        DatasetReader(dataset)


def test_missing_frame_file(dataset):
    (dataset / "rgb" / "000001.png").rename(dataset / "rgb" / "000005.png")
    with pytest.raises(DatasetError, match=r"missing frame file rgb/000001.png"):
        DatasetReader(dataset)
    (dataset / "rgb" / "000005.png").rename(dataset / "rgb" / "000001.png")
    ds = DatasetReader(dataset)
    (dataset / "depth" / "000002.png").unlink()
    with pytest.raises(DatasetError, match=r"missing frame file depth/000002.png"):
        ds.frame(2)
    with pytest.raises(DatasetError, match=r"poses.txt has 3 poses but depth/ holds 2 .png frames "
                                           r"\(first unmatched: depth/000002.png\)"):
        DatasetReader(dataset)


def test_pose_and_frame_count_mismatch(dataset):
    edit_line(dataset / "poses.txt", 3, None)
    with pytest.raises(DatasetError, match=r"poses.txt has 2 poses but rgb/ holds 3 .png frames "
                                           r"\(first unmatched: rgb/000002.png\)"):
        DatasetReader(dataset)


def test_corrupt_png(dataset):
    (dataset / "depth" / "000000.png").write_bytes(b"not a png at all")
    data = (dataset / "rgb" / "000001.png").read_bytes()
    (dataset / "rgb" / "000001.png").write_bytes(data[: len(data) // 2])
    ds = DatasetReader(dataset)
    with pytest.raises(DatasetError, match=r"depth/000000.png is not a readable PNG"):
        ds.frame(0)
    with pytest.raises(DatasetError, match=r"rgb/000001.png is not a readable PNG"):
        ds.frame(1)


def test_wrong_image_modes(dataset):
    Image.fromarray(np.full((24, 32), 90, np.uint8)).save(dataset / "depth" / "000002.png")
    Image.fromarray(np.zeros((24, 32, 4), np.uint8)).save(dataset / "rgb" / "000001.png")
    Image.fromarray(np.zeros((24, 32), np.uint8)).save(dataset / "semantic" / "000000.png")
    ds = DatasetReader(dataset)
    with pytest.raises(DatasetError, match="depth/000002.png is 8-bit; depth must be 16-bit millimetres"):
        ds.frame(2)
    with pytest.raises(DatasetError, match="rgb/000001.png has mode RGBA; rgb must be 8-bit RGB"):
        ds.frame(1)
    # A frame never opens its label images, so a broken one shows only when the truth is asked for.
    assert ds.frame(0).semantic is None
    with pytest.raises(DatasetError, match="semantic/000000.png is 8-bit; semantic must be 16-bit category ids"):
        ds.labels(0)


def test_wrong_image_size(dataset):
    (dataset / "rgb" / "000000.png").write_bytes(png_bytes(np.zeros((12, 16, 3), np.uint8)))
    with pytest.raises(DatasetError, match="rgb/000000.png is 16x12; intrinsics.json says 32x24"):
        DatasetReader(dataset).frame(0)


def test_depth_in_metres_is_caught(dataset):
    metres = np.full((24, 32), 2, np.uint16)  # 2 m written as the number 2
    metres[0, 0] = 0
    (dataset / "depth" / "000001.png").write_bytes(png_bytes(metres))
    with pytest.raises(DatasetError, match=r"depth/000001.png: every valid depth is below 30 \(at most 2\), which "
                                           r"looks like metres; expected millimetres \(depth_scale 1000\)"):
        DatasetReader(dataset).frame(1)
    (dataset / "depth" / "000001.png").write_bytes(png_bytes(np.zeros((24, 32), np.uint16)))
    assert (DatasetReader(dataset).frame(1).depth == 0).all()  # an empty frame is not suspicious


def test_bad_poses(dataset):
    poses = dataset / "poses.txt"
    good = poses.read_text()
    edit_line(poses, 2, "0.150000 1.0 nan 0.5 0 0 0 1")
    with pytest.raises(DatasetError, match=r"poses.txt line 2: not a finite number \('0.150000 1.0 nan"):
        DatasetReader(dataset)
    poses.write_text(good)
    edit_line(poses, 3, "0.250000 1.0 2.0 0.5 0 0 1")
    with pytest.raises(DatasetError, match=r"poses.txt line 3: 7 columns; TUM lines have 8"):
        DatasetReader(dataset)
    poses.write_text(good)
    edit_line(poses, 1, "0.050000 1.0 2.0 0.5 0 0 x 1")
    with pytest.raises(DatasetError, match=r"poses.txt line 1: .* holds something that is not a number"):
        DatasetReader(dataset)
    poses.write_text(good)
    edit_line(poses, 2, "0.150000 1.0 2.0 0.5 0 0 0 2")
    with pytest.raises(DatasetError, match=r"poses.txt line 2: quaternion norm 2 is not 1 .*not an orthonormal"):
        DatasetReader(dataset)
    poses.write_text("# a TUM comment\n\n" + good)
    assert len(DatasetReader(dataset)) == N


def test_missing_folder_and_poses(tmp_path, dataset):
    shutil.rmtree(dataset / "depth")
    with pytest.raises(DatasetError, match="missing folder depth/"):
        DatasetReader(dataset)
    (dataset / "poses.txt").unlink()
    with pytest.raises(DatasetError, match="missing poses.txt"):
        DatasetReader(dataset)
    with pytest.raises(DatasetError, match="no dataset folder at"):
        DatasetReader(tmp_path / "nowhere")


def test_broken_detections_name_the_file(tmp_path):
    root = tmp_path / "ds"
    write_dataset(root, make_frames(), noisy=True)
    (root / "detections" / "000001.json").write_text('{"detections": "no"}')
    with pytest.raises(DatasetError, match='detections/000001.json has no "detections" list'):
        DatasetReader(root).detections(1)
    shape = (CAM.height, CAM.width)
    mask = np.zeros(shape, bool)
    mask[:2, :2] = True
    DatasetWriter(root, CAM).write_detections(1, [Detection(mask, 12, 0.5, (0, 0, 2, 2))])
    (root / "detections" / "000001.png").write_bytes(png_bytes(np.zeros((4, 4), np.uint16)))
    with pytest.raises(DatasetError, match="detections/000001.png is 4x4; intrinsics.json says 32x24"):
        DatasetReader(root).detections(1)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077])
def test_atomic_write_gives_the_mode_of_the_umask_not_0600(tmp_path, mask):
    from sensors.dataset import atomic_write, file_mode

    old = os.umask(mask)
    try:
        assert file_mode() == 0o666 & ~mask
        atomic_write(tmp_path / "a.bin", b"data")
    finally:
        os.umask(old)
    assert (tmp_path / "a.bin").read_bytes() == b"data"
    assert (tmp_path / "a.bin").stat().st_mode & 0o777 == 0o666 & ~mask
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]  # no temporary file left beside it
