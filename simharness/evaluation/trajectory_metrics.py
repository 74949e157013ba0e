"""Trajectory scores: absolute trajectory error (ATE) and relative pose error (RPE) against the truth.

ATE (Sturm et al., the TUM RGB-D benchmark): the estimated camera positions are aligned to the true
ones by the rigid motion (rotation and translation, no scale: a metric RGB-D robot knows its scale)
that minimises their squared distances (Umeyama's closed form), then the RMSE of the remaining
position errors. RPE: over every pair of frames `rpe_delta` frames apart on the same floor segment,
the error of the estimated relative motion against the true one, its translation (m) and its
rotation angle (deg), as RMSE. A fixed frame delta rather than a fixed distance, because the
robot turns in place to scan rooms (a distance window would skip those turns, where heading drift
is made); a pair that straddles two floor segments is skipped: the robot is carried between floors
and no sensor measures that move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simharness.errors import UsageError

#: Frames apart of the pairs that RPE compares (at the default 1 frame/s: one second of motion).
RPE_DELTA = 1
#: Timestamps of a trajectory and of the truth that differ by less than this (s) are the same frame.
STAMP_TOL = 1e-4


@dataclass(frozen=True)
class TrajectoryError:
    """ATE and RPE of one estimated trajectory.

    Attributes
    ----------
    frames : int
        Frames compared (those the estimate and the truth share).
    ate_rmse_m, ate_max_m : float
        RMSE and largest position error after the rigid alignment, metres.
    rpe_translation_m, rpe_rotation_deg : float or None
        RMSE of the relative-motion error over pairs `rpe_delta` frames apart on one segment;
        None when no such pair exists.
    rpe_pairs : int
    """

    frames: int
    ate_rmse_m: float
    ate_max_m: float
    rpe_translation_m: float | None
    rpe_rotation_deg: float | None
    rpe_pairs: int

    def to_dict(self) -> dict:
        r = lambda v: None if v is None else round(float(v), 6)  # noqa: E731
        return {"frames": self.frames, "ate_rmse_m": r(self.ate_rmse_m), "ate_max_m": r(self.ate_max_m),
                "rpe_translation_m": r(self.rpe_translation_m), "rpe_rotation_deg": r(self.rpe_rotation_deg),
                "rpe_pairs": self.rpe_pairs}


def align_rigid(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3, 3) and translation (3,) minimising sum |R @ src_i + t - dst_i|^2 (Umeyama, no scale).

    `src`, `dst`: (N, 3) float64 positions, metres, in their own world frames.
    """
    src, dst = np.asarray(src, np.float64), np.asarray(dst, np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3 or len(src) == 0:
        raise UsageError(f"align_rigid: positions are {src.shape} and {dst.shape}; expected two (N, 3), N >= 1")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    U, _, Vt = np.linalg.svd((dst - mu_d).T @ (src - mu_s))
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])  # a rotation, never a reflection
    R = U @ S @ Vt
    return R, mu_d - R @ mu_s


