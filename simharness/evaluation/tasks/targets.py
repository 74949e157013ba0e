"""The ground truth of a task's targets: footprints, success zones, and whether a target is in view.

An object's footprint is its oriented box projected onto the floor; its success zone is every
point within the success distance of it on its floor that lies in its walled space (its room, the
rooms an open-plan opening joins to it, and the doorways out of them: a point on the far side of a
wall is near the object but no place to find it from), and a room's is its polygon. A target is in
view from a pose when the instance image cast through the camera at that pose (the exact meshes,
`World.ray_instance`) holds at least `min_pixels` pixels of it; only the pixels inside the target's
projected box are cast, as no other pixel can show it.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from scenes.model import Room, Scene, SceneObject
from sensors.camera import Intrinsics
from simharness.sim.geodesic import Zone
from simharness.sim.raycast import InstanceRays
from simharness.sim.robot import RobotConfig, T_world_camera

#: Pixels a projected box may cover before every other pixel is cast first.
_BIG_WINDOW = 400

def footprint(o: SceneObject) -> Polygon:
    """The object's oriented box projected onto the floor (world xy)."""
    T = o.T_world_object
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * np.asarray(o.extents) / 2
    return shapely.convex_hull(shapely.MultiPoint((corners @ T[:3, :3].T + T[:3, 3])[:, :2]))


def floor_of(scene: Scene) -> dict[str, int]:
    """Room id -> floor index."""
    index = {f.id: f.index for f in scene.floors}
    return {r.id: index[r.floor] for r in scene.rooms}


def walled_space(scene: Scene, room: str) -> shapely.Geometry:
    """The room's polygon with those an open-plan opening joins to it, grown by the wall thickness
    (so that it holds the doorways out of it)."""
    joined, todo = {room}, [room]
    while todo:
        r = todo.pop()
        for d in scene.doors:
            if d.kind == "opening" and r in d.rooms:
                for other in d.rooms:
                    if other not in joined:
                        joined.add(other)
                        todo.append(other)
    grow = float(scene.spec.get("wall_thickness", 0.12))
    return shapely.union_all([Polygon(scene.room(r).polygon) for r in sorted(joined)]).buffer(grow, join_style="mitre")


def object_zone(scene: Scene, o: SceneObject, distance: float) -> Zone:
    """Where the robot's centre is within `distance` metres of the object's footprint, in its walled
    space, on its floor."""
    return Zone(floor_of(scene)[o.room],
                shapely.intersection(footprint(o).buffer(distance, quad_segs=16), walled_space(scene, o.room)))


def room_zone(scene: Scene, room: Room) -> Zone:
    """The room's polygon on its floor."""
    return Zone(floor_of(scene)[room.id], Polygon(room.polygon))


class Visibility:
    """Pixels of an object in the camera's instance image at a robot pose (see the module docstring).

    Parameters
    ----------
    scene : Scene
    rays : InstanceRays
        The scene's ray caster.
    intrinsics : Intrinsics
        The camera the image is cast through.
    robot : RobotConfig
        The camera mount.
    min_pixels : int
        Pixels of the target that make it visible.
    """

    def __init__(self, scene: Scene, rays: InstanceRays, intrinsics: Intrinsics, robot: RobotConfig,
                 min_pixels: int) -> None:
        self.rays, self.intrinsics, self.robot, self.min_pixels = rays, intrinsics, robot, int(min_pixels)
        self._elevation = {f.index: f.elevation for f in scene.floors}

    def pixels(self, floor: int, x: float, y: float, yaw: float, o: SceneObject) -> int:
        """Pixels of `o` in the instance image of a robot at (x, y, yaw) on `floor`."""
        T = T_world_camera(x, y, yaw, self._elevation[floor], self.robot)
        window = self._window(T, np.asarray(o.aabb, float))
        if window is None:
            return 0
        u0, v0, u1, v1 = window
        if (u1 - u0) * (v1 - v0) > _BIG_WINDOW:
            # Every other pixel in each direction is a pixel of the full image: enough of them is
            # enough, and none of them is taken for none (a big box that shows only between them
            # shows a sliver narrower than two pixels).
            sub = self.rays.image(T, _strided(self.intrinsics, 2), (u0 // 2, v0 // 2, -(-u1 // 2), -(-v1 // 2)))
            n = int((sub == o.instance_id).sum())
            if n >= self.min_pixels or n == 0:
                return n
        return int((self.rays.image(T, self.intrinsics, window) == o.instance_id).sum())

    def visible(self, floor: int, x: float, y: float, yaw: float, o: SceneObject) -> bool:
        """Whether at least `min_pixels` pixels of `o` are in view."""
        return self.pixels(floor, x, y, yaw, o) >= self.min_pixels

    def _window(self, T: np.ndarray, aabb: np.ndarray) -> tuple[int, int, int, int] | None:
        """The pixel bounds of the box's projection, None when it lies wholly behind the camera."""
        corners = np.array([[aabb[i, 0], aabb[j, 1], aabb[k, 2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        pc = (corners - T[:3, 3]) @ T[:3, :3]
        intr = self.intrinsics
        if (pc[:, 2] <= 1e-3).all():
            return None
        if (pc[:, 2] <= 1e-3).any():
            return 0, 0, intr.width, intr.height  # the box reaches behind the camera: every pixel may show it
        u = intr.fx * pc[:, 0] / pc[:, 2] + intr.cx
        v = intr.fy * pc[:, 1] / pc[:, 2] + intr.cy
        u0, u1 = max(int(math.floor(u.min())), 0), min(int(math.ceil(u.max())) + 1, intr.width)
        v0, v1 = max(int(math.floor(v.min())), 0), min(int(math.ceil(v.max())) + 1, intr.height)
        return None if u1 <= u0 or v1 <= v0 else (u0, v0, u1, v1)


def _strided(intr: Intrinsics, s: int) -> Intrinsics:
    """The camera sampled at every `s`-th pixel from (0, 0): pixel (u, v) of it is (s u, s v) of `intr`."""
    from dataclasses import replace

    return replace(intr, width=-(-intr.width // s), height=-(-intr.height // s), fx=intr.fx / s, fy=intr.fy / s,
                   cx=intr.cx / s, cy=intr.cy / s)
