"""Each dataset export read back by a reader written from its loader's code path (ConceptGraphs'
and HOV-SG's Replica and ScanNet loaders, hydra_python's FileDataLoader and Trajectory.from_csv,
TUM's associate-style lists): the same frames, depth in metres within the format's quantisation,
and poses within 1e-6, against our DatasetReader."""

import csv
import json
import os
import re

import imageio.v3 as iio
import numpy as np
import pytest
import yaml
from PIL import Image
from scipy.spatial.transform import Rotation

from sensors.dataset import DatasetReader
from simharness.cli import main
from simharness.errors import UsageError
from simharness.interop.datasets import DATASET_FORMATS, dataset_format, export_dataset


def natural(paths):
    """natsort's order for names like frame2 < frame10."""
    return sorted(paths, key=lambda p: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(p))])


def read_replica_conceptgraphs(base, sequence, config_path):
    """ConceptGraphs' ReplicaDataset: config YAML, natsorted globs, traj.txt lines reshaped to 4x4."""
    with open(config_path) as f:
        cfg = yaml.full_load(f)
    folder = os.path.join(base, sequence)
    colors = natural(p for p in os.listdir(os.path.join(folder, "results")) if p.startswith("frame") and
                     p.endswith(".jpg"))
    depths = natural(p for p in os.listdir(os.path.join(folder, "results")) if p.startswith("depth") and
                     p.endswith(".png"))
    with open(os.path.join(folder, "traj.txt")) as f:
        lines = f.readlines()
    poses = [np.array(list(map(float, lines[i].split()))).reshape(4, 4) for i in range(len(colors))]
    scale = cfg["camera_params"]["png_depth_scale"]
    rgb = [np.asarray(iio.imread(os.path.join(folder, "results", p))) for p in colors]
    depth = [np.asarray(iio.imread(os.path.join(folder, "results", p)), dtype=np.int64) / scale for p in depths]
    K = np.array([[cfg["camera_params"]["fx"], 0, cfg["camera_params"]["cx"]],
                  [0, cfg["camera_params"]["fy"], cfg["camera_params"]["cy"]], [0, 0, 1]])
    return rgb, depth, poses, K


def read_replica_hovsg(root_dir):
    """HOV-SG's ReplicaDataset: cam_params.json in the parent folder, os.walk of results/, sort."""
    with open(os.path.split(root_dir)[0] + "/cam_params.json") as f:
        cam = json.load(f)["camera"]
    rgbs, depths = [], []
    for root, _, files in os.walk(os.path.join(root_dir, "results")):
        for name in files:
            if name.startswith("frame"):
                rgbs.append(os.path.join(root, name))
            elif name.startswith("depth"):
                depths.append(os.path.join(root, name))
    rgbs.sort()
    depths.sort()
    with open(os.path.join(root_dir, "traj.txt")) as f:
        lines = f.readlines()
    poses = [np.array([float(v) for v in line.split()]).reshape(4, 4) for line in lines]
    depth = [np.array(Image.open(p)).astype(np.float32) / cam["scale"] for p in depths]
    K = np.array([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]])
    return [np.array(Image.open(p)) for p in rgbs], depth, poses, K


def read_scannet_hovsg(root_dir):
    """HOV-SG's ScannetDataset: string-sorted listdirs zipped, 4x4 text files, depth / 1000."""
    names = {d: sorted(os.listdir(root_dir + d)) for d in ("color", "depth", "pose")}
    K = np.array([[float(x) for x in line.split()] for line in open(root_dir + "intrinsic/intrinsic_depth.txt")])
    frames = []
    for c, d, p in zip(names["color"], names["depth"], names["pose"]):
        pose = np.array([[float(x) for x in line.split()] for line in open(root_dir + "pose/" + p)])
        frames.append((int(c.split(".")[0]), np.array(Image.open(root_dir + "color/" + c)),
                       np.array(Image.open(root_dir + "depth/" + d)).astype(np.float32) / 1000.0, pose))
        assert c.split(".")[0] == d.split(".")[0] == p.split(".")[0]  # zipped names stay paired
    return frames, K[:3, :3]


def read_scannet_conceptgraphs(folder):
    """ConceptGraphs' ScannetDataset: natsorted color/*.jpg, depth/*.png, pose/*.txt via np.loadtxt."""
    poses = [np.loadtxt(p) for p in natural(os.path.join(folder, "pose", n) for n in os.listdir(folder + "/pose"))]
    depths = natural(os.path.join(folder, "depth", n) for n in os.listdir(folder + "/depth"))
    return poses, [np.asarray(iio.imread(p), dtype=np.int64) / 1000.0 for p in depths]


