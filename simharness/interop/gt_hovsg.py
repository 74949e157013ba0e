"""Ground truth for HOV-SG's evaluator: ``scene_info.json`` and ``objects/<id>.ply`` beside it.

HOV-SG's `HM3DSemanticEvaluator.load_gt_graph_from_json` reads

- ``levels``: ``{id, lower, upper, regions, objects}`` (heights bounding the floor, the ids on it);
- ``regions``: ``{id, floor_id, category, voted_category, min_height, max_height, mean_height,
  bev_region_points, objects}``: the room's top-down points, compared with predicted rooms after
  a 5 cm voxel down-sampling;
- ``objects``: ``{id, region_id, floor_id, category, hex, aabb_center, aabb_dims, obb_center,
  obb_dims, obb_rotation, obb_local_to_world, obb_world_to_local, obb_volume,
  obb_half_extents}``, and each object's points from ``objects/<id>.ply``;

and keys rooms and objects by their integer ids. HOV-SG works in Habitat's frame (y up), so every
coordinate here is Habitat's: ``(x, y, z)_habitat = (x, z, -y)_ours``; heights are our z.
Floors and regions are numbered by their order in scene.json, objects by their instance id.
``obb_rotation`` is the quaternion (x, y, z, w) of ``obb_local_to_world``. ``bev_region_points``
lie on a grid of `BEV_STEP` (each rectangle of the room's polygon sampled at cell centres, the
spacing fitted to the rectangle so that their count times ``BEV_STEP ** 2`` is closest to its
area), at the floor's height.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import trimesh

from scenes.io import atomic_write
from scenes.model import Scene
from sensors.tum import matrix_to_quaternion
from simharness.interop.room_boxes import rectangles

#: Nominal spacing (m) of the top-down region points.
BEV_STEP = 0.02
#: Surface points per square metre of the object point clouds (at least 200, at most 20000 each).
OBJECT_POINTS_PER_M2 = 4000.0

#: Our world (z up) -> Habitat's (y up).
HABITAT_FROM_OURS = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def to_habitat(points: np.ndarray) -> np.ndarray:
    """(N, 3) points of our world in Habitat's frame."""
    return np.asarray(points, np.float64).reshape(-1, 3) @ HABITAT_FROM_OURS.T


def bev_points(polygon, height: float, what: str) -> np.ndarray:
    """(N, 3) Habitat points on the `BEV_STEP` grid of a rectilinear polygon, at `height` (our z)."""
    chunks = []
    for x0, y0, x1, y1 in rectangles(polygon, what):
        w, h = x1 - x0, y1 - y0
        # The grid counts closest to the area (spacing within a cell of BEV_STEP): count * BEV_STEP**2
        # then measures the room, as HOV-SG's voxel counts of these points do.
        nx, ny = min(((a, b) for a in {max(1, math.floor(w / BEV_STEP)), math.ceil(w / BEV_STEP)}
                      for b in {max(1, math.floor(h / BEV_STEP)), math.ceil(h / BEV_STEP)}),
                     key=lambda ab: (abs(ab[0] * ab[1] * BEV_STEP ** 2 - w * h), ab))
        xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        chunks.append(np.stack([X.ravel(), Y.ravel(), np.full(X.size, height)], -1))
    return to_habitat(np.concatenate(chunks)) if chunks else np.zeros((0, 3))


def _round(x) -> list:
    return np.round(np.asarray(x, np.float64), 6).tolist()


def _object_record(scene: Scene, obj, region: int, floor: int) -> tuple[dict, np.ndarray]:
    mesh = scene.world_mesh(obj.id)
    T = np.asarray(obj.T_world_object, np.float64)
    local = trimesh.transform_points(mesh.vertices, np.linalg.inv(T))
    lo, hi = local.min(axis=0), local.max(axis=0)
    C = np.eye(4)
    C[:3, :3] = HABITAT_FROM_OURS
    box = np.eye(4)
    box[:3, 3] = (lo + hi) / 2
    local_to_world = C @ T @ box
    dims = hi - lo
    world = to_habitat(mesh.vertices)
    wlo, whi = world.min(axis=0), world.max(axis=0)
    n = int(np.clip(mesh.area * OBJECT_POINTS_PER_M2, 200, 20000))
    points, _ = trimesh.sample.sample_surface(mesh, n, seed=obj.instance_id)
    r, g, b = obj.rgb
    return {"id": obj.instance_id, "region_id": region, "floor_id": floor, "category": obj.category,
            "hex": f"{r:02x}{g:02x}{b:02x}",
            "aabb_center": _round((wlo + whi) / 2), "aabb_dims": _round(whi - wlo),
            "obb_center": _round(local_to_world[:3, 3]), "obb_dims": _round(dims),
            "obb_rotation": _round(matrix_to_quaternion(local_to_world[:3, :3])),
            "obb_local_to_world": _round(local_to_world), "obb_world_to_local": _round(np.linalg.inv(local_to_world)),
            "obb_volume": round(float(np.prod(dims)), 9), "obb_half_extents": _round(dims / 2),
            "simharness_id": obj.id}, to_habitat(points)


def write_hovsg(scene: Scene, path: str | os.PathLike) -> Path:
    """Write scene_info.json at `path` and objects/<id>.ply beside it; returns the objects folder."""
    path = Path(path)
    floor_index = {f.id: i for i, f in enumerate(scene.floors)}
    room_index = {r.id: i for i, r in enumerate(scene.rooms)}
    levels = [{"id": i, "lower": f.elevation, "upper": f.elevation + f.height,
               "regions": [room_index[r.id] for r in scene.rooms if r.floor == f.id],
               "objects": [o.instance_id for o in scene.objects if scene.room(o.room).floor == f.id]}
              for i, f in enumerate(scene.floors)]
    floors = {f.id: f for f in scene.floors}
    regions = []
    for r in scene.rooms:
        f = floors[r.floor]
        regions.append({"id": room_index[r.id], "floor_id": floor_index[r.floor], "category": r.label,
                        "voted_category": r.label, "min_height": f.elevation, "max_height": f.elevation + f.height,
                        "mean_height": f.elevation + f.height / 2,
                        "bev_region_points": _round(bev_points(r.polygon, f.elevation, f"room {r.id}'s polygon")),
                        "objects": [o.instance_id for o in scene.objects if o.room == r.id],
                        "simharness_id": r.id})
    objects = []
    folder = path.parent / "objects"
    folder.mkdir(parents=True, exist_ok=True)
    for o in scene.objects:
        record, points = _object_record(scene, o, room_index[o.room], floor_index[scene.room(o.room).floor])
        objects.append(record)
        atomic_write(folder / f"{o.instance_id}.ply", trimesh.PointCloud(points).export(file_type="ply"))
    doc = {"scene": f"simharness-seed-{scene.seed}", "frame": "habitat (y up): (x, z, -y) of simharness",
           "levels": levels, "regions": regions, "objects": objects}
    atomic_write(path, (json.dumps(doc) + "\n").encode())
    return folder
