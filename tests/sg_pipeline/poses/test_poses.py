"""Pose correction: drift injected into a rendered tour with a revisit is corrected; the build uses,
writes and times the poses it built on; bad settings are refused by name."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from scenes.spec import preset
from sensors.camera import camera
from sensors.dataset import DatasetReader, DatasetWriter, read_tum
from sensors.frame import Frame
from sg_pipeline.build import BuildConfig, build
from sg_pipeline.errors import ConfigError
from sg_pipeline.poses import PosesConfig, frame_segments
from sg_pipeline.poses.estimate import correct_poses
from sg_pipeline.poses.manhattan import rotate_about, wall_direction
from sg_pipeline.poses.planar import heading, planar, rot_z, wrap

#: Frames of the tiny seed-1 tour: a turn in place (frame 12 looks where frame 0 did), then two legs
#: on to the next room, the first past the spot of frame 8 (frame 17): two revisits.
FRAMES = 30
#: Injected drift: wheels that over-read every turn by 10 % and every metre by 5 % (a wrong wheel
#: base and radius) and a heading that creeps by 1.5 degrees a frame (a gyro bias), far beyond the
#: realistic preset's random drift on so short a tour.
YAW_GAIN, STEP_GAIN, YAW_BIAS = 1.10, 1.05, np.radians(1.5)


def _biased(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) odometry of true (N, 4, 4) `poses` integrated from biased planar motions."""
    out = poses.copy()
    yaw, xy = heading(poses[0]), poses[0, :2, 3].copy()
    for k in range(1, len(poses)):
        h0, h1 = heading(poses[k - 1]), heading(poses[k])
        body = rot_z(-h0)[:2, :2] @ (poses[k, :2, 3] - poses[k - 1, :2, 3])
        xy = xy + rot_z(yaw)[:2, :2] @ (STEP_GAIN * body)
        yaw += YAW_GAIN * wrap(h1 - h0) + YAW_BIAS
        out[k, :3, :3] = rot_z(yaw - h1) @ poses[k, :3, :3]
        out[k, :2, 3] = xy
    return out


@pytest.fixture(scope="module")
def drifted(tmp_path_factory, generated, tour_poses, scene_renderer):
    """A tiny rendered dataset (160x120, 30 frames of the simulated robot's tour) with biased odometry
    in poses_noisy.txt."""
    scene = generated.one(preset("tiny", seed=1))
    poses = tour_poses(scene, fps=1.0, seed=1)[:FRAMES]
    intr = camera("femto-bolt", (160, 120))
    root = tmp_path_factory.mktemp("drifted")
    writer = DatasetWriter(root, intr)
    renderer = scene_renderer(scene, intr)
    try:
        for k, T in enumerate(poses):
            img = renderer.render(T)
            writer.write(Frame(k, float(k), img.rgb, img.depth, img.semantic, img.instance, T, intr.K))
    finally:
        renderer.close()
    writer.close(poses, np.arange(float(FRAMES)), noisy_poses=_biased(poses))
    labels = {"categories": [{"id": c.id, "name": c.name, "kind": c.kind} for c in scene.categories]}
    (root / "categories.json").write_text(json.dumps(labels))
    return root


def test_drift_with_a_revisit_is_corrected(drifted, ate_rmse):
    reader = DatasetReader(drifted)
    # Full-size images: at 160x120 a shrunk copy is too small for the odometry's image pyramid.
    est = correct_poses(reader, list(range(FRAMES)), PosesConfig(mode="corrected", scale=1), noisy=True)
    raw = ate_rmse(reader.noisy_poses(), reader.poses)
    fixed = ate_rmse(est.poses, reader.poses)
    assert raw > 0.05  # the drift is real
    assert fixed <= 0.5 * raw
    assert est.stats["loops_verified"] >= 1 and est.stats["loops_kept"] >= 1
    assert est.stats["visual_edges"] + est.stats["wheel_only_edges"] == FRAMES - 1
    assert est.poses.shape == (FRAMES, 4, 4) and est.poses.dtype == np.float64
    # Height, roll and pitch stay the given ones: wheel odometry only drifts in the plane.
    np.testing.assert_allclose(est.poses[:, 2, 3], reader.poses[:, 2, 3], atol=1e-9)
    np.testing.assert_allclose(est.poses[:, 2, :3], reader.noisy_poses()[:, 2, :3], atol=1e-9)
    assert set(est.seconds) == {"odometry", "loop_closure", "optimisation"}


