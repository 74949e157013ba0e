"""Exact 3D verification of a scene: mesh-mesh intersection through FCL (python-fcl via trimesh).

Placement reasons in 2D footprints; this module checks the result on the real triangles, so a
chair that pokes through a wall or a cup sunk into a table is found, not assumed away.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
import scipy.sparse
import shapely
import trimesh
from scipy.sparse.csgraph import connected_components

from scenes.model import Scene

DOORWAY_REACH = 0.3  # a doorway extends this far into each room beyond the wall faces


@dataclass(frozen=True)
class Problem:
    """A verification failure: what, and between which named things."""

    kind: str  # "collision" | "doorway" | "outside_room" | "support"
    a: str
    b: str
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.kind}: {self.a} / {self.b}{': ' + self.detail if self.detail else ''}"


def collisions(scene: Scene, manager: trimesh.collision.CollisionManager | None = None) -> list[Problem]:
    """Pairs of objects, or an object and the structure, whose meshes intersect. `manager`: one that
    holds the scene's objects already (`_objects`; the structure is added to it)."""
    manager = manager or _objects(scene)
    for name, mesh in scene.structure_meshes.items():
        manager.add_object(name, mesh)
    hit, pairs = manager.in_collision_internal(return_names=True)
    structure = set(scene.structure_meshes)
    out = [Problem("collision", *sorted(p)) for p in pairs if not (p[0] in structure and p[1] in structure)]
    return sorted(out, key=lambda p: (p.a, p.b))


class _Manager(trimesh.collision.CollisionManager):
    """trimesh's collision manager, with the FCL geometry of each mesh made faster (`fcl_geometry`)."""

    def _get_fcl_obj(self, mesh: trimesh.Trimesh) -> fcl.CollisionGeometry:
        return fcl_geometry(mesh)


def fcl_geometry(mesh: trimesh.Trimesh) -> fcl.CollisionGeometry:
    """The FCL geometry trimesh's `CollisionManager` makes of `mesh`, the same one, made faster.

    trimesh makes a convex mesh an `fcl.Convex` and any other a BVH. Its convexity test first asks
    for a watertight mesh of one body, both through cached edge graphs that cost more than the BVH;
    a mesh of several bodies is no convex whatever the rest says, and most meshes here have several
    (an object's parts share no vertices), so the body count, counted as trimesh counts it (vertices
    joined by face edges, an unused vertex a body of its own), decides them without the graphs. A
    mesh of one body is left to trimesh's own test. The BVH takes plain arrays: fcl reads them row
    by row, and a row of trimesh's tracked arrays costs a Python call of its own.
    """
    if _bodies(mesh) == 1 and mesh.is_convex:
        return trimesh.collision.mesh_to_convex(mesh)
    bvh = fcl.BVHModel()
    bvh.beginModel(num_tris_=len(mesh.faces), num_vertices_=len(mesh.vertices))
    bvh.addSubModel(verts=mesh.vertices.view(np.ndarray), triangles=mesh.faces.view(np.ndarray))
    bvh.endModel()
    return bvh


