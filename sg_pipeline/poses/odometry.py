"""Frame-to-frame RGB-D odometry (Open3D, hybrid photometric and geometric term), checked against
and fused with the wheel odometry of the given poses.

A frame is kept small: its images shrunk by `PosesConfig.scale` for odometry, and a voxel-downsampled
point cloud with normals for loop-closure verification.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import open3d as o3d

from sg_pipeline.poses.config import PosesConfig
from sg_pipeline.poses.planar import information, motion

#: Pixel stride of the shrunk depth a frame's point cloud is made from. Every pixel: with every
#: second one, ICP verified 35 instead of 58 of the 94 loop candidates of the seed-1 realistic tour,
#: and its first floor's ATE grew from 0.018 to 0.058 m.
_CLOUD_STRIDE = 1
#: Gauss-Newton iterations per pyramid level, coarse to fine: the wheels' seed is close, and more
#: iterations did not make the steps of the seed-1 realistic tour more accurate.
_ITERATIONS = (10, 5, 3)
#: Pixels whose depths differ by more than this (m) after warping are no correspondence.
_DEPTH_DIFF_MAX = 0.07
#: Depth beyond this (m) is left out of odometry: ToF noise grows with range.
_ODOMETRY_DEPTH_MAX = 6.0
#: An RGB-D result may stray from the wheels by the config's limits plus this share of the motion.
_DEVIATION_SHARE = 0.2
#: Floor of a wheel edge's heading standard deviation (degrees), so a standstill is no certainty.
_WHEEL_FLOOR_DEG = 0.1
#: Rec. 601 luma weights, scaled so that 0-255 colours give 0-1 intensity.
_LUMA = np.array([0.299, 0.587, 0.114], np.float32) / 255.0


class FrameData:
    """What pose estimation keeps of one frame.

    Attributes
    ----------
    rgbd : open3d.geometry.RGBDImage
        Intensity (0-1 float) and depth (metres, float32) shrunk by the config's scale.
    cloud : open3d.geometry.PointCloud
        Camera-frame points (metres) downsampled to `voxel` metres, with normals; made on first use
        (only loop candidates and the wall direction need one).
    """

    def __init__(self, rgbd: o3d.geometry.RGBDImage, pinhole: o3d.camera.PinholeCameraIntrinsic | None = None,
                 voxel: float = 0.05, depth_max: float = 10.0) -> None:
        self.rgbd, self._pinhole, self._voxel, self._depth_max = rgbd, pinhole, voxel, depth_max

    @cached_property
    def cloud(self) -> o3d.geometry.PointCloud:
        cloud = o3d.geometry.PointCloud.create_from_depth_image(self.rgbd.depth, self._pinhole, depth_scale=1.0,
                                                                depth_trunc=self._depth_max, stride=_CLOUD_STRIDE)
        cloud = cloud.voxel_down_sample(self._voxel)
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * self._voxel, max_nn=30))
        return cloud


@dataclass(frozen=True)
class OdometryEdge:
    """The motion between consecutive frames s and t = s + 1.

    Attributes
    ----------
    wheel : (4, 4) float64
        `T_t_s` (frame s to frame t) of the given poses.
    visual : (4, 4) float64 or None
        `T_t_s` of RGB-D odometry; None where it failed or strayed from the wheels.
    wheel_info : (6, 6) float64
        Information matrix of the wheel edge (Open3D order: rotation, translation).
    """

    wheel: np.ndarray
    visual: np.ndarray | None
    wheel_info: np.ndarray


class Odometry:
    """RGB-D odometry at the shrunk size of a camera.

    Parameters
    ----------
    intrinsics : sensors.camera.Intrinsics
        The full-size camera.
    config : PosesConfig
    """

    def __init__(self, intrinsics, config: PosesConfig) -> None:
        self.config = config
        s = config.scale
        self.size = (intrinsics.width // s, intrinsics.height // s)
        self.pinhole = o3d.camera.PinholeCameraIntrinsic(self.size[0], self.size[1], intrinsics.fx / s,
                                                         intrinsics.fy / s, intrinsics.cx / s, intrinsics.cy / s)
        self.depth_max = float(intrinsics.depth_max)
        self.option = o3d.pipelines.odometry.OdometryOption(
            o3d.utility.IntVector(list(_ITERATIONS)), _DEPTH_DIFF_MAX, float(intrinsics.depth_min),
            min(self.depth_max, _ODOMETRY_DEPTH_MAX))
        self.jacobian = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()

    def frame_data(self, rgb: np.ndarray, depth: np.ndarray) -> FrameData:
        """`FrameData` of (H, W, 3) uint8 colour and (H, W) float32 depth (metres, 0 = invalid)."""
        s = self.config.scale
        h, w = self.size[1] * s, self.size[0] * s
        # Both subsampled, never averaged: no value mixes two surfaces at an edge (and it is cheap).
        gray = np.ascontiguousarray(rgb[:h:s, :w:s] @ _LUMA, dtype=np.float32)
        small = np.ascontiguousarray(depth[:h:s, :w:s], dtype=np.float32)
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(gray), o3d.geometry.Image(small), depth_scale=1.0, depth_trunc=self.depth_max,
            convert_rgb_to_intensity=False)
        return FrameData(rgbd, self.pinhole, self.config.loop_voxel_m, self.depth_max)

    def edge(self, source: FrameData, target: FrameData, given_s: np.ndarray, given_t: np.ndarray) -> OdometryEdge:
        """The odometry edge from frame s to frame t, seeded with the wheels' motion (the given poses)."""
        c = self.config
        wheel = np.linalg.inv(given_t) @ given_s
        dist, turn = motion(np.eye(4), wheel)
        wheel_info = information(c.wheel_floor_m + c.wheel_sigma_per_m * dist,
                                 _WHEEL_FLOOR_DEG + c.wheel_sigma_deg_per_deg * turn + c.wheel_sigma_deg_per_m * dist)
        ok, T, _ = o3d.pipelines.odometry.compute_rgbd_odometry(source.rgbd, target.rgbd, self.pinhole, wheel,
                                                                self.jacobian, self.option)
        visual = None
        if ok:
            dev_m, dev_deg = motion(wheel, np.asarray(T))
            if dev_m <= c.max_odom_deviation_m + _DEVIATION_SHARE * dist \
                    and dev_deg <= c.max_odom_deviation_deg + _DEVIATION_SHARE * turn:
                visual = np.asarray(T).copy()
        return OdometryEdge(wheel, visual, wheel_info)
