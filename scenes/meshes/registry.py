"""The explicit registry of mesh builders, by category, and `build_object`, which checks and runs one."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from scenes.errors import did_you_mean
from scenes.meshes.appliances import (_cell_phone, _keyboard, _laptop, _microwave, _mouse, _oven, _refrigerator,
                                      _remote, _toaster, _treadmill, _tv, _washing_machine)
from scenes.meshes.decor import (_bath_mat, _coat_rack, _console_table, _keys, _laundry_basket, _mirror, _picture,
                                 _radiator, _shoe_rack, _toilet_paper, _towel, _umbrella_stand, _waste_bin)
from scenes.meshes.furniture import (_bathtub, _bed, _bench, _bookshelf, _box_category, _cabinet, _chair,
                                     _coffee_table, _couch, _counter, _desk, _dining_table, _nightstand, _shelf,
                                     _sink, _toilet, _tv_stand, _wardrobe)
from scenes.meshes.primitives import Builder, ObjectModel, _assemble
from scenes.meshes.small import (_apple, _backpack, _banana, _baseball_bat, _book, _bottle, _bowl, _cake, _clock,
                                 _cup, _hair_drier, _handbag, _orange, _potted_plant, _scissors, _skateboard,
                                 _sports_ball, _suitcase, _teddy_bear, _tennis_racket, _toothbrush, _umbrella,
                                 _vase, _wine_glass)
from scenes.meshes.vehicles import _bicycle, _car, _motorcycle

BUILDERS: dict[str, Builder] = {
    "bed": _bed, "chair": _chair, "couch": _couch, "dining table": _dining_table, "toilet": _toilet,
    "sink": _sink, "tv": _tv, "laptop": _laptop, "mouse": _mouse, "remote": _remote, "keyboard": _keyboard,
    "cell phone": _cell_phone, "microwave": _microwave, "oven": _oven, "toaster": _toaster,
    "refrigerator": _refrigerator, "potted plant": _potted_plant, "book": _book, "clock": _clock,
    "vase": _vase, "scissors": _scissors, "teddy bear": _teddy_bear, "hair drier": _hair_drier,
    "toothbrush": _toothbrush, "bowl": _bowl, "cup": _cup, "bottle": _bottle, "wine glass": _wine_glass,
    "banana": _banana, "apple": _apple, "orange": _orange, "cake": _cake, "backpack": _backpack,
    "umbrella": _umbrella, "handbag": _handbag, "suitcase": _suitcase, "sports ball": _sports_ball,
    "tennis racket": _tennis_racket, "skateboard": _skateboard, "bicycle": _bicycle,
    "motorcycle": _motorcycle, "car": _car, "bench": _bench, "baseball bat": _baseball_bat, "desk": _desk,
    "bookshelf": _bookshelf, "shelf": _shelf, "cabinet": _cabinet, "counter": _counter,
    "nightstand": _nightstand, "wardrobe": _wardrobe, "tv stand": _tv_stand, "coffee table": _coffee_table,
    "washing machine": _washing_machine, "bathtub": _bathtub, "treadmill": _treadmill, "box": _box_category,
    "picture": _picture, "mirror": _mirror, "towel": _towel, "radiator": _radiator, "coat rack": _coat_rack,
    "shoe rack": _shoe_rack, "console table": _console_table, "keys": _keys, "waste bin": _waste_bin,
    "laundry basket": _laundry_basket, "bath mat": _bath_mat, "toilet paper": _toilet_paper,
    "umbrella stand": _umbrella_stand,
}
CATEGORIES: tuple[str, ...] = tuple(sorted(BUILDERS))

# Appearance states a category accepts besides None (the object catalog draws from these); all other
# categories accept only None.  "closed" umbrellas and "parked" cars look like None.
_ON_OFF, _OPEN_CLOSED, _FILL = ("on", "off"), ("closed", "open"), ("empty", "full")
_STATES: dict[str, tuple[str, ...]] = {
    "tv": _ON_OFF, "microwave": _ON_OFF, "oven": _ON_OFF, "toaster": _ON_OFF, "washing machine": _ON_OFF,
    "treadmill": _ON_OFF, "hair drier": _ON_OFF, "laptop": _OPEN_CLOSED, "book": _OPEN_CLOSED,
    "backpack": _OPEN_CLOSED, "handbag": _OPEN_CLOSED, "suitcase": _OPEN_CLOSED, "cabinet": _OPEN_CLOSED,
    "wardrobe": _OPEN_CLOSED, "bowl": _FILL, "cup": _FILL, "wine glass": _FILL, "bottle": _FILL,
    "toilet": ("lid closed", "lid open"), "sink": ("tap off", "tap on"), "cell phone": ("locked", "ringing"),
    "banana": ("ripe", "unripe"), "cake": ("whole", "sliced"), "umbrella": ("closed",), "car": ("parked",),
    "bathtub": _FILL, "box": _OPEN_CLOSED,
}


def build_object(category: str, extents: ArrayLike, primary: ArrayLike, secondary: ArrayLike,
                 state: str | None = None) -> ObjectModel:
    """Build the mesh and support surfaces of one object.

    Parameters
    ----------
    category : str
        One of :data:`CATEGORIES`.
    extents : array_like, shape (3,)
        Full lengths of the bounding box (width x, depth y, height z), metres, all > 0.
    primary : array_like, shape (3,)
        RGB (0-255) of the main body / upholstery / paint.
    secondary : array_like, shape (3,)
        RGB (0-255) of legs / frame / trim.
    state : str or None
        Appearance state, one of the category's states in ``_STATES`` (e.g. "on"/"off" for a tv,
        "empty"/"full" for a cup); categories without states accept only None.  It never changes the
        extents.  A laptop's open/closed form follows its extents (closed when h < 0.05 m); an "open"
        box offers an "in" surface on its floor instead of its lid.

    Returns
    -------
    ObjectModel
        ``mesh`` with vertex colours (n, 4) uint8 and bounds exactly ``[-e/2, +e/2]`` in the object
        frame (front towards +y), and ``surfaces`` in the same frame.

    Raises
    ------
    ValueError
        For an unknown category (with a suggestion), an invalid state, or malformed extents/colours.
    """
    builder = BUILDERS.get(category)
    if builder is None:
        raise ValueError(f"unknown object category {category!r}; known: {', '.join(CATEGORIES)}."
                         f"{did_you_mean(category, CATEGORIES)}")
    if state is not None and state not in _STATES.get(category, ()):
        raise ValueError(f"invalid state {state!r} for {category!r}; allowed: {_STATES.get(category, ())} or None")
    e = np.asarray(extents, dtype=float)
    if e.shape != (3,) or not np.all(np.isfinite(e)) or np.any(e <= 0):
        raise ValueError(f"extents must be 3 positive finite lengths, got {extents!r}")
    colours = []
    for name, c in (("primary", primary), ("secondary", secondary)):
        a = np.asarray(c)
        if a.shape != (3,) or np.any(a < 0) or np.any(a > 255):
            raise ValueError(f"{name} must be an RGB triple in 0..255, got {c!r}")
        colours.append(tuple(int(v) for v in a))
    parts, surfaces = builder(e, colours[0], colours[1], state)
    return _assemble(parts, surfaces, e)