def test_the_build_uses_writes_and_times_the_poses(drifted, tmp_path):
    config = BuildConfig(segmenter="gt", noisy=True, frame_stride=3, poses=PosesConfig(mode="corrected", scale=1))
    result = build(drifted, tmp_path / "corrected", config)
    stamps, used = read_tum(tmp_path / "corrected" / "trajectory.txt", "trajectory.txt")
    np.testing.assert_array_equal(stamps, np.arange(0.0, FRAMES, 3))
    timing = json.loads((tmp_path / "corrected" / "timing.json").read_text())["seconds"]
    assert {"poses_odometry", "poses_loop_closure", "poses_optimisation"} <= set(timing)
    graph = json.loads((tmp_path / "corrected" / "graph.json").read_text())["graph"]
    assert graph["poses"]["used"] == "corrected" and graph["config"]["poses"]["mode"] == "corrected"
    reader = DatasetReader(drifted)
    assert not np.allclose(used, reader.noisy_poses()[::3])
    assert result.frames == FRAMES // 3
    # auto on a clean build trusts the given poses: the file holds them, and no pose pass ran.
    build(drifted, tmp_path / "clean", BuildConfig(segmenter="gt", frame_stride=3))
    _, given = read_tum(tmp_path / "clean" / "trajectory.txt", "trajectory.txt")
    np.testing.assert_allclose(given, reader.poses[::3], atol=1e-6)
    assert "poses_odometry" not in json.loads((tmp_path / "clean" / "timing.json").read_text())["seconds"]


def test_floor_segments_from_render_json_or_from_jumps(tmp_path):
    poses = np.repeat(np.eye(4)[None], 6, axis=0)
    poses[3:, 0, 3] = 10.0  # carried 10 m between frames 2 and 3
    np.testing.assert_array_equal(frame_segments(tmp_path, poses), [0, 0, 0, 1, 1, 1])
    (tmp_path / "render.json").write_text(json.dumps({"segments": [{"first": 0, "count": 2}, {"first": 2, "count": 4}]}))
    np.testing.assert_array_equal(frame_segments(tmp_path, poses), [0, 0, 1, 1, 1, 1])
    (tmp_path / "render.json").write_text("{not json")
    with pytest.raises(ConfigError, match="render.json is not readable JSON"):
        frame_segments(tmp_path, poses)


def test_planar_keeps_the_given_height_roll_and_pitch():
    given = np.eye(4)
    given[:3, :3] = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # camera looking along world y
    given[:3, 3] = [1.0, 2.0, 1.2]
    est = rotate_about(given[None], np.zeros(2), 0.3)[0]
    est[2, 3] += 0.5  # a height error the estimate must not bring in
    out = planar(est, given)
    assert heading(out) == pytest.approx(heading(given) + 0.3)
    np.testing.assert_allclose(out[:2, 3], est[:2, 3])
    assert out[2, 3] == 1.2


def test_wall_direction_is_found_modulo_a_quarter_turn():
    import open3d as o3d

    from sg_pipeline.poses.odometry import FrameData

    cloud = o3d.geometry.PointCloud()
    a = np.radians(12.0)
    normals = np.array([[np.cos(a), np.sin(a), 0.0], [-np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]] * 10)
    cloud.points = o3d.utility.Vector3dVector(np.zeros((30, 3)))
    cloud.normals = o3d.utility.Vector3dVector(normals)
    frame = FrameData(None)
    frame.cloud = cloud
    angle, strength = wall_direction([frame], np.eye(4)[None])
    assert np.degrees(angle) == pytest.approx(12.0) and strength == pytest.approx(1.0)


@pytest.mark.parametrize("field, value, message", [
    ("mode", "corected", "poses mode = 'corected': valid are given, corrected, auto. Did you mean 'corrected'?"),
    ("scale", 0, "poses scale = 0: must be a whole number >= 1"),
    ("loop_radius_m", -1.0, "poses loop_radius_m = -1.0: must be a number > 0"),
    ("loop_min_fitness", 1.5, "poses loop_min_fitness = 1.5: must be a share in (0, 1]"),
    ("align_floors", "yes", "poses align_floors = 'yes': must be true or false"),
])
def test_bad_settings_are_named(field, value, message):
    with pytest.raises(ConfigError) as e:
        PosesConfig(**{field: value})
    assert str(e.value) == message


def test_auto_keeps_exact_poses_of_a_noisy_build_without_odometry(drifted, tmp_path):
    """Depth noise alone (no poses_noisy.txt): the given poses are exact, so auto does not correct them."""
    root = tmp_path / "depth-noise-only"
    shutil.copytree(drifted, root)
    (root / "poses_noisy.txt").unlink()
    build(root, tmp_path / "graph", BuildConfig(segmenter="gt", noisy=True, frame_stride=3))
    graph = json.loads((tmp_path / "graph" / "graph.json").read_text())["graph"]
    assert graph["poses"] == {"mode": "auto", "used": "given"}
    _, used = read_tum(tmp_path / "graph" / "trajectory.txt", "trajectory.txt")
    np.testing.assert_allclose(used, DatasetReader(root).poses[::3], atol=1e-6)
