"""ATE and RPE of known synthetic trajectories, and the trajectory section scored from files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensors.camera import Intrinsics
from sensors.dataset import DatasetReader, DatasetWriter, tum_bytes
from sensors.frame import Frame
from simharness.errors import UsageError
from simharness.evaluation.trajectory_metrics import align_rigid, score_trajectory, trajectory_error


def _rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _pose(R: np.ndarray, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def _walk(n: int, step: float = 1.0, turn_deg: float = 0.0) -> np.ndarray:
    """(n, 4, 4): `step` metres forward (body x) and `turn_deg` about z between frames."""
    poses = [np.eye(4)]
    for _ in range(n - 1):
        poses.append(poses[-1] @ _pose(_rz(turn_deg), [step, 0.0, 0.0]))
    return np.array(poses)


def _random_motion(rng: np.random.Generator) -> np.ndarray:
    q = rng.standard_normal(4)
    x, y, z, w = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return _pose(R, rng.uniform(-5, 5, 3))


def test_a_rigidly_moved_copy_has_zero_error():
    gt = _walk(20, 0.5, 17.0)
    gt[:, 2, 3] = np.linspace(0, 1, 20)  # not planar, so the alignment must find a full 3-D rotation
    est = _random_motion(np.random.default_rng(3)) @ gt
    e = trajectory_error(est, gt)
    assert e.frames == 20 and e.rpe_pairs == 19
    assert e.ate_rmse_m == pytest.approx(0.0, abs=1e-9) and e.ate_max_m == pytest.approx(0.0, abs=1e-9)
    assert e.rpe_translation_m == pytest.approx(0.0, abs=1e-9) and e.rpe_rotation_deg == pytest.approx(0.0, abs=1e-5)


def test_a_known_scale_error_gives_its_ate_whatever_the_frame():
    # Square corners 1.1x too far from their centre: no rigid motion removes a scale, so every corner
    # stays 0.1 * sqrt(2) m off.
    corners = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]], float)
    gt = np.array([_pose(np.eye(3), c) for c in corners])
    est = np.array([_pose(np.eye(3), 1.1 * c) for c in corners])
    moved = _random_motion(np.random.default_rng(5)) @ est
    for e in (trajectory_error(est, gt), trajectory_error(moved, gt)):
        assert e.ate_rmse_m == pytest.approx(0.1 * math.sqrt(2), rel=1e-9)
        assert e.ate_max_m == pytest.approx(0.1 * math.sqrt(2), rel=1e-9)


def test_rpe_of_a_known_step_and_turn_error():
    gt = _walk(10, 1.0, 10.0)
    est = _walk(10, 1.1, 11.0)  # 0.1 m and 1 degree wrong per step
    e = trajectory_error(est, gt)
    assert e.rpe_pairs == 9
    assert e.rpe_translation_m == pytest.approx(0.1, rel=1e-9)
    assert e.rpe_rotation_deg == pytest.approx(1.0, rel=1e-9)
    assert trajectory_error(est, gt, rpe_delta=3).rpe_pairs == 7


def test_rpe_skips_pairs_across_floor_segments():
    gt = _walk(6)
    est = gt.copy()
    est[3:, 0, 3] += 5.0  # a carry between floors that the estimate places wrong
    whole = trajectory_error(est, gt)
    split = trajectory_error(est, gt, segments=np.array([0, 0, 0, 1, 1, 1]))
    assert whole.rpe_pairs == 5 and whole.rpe_translation_m == pytest.approx(5.0 / math.sqrt(5))
    assert split.rpe_pairs == 4 and split.rpe_translation_m == pytest.approx(0.0, abs=1e-12)


def test_alignment_is_a_rotation_never_a_reflection():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(10, 3))
    R, t = align_rigid(src, src * np.array([1, 1, -1]))  # a mirror image: the best rotation, not the mirror
    assert np.linalg.det(R) == pytest.approx(1.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"rpe_delta": 0}, "rpe_delta = 0: must be a whole number of frames >= 1"),
    ({"segments": np.zeros(3)}, "segments are (3,); expected (5,), one per frame"),
])
def test_bad_arguments_name_the_value(kwargs, message):
    with pytest.raises(UsageError) as e:
        trajectory_error(_walk(5), _walk(5), **kwargs)
    assert message in str(e.value)


def test_shapes_that_disagree_are_refused():
    with pytest.raises(UsageError, match=r"poses are \(5, 4, 4\) and \(4, 4, 4\)"):
        trajectory_error(_walk(5), _walk(4))


@pytest.fixture()
def dataset(tmp_path):
    """A 6-frame dataset of 8x8 blank images whose odometry is 0.2 m off from frame 3 on."""
    intr = Intrinsics(8, 8, 8.0, 8.0, 4.0, 4.0)
    w = DatasetWriter(tmp_path / "data", intr)
    gt = _walk(6, 0.5)
    for k in range(6):
        w.write(Frame(k, float(k), np.zeros((8, 8, 3), np.uint8), np.full((8, 8), 2.0, np.float32), None, None,
                      gt[k], intr.K))
    noisy = gt.copy()
    noisy[3:, 1, 3] += 0.2
    w.close(gt, np.arange(6.0), noisy_poses=noisy)
    return DatasetReader(tmp_path / "data")


def test_score_trajectory_reads_the_poses_used_and_the_raw_odometry(dataset, tmp_path):
    path = tmp_path / "trajectory.txt"
    path.write_bytes(tum_bytes(dataset.timestamps[::2], dataset.poses[::2]))  # a build with frame_stride 2
    doc = score_trajectory(path, dataset)
    assert doc["used"]["frames"] == 3 and doc["used"]["ate_rmse_m"] == pytest.approx(0.0, abs=1e-6)
    assert doc["odometry"]["frames"] == 3 and 0.03 < doc["odometry"]["ate_rmse_m"] < 0.2
    assert doc["ate_ratio"] == pytest.approx(0.0, abs=1e-4)
    assert score_trajectory(tmp_path / "absent.txt", dataset) is None


def test_a_trajectory_of_another_dataset_is_refused(dataset, tmp_path):
    path = tmp_path / "trajectory.txt"
    path.write_bytes(tum_bytes(dataset.timestamps + 0.5, dataset.poses))
    with pytest.raises(UsageError, match=r"timestamp 0\.500000 matches no frame of the dataset's poses.txt"):
        score_trajectory(path, dataset)


def test_a_bad_pose_mode_is_refused_by_name(tmp_path, capsys):
    from sg_pipeline.errors import ConfigError
    from sg_pipeline.poses import PosesConfig
    from simharness.cli import main

    with pytest.raises(ConfigError, match=r"poses mode = 'corected': valid are given, corrected, auto"):
        PosesConfig(mode="corected")
    with pytest.raises(SystemExit) as e:
        main(["build", str(tmp_path), "--out", str(tmp_path / "g"), "--poses", "corected"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --poses: invalid choice: 'corected'" in err and "corrected" in err.split("choose from")[1]