def read_hydra(path):
    """hydra_python's FileDataLoader: Trajectory.from_csv (header skipped, int ns, x y z, qw qx qy qz),
    camera_info.yaml, imageio.v3 images named by index in the folder itself; world_T_body from the
    (w, x, y, z) quaternion rolled to scipy's (x, y, z, w)."""
    with open(os.path.join(path, "camera_info.yaml")) as f:
        info = yaml.safe_load(f.read())
    times, poses = [], []
    with open(os.path.join(path, "poses.csv")) as f:
        reader = csv.reader(f)
        next(reader)
        for row in reader:
            times.append(int(row[0]))
            poses.append([float(x) for x in row[1:]])
    out = []
    for index, (t, p) in enumerate(zip(times, poses)):
        T = np.eye(4)
        T[:3, 3] = p[:3]
        T[:3, :3] = Rotation.from_quat(np.roll(np.array(p[3:]), -1)).as_matrix()
        out.append((t, T, iio.imread(os.path.join(path, f"rgb_{index:07d}.png")),
                    iio.imread(os.path.join(path, f"depth_{index:07d}.tiff")),
                    iio.imread(os.path.join(path, f"labels_{index:07d}.png"))))
        for folder, name in (("color", "rgb"), ("depth", "depth"), ("labels", "labels")):
            ext = "tiff" if name == "depth" else "png"  # the logger's subfolders hold the same files
            assert os.path.samefile(os.path.join(path, folder, f"{name}_{index:07d}.{ext}"),
                                    os.path.join(path, f"{name}_{index:07d}.{ext}"))
    K = np.array([[info["fx"], 0, info["cx"]], [0, info["fy"], info["cy"]], [0, 0, 1]])
    return out, K


def read_tum(path):
    """TUM lists: '#' lines skipped, 'timestamp file' pairs associated by timestamp, depth / 5000,
    ground truth 'timestamp tx ty tz qx qy qz qw'."""
    def lines(name):
        with open(os.path.join(path, name)) as f:
            return [line.split() for line in f if line.strip() and not line.startswith("#")]
    rgb = {float(t): n for t, n in lines("rgb.txt")}
    depth = {float(t): n for t, n in lines("depth.txt")}
    out = []
    for row in lines("groundtruth.txt"):
        t = float(row[0])
        T = np.eye(4)
        T[:3, 3] = [float(v) for v in row[1:4]]
        T[:3, :3] = Rotation.from_quat([float(v) for v in row[4:8]]).as_matrix()
        out.append((t, T, np.array(Image.open(os.path.join(path, rgb[t]))),
                    np.array(Image.open(os.path.join(path, depth[t]))).astype(np.float64) / 5000.0))
    return out


def _jpeg_close(got, want):
    """JPEG at quality 95, 4:4:4: a mean error under 2 grey levels, PSNR over 30 dB."""
    err = np.abs(got.astype(float) - want.astype(float))
    psnr = 10 * np.log10(255 ** 2 / max((err ** 2).mean(), 1e-12))
    return err.mean() < 2.0 and psnr > 30, (err.mean(), psnr)


@pytest.fixture(scope="module")
def ours(tiny_run):
    return DatasetReader(tiny_run / "dataset")


@pytest.fixture(scope="module")
def exports(tiny_run, tmp_path_factory):
    root = tmp_path_factory.mktemp("exports")
    return {name: (root / name, export_dataset(tiny_run / "dataset", name, root / name)) for name in DATASET_FORMATS}


def test_replica_reads_back_in_conceptgraphs_and_hovsg(ours, exports):
    out, summary = exports["replica"]
    assert summary.frames == len(ours) and summary.out == out / "dataset"
    for rgb, depth, poses, K in (read_replica_conceptgraphs(out, "dataset", out / "dataconfig_replica.yaml"),
                                 read_replica_hovsg(str(out / "dataset"))):
        assert len(rgb) == len(depth) == len(poses) == len(ours)
        np.testing.assert_allclose(K, ours.intrinsics.K)
        for i in range(len(ours)):
            ok, why = _jpeg_close(rgb[i], ours.rgb(i))
            assert ok, (i, why)
            assert np.abs(depth[i] - ours.depth(i)).max() <= 0.5 / 6553.5 + 1e-7
            assert np.abs(poses[i] - ours.poses[i]).max() < 1e-6


