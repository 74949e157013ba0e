"""Noise models: their statistics against the configured values, determinism, guards and presets."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from sensors.camera import Intrinsics
from sensors.errors import SensorsError
from sensors.noise import (NOISE_PRESETS, DepthNoise, NoiseConfig, NoiseError, OdometryDrift, RgbNoise,
                           noise_preset)

CAM = Intrinsics(320, 240, fx=200.0, fy=200.0, cx=159.5, cy=119.5, depth_min=0.3, depth_max=8.0)
CLEAN_SL = DepthNoise(kind="structured_light", baseline_m=0.05, sigma_disparity_px=0.1, subpixel_px=0.0,
                      edge_dropout=0.0, dropout_rate=0.0)
CLEAN_TOF = DepthNoise(kind="tof", sigma_m=0.002, sigma_per_m=0.001, edge_dropout=0.0, dropout_rate=0.0)


def plane(z: float) -> np.ndarray:
    return np.full((CAM.height, CAM.width), z, np.float32)


def error_sd(model: DepthNoise, z: float, seed: int = 0) -> float:
    out = model.apply(plane(z), CAM, np.random.default_rng(seed))
    assert (out > 0).all()
    return float(np.std(out - z))


def test_structured_light_sigma_grows_with_z_squared():
    s1, s3 = error_sd(CLEAN_SL, 1.0), error_sd(CLEAN_SL, 3.0)
    assert s1 == pytest.approx(1.0 * 0.1 / (200.0 * 0.05), rel=0.05)  # 1 cm at 1 m
    assert s3 / s1 == pytest.approx(9.0, rel=0.1)


def test_structured_light_quantises_disparity_to_subpixel_steps():
    model = replace(CLEAN_SL, sigma_disparity_px=0.0, subpixel_px=0.25)
    out = model.apply(plane(2.3), CAM, np.random.default_rng(0))
    disparity = 200.0 * 0.05 / out.astype(np.float64)  # true 4.3478 px -> 4.25 px
    assert np.allclose(disparity, 4.25, atol=1e-4)
    assert float(out[0, 0]) == pytest.approx(10.0 / 4.25, abs=1e-6)


def test_tof_sigma_is_roughly_flat():
    s1, s3 = error_sd(CLEAN_TOF, 1.0), error_sd(CLEAN_TOF, 3.0)
    assert s1 == pytest.approx(0.003, rel=0.05)
    assert s3 == pytest.approx(0.005, rel=0.05)
    assert s3 / s1 < 2.0


def test_depth_outside_range_and_invalid_stay_zero():
    depth = plane(2.0)
    depth[0, :10] = 0.1      # nearer than depth_min 0.3
    depth[1, :10] = 12.0     # beyond depth_max 8
    depth[2, :10] = 0.0      # invalid already
    depth[3, :10] = np.nan
    for model in (CLEAN_SL, CLEAN_TOF, NOISE_PRESETS["realsense-d435"].depth, NOISE_PRESETS["femto-bolt"].depth):
        out = model.apply(depth, CAM, np.random.default_rng(1))
        assert out.dtype == np.float32 and out.shape == depth.shape
        assert (out[:4, :10] == 0).all()
        valid = out[out > 0]
        assert valid.min() >= CAM.depth_min and valid.max() <= CAM.depth_max


def step_image() -> np.ndarray:
    depth = plane(1.0)
    depth[:, 160:] = 2.0
    return depth


def test_edge_dropout_only_near_a_depth_step():
    model = replace(CLEAN_TOF, edge_jump_m=0.1, edge_px=2, edge_dropout=1.0)
    out = model.apply(step_image(), CAM, np.random.default_rng(0))
    dropped_cols = np.flatnonzero((out == 0).any(axis=0))
    # The step lies between columns 159 and 160; edge_px 2 reaches 1.5 px on either side.
    assert dropped_cols.tolist() == [158, 159, 160, 161]
    assert (out[:, [158, 159, 160, 161]] == 0).all()
    ramp = np.tile(np.linspace(1.0, 3.0, CAM.width, dtype=np.float32), (CAM.height, 1))  # 6 mm per pixel
    assert (model.apply(ramp, CAM, np.random.default_rng(0)) > 0).all()


def test_edge_dropout_probability_and_speckle_rate():
    half = replace(CLEAN_TOF, edge_px=1, edge_dropout=0.5)
    out = half.apply(step_image(), CAM, np.random.default_rng(0))
    assert (out[:, 159:161] == 0).mean() == pytest.approx(0.5, abs=0.07)
    assert (out[:, :159] > 0).all()
    speckle = replace(CLEAN_TOF, dropout_rate=0.05)
    assert (speckle.apply(plane(2.0), CAM, np.random.default_rng(0)) == 0).mean() == pytest.approx(0.05, abs=0.005)


def test_tof_flying_pixels_lie_between_the_two_sides():
    model = replace(CLEAN_TOF, sigma_m=0.0, sigma_per_m=0.0, edge_px=1, flying_pixels=1.0)
    out = model.apply(step_image(), CAM, np.random.default_rng(0))
    edge = out[:, 159:161]
    assert ((edge > 1.0) & (edge < 2.0)).mean() > 0.95
    assert (out[:, :159] == 1.0).all() and (out[:, 161:] == 2.0).all()


def test_depth_noise_is_deterministic_per_seed():
    model = NOISE_PRESETS["realsense-d435"].depth
    a = model.apply(step_image(), CAM, np.random.default_rng(7))
    b = model.apply(step_image(), CAM, np.random.default_rng(7))
    c = model.apply(step_image(), CAM, np.random.default_rng(8))
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)


def test_depth_noise_guards():
    with pytest.raises(NoiseError, match=r"expected \(H, W\) float of the intrinsics' size \(240, 320\)"):
        CLEAN_SL.apply(np.zeros((10, 10), np.float32), CAM, np.random.default_rng(0))
    with pytest.raises(NoiseError, match="kind = 'lidar': must be one of structured_light, tof"):
        DepthNoise(kind="lidar")
    with pytest.raises(NoiseError, match=r"edge_dropout = 1.5: must be a number in \[0.0, 1.0\]"):
        DepthNoise(edge_dropout=1.5)


def test_rgb_noise_keeps_dtype_shape_and_mean():
    rgb = np.full((120, 160, 3), 128, np.uint8)
    model = RgbNoise(read_sigma=2.0, shot_gain=0.5)
    out = model.apply(rgb, np.random.default_rng(0))
    assert out.dtype == np.uint8 and out.shape == rgb.shape
    assert out.astype(float).mean() == pytest.approx(128.0, abs=0.1)
    assert out.astype(float).std() == pytest.approx(math.sqrt(2.0**2 + 0.5 * 128), rel=0.05)
    dark = model.apply(np.full((120, 160, 3), 16, np.uint8), np.random.default_rng(0)).astype(float)
    assert dark.std() < out.astype(float).std()  # shot noise grows with brightness
    assert out.tobytes() == model.apply(rgb, np.random.default_rng(0)).tobytes()
    assert not np.array_equal(out, model.apply(rgb, np.random.default_rng(1)))
    with pytest.raises(NoiseError, match=r"expected \(H, W, 3\) uint8"):
        model.apply(rgb.astype(np.float32), np.random.default_rng(0))


def rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def robot_tour(n: int = 100, step: float = 0.1, turn: float = 0.03) -> np.ndarray:
    """A robot driving an arc; its camera at 1.2 m, tilted 20 degrees down, OpenCV axes."""
    tilt = math.radians(20)
    # Robot frame x forward, y left, z up; the camera's columns are its x (right), y (down), z (forward) axes.
    forward, right = np.array([math.cos(tilt), 0.0, -math.sin(tilt)]), np.array([0.0, -1.0, 0.0])
    mount = np.column_stack([right, np.cross(forward, right), forward])
    poses, xy, yaw = [], np.zeros(2), 0.3
    for _ in range(n):
        T = np.eye(4)
        T[:3, :3] = rz(yaw) @ mount
        T[:3, 3] = [xy[0], xy[1], 1.2]
        poses.append(T)
        xy = xy + step * np.array([math.cos(yaw), math.sin(yaw)])
        yaw += turn
    return np.array(poses)


def test_robot_tour_is_a_valid_camera_trajectory():
    poses = robot_tour()
    R = poses[0, :3, :3]
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert R[2, 1] < -0.9  # image down points mostly down


def test_odometry_first_pose_exact_and_planar():
    poses = robot_tour()
    out = OdometryDrift().apply(poses, np.random.default_rng(0))
    assert out.shape == poses.shape and out.dtype == np.float64
    assert np.array_equal(out[0], poses[0])
    # Height, roll and pitch: the camera axes' z components and the z coordinate are untouched.
    assert np.allclose(out[:, 2, :], poses[:, 2, :], atol=1e-12)
    assert np.allclose(out[:, 3, :], poses[:, 3, :])
    for R in out[:, :3, :3]:
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.abs(out[1:, :2, 3] - poses[1:, :2, 3]).max() > 1e-3


def test_odometry_error_grows_with_distance():
    poses = robot_tour()
    drift = OdometryDrift(sigma_translation=0.02, sigma_yaw=0.02, sigma_yaw_per_m=0.005)
    errors = np.array([np.linalg.norm(drift.apply(poses, np.random.default_rng(s))[:, :2, 3] - poses[:, :2, 3], axis=1)
                       for s in range(40)]).mean(axis=0)
    assert errors[0] == 0.0
    assert errors[10] < errors[40] < errors[99]
    assert 0.01 < errors[99] < 1.0  # about 10 m driven


def test_odometry_without_noise_reproduces_the_poses():
    poses = robot_tour()
    out = OdometryDrift(0.0, 0.0, 0.0).apply(poses, np.random.default_rng(0))
    assert np.allclose(out, poses, atol=1e-9)


def test_odometry_is_deterministic_and_checks_shape():
    poses = robot_tour(20)
    a = OdometryDrift().apply(poses, np.random.default_rng(3))
    assert a.tobytes() == OdometryDrift().apply(poses, np.random.default_rng(3)).tobytes()
    assert not np.array_equal(a, OdometryDrift().apply(poses, np.random.default_rng(4)))
    with pytest.raises(NoiseError, match=r"poses are \(4, 4\); expected \(N, 4, 4\)"):
        OdometryDrift().apply(np.eye(4), np.random.default_rng(0))


def test_the_stepper_gives_the_whole_trajectorys_drift_bit_for_bit():
    poses = robot_tour(60)
    poses = np.concatenate([poses[:30], poses[29:30], poses[30:]])  # a blocked step: the same pose twice
    drift = OdometryDrift()
    whole = drift.apply(poses, np.random.default_rng(9))
    stepper = drift.stepper(poses[0], np.random.default_rng(9))
    stepped = np.array([stepper.pose] + [stepper.step(T) for T in poses[1:]])
    assert stepped.tobytes() == whole.tobytes()
    assert np.array_equal(stepper.pose, whole[-1])
    # The check sees a stepper that skips a motion: every later pose differs.
    skipping = drift.stepper(poses[0], np.random.default_rng(9))
    skipped = np.array([skipping.pose] + [skipping.step(T) for T in np.delete(poses, 30, axis=0)[1:]])
    assert not np.array_equal(skipped, np.delete(whole, 30, axis=0))
    with pytest.raises(NoiseError, match=r"OdometryStepper.step: pose is \(3, 3\); expected \(4, 4\)"):
        stepper.step(np.eye(3))


def test_presets():
    assert set(NOISE_PRESETS) == {"none", "realsense-d435", "femto-bolt", "drift", "yolov8-like", "realistic",
                                  "detector-perfect", "detector-good", "detector-poor"}
    assert NOISE_PRESETS["detector-perfect"].detector.miss_rate == 0.0
    assert noise_preset("none") == NoiseConfig()
    assert NOISE_PRESETS["realsense-d435"].depth.kind == "structured_light"
    assert NOISE_PRESETS["femto-bolt"].depth.kind == "tof"
    assert NOISE_PRESETS["drift"].depth is None and NOISE_PRESETS["drift"].odometry is not None
    assert NOISE_PRESETS["yolov8-like"].detector.miss_rate == 0.15
    r = NOISE_PRESETS["realistic"]
    assert None not in (r.depth, r.rgb, r.odometry, r.detector)
    with pytest.raises(NoiseError, match="unknown noise preset 'realsense'. Did you mean 'realsense-d435'?"):
        noise_preset("realsense")
    assert issubclass(NoiseError, SensorsError) and issubclass(NoiseError, ValueError)


def test_noisy_means_the_sensor_data_changes():
    """A detector alone keeps depth, colour and poses clean; any of those three makes the data noisy."""
    assert [n for n, c in sorted(NOISE_PRESETS.items()) if c.noisy] == ["drift", "femto-bolt", "realistic",
                                                                       "realsense-d435"]
    assert not noise_preset("none:detector=good").noisy and noise_preset("none:rgb=default").noisy


@pytest.mark.parametrize("name", sorted(NOISE_PRESETS))
def test_every_preset_runs_on_a_small_frame(name):
    cfg = NOISE_PRESETS[name]
    rng = np.random.default_rng(0)
    small = Intrinsics(32, 24, 20.0, 20.0, 15.5, 11.5)
    if cfg.depth:
        assert cfg.depth.apply(np.full((24, 32), 2.0, np.float32), small, rng).shape == (24, 32)
    if cfg.rgb:
        assert cfg.rgb.apply(np.zeros((24, 32, 3), np.uint8), rng).dtype == np.uint8
    if cfg.odometry:
        assert cfg.odometry.apply(robot_tour(5), rng).shape == (5, 4, 4)
