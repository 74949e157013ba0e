"""The pose pass of a build: corrected `T_world_camera` of every frame used, before any is fused.

Per floor segment (frames the robot drove through in one go): RGB-D odometry between consecutive
frames seeded with and fused with the wheel odometry of the given poses, loop closures, and a pose
graph; the result keeps the given height, roll and pitch (wheel odometry is planar: only x, y and
heading drift). Segments are never joined by an odometry edge: the robot is carried between
floors and no sensor measures that move, so a segment is placed where its given poses put it, moved
by the correction the end of the segment before it received (the given poses inherit the drift
accumulated up to there), then turned about its first frame so that its walls run the way the first
segment's do (`sg_pipeline.poses.manhattan`), which removes the heading error of the carry.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from sg_pipeline.poses.config import PosesConfig
from sg_pipeline.poses.loop_closure import LoopClosure, candidates, verify
from sg_pipeline.poses.manhattan import quarter_wrap, rotate_about, wall_direction
from sg_pipeline.poses.odometry import FrameData, Odometry
from sg_pipeline.poses.planar import planar
from sg_pipeline.poses.pose_graph import chain, optimise
from sg_pipeline.poses.segments import frame_segments

#: Wall directions that agree less than this (resultant length) are no evidence of a floor's heading.
_MIN_WALL_STRENGTH = 0.3
#: Every k-th frame of a segment is enough to see its walls (each frame's cloud is made on demand).
_WALL_FRAME_STRIDE = 3
#: Largest heading change between floors that wall alignment makes (a carry drifts a few degrees).
_MAX_FLOOR_TURN_DEG = 20.0


@dataclass(frozen=True)
class PoseEstimate:
    """What the pose pass found.

    Attributes
    ----------
    poses : (N, 4, 4) float64
        Corrected `T_world_camera` of the frames used, in their order.
    seconds : dict of str to float
        ``odometry`` (reading frames and RGB-D odometry), ``loop_closure`` (candidates and ICP) and
        ``optimisation`` wall time.
    stats : dict of str to int
        segments, visual_edges (RGB-D odometry accepted), wheel_only_edges, loop_candidates,
        loops_verified, loops_kept (after the optimiser's pruning), floors_aligned (segments turned to
        the first one's wall direction).
    """

    poses: np.ndarray
    seconds: dict[str, float] = field(default_factory=dict)
    stats: dict[str, int] = field(default_factory=dict)


def correct_poses(reader, frames: list[int], config: PosesConfig, *, noisy: bool) -> PoseEstimate:
    """Corrected poses of `frames` (indices into the `sensors.dataset.DatasetReader` `reader`), from
    its noisy variants with `noisy` (depth_noisy/, rgb_noisy/, poses_noisy.txt where present)."""
    given_all = reader.noisy_poses() if noisy and reader.has("poses_noisy.txt") else reader.poses
    seg_all = frame_segments(reader.root, given_all, config)
    given, seg = given_all[frames], seg_all[frames]
    odo = Odometry(reader.intrinsics, config)
    depth_dir = "depth_noisy" if noisy and reader.has("depth_noisy") else "depth"
    seconds = {"odometry": 0.0, "loop_closure": 0.0, "optimisation": 0.0}
    stats = dict.fromkeys(("segments", "visual_edges", "wheel_only_edges", "loop_candidates", "loops_verified",
                           "loops_kept", "floors_aligned"), 0)
    out = np.empty_like(given)
    correction = np.eye(4)  # world-frame planar move the end of the previous segment received
    reference = None  # wall direction of the first segment
    for s in np.unique(seg):
        idx = np.flatnonzero(seg == s)
        g = correction @ given[idx]
        t0 = time.perf_counter()
        data = [odo.frame_data(reader.rgb(frames[k], noisy=noisy), reader.depth(frames[k], folder=depth_dir))
                for k in idx]
        edges = [odo.edge(data[k], data[k + 1], g[k], g[k + 1]) for k in range(len(idx) - 1)]
        t1 = time.perf_counter()
        initial = chain(g[0], edges)
        loops = _loops(data, initial, config, stats)
        t2 = time.perf_counter()
        poses, kept = optimise(initial, edges, loops, config) if len(idx) > 1 else (g, 0)
        t3 = time.perf_counter()
        out[idx] = [planar(T, G) for T, G in zip(poses, g)]
        if config.align_floors:
            reference = _align_floor(out, idx, data, reference, stats)
        correction = out[idx[-1]] @ np.linalg.inv(given[idx[-1]])
        seconds["odometry"] += t1 - t0
        seconds["loop_closure"] += t2 - t1
        seconds["optimisation"] += t3 - t2
        stats["segments"] += 1
        stats["visual_edges"] += sum(e.visual is not None for e in edges)
        stats["wheel_only_edges"] += sum(e.visual is None for e in edges)
        stats["loops_kept"] += kept
    return PoseEstimate(out, seconds, stats)


def _align_floor(out: np.ndarray, idx: np.ndarray, data: list[FrameData], reference, stats: dict):
    """Turn segment `idx` of `out` in place about its first position so that its wall direction
    matches `reference` (the first segment's, which this returns: that segment's own where None)."""
    angle, strength = wall_direction(data[::_WALL_FRAME_STRIDE], out[idx][::_WALL_FRAME_STRIDE])
    if reference is None:
        return (angle, strength)
    turn = quarter_wrap(reference[0] - angle)
    # Both maps must show clear walls, and the turn must be one a carry's drift can make.
    if min(strength, reference[1]) >= _MIN_WALL_STRENGTH and abs(turn) <= math.radians(_MAX_FLOOR_TURN_DEG):
        out[idx] = rotate_about(out[idx], out[idx[0], :3, 3], turn)
        stats["floors_aligned"] += 1
    return reference


def _loops(data: list[FrameData], initial: np.ndarray, config: PosesConfig, stats: dict) -> list[LoopClosure]:
    pairs = candidates(initial, config)
    found = []
    for j, i in pairs:
        T_init = np.linalg.inv(initial[i]) @ initial[j]
        lc = verify(data[j], data[i], T_init, config, (j, i))
        if lc is not None:
            found.append(lc)
    stats["loop_candidates"] += len(pairs)
    stats["loops_verified"] += len(found)
    return found
