"""The ground-truth scene: typed records that mirror scene.json one to one.

All coordinates are in the world frame (right-handed, z up, metres). Ids say what they name:
``B0`` building, ``F0`` floor, ``R3`` room, ``D2`` door, ``W4`` window, ``S0`` stair flight, ``O17``
object (whose ``instance_id`` is 17, the value its pixels carry in instance images).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from scenes.catalog import Category


@dataclass(frozen=True)
class Building:
    id: str
    label: str


@dataclass(frozen=True)
class Floor:
    """A storey. `elevation` is the height of its floor surface, `height` floor to ceiling (m)."""

    id: str
    index: int
    elevation: float
    height: float


@dataclass(frozen=True)
class Room:
    """A room of one floor.

    Attributes
    ----------
    polygon : tuple of (x, y)
        Counter-clockwise outline of the free interior, metres, world: any simple rectilinear
        polygon (an L-shaped living/dining area). Walled sides lie on the wall faces; an open-plan
        side (a door of kind ``"opening"`` with no wall) lies on the boundary line itself.
    label : str
        Its main type (a Stanford 3DSG scene category).
    labels : tuple of str
        Every function it serves: ``(label,)``, or two types for a multi-functional room.
    floor_material, wall_material : str
        Names of `scenes.materials.MATERIALS`: its floor finish and the paint (or tiles) of its
        side of its walls.
    """

    id: str
    floor: str
    label: str
    labels: tuple[str, ...]
    polygon: tuple[tuple[float, float], ...]
    multifunctional: bool
    description: str
    floor_material: str = "oak_parquet"
    wall_material: str = "white_paint"

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the polygon."""
        p = np.asarray(self.polygon)
        return (float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()), float(p[:, 1].max()))

    @property
    def area(self) -> float:
        p = np.asarray(self.polygon)
        x, y = p[:, 0], p[:, 1]
        return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass(frozen=True)
class Door:
    """An opening between two rooms of a floor, or from outside into a room.

    Attributes
    ----------
    rooms : (str, str)
        The two room ids; for an entrance ``(room id, "outside")``.
    center : (x, y, z)
        Centre of the opening at its mid height, metres, world.
    width : float
        Clear width of the opening (m); for an open-plan ``"opening"``, the whole gap.
    axis : str
        ``"x"`` when the wall runs along x (the door is crossed along y), else ``"y"``.
    kind : str
        ``"door"`` (a framed door with an open leaf), ``"opening"`` (open plan: a wide gap or no
        wall at all, a virtual boundary between the two rooms) or ``"entrance"`` (the front door
        from outside, closed).
    """

    id: str
    rooms: tuple[str, str]
    center: tuple[float, float, float]
    width: float
    height: float
    axis: str
    floor: str
    kind: str = "door"


@dataclass(frozen=True)
class Window:
    """A window in an exterior wall of a room: an opening with a frame; its glass is not modelled.

    Attributes
    ----------
    center : (x, y, z)
        Centre of the opening, metres, world (z at its mid height).
    width, height : float
        Clear size of the opening (m).
    sill : float
        Height of the opening's bottom above the room's floor (m).
    axis : str
        ``"x"`` when the wall runs along x, else ``"y"``.
    """

    id: str
    room: str
    floor: str
    center: tuple[float, float, float]
    width: float
    height: float
    sill: float
    axis: str


@dataclass(frozen=True)
class Stair:
    """A flight of steps from a staircase room to the staircase room of the floor above."""

    id: str
    rooms: tuple[str, str]  # (lower room, upper room)
    aabb: tuple[tuple[float, float, float], tuple[float, float, float]]  # the flight of steps
    opening: tuple[tuple[float, float], tuple[float, float]]  # the stairwell in the upper floor, [[x, y] min, max]


@dataclass(frozen=True)
class Wall:
    """An axis-aligned wall box (a piece between openings, or a lintel above a door)."""

    floor: str
    aabb: tuple[tuple[float, float, float], tuple[float, float, float]]


@dataclass(frozen=True)
class SceneObject:
    """One object instance.

    Attributes
    ----------
    T_world_object : (4, 4) float64
        Pose of the object frame (origin at its bounding-box centre, front +y, z up) in the world.
    extents : (3,) float64
        Full side lengths of its bounding box in the object frame (m).
    aabb : (2, 3) float64
        World-frame axis-aligned bounds of its mesh, [[min], [max]].
    support : str
        ``"floor"``, ``"wall"`` or the id of the object it stands on or in.
    relation : str or None
        ``"on"`` or ``"in"`` when `support` is an object, else None.
    color : str
        Name of its main colour (`scenes.catalog.COLORS`); `rgb` is its value.
    placement : str
        How it was placed: ``"wall"``, ``"free"``, ``"on"`` or ``"wall_mounted"``.
    material : str
        What it is made of (`scenes.materials.object_material`): ``"wood"``, ``"fabric"``, ...
    """

    id: str
    instance_id: int
    category: str
    room: str
    T_world_object: np.ndarray
    extents: np.ndarray
    aabb: np.ndarray
    support: str
    relation: str | None
    color: str
    rgb: tuple[int, int, int]
    affordances: tuple[str, ...]
    operable: bool
    state: str | None
    placement: str
    material: str = "plastic"


@dataclass
class Scene:
    """A generated apartment: the records of scene.json and the meshes of scene.glb.

    `object_meshes` are in their object frames (place them with ``T_world_object``);
    `structure_meshes` are in the world frame, keyed ``"F0/wall"``, ``"F0/floor/oak_parquet"``, ...:
    floor id, category, and for finished surfaces the material's name.
    `plan` holds, beside the layout's summary, ``outlines``: per floor index the footprint's
    outline [[x, y], ...], counter-clockwise on the wall centre lines.
    """

    seed: int
    spec: dict
    plan: dict
    categories: tuple[Category, ...]
    building: Building
    floors: tuple[Floor, ...]
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    stairs: tuple[Stair, ...]
    walls: tuple[Wall, ...]
    objects: tuple[SceneObject, ...]
    windows: tuple[Window, ...] = ()
    object_meshes: dict[str, trimesh.Trimesh] = field(default_factory=dict, repr=False)
    structure_meshes: dict[str, trimesh.Trimesh] = field(default_factory=dict, repr=False)

    def room(self, room_id: str) -> Room:
        for r in self.rooms:
            if r.id == room_id:
                return r
        raise KeyError(f"no room {room_id!r}; rooms: {', '.join(r.id for r in self.rooms)}")

    def object(self, object_id: str) -> SceneObject:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(f"no object {object_id!r}")

    def world_mesh(self, object_id: str) -> trimesh.Trimesh:
        """The object's mesh moved into the world frame (a copy)."""
        m = self.object_meshes[object_id].copy()
        m.apply_transform(self.object(object_id).T_world_object)
        return m

    def structure_category(self, node: str) -> str:
        """Category of a structure mesh from its key: ``"F0/wall"`` and ``"F0/wall/sage_paint"`` -> ``"wall"``."""
        return node.split("/")[1]
