"""Instance images by ray casting the scene's exact render meshes (Open3D's Embree ray caster).

What the camera at a pose sees of each object, as a renderer's instance image would show it, for
the checks that need it far more often than a render could be afforded (is a target in view from
this stop?): a ray per pixel centre, the instance id of the first mesh it meets. Embree casts a
ray in a fraction of a microsecond, some fifty times faster than pybullet's ray test over the
same meshes (`World.ray_depth`).
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from scenes.model import Scene
from sensors.camera import Intrinsics
from simharness.errors import UsageError
from simharness.sim.scene_render import render_meshes


class InstanceRays:
    """The render meshes of `scene` in one ray-casting scene, each tagged with its instance id."""

    def __init__(self, scene: Scene) -> None:
        self._scene = o3d.t.geometry.RaycastingScene()
        instance = []
        for m in render_meshes(scene):
            gid = self._scene.add_triangles(o3d.core.Tensor(np.asarray(m.vertices, np.float32)),
                                            o3d.core.Tensor(np.asarray(m.faces, np.uint32)))
            instance.append((gid, m.instance))
        lut = np.zeros(max((g for g, _ in instance), default=0) + 1, np.uint16)
        for gid, inst in instance:
            lut[gid] = inst
        self._lut = lut

    def image(self, T_world_camera: np.ndarray, intrinsics: Intrinsics,
              window: tuple[int, int, int, int] | None = None, *, zfar: float = 30.0) -> np.ndarray:
        """The instance image of a camera at `T_world_camera`.

        Parameters
        ----------
        T_world_camera : (4, 4) float
            Camera pose, OpenCV axes (x right, y down, z forward).
        intrinsics : Intrinsics
        window : (u0, v0, u1, v1) or None
            Cast only the pixels u0 <= u < u1, v0 <= v < v1 (the others read 0); None: all.
        zfar : float
            Far plane (m): beyond it nothing is seen.

        Returns
        -------
        (H, W) uint16
            The instance id (scene.json ``objects[].instance_id``) of the first surface each pixel's
            ray meets; 0 for structure, nothing, or outside the window.
        """
        T = np.asarray(T_world_camera, float)
        if T.shape != (4, 4):
            raise UsageError(f"instance image T_world_camera has shape {T.shape}; expected (4, 4)")
        u0, v0, u1, v1 = window or (0, 0, intrinsics.width, intrinsics.height)
        u0, v0 = max(int(u0), 0), max(int(v0), 0)
        u1, v1 = min(int(u1), intrinsics.width), min(int(v1), intrinsics.height)
        out = np.zeros((intrinsics.height, intrinsics.width), np.uint16)
        if u1 <= u0 or v1 <= v0:
            return out
        v, u = np.mgrid[v0:v1, u0:u1]
        d = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
                      np.ones(u.shape)], axis=-1).reshape(-1, 3) @ T[:3, :3].T
        rays = np.hstack([np.broadcast_to(T[:3, 3], d.shape), d]).astype(np.float32)
        hit = self._scene.cast_rays(o3d.core.Tensor(rays))
        gid = hit["geometry_ids"].numpy()
        seen = hit["t_hit"].numpy() <= zfar  # t counts along the direction of unit camera z: depth
        ids = self._lut[np.where(gid < len(self._lut), gid, 0)]
        out[v0:v1, u0:u1] = np.where(seen, ids, 0).reshape(u.shape)
        return out
