"""A scene as the renderers want it: world-frame `RenderMesh` records with textures, and its lights.

Structure stays merged per floor, category and material (few draw calls); every object is its own
mesh, carrying its category id and instance id, so label images are exact per pixel. Materials
(`scenes.materials`) reach `sensors` as `Texture` records, since `sensors` knows nothing of
scenes: a structure mesh keyed ``"F0/floor/oak_parquet"`` gets that material's pattern, an object
its own material's (wood grain on a wooden table); plain materials (paint, metal) get none.

Lights vary from room to room and from scene to scene, deterministically (from the scene's seed
and the room's or window's id): each room has a ceiling lamp of its own strength and colour
temperature (warm to neutral white), and each window lets in daylight, cool and bright, as a
lamp just inside the opening.
"""

from __future__ import annotations

import zlib

import numpy as np
from shapely.geometry import Point, Polygon

from scenes.materials import material
from scenes.model import Room, Scene, Window
from sensors.render.base import Light, RenderMesh, Texture
from sensors.render.lighting import color_temperature

#: The random stream of the lights (apart from those of `scenes.generate`, which end at 4).
_LIGHT_STREAM = 10
#: Colour temperatures of ceiling lamps (warm white to neutral white) and of daylight, kelvin.
LAMP_KELVIN = (2700.0, 4200.0)
DAYLIGHT_KELVIN = (5500.0, 7500.0)
#: How far inside the opening (metres from the wall's centre line) a window's daylight hangs.
WINDOW_INSET = 0.45
#: How far a window's daylight reaches (metres): mostly its own room, and a cheaper bake than a lamp's.
DAYLIGHT_REACH = 5.0


def render_meshes(scene: Scene) -> list[RenderMesh]:
    """Every mesh of `scene` in the world frame, with its semantic and instance ids and texture."""
    ids = {c.name: c.id for c in scene.categories}
    out = []
    for name, mesh in scene.structure_meshes.items():
        parts = name.split("/")
        out.append(_mesh(name, mesh.vertices, mesh.faces, mesh.visual.vertex_colors,
                         ids[scene.structure_category(name)], 0, texture(parts[2]) if len(parts) > 2 else None))
    for o in scene.objects:
        m = scene.object_meshes[o.id]
        T = o.T_world_object
        out.append(_mesh(o.id, m.vertices @ T[:3, :3].T + T[:3, 3], m.faces, m.visual.vertex_colors,
                         ids[o.category], o.instance_id, texture(o.material)))
    return out


def texture(material_name: str) -> Texture | None:
    """The `Texture` of a material of `scenes.materials.MATERIALS`, or None for a plain one.

    Raises
    ------
    scenes.errors.UnknownNameError
        For a name that is not a material (with the closest one).
    """
    m = material(material_name)
    if m.pattern == "plain":
        return None
    return Texture(m.name, m.pattern, m.rgb, m.scale, m.contrast)


def room_lights(scene: Scene, below_ceiling: float = 0.25) -> list[Light]:
    """The lights of `scene`: one lamp per room, centred just below its ceiling, then daylight
    just inside each window.

    A lamp's strength grows with its room's area and is varied by a factor in [0.75, 1.3]; its
    colour temperature is drawn from `LAMP_KELVIN`. Daylight has one strength and temperature
    per scene (overcast to bright, `DAYLIGHT_KELVIN`), scaled per window by its opening's area.
    Everything is drawn from ``default_rng([seed, 10, crc32(id)])``: the same scene gives the same
    lights, and a room's lamp does not change when another room does.
    """
    floors = {f.id: f for f in scene.floors}
    out = []
    for r in scene.rooms:
        x0, y0, x1, y1 = r.bounds
        f = floors[r.floor]
        rng = _rng(scene, r.id)
        strength = float(np.clip(r.area / 12.0, 0.6, 2.0)) * float(rng.uniform(0.75, 1.3))
        out.append(Light(((x0 + x1) / 2, (y0 + y1) / 2, f.elevation + f.height - below_ceiling), strength,
                         color_temperature(float(rng.uniform(*LAMP_KELVIN)))))
    sky = _rng(scene, "daylight")
    daylight, tint = float(sky.uniform(0.7, 1.5)), color_temperature(float(sky.uniform(*DAYLIGHT_KELVIN)))
    rooms = {r.id: r for r in scene.rooms}
    for w in scene.windows:
        area = float(np.clip(w.width * w.height / 1.5, 0.5, 1.5))
        out.append(Light(_inside(w, rooms[w.room]), daylight * area, tint, DAYLIGHT_REACH))
    return out


def _inside(window: Window, room: Room) -> tuple[float, float, float]:
    """The point `WINDOW_INSET` in front of `window`'s centre, on its room's side of the wall."""
    c = np.asarray(window.center, np.float64)
    normal = np.array([0.0, 1.0, 0.0]) if window.axis == "x" else np.array([1.0, 0.0, 0.0])
    polygon = Polygon(room.polygon)
    side = 1.0 if polygon.contains(Point(*(c + WINDOW_INSET * normal)[:2])) else -1.0
    if not polygon.contains(Point(*(c + side * WINDOW_INSET * normal)[:2])):
        # A room thinner than the inset: face its centre instead.
        centre = np.asarray(polygon.centroid.coords[0])
        side = 1.0 if (centre - c[:2]) @ normal[:2] >= 0 else -1.0
    p = c + side * WINDOW_INSET * normal
    return float(p[0]), float(p[1]), float(p[2])


def _rng(scene: Scene, key: str) -> np.random.Generator:
    return np.random.default_rng([scene.seed, _LIGHT_STREAM, zlib.crc32(key.encode())])


def _mesh(name, vertices, faces, colors, semantic, instance, tex: Texture | None) -> RenderMesh:
    return RenderMesh(name, np.ascontiguousarray(vertices, np.float64), np.ascontiguousarray(faces, np.int64),
                      np.ascontiguousarray(colors, np.uint8), int(semantic), int(instance), tex)