def trajectory_error(est: np.ndarray, gt: np.ndarray, segments: np.ndarray | None = None,
                     rpe_delta: int = RPE_DELTA) -> TrajectoryError:
    """ATE and RPE of `est` against `gt`.

    Parameters
    ----------
    est, gt : (N, 4, 4) float64
        `T_world_camera` of the same N frames, estimated and true.
    segments : (N,) int, optional
        Floor segment of each frame; RPE pairs stay within one. None: one segment.
    rpe_delta : int
        Frames apart of the RPE pairs, >= 1.
    """
    est, gt = np.asarray(est, np.float64), np.asarray(gt, np.float64)
    if est.shape != gt.shape or est.ndim != 3 or est.shape[1:] != (4, 4) or len(est) == 0:
        raise UsageError(f"trajectory_error: poses are {est.shape} and {gt.shape}; expected two (N, 4, 4), N >= 1")
    if isinstance(rpe_delta, bool) or not isinstance(rpe_delta, (int, np.integer)) or rpe_delta < 1:
        raise UsageError(f"rpe_delta = {rpe_delta!r}: must be a whole number of frames >= 1")
    seg = np.zeros(len(est), int) if segments is None else np.asarray(segments)
    if seg.shape != (len(est),):
        raise UsageError(f"segments are {seg.shape}; expected ({len(est)},), one per frame")
    R, t = align_rigid(est[:, :3, 3], gt[:, :3, 3])
    err = np.linalg.norm(est[:, :3, 3] @ R.T + t - gt[:, :3, 3], axis=1)
    i = np.arange(len(est) - rpe_delta)
    i = i[seg[i] == seg[i + rpe_delta]]
    trans, rot = [], []
    for a in i:
        d_est = np.linalg.inv(est[a]) @ est[a + rpe_delta]
        d_gt = np.linalg.inv(gt[a]) @ gt[a + rpe_delta]
        e = np.linalg.inv(d_gt) @ d_est
        trans.append(np.linalg.norm(e[:3, 3]))
        rot.append(math.degrees(math.acos(np.clip((np.trace(e[:3, :3]) - 1) / 2, -1.0, 1.0))))
    rms = lambda v: float(np.sqrt(np.mean(np.square(v)))) if len(v) else None  # noqa: E731
    return TrajectoryError(len(est), float(np.sqrt(np.mean(err ** 2))), float(err.max()), rms(trans), rms(rot),
                           len(i))


def match_stamps(stamps: np.ndarray, truth_stamps: np.ndarray, what: str) -> np.ndarray:
    """(N,) index into `truth_stamps` of each of `stamps` (both seconds); `UsageError` naming the first
    timestamp with no true frame within `STAMP_TOL`."""
    truth_stamps = np.asarray(truth_stamps, np.float64)
    order = np.argsort(truth_stamps)
    pos = np.clip(np.searchsorted(truth_stamps[order], stamps), 1, max(len(order) - 1, 1))
    cand = np.stack([order[pos - 1], order[np.minimum(pos, len(order) - 1)]], axis=1)
    best = cand[np.arange(len(stamps)), np.argmin(np.abs(truth_stamps[cand] - np.asarray(stamps)[:, None]), axis=1)]
    off = np.abs(truth_stamps[best] - stamps)
    if len(off) and off.max() > STAMP_TOL:
        k = int(np.argmax(off))
        raise UsageError(f"{what}: timestamp {stamps[k]:.6f} matches no frame of the dataset's poses.txt "
                         f"(nearest {truth_stamps[best[k]]:.6f}); is it the trajectory of this dataset?")
    return best


def score_trajectory(trajectory_path, dataset) -> dict | None:
    """metrics.json ``trajectory``: ATE/RPE of the poses the pipeline used (TUM `trajectory_path`, beside
    graph.json) and of the dataset's raw odometry (poses_noisy.txt, where it has one) against its poses.txt.

    `dataset` is a `sensors.dataset.DatasetReader`. None when the pipeline wrote no trajectory.
    """
    from sensors.dataset import read_tum
    from sensors.errors import DatasetError
    from sg_pipeline.poses.segments import frame_segments

    if not trajectory_path.exists():
        return None
    try:
        stamps, used = read_tum(trajectory_path, trajectory_path.name)
    except DatasetError as e:  # the file is the pipeline's output: say so, not a dataset problem
        raise UsageError(f"{trajectory_path}: {e}") from None
    if len(stamps) == 0:
        raise UsageError(f"{trajectory_path} holds no pose; expected a TUM line per frame the pipeline used")
    idx = match_stamps(stamps, dataset.timestamps, str(trajectory_path))
    seg = frame_segments(dataset.root, dataset.poses)[idx]
    doc = {"rpe_delta_frames": RPE_DELTA, "alignment": "rigid SE(3), Umeyama, no scale",
           "used": trajectory_error(used, dataset.poses[idx], seg).to_dict(), "odometry": None}
    if dataset.has("poses_noisy.txt"):
        doc["odometry"] = trajectory_error(dataset.noisy_poses()[idx], dataset.poses[idx], seg).to_dict()
        ate_raw = doc["odometry"]["ate_rmse_m"]
        doc["ate_ratio"] = round(doc["used"]["ate_rmse_m"] / ate_raw, 6) if ate_raw > 0 else None
    return doc