def test_scannet_reads_back_in_hovsg_and_conceptgraphs(ours, exports):
    out, summary = exports["scannet"]
    frames, K = read_scannet_hovsg(str(out) + "/")
    assert len(frames) == len(ours)
    np.testing.assert_allclose(K, ours.intrinsics.K)
    for i, rgb, depth, pose in frames:
        assert _jpeg_close(rgb, ours.rgb(i))[0]
        np.testing.assert_array_equal(depth, ours.depth(i))  # millimetres: ours exactly
        assert np.abs(pose - ours.poses[i]).max() < 1e-6
    poses, depths = read_scannet_conceptgraphs(str(out))
    assert all(np.abs(p - q).max() < 1e-6 for p, q in zip(poses, ours.poses))
    assert all(np.allclose(d, ours.depth(i), atol=1e-6) for i, d in enumerate(depths))


def test_hydra_reads_back_in_hydra_python(ours, exports):
    out, _ = exports["hydra"]
    frames, K = read_hydra(out)
    assert len(frames) == len(ours)
    np.testing.assert_allclose(K, ours.intrinsics.K)
    for i, (t, T, rgb, depth, labels) in enumerate(frames):
        assert t == round(ours.timestamps[i] * 1e9)
        np.testing.assert_array_equal(rgb, ours.rgb(i))
        assert depth.dtype == np.float32
        np.testing.assert_array_equal(depth, ours.depth(i))
        np.testing.assert_array_equal(labels, ours.label(i, "semantic"))
        assert np.abs(T - ours.poses[i]).max() < 1e-6
    space = yaml.safe_load((out / "labelspace.yaml").read_text())
    names = {e["label"]: e["name"] for e in space["label_names"]}
    cats = json.loads((ours.root / "categories.json").read_text())["categories"]
    assert names == {c["id"]: c["name"] for c in cats}


def test_tum_reads_back_with_associated_lists(ours, exports):
    out, _ = exports["tum"]
    frames = read_tum(out)
    assert len(frames) == len(ours)
    for i, (t, T, rgb, depth) in enumerate(frames):
        assert t == pytest.approx(ours.timestamps[i], abs=1e-6)
        np.testing.assert_array_equal(rgb, ours.rgb(i))
        assert np.abs(depth - ours.depth(i)).max() <= 0.5 / 5000 + 1e-7
        assert np.abs(T - ours.poses[i]).max() < 1e-6


def test_a_broken_pose_is_caught_by_the_reader_comparison(ours, exports, tmp_path):
    """The pose check of these tests fails on an export whose traj.txt is transposed (column-major)."""
    out, _ = exports["replica"]
    bad = tmp_path / "bad"
    (bad / "dataset").mkdir(parents=True)
    lines = (out / "dataset" / "traj.txt").read_text().splitlines()
    (bad / "dataset" / "traj.txt").write_text("".join(
        " ".join(map(str, np.array(line.split(), float).reshape(4, 4).T.ravel())) + "\n" for line in lines))
    (bad / "dataset" / "results").symlink_to(out / "dataset" / "results")
    (bad / "cam_params.json").write_text((out / "cam_params.json").read_text())
    _, _, poses, _ = read_replica_hovsg(str(bad / "dataset"))
    assert max(np.abs(p - q).max() for p, q in zip(poses, ours.poses)) > 1e-6


def test_unknown_format_and_busy_folder_are_refused(tiny_run, tmp_path, capsys):
    with pytest.raises(UsageError, match="unknown dataset format 'scanet'. Did you mean 'scannet'"):
        dataset_format("scanet")
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x").write_text("x")
    assert main(["export-dataset", str(tiny_run / "dataset"), "--format", "tum", "--out",
                 str(tmp_path / "busy")]) == 2
    assert "not an empty folder" in capsys.readouterr().err
    assert main(["export-dataset", str(tiny_run / "dataset"), "--format", "tum", "--out",
                 str(tmp_path / "ok")]) == 0
    assert (tmp_path / "ok" / "groundtruth.txt").read_text().count("\n") == 3 + len(DatasetReader(
        tiny_run / "dataset"))


def test_exports_are_byte_stable(tiny_run, exports, tmp_path):
    """The same dataset exported twice gives the same bytes, file for file, in every layout."""
    for name, (first, _) in exports.items():
        again = tmp_path / name
        export_dataset(tiny_run / "dataset", name, again)
        files = sorted(p.relative_to(first) for p in first.rglob("*") if p.is_file())
        assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
        assert all((first / f).read_bytes() == (again / f).read_bytes() for f in files), name