def _bodies(mesh: trimesh.Trimesh) -> int:
    """The connected groups of vertices of `mesh`, as `Trimesh.body_count` counts them."""
    faces = mesh.faces.view(np.ndarray)
    edges = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = len(mesh.vertices)
    graph = scipy.sparse.coo_matrix((np.ones(len(edges), bool), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return int(connected_components(graph, directed=False, return_labels=False))


def _objects(scene: Scene) -> trimesh.collision.CollisionManager:
    """A collision manager of the scene's objects, placed (building each one's BVH is most of the cost)."""
    manager = _Manager()
    for o in scene.objects:
        manager.add_object(o.id, scene.object_meshes[o.id], transform=o.T_world_object)
    return manager


def doorway_boxes(scene: Scene, wall_thickness: float) -> dict[str, trimesh.Trimesh]:
    """The free volume of every door opening, as a box mesh keyed by door id."""
    out = {}
    for d in scene.doors:
        half_along = d.width / 2
        half_across = wall_thickness / 2 + DOORWAY_REACH
        ext = [2 * half_along, 2 * half_across] if d.axis == "x" else [2 * half_across, 2 * half_along]
        b = trimesh.creation.box(extents=[*ext, d.height - 0.02])
        b.apply_translation(d.center)
        out[d.id] = b
    return out


def doorway_blockers(scene: Scene, wall_thickness: float,
                     manager: trimesh.collision.CollisionManager | None = None) -> list[Problem]:
    """Objects whose meshes reach into a door opening. `manager`: one of the scene's objects only
    (`_objects`)."""
    manager = manager or _objects(scene)
    out = []
    for door_id, b in doorway_boxes(scene, wall_thickness).items():
        hit, names = manager.in_collision_single(b, return_names=True)
        out += [Problem("doorway", n, door_id) for n in sorted(names)]
    return out


def containment(scene: Scene, tol: float = 1e-6) -> list[Problem]:
    """Objects whose outline (the convex hull of their mesh from above) leaves their room's polygon,
    or that do not rest on their support."""
    out = []
    by_id = {o.id: o for o in scene.objects}
    floors = {f.id: f for f in scene.floors}
    areas = {r.id: shapely.Polygon(r.polygon).buffer(tol, join_style="mitre") for r in scene.rooms}
    walls = {f: np.array([w.aabb for w in scene.walls if w.floor == f], float).reshape(-1, 2, 3) for f in floors}
    supports: dict[str, trimesh.Trimesh] = {}  # each support's world mesh, made (and its ray index built) once
    for o in scene.objects:
        room = scene.room(o.room)
        lo, hi = o.aabb
        # The mesh's outline seen from above, exactly: an L-shaped room's bounding box is no test.
        v = scene.object_meshes[o.id].vertices @ o.T_world_object[:3, :3].T + o.T_world_object[:3, 3]
        hull = shapely.MultiPoint(v[:, :2]).convex_hull
        if not areas[o.room].covers(hull):
            outside = hull.difference(areas[o.room]).area
            out.append(Problem("outside_room", o.id, o.room, f"{outside:.4f} m^2 of its outline (aabb "
                               f"{np.round(o.aabb, 3).tolist()}) lies outside the room's polygon"))
        bottom = lo[2]
        if o.support == "floor":
            want = floors[room.floor].elevation
            if not 0.0 <= bottom - want <= 0.005:
                out.append(Problem("support", o.id, "floor", f"bottom {bottom:.4f} vs floor {want:.4f}"))
        elif o.support == "wall":
            gap = _wall_gap(o.aabb, walls[room.floor])
            if gap > 0.02:
                out.append(Problem("support", o.id, "wall", f"{gap:.3f} m from the nearest wall"))
        else:
            # A ray straight down from the middle of the object's base must meet its support at once.
            s = by_id[o.support]
            origin = np.array([[*o.T_world_object[:2, 3], bottom + 5e-4]])
            if s.id not in supports:
                supports[s.id] = scene.world_mesh(s.id)
            hits, _, _ = supports[s.id].ray.intersects_location(origin, np.array([[0.0, 0.0, -1.0]]))
            drop = origin[0, 2] - hits[:, 2].max() if len(hits) else np.inf
            if not drop <= 0.003:
                out.append(Problem("support", o.id, s.id, f"base is {drop:.4f} m above the support surface"))
    return out


def _wall_gap(box, walls) -> float:
    """The distance from an axis-aligned box [[min], [max]] to the nearest of `walls` (n, 2, 3), 0 where
    they touch or overlap; the minimum of `numpy.linalg.norm` of each gap vector, to the bit: the
    vectorised norms (which may round otherwise) only pick the few walls that can be nearest."""
    box = np.asarray(box, float)
    d = np.maximum(0.0, np.maximum(box[0] - walls[:, 1], walls[:, 0] - box[1]))
    rough = np.sqrt((d * d).sum(axis=1))
    near = np.flatnonzero(rough <= rough.min() * (1.0 + 1e-9))
    return min(float(np.linalg.norm(d[i])) for i in near)


def verify(scene: Scene, wall_thickness: float) -> list[Problem]:
    """Every verification at once; an empty list means the scene is sound."""
    # The objects' BVHs are built once: the doorways are checked against the objects alone, then the
    # structure joins them for the collision check.
    manager = _objects(scene)
    doorways = doorway_blockers(scene, wall_thickness, manager)
    return collisions(scene, manager) + doorways + containment(scene)
