"""A scene as the renderers want it: world-frame `RenderMesh` records and ceiling lamps.

Structure stays merged per floor and category (few draw calls); every object is its own mesh,
carrying its category id and instance id, so label images are exact per pixel.
"""

from __future__ import annotations

import numpy as np

from scenes.model import Scene
from sensors.render.base import Light, RenderMesh


def render_meshes(scene: Scene) -> list[RenderMesh]:
    """Every mesh of `scene` in the world frame, with its semantic and instance ids."""
    ids = {c.name: c.id for c in scene.categories}
    out = []
    for name, mesh in scene.structure_meshes.items():
        out.append(_mesh(name, mesh.vertices, mesh.faces, mesh.visual.vertex_colors, ids[scene.structure_category(name)],
                         0))
    for o in scene.objects:
        m = scene.object_meshes[o.id]
        T = o.T_world_object
        out.append(_mesh(o.id, m.vertices @ T[:3, :3].T + T[:3, 3], m.faces, m.visual.vertex_colors,
                         ids[o.category], o.instance_id))
    return out


def room_lights(scene: Scene, below_ceiling: float = 0.25) -> list[Light]:
    """One lamp per room, centred just below its ceiling; big rooms get a brighter one."""
    floors = {f.id: f for f in scene.floors}
    out = []
    for r in scene.rooms:
        x0, y0, x1, y1 = r.bounds
        f = floors[r.floor]
        out.append(Light(((x0 + x1) / 2, (y0 + y1) / 2, f.elevation + f.height - below_ceiling),
                         float(np.clip(r.area / 12.0, 0.6, 2.0))))
    return out


def _mesh(name, vertices, faces, colors, semantic, instance) -> RenderMesh:
    return RenderMesh(name, np.ascontiguousarray(vertices, np.float64), np.ascontiguousarray(faces, np.int64),
                      np.ascontiguousarray(colors, np.uint8), int(semantic), int(instance))
