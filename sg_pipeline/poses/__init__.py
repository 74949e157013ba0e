"""Pose correction: RGB-D odometry fused with wheel odometry, loop closures and a pose graph.

The estimator (`sg_pipeline.poses.estimate`, Open3D) is imported where it runs, so reading a config
or a dataset's floor segments stays light.
"""

from sg_pipeline.poses.config import POSE_MODES, PosesConfig
from sg_pipeline.poses.segments import frame_segments

__all__ = ["POSE_MODES", "PosesConfig", "frame_segments"]
