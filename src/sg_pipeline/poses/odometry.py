"""Frame-to-frame RGB-D odometry (Open3D, hybrid photometric and geometric term), checked against
and fused with the wheel odometry of the given poses.

A frame is kept small: its images shrunk by `PosesConfig.scale` for odometry, and a voxel-downsampled
point cloud with normals for loop-closure verification.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from sg_pipeline.poses.config import PosesConfig
from sg_pipeline.poses.planar import information, motion


@dataclass
class FrameData:
    """What pose estimation keeps of one frame.

    Attributes
    ----------
    rgbd : open3d.geometry.RGBDImage
        Intensity (0-1 float) and depth (metres, float32) shrunk by the config's scale.
    cloud : open3d.geometry.PointCloud
        Camera-frame points (metres) downsampled to `loop_voxel_m`, with normals.
    """

    rgbd: o3d.geometry.RGBDImage
    cloud: o3d.geometry.PointCloud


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
        self.option = o3d.pipelines.odometry.OdometryOption(o3d.utility.IntVector([20, 10, 5]), 0.07,
                                                            float(intrinsics.depth_min), min(self.depth_max, 6.0))
        self.jacobian = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()

    def frame_data(self, rgb: np.ndarray, depth: np.ndarray) -> FrameData:
        """`FrameData` of (H, W, 3) uint8 colour and (H, W) float32 depth (metres, 0 = invalid)."""
        s = self.config.scale
        h, w = self.size[1] * s, self.size[0] * s
        # Block means of intensity; depth by subsampling, so no value mixes two surfaces at an edge.
        gray = rgb[:h, :w].astype(np.float32).mean(axis=2) / 255.0
        gray = gray.reshape(self.size[1], s, self.size[0], s).mean(axis=(1, 3))
        small = np.ascontiguousarray(depth[:h:s, :w:s], dtype=np.float32)
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(gray, dtype=np.float32)), o3d.geometry.Image(small),
            depth_scale=1.0, depth_trunc=self.depth_max, convert_rgb_to_intensity=False)
        cloud = o3d.geometry.PointCloud.create_from_depth_image(o3d.geometry.Image(small), self.pinhole,
                                                                depth_scale=1.0, depth_trunc=self.depth_max)
        cloud = cloud.voxel_down_sample(self.config.loop_voxel_m)
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * self.config.loop_voxel_m, max_nn=30))
        return FrameData(rgbd, cloud)

    def edge(self, source: FrameData, target: FrameData, given_s: np.ndarray, given_t: np.ndarray) -> OdometryEdge:
        """The odometry edge from frame s to frame t, seeded with the wheels' motion (the given poses)."""
        c = self.config
        wheel = np.linalg.inv(given_t) @ given_s
        dist, turn = motion(np.eye(4), wheel)
        wheel_info = information(c.wheel_floor_m + c.wheel_sigma_per_m * dist,
                                 0.1 + c.wheel_sigma_deg_per_deg * turn + c.wheel_sigma_deg_per_m * dist)
        ok, T, _ = o3d.pipelines.odometry.compute_rgbd_odometry(source.rgbd, target.rgbd, self.pinhole, wheel,
                                                                self.jacobian, self.option)
        visual = None
        if ok:
            dev_m, dev_deg = motion(wheel, np.asarray(T))
            if dev_m <= c.max_odom_deviation_m + 0.2 * dist and dev_deg <= c.max_odom_deviation_deg + 0.2 * turn:
                visual = np.asarray(T).copy()
        return OdometryEdge(wheel, visual, wheel_info)
