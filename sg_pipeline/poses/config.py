"""`PosesConfig`: how the pipeline gets the camera poses it builds on (given, or corrected)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from sg_pipeline.errors import ConfigError, did_you_mean

#: Pose modes: "given" trusts the dataset's poses; "corrected" estimates them (RGB-D odometry fused
#: with the given ones, loop closures, a pose graph); "auto" corrects where the build reads odometry
#: (the noisy poses) and trusts the clean poses of a clean dataset.
POSE_MODES = ("given", "corrected", "auto")


@dataclass(frozen=True)
class PosesConfig:
    """Pose correction settings.

    Attributes
    ----------
    mode : str
        One of `POSE_MODES`.
    scale : int
        RGB-D odometry runs on images shrunk by this whole factor (2: 160x120 of 320x240).
    odom_sigma_m, odom_sigma_deg : float
        Standard deviation of an accepted RGB-D odometry or loop-closure edge (metres, degrees per
        axis): its information matrix in the pose graph.
    wheel_sigma_per_m, wheel_sigma_deg_per_deg, wheel_sigma_deg_per_m, wheel_floor_m : float
        Standard deviation of a wheel-odometry edge: metres per metre driven (plus `wheel_floor_m`),
        degrees per degree turned and per metre driven (plus a floor of 0.1 degree).
    max_odom_deviation_m, max_odom_deviation_deg : float
        An RGB-D odometry result that moves further than this from the wheel odometry's motion
        (plus 20 % of that motion) is rejected: the wheels then carry the edge alone.
    loop_radius_m, loop_max_yaw_deg : float
        Frames whose estimated positions lie within this distance and headings within this angle
        are loop-closure candidates.
    loop_min_gap : int
        Fewest frames between the two frames of a loop closure (closer ones are odometry's).
    loop_per_frame : int
        At most this many loop candidates are verified per frame (nearest first).
    loop_voxel_m : float
        Voxel size of the point clouds ICP verifies candidates with (metres).
    loop_min_fitness, loop_max_rmse_m : float
        ICP verification: the share of points with a correspondence within 2 voxels must reach
        `loop_min_fitness` and their RMSE must stay below `loop_max_rmse_m`.
    align_floors : bool
        Turn each floor segment after the first so that its walls run the first one's way
        (`sg_pipeline.poses.manhattan`): buildings are rectilinear, and no sensor joins two floors.
    segment_jump_m : float
        Where the dataset records no floor segments (render.json), consecutive given poses further
        apart than this start a new segment (the robot was carried).
    """

    mode: str = "auto"
    scale: int = 2
    odom_sigma_m: float = 0.01
    odom_sigma_deg: float = 0.3
    wheel_sigma_per_m: float = 0.03
    wheel_sigma_deg_per_deg: float = 0.03
    wheel_sigma_deg_per_m: float = 0.5
    wheel_floor_m: float = 0.005
    max_odom_deviation_m: float = 0.1
    max_odom_deviation_deg: float = 5.0
    loop_radius_m: float = 1.0
    loop_max_yaw_deg: float = 30.0
    loop_min_gap: int = 8
    loop_per_frame: int = 1
    loop_voxel_m: float = 0.05
    loop_min_fitness: float = 0.5
    loop_max_rmse_m: float = 0.03
    align_floors: bool = True
    segment_jump_m: float = 1.5

    def __post_init__(self) -> None:
        if self.mode not in POSE_MODES:
            raise ConfigError(f"poses mode = {self.mode!r}: valid are {', '.join(POSE_MODES)}."
                              f"{did_you_mean(self.mode, POSE_MODES)}")
        for name in ("scale", "loop_min_gap", "loop_per_frame"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"poses {name} = {v!r}: must be a whole number >= 1")
        for name in ("odom_sigma_m", "odom_sigma_deg", "wheel_sigma_per_m", "wheel_sigma_deg_per_deg",
                     "wheel_sigma_deg_per_m", "wheel_floor_m", "max_odom_deviation_m", "max_odom_deviation_deg",
                     "loop_radius_m", "loop_max_yaw_deg", "loop_voxel_m", "loop_max_rmse_m", "segment_jump_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"poses {name} = {v!r}: must be a number > 0")
        if not isinstance(self.align_floors, bool):
            raise ConfigError(f"poses align_floors = {self.align_floors!r}: must be true or false")
        f = self.loop_min_fitness
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0 < f <= 1:
            raise ConfigError(f"poses loop_min_fitness = {f!r}: must be a share in (0, 1]")

    def corrects(self, odometry: bool) -> bool:
        """Whether poses are estimated for a build whose given poses are odometry (`odometry`: it reads
        the noisy variants and the dataset has poses_noisy.txt) or exact."""
        return self.mode == "corrected" or (self.mode == "auto" and odometry)
