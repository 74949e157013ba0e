"""Pose correction: RGB-D odometry fused with wheel odometry, loop closures and a pose graph."""

from sg_pipeline.poses.config import POSE_MODES, PosesConfig
from sg_pipeline.poses.estimate import PoseEstimate, correct_poses, frame_segments

__all__ = ["POSE_MODES", "PosesConfig", "PoseEstimate", "correct_poses", "frame_segments"]
