"""Loop closures: frames that see a place again, found by estimated position and heading, and
verified geometrically by ICP (point-to-plane, coarse to fine) on their point clouds.

A candidate is kept only when ICP finds enough overlap (fitness), a tight fit (inlier RMSE), and
geometry that fixes every direction of translation: a view of a corridor or of one wall lets ICP
slide along it, and a closure that slid would pull the map toward the drift it should remove.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from sg_pipeline.poses.config import PosesConfig
from sg_pipeline.poses.odometry import FrameData
from sg_pipeline.poses.planar import heading, motion, wrap

#: ICP passes: correspondence distances in voxels of `loop_voxel_m`, coarse to fine.
_ICP_VOXELS = (4.0, 1.5)
#: Smallest eigenvalue of the mean n n^T of the matched target normals: below it ICP can slide.
_MIN_CONSTRAINT = 0.03
#: A verified closure may move the candidate's relative pose by at most this much (m, deg).
_MAX_SHIFT = (0.6, 20.0)


@dataclass(frozen=True)
class LoopClosure:
    """A verified loop: `T_target_source` maps frame `source`'s camera points into frame `target`'s.

    Attributes
    ----------
    source, target : int
        Frame positions within the segment (source later than target).
    T_target_source : (4, 4) float64
    fitness, rmse : float
        ICP's share of matched points and their RMSE (m).
    """

    source: int
    target: int
    T_target_source: np.ndarray
    fitness: float
    rmse: float


def candidates(poses: np.ndarray, config: PosesConfig) -> list[tuple[int, int]]:
    """(source, target) pairs of one segment's estimated (N, 4, 4) poses that may see the same place:
    at least `loop_min_gap` frames apart, within `loop_radius_m` and `loop_max_yaw_deg`; per source
    frame the `loop_per_frame` nearest earlier frames."""
    xy = poses[:, :2, 3]
    yaw = np.array([heading(T) for T in poses])
    out = []
    for j in range(config.loop_min_gap, len(poses)):
        earlier = np.arange(j - config.loop_min_gap + 1)
        d = np.linalg.norm(xy[earlier] - xy[j], axis=1)
        turn = np.abs([math.degrees(wrap(a - yaw[j])) for a in yaw[earlier]])
        near = earlier[(d <= config.loop_radius_m) & (turn <= config.loop_max_yaw_deg)]
        for i in near[np.argsort(d[near], kind="stable")][:config.loop_per_frame]:
            out.append((j, int(i)))
    return out


def verify(source: FrameData, target: FrameData, T_init: np.ndarray, config: PosesConfig,
           pair: tuple[int, int]) -> LoopClosure | None:
    """ICP of `source` onto `target` from `T_init` (`T_target_source` of the estimate); None if rejected."""
    if len(source.cloud.points) < 50 or len(target.cloud.points) < 50:
        return None
    T = T_init
    estimation = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    criteria = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=15)
    for k in _ICP_VOXELS:
        result = o3d.pipelines.registration.registration_icp(source.cloud, target.cloud, k * config.loop_voxel_m, T,
                                                             estimation, criteria)
        T = np.asarray(result.transformation)
    if result.fitness < config.loop_min_fitness or result.inlier_rmse > config.loop_max_rmse_m:
        return None
    shift_m, shift_deg = motion(T_init, T)
    if shift_m > _MAX_SHIFT[0] or shift_deg > _MAX_SHIFT[1]:
        return None
    matched = np.asarray(result.correspondence_set)[:, 1]
    normals = np.asarray(target.cloud.normals)[matched]
    if np.linalg.eigvalsh(normals.T @ normals / len(normals))[0] < _MIN_CONSTRAINT:
        return None
    return LoopClosure(pair[0], pair[1], T.copy(), float(result.fitness), float(result.inlier_rmse))
