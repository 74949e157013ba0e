"""Surface materials: what floors, walls and objects are made of, and how each one looks.

A material is named in the ground truth (scene.json: rooms' ``floor_material`` and
``wall_material``, objects' ``material``) and in the mesh keys of scene.glb
(``"F0/floor/oak_parquet"``). Its `rgb` is the mean colour, written into the vertex colours so that
every renderer and every viewer of scene.glb shows something sensible; renderers that draw
textures add the `pattern` on top (see `sensors.render.textures`).

Names are plain words that reach LLM prompts ("a wooden table"): the `kind` is the word an
annotator would use (the Stanford 3D Scene Graph data records ``material`` per object: wood,
fabric, metal, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.errors import UnknownNameError


@dataclass(frozen=True)
class Material:
    """One surface material.

    Attributes
    ----------
    name : str
        Unique name, e.g. ``"oak_parquet"``.
    kind : str
        What it is made of, as an annotator would say it: ``"wood"``, ``"tile"``, ``"carpet"``,
        ``"paint"``, ``"stone"``, ``"concrete"``, ``"fabric"``, ``"metal"``, ``"plastic"``,
        ``"glass"``, ``"ceramic"``, ``"leather"``, ``"paper"``.
    rgb : (int, int, int)
        Mean sRGB colour, 0-255.
    pattern : str
        Texture pattern a textured renderer draws: ``"planks"``, ``"tiles"``, ``"noise"`` (carpet,
        concrete, fabric), ``"plain"`` (paint: no texture).
    scale : float
        Size of one pattern repeat in metres (a plank's length, a tile's side).
    contrast : float
        Strength of the pattern around `rgb`, in [0, 1].
    """

    name: str
    kind: str
    rgb: tuple[int, int, int]
    pattern: str = "plain"
    scale: float = 0.5
    contrast: float = 0.0


_TABLE: tuple[Material, ...] = (
    # Floors
    Material("oak_parquet", "wood", (182, 136, 88), "planks", 0.9, 0.35),
    Material("walnut_parquet", "wood", (112, 76, 48), "planks", 0.9, 0.35),
    Material("pale_laminate", "wood", (206, 180, 140), "planks", 1.2, 0.25),
    Material("grey_oak_laminate", "wood", (150, 140, 128), "planks", 1.2, 0.3),
    Material("white_tiles", "tile", (228, 228, 222), "tiles", 0.3, 0.3),
    Material("grey_tiles", "tile", (150, 152, 154), "tiles", 0.45, 0.3),
    Material("terracotta_tiles", "tile", (178, 98, 64), "tiles", 0.3, 0.3),
    Material("slate_tiles", "stone", (74, 78, 84), "tiles", 0.6, 0.3),
    Material("beige_carpet", "carpet", (196, 178, 150), "noise", 0.2, 0.2),
    Material("grey_carpet", "carpet", (126, 126, 130), "noise", 0.2, 0.2),
    Material("blue_carpet", "carpet", (70, 88, 130), "noise", 0.2, 0.2),
    Material("concrete_floor", "concrete", (150, 148, 142), "noise", 1.0, 0.25),
    # Walls
    Material("white_paint", "paint", (234, 234, 228)),
    Material("cream_paint", "paint", (236, 224, 196)),
    Material("light_grey_paint", "paint", (196, 198, 200)),
    Material("sage_paint", "paint", (170, 186, 160)),
    Material("sky_blue_paint", "paint", (166, 190, 214)),
    Material("terracotta_paint", "paint", (206, 150, 118)),
    Material("butter_paint", "paint", (236, 214, 150)),
    Material("wall_tiles", "tile", (226, 230, 232), "tiles", 0.2, 0.25),
    Material("concrete_wall", "concrete", (168, 166, 160), "noise", 1.0, 0.2),
    # Objects (the colour of an object comes from its palette; these name what it is made of)
    Material("wood", "wood", (160, 120, 80), "planks", 0.6, 0.2),
    Material("fabric", "fabric", (140, 140, 140), "noise", 0.1, 0.15),
    Material("leather", "leather", (100, 70, 50), "noise", 0.3, 0.1),
    Material("metal", "metal", (180, 182, 186)),
    Material("plastic", "plastic", (200, 200, 200)),
    Material("glass", "glass", (200, 220, 230)),
    Material("ceramic", "ceramic", (236, 236, 232)),
    Material("paper", "paper", (230, 226, 214)),
    Material("stone", "stone", (150, 150, 146), "noise", 0.5, 0.15),
)

MATERIALS: dict[str, Material] = {m.name: m for m in _TABLE}

# Which floors and walls each room type gets (names of `MATERIALS`, equally likely).
_WOOD = ("oak_parquet", "walnut_parquet", "pale_laminate", "grey_oak_laminate")
_CARPET = ("beige_carpet", "grey_carpet", "blue_carpet")
_WET = ("white_tiles", "grey_tiles", "slate_tiles")
_HARD = ("grey_tiles", "terracotta_tiles", "slate_tiles", "white_tiles")
_PAINT = ("white_paint", "cream_paint", "light_grey_paint", "sage_paint", "sky_blue_paint", "terracotta_paint",
          "butter_paint")
_FLOORS: dict[str, tuple[str, ...]] = {
    "bathroom": _WET, "utility_room": _WET, "pantry_room": _HARD, "kitchen": _HARD + ("pale_laminate",),
    "garage": ("concrete_floor",), "storage_room": ("concrete_floor", "grey_tiles", "pale_laminate"),
    "lobby": _HARD + _WOOD, "staircase": _WOOD + ("slate_tiles",), "corridor": _WOOD + _HARD,
    "bedroom": _WOOD + _CARPET, "childs_room": _WOOD + _CARPET, "playroom": _WOOD + _CARPET,
    "television_room": _WOOD + _CARPET, "home_office": _WOOD + _CARPET, "closet": _WOOD + _CARPET,
    "exercise_room": ("concrete_floor", "grey_carpet") + _WOOD,
}
_WALLS: dict[str, tuple[str, ...]] = {
    "bathroom": ("wall_tiles", "white_paint", "light_grey_paint"), "garage": ("concrete_wall", "white_paint"),
    "utility_room": ("white_paint", "wall_tiles", "light_grey_paint"), "storage_room": ("white_paint", "concrete_wall"),
    "kitchen": ("white_paint", "wall_tiles", "cream_paint", "butter_paint", "sage_paint"),
}

# What each object category is made of, most likely first (categories not listed: plastic).
_OBJECTS: dict[str, tuple[str, ...]] = {
    "chair": ("wood", "fabric", "metal", "plastic"), "couch": ("fabric", "leather"), "bed": ("fabric", "wood"),
    "dining table": ("wood", "glass", "stone"), "coffee table": ("wood", "glass"), "desk": ("wood", "metal"),
    "nightstand": ("wood",), "wardrobe": ("wood",), "bookshelf": ("wood",), "shelf": ("wood", "metal"),
    "cabinet": ("wood",), "counter": ("stone", "wood"), "tv stand": ("wood",), "bench": ("wood", "metal"),
    "toilet": ("ceramic",), "sink": ("ceramic", "metal"), "bathtub": ("ceramic",), "vase": ("ceramic", "glass"),
    "bowl": ("ceramic", "glass"), "cup": ("ceramic", "glass"), "wine glass": ("glass",), "bottle": ("glass", "plastic"),
    "refrigerator": ("metal",), "oven": ("metal",), "microwave": ("metal",), "toaster": ("metal",),
    "washing machine": ("metal",), "treadmill": ("metal",), "car": ("metal",), "bicycle": ("metal",),
    "motorcycle": ("metal",), "scissors": ("metal",), "knife": ("metal",), "book": ("paper",), "box": ("paper",),
    "teddy bear": ("fabric",), "backpack": ("fabric",), "handbag": ("leather", "fabric"), "suitcase": ("plastic", "fabric"),
    "potted plant": ("ceramic",),
    "picture": ("wood", "metal"), "mirror": ("glass",), "towel": ("fabric",), "clock": ("plastic", "metal", "wood"), "umbrella": ("fabric",), "tie": ("fabric",),
    "radiator": ("metal",), "coat rack": ("fabric", "wood"), "shoe rack": ("wood", "metal"), "console table": ("wood",),
    "keys": ("metal",), "waste bin": ("metal", "plastic"), "laundry basket": ("plastic", "fabric"),
    "bath mat": ("fabric",), "toilet paper": ("paper",), "umbrella stand": ("ceramic", "metal"),
}


def material(name: str) -> Material:
    """Look up a material by name; unknown names raise with a suggestion."""
    try:
        return MATERIALS[name]
    except KeyError:
        raise UnknownNameError("material", name, MATERIALS) from None


def floor_material(room_type: str, rng: np.random.Generator) -> str:
    """A floor finish for a room of `room_type` (living rooms and dining rooms: wood or tiles)."""
    choices = _FLOORS.get(room_type, _WOOD + ("grey_tiles",))
    return str(choices[int(rng.integers(len(choices)))])


def wall_material(room_type: str, rng: np.random.Generator) -> str:
    """A wall finish for a room of `room_type`: paint in a varied colour, tiles in wet rooms."""
    choices = _WALLS.get(room_type, _PAINT)
    return str(choices[int(rng.integers(len(choices)))])


def object_material(category: str, rng: np.random.Generator) -> str:
    """What an object of `category` is made of (a kind: ``"wood"``, ``"fabric"``, ...)."""
    choices = _OBJECTS.get(category, ("plastic",))
    return str(choices[int(rng.integers(len(choices)))])
