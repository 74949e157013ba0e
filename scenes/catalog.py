"""The object catalog: every category a scene may hold, with its size, placement and semantics.

Category ids are part of the file formats (the semantic images store them), so they are fixed by
the order of `_TABLE` below: new categories are appended, never inserted or renumbered.

Sizes are real dimensions in metres, (width x, depth y, height z) of the object's bounding box in
its own frame, whose front faces +y (see `scenes.meshes`). Each instance jitters them per axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from scenes.errors import UnknownNameError

#: Named colours (sRGB, 0-255). Names reach LLM prompts ("a blue couch"), so keep them plain.
COLORS: dict[str, tuple[int, int, int]] = {
    "white": (232, 232, 226),
    "cream": (236, 226, 198),
    "beige": (205, 185, 150),
    "light grey": (178, 180, 182),
    "grey": (120, 122, 126),
    "dark grey": (64, 66, 70),
    "black": (32, 32, 34),
    "silver": (192, 194, 198),
    "oak": (186, 140, 90),
    "walnut": (110, 72, 44),
    "brown": (120, 80, 50),
    "red": (180, 40, 40),
    "orange": (230, 130, 30),
    "yellow": (230, 200, 50),
    "green": (60, 130, 70),
    "olive": (120, 120, 60),
    "teal": (40, 120, 130),
    "blue": (50, 80, 160),
    "navy": (30, 40, 90),
    "purple": (110, 60, 140),
    "pink": (220, 140, 170),
    "terracotta": (190, 100, 60),
}

#: Placement modes: against a wall on the floor, free on the floor, on/in a support, on a wall.
PLACEMENT_MODES = ("wall", "free", "on", "wall_mounted")


@dataclass(frozen=True)
class Placement:
    """One way an object of a category can stand in a room.

    Attributes
    ----------
    mode : str
        One of `PLACEMENT_MODES`.
    extents : tuple of float
        Nominal (width, depth, height) in metres for this way of standing (a floor plant is bigger
        than a table plant; a standing book is a lying book turned up).
    supports : tuple of str
        For ``mode == "on"``: categories it may stand on or in, most preferred first.
    weight : float
        Relative probability of choosing this placement among the category's placements.
    """

    mode: str
    extents: tuple[float, float, float]
    supports: tuple[str, ...] = ()
    weight: float = 1.0


@dataclass(frozen=True)
class ObjectCategory:
    """A category of movable or fixed object (not structure)."""

    name: str
    placements: tuple[Placement, ...]
    colors: tuple[str, ...]
    secondary: tuple[str, ...] = ("black",)
    affordances: tuple[str, ...] = ()
    operable: bool = False  # True: a robot can pick it up and carry it; False: an asset
    states: tuple[str, ...] = ()  # the first is the most common
    coco: bool = True  # one of the 80 COCO classes (what an off-the-shelf detector knows)
    jitter: float = 0.08  # per-axis relative size variation between instances
    id: int = field(default=0, compare=False)


@dataclass(frozen=True)
class Category:
    """An entry of scene.json's ``categories``: the ids that semantic images store."""

    id: int
    name: str
    kind: str  # "object" | "structure"


STRUCTURE = ("wall", "floor", "ceiling", "door", "stairs")

_WOOD = ("oak", "walnut", "white", "black", "grey")
_FABRIC = ("grey", "blue", "beige", "green", "brown", "navy", "dark grey", "red", "teal")
_APPLIANCE = ("white", "silver", "black")
_SMALL = ("red", "blue", "white", "black", "green", "yellow", "orange", "pink", "purple")
_SURFACES = ("dining table", "desk", "counter", "coffee table", "nightstand", "cabinet", "tv stand")
_SHELVES = ("bookshelf", "shelf")


def _p(mode: str, w: float, d: float, h: float, supports: tuple[str, ...] = (), weight: float = 1.0):
    return Placement(mode, (w, d, h), supports, weight)


_TABLE: tuple[ObjectCategory, ...] = (
    ObjectCategory("bed", (_p("wall", 1.6, 2.05, 0.95, weight=2), _p("wall", 0.95, 2.0, 0.9)),
                   ("white", "beige", "light grey", "blue", "cream"), _WOOD,
                   ("sleep on", "sit on", "lie on")),
    ObjectCategory("chair", (_p("free", 0.46, 0.5, 0.9),), _WOOD + ("red", "blue"), _WOOD,
                   ("sit on", "move")),
    ObjectCategory("couch", (_p("wall", 2.0, 0.9, 0.85),), _FABRIC, ("black", "walnut", "oak"),
                   ("sit on", "lie on")),
    ObjectCategory("dining table", (_p("free", 1.6, 0.9, 0.75), _p("free", 1.2, 0.8, 0.75)),
                   _WOOD, _WOOD, ("eat at", "put things on")),
    ObjectCategory("toilet", (_p("wall", 0.4, 0.68, 0.78),), ("white",), ("white",),
                   ("sit on", "flush"), states=("lid closed", "lid open")),
    ObjectCategory("sink", (_p("wall", 0.6, 0.48, 0.88),), ("white", "oak", "grey", "walnut"),
                   ("white",), ("wash hands in", "fill water from"), states=("tap off", "tap on")),
    ObjectCategory("tv", (_p("on", 1.0, 0.2, 0.65, ("tv stand", "cabinet", "desk"), 2),
                          _p("wall_mounted", 1.1, 0.06, 0.65)),
                   ("black", "dark grey", "silver"), ("black",), ("watch", "turn on"),
                   states=("off", "on")),
    ObjectCategory("laptop", (_p("on", 0.33, 0.24, 0.22, ("desk", "dining table", "coffee table", "bed")),),
                   ("silver", "dark grey", "black"), ("black",), ("type on", "carry", "open"),
                   operable=True, states=("open", "closed")),
    ObjectCategory("mouse", (_p("on", 0.06, 0.11, 0.035, ("desk",)),), ("black", "white", "grey"),
                   affordances=("click", "carry"), operable=True),
    ObjectCategory("remote", (_p("on", 0.05, 0.18, 0.022, ("coffee table", "tv stand", "couch")),),
                   ("black", "dark grey"), affordances=("press", "carry"), operable=True),
    ObjectCategory("keyboard", (_p("on", 0.44, 0.14, 0.03, ("desk",)),), ("black", "white", "grey"),
                   affordances=("type on", "carry"), operable=True),
    ObjectCategory("cell phone", (_p("on", 0.075, 0.15, 0.009, ("desk", "nightstand", "coffee table",
                                                                 "dining table", "counter")),),
                   ("black", "silver", "blue", "white"), affordances=("call", "carry"), operable=True,
                   states=("locked", "ringing")),
    ObjectCategory("microwave", (_p("on", 0.5, 0.38, 0.3, ("counter", "cabinet", "shelf")),),
                   _APPLIANCE, ("black",), ("heat food", "open"), states=("off", "on")),
    ObjectCategory("oven", (_p("wall", 0.6, 0.6, 0.9),), _APPLIANCE, ("black",),
                   ("bake", "cook on", "open"), states=("off", "on")),
    ObjectCategory("toaster", (_p("on", 0.28, 0.18, 0.2, ("counter",)),), _APPLIANCE + ("red",),
                   ("black",), ("toast bread",), operable=True, states=("off", "on")),
    ObjectCategory("refrigerator", (_p("wall", 0.7, 0.7, 1.8),), _APPLIANCE, ("grey",),
                   ("store food", "open")),
    ObjectCategory("potted plant", (_p("free", 0.45, 0.45, 0.9, weight=2),
                                    _p("on", 0.18, 0.18, 0.3, _SURFACES + _SHELVES)),
                   ("terracotta", "white", "grey", "black"), ("green",), ("water",), operable=True),
    ObjectCategory("book", (_p("on", 0.16, 0.24, 0.035, _SURFACES + ("bed", "couch")),
                            _p("on", 0.035, 0.18, 0.24, ("bookshelf",), 2)),
                   ("red", "blue", "green", "yellow", "navy", "black", "white", "orange"),
                   affordances=("read", "carry"), operable=True, states=("closed", "open")),
    ObjectCategory("clock", (_p("wall_mounted", 0.3, 0.05, 0.3, weight=2),
                             _p("on", 0.15, 0.08, 0.18, ("nightstand", "desk", "cabinet", "shelf", "bookshelf"))),
                   ("white", "black", "silver", "oak"), ("black",), ("tell time",)),
    ObjectCategory("vase", (_p("on", 0.14, 0.14, 0.3, ("dining table", "coffee table", "cabinet", "tv stand",
                                                       "bookshelf", "counter")),),
                   ("white", "blue", "terracotta", "green", "grey"), affordances=("hold flowers", "carry"),
                   operable=True),
    ObjectCategory("scissors", (_p("on", 0.08, 0.2, 0.015, ("desk", "counter", "cabinet")),),
                   ("red", "black", "orange"), ("silver",), ("cut", "carry"), operable=True),
    ObjectCategory("teddy bear", (_p("on", 0.25, 0.2, 0.3, ("bed", "couch", "shelf", "bookshelf"), 2),
                                  _p("free", 0.4, 0.35, 0.5)),
                   ("brown", "beige", "white", "pink"), affordances=("hug", "play with", "carry"),
                   operable=True),
    ObjectCategory("hair drier", (_p("on", 0.25, 0.1, 0.22, ("sink", "cabinet", "shelf")),),
                   ("black", "white", "pink"), affordances=("dry hair", "carry"), operable=True,
                   states=("off", "on")),
    ObjectCategory("toothbrush", (_p("on", 0.02, 0.19, 0.02, ("sink", "cabinet")),),
                   ("white", "blue", "green", "pink"), ("white",), ("brush teeth", "carry"),
                   operable=True),
    ObjectCategory("bowl", (_p("on", 0.16, 0.16, 0.07, ("dining table", "counter", "coffee table", "shelf")),),
                   ("white", "blue", "cream", "terracotta", "grey"), affordances=("eat from", "carry", "fill"),
                   operable=True, states=("empty", "full")),
    ObjectCategory("cup", (_p("on", 0.11, 0.085, 0.1, _SURFACES + ("sink",)),),
                   ("white", "blue", "red", "black", "yellow", "green"),
                   affordances=("drink from", "carry", "fill"), operable=True, states=("empty", "full")),
    ObjectCategory("bottle", (_p("on", 0.075, 0.075, 0.28, ("counter", "dining table", "shelf", "desk",
                                                            "sink", "cabinet", "coffee table")),),
                   ("green", "blue", "white", "brown"), ("white",), ("drink from", "pour", "carry"),
                   operable=True, states=("full", "empty")),
    ObjectCategory("wine glass", (_p("on", 0.075, 0.075, 0.18, ("dining table", "counter", "coffee table",
                                                                "cabinet")),),
                   ("light grey",), affordances=("drink from", "carry"), operable=True,
                   states=("empty", "full")),
    ObjectCategory("banana", (_p("on", 0.2, 0.06, 0.04, ("counter", "dining table", "shelf")),),
                   ("yellow",), affordances=("eat", "carry"), operable=True, states=("ripe", "unripe")),
    ObjectCategory("apple", (_p("on", 0.08, 0.08, 0.085, ("counter", "dining table", "shelf", "desk")),),
                   ("red", "green"), ("brown",), ("eat", "carry"), operable=True),
    ObjectCategory("orange", (_p("on", 0.08, 0.08, 0.08, ("counter", "dining table", "shelf")),),
                   ("orange",), affordances=("eat", "peel", "carry"), operable=True),
    ObjectCategory("cake", (_p("on", 0.24, 0.24, 0.1, ("dining table", "counter")),),
                   ("cream", "brown", "pink", "white"), ("white",), ("eat", "cut", "carry"),
                   operable=True, states=("whole", "sliced")),
    ObjectCategory("backpack", (_p("free", 0.32, 0.2, 0.45, weight=2), _p("on", 0.32, 0.2, 0.45, ("bench", "bed"))),
                   ("black", "blue", "red", "grey", "green"), affordances=("carry", "open", "wear"),
                   operable=True, states=("closed", "open")),
    ObjectCategory("umbrella", (_p("free", 0.1, 0.1, 0.9),), ("black", "navy", "red"), ("black",),
                   ("open", "carry"), operable=True, states=("closed",)),
    ObjectCategory("handbag", (_p("on", 0.3, 0.14, 0.25, ("bed", "bench", "nightstand", "cabinet", "shelf"), 2),
                               _p("free", 0.3, 0.14, 0.25)),
                   ("brown", "black", "red", "beige"), affordances=("carry", "open"), operable=True,
                   states=("closed", "open")),
    ObjectCategory("suitcase", (_p("free", 0.45, 0.25, 0.65),), ("black", "grey", "navy", "red", "silver"),
                   ("black",), ("carry", "roll", "open", "pack"), operable=True, states=("closed", "open")),
    ObjectCategory("sports ball", (_p("free", 0.22, 0.22, 0.22, weight=2), _p("on", 0.22, 0.22, 0.22, ("shelf",))),
                   ("orange", "white", "red", "blue"), affordances=("throw", "kick", "carry"), operable=True),
    ObjectCategory("tennis racket", (_p("free", 0.27, 0.68, 0.03), _p("on", 0.27, 0.68, 0.03, ("bench", "shelf"))),
                   ("black", "blue", "red", "white"), ("black",), ("swing", "carry"), operable=True),
    ObjectCategory("skateboard", (_p("free", 0.2, 0.8, 0.1),), ("black", "red", "blue", "oak"), ("white",),
                   ("ride", "carry"), operable=True),
    ObjectCategory("bicycle", (_p("free", 0.6, 1.75, 1.05),), ("red", "blue", "black", "silver", "green"),
                   ("black",), ("ride", "push")),
    ObjectCategory("motorcycle", (_p("free", 0.8, 2.1, 1.1),), ("red", "black", "blue", "silver"), ("black",),
                   ("ride",)),
    ObjectCategory("car", (_p("free", 1.8, 4.4, 1.45),), ("red", "blue", "black", "silver", "white", "grey"),
                   ("black",), ("drive", "open"), states=("parked",)),
    ObjectCategory("bench", (_p("wall", 1.2, 0.4, 0.45), _p("free", 1.2, 0.4, 0.45)), _WOOD, ("black", "walnut"),
                   ("sit on", "put things on")),
    ObjectCategory("baseball bat", (_p("free", 0.07, 0.85, 0.07), _p("on", 0.07, 0.85, 0.07, ("bench", "shelf"))),
                   ("oak", "black", "silver"), affordances=("swing", "carry"), operable=True),
    # Furniture that COCO lacks but every home has: the supports of the small things above.
    ObjectCategory("desk", (_p("wall", 1.2, 0.6, 0.75),), _WOOD, ("black", "silver"),
                   ("work at", "put things on"), coco=False),
    ObjectCategory("bookshelf", (_p("wall", 0.8, 0.3, 1.8),), _WOOD, _WOOD, ("store books", "put things on"),
                   coco=False),
    ObjectCategory("shelf", (_p("wall", 1.0, 0.45, 1.8),), ("silver", "grey", "black", "oak"), ("silver",),
                   ("store things", "put things on"), coco=False),
    ObjectCategory("cabinet", (_p("wall", 0.9, 0.45, 0.9),), _WOOD, ("silver", "black"),
                   ("store things", "open", "put things on"), coco=False, states=("closed", "open")),
    ObjectCategory("counter", (_p("wall", 1.8, 0.6, 0.9), _p("wall", 1.2, 0.6, 0.9)),
                   ("white", "oak", "grey", "dark grey", "navy"), ("black", "white", "grey"),
                   ("prepare food on", "put things on", "store things"), coco=False),
    ObjectCategory("nightstand", (_p("wall", 0.45, 0.4, 0.55),), _WOOD, ("silver", "black"),
                   ("put things on", "open"), coco=False),
    ObjectCategory("wardrobe", (_p("wall", 1.0, 0.6, 2.0),), _WOOD, ("silver", "black"),
                   ("store clothes", "open"), coco=False, states=("closed", "open")),
    ObjectCategory("tv stand", (_p("wall", 1.4, 0.4, 0.5),), _WOOD, ("black", "silver"),
                   ("put things on", "store things"), coco=False),
    ObjectCategory("coffee table", (_p("free", 1.0, 0.55, 0.42),), _WOOD, _WOOD, ("put things on",), coco=False),
    ObjectCategory("washing machine", (_p("wall", 0.6, 0.6, 0.85),), ("white", "silver"), ("dark grey",),
                   ("wash clothes", "open"), coco=False, states=("off", "on")),
    ObjectCategory("bathtub", (_p("wall", 1.7, 0.75, 0.55),), ("white", "cream"), ("silver",),
                   ("bathe in", "fill water"), coco=False, states=("empty", "full")),
    ObjectCategory("treadmill", (_p("wall", 0.8, 1.8, 1.3), _p("free", 0.8, 1.8, 1.3)), ("black", "dark grey"),
                   ("silver",), ("run on", "walk on", "turn on"), coco=False, states=("off", "on")),
    ObjectCategory("box", (_p("free", 0.5, 0.4, 0.35), _p("on", 0.4, 0.3, 0.28, ("shelf",))),
                   ("beige", "brown"), ("cream",), ("store things", "carry", "open"), operable=True,
                   coco=False, states=("closed", "open")),
)

#: Structure categories added after the object table: ids are append-only, so they follow the objects.
LATER_STRUCTURE = ("window",)

#: Object categories added after `LATER_STRUCTURE` (ids append-only): what real homes hang on their
#: walls (no COCO class, none of the Stanford 3DSG reference classes).
_LATER_OBJECTS: tuple[ObjectCategory, ...] = (
    ObjectCategory("picture", (_p("wall_mounted", 0.6, 0.03, 0.45), _p("wall_mounted", 0.4, 0.03, 0.55),
                               _p("wall_mounted", 1.0, 0.03, 0.65)),
                   ("blue", "red", "yellow", "green", "teal", "orange", "cream", "navy"),
                   ("black", "oak", "white", "walnut", "silver"), ("look at",), coco=False, jitter=0.2),
    ObjectCategory("mirror", (_p("wall_mounted", 0.6, 0.03, 0.8), _p("wall_mounted", 0.5, 0.03, 1.2)),
                   ("silver",), ("white", "black", "oak", "silver"), ("look in",), coco=False, jitter=0.15),
    ObjectCategory("towel", (_p("wall_mounted", 0.5, 0.06, 0.7),),
                   ("white", "blue", "cream", "grey", "pink", "green", "navy"), ("silver",),
                   ("dry hands", "dry off", "carry"), operable=True, coco=False, jitter=0.15),
    # What real halls, bathrooms and bare walls hold: fixtures and household things that
    # fill the wall stretches furniture leaves free; none is a reference class.
    ObjectCategory("radiator", (_p("wall_mounted", 0.8, 0.1, 0.6, weight=2), _p("wall_mounted", 1.2, 0.1, 0.5),
                                _p("wall_mounted", 0.5, 0.1, 0.8)),
                   ("white", "cream", "light grey"), ("white", "silver"), ("heat the room", "dry things on"),
                   coco=False, jitter=0.1),
    ObjectCategory("coat rack", (_p("wall_mounted", 0.9, 0.3, 1.1), _p("wall_mounted", 0.6, 0.3, 1.0)),
                   ("navy", "black", "beige", "brown", "grey", "red", "olive", "green"),
                   ("oak", "walnut", "black", "white", "silver"), ("hang coats on", "take a coat from"),
                   coco=False),
    ObjectCategory("shoe rack", (_p("wall", 0.8, 0.3, 0.5), _p("wall", 0.6, 0.3, 0.45)), _WOOD + ("silver",),
                   ("black",), ("store shoes", "put things on"), coco=False),
    ObjectCategory("console table", (_p("wall", 1.0, 0.35, 0.8), _p("wall", 0.8, 0.3, 0.78)), _WOOD,
                   ("silver", "black", "oak"), ("put things on", "leave keys on"), coco=False),
    ObjectCategory("keys", (_p("on", 0.09, 0.05, 0.02, ("console table", "shoe rack", "cabinet", "nightstand",
                                                         "shelf", "counter")),),
                   ("red", "blue", "black", "green", "yellow"), ("silver",), ("carry", "unlock doors with"),
                   operable=True, coco=False, jitter=0.1),
    ObjectCategory("waste bin", (_p("wall", 0.28, 0.28, 0.35), _p("wall", 0.22, 0.22, 0.3)),
                   ("silver", "white", "black", "grey"), ("black", "silver"), ("throw rubbish in", "empty", "carry"),
                   operable=True, coco=False),
    ObjectCategory("laundry basket", (_p("wall", 0.5, 0.36, 0.55),), ("beige", "white", "grey", "brown", "blue"),
                   ("white", "blue", "grey", "pink", "navy"), ("put laundry in", "carry", "empty"),
                   operable=True, coco=False),
    ObjectCategory("bath mat", (_p("free", 0.8, 0.5, 0.012), _p("free", 0.6, 0.45, 0.012)),
                   ("white", "blue", "grey", "cream", "green", "beige", "navy", "pink"), ("white",),
                   ("stand on", "dry feet on", "carry"), operable=True, coco=False),
    ObjectCategory("toilet paper", (_p("wall_mounted", 0.16, 0.13, 0.13),), ("white",), ("silver", "white", "black"),
                   ("tear off", "wipe with"), coco=False, jitter=0.05),
    ObjectCategory("umbrella stand", (_p("wall", 0.25, 0.25, 0.6),), ("black", "grey", "terracotta", "white", "silver"),
                   ("navy", "red", "black", "green"), ("hold umbrellas", "take an umbrella from"), coco=False),
)

OBJECTS: dict[str, ObjectCategory] = {}
for _i, _c in enumerate(_TABLE):
    OBJECTS[_c.name] = ObjectCategory(**{**_c.__dict__, "id": len(STRUCTURE) + 1 + _i})
for _i, _c in enumerate(_LATER_OBJECTS):
    OBJECTS[_c.name] = ObjectCategory(**{**_c.__dict__, "id": len(STRUCTURE) + len(_TABLE) + len(LATER_STRUCTURE)
                                         + 1 + _i})

CATEGORIES: tuple[Category, ...] = tuple(sorted(
    [Category(i + 1, n, "structure") for i, n in enumerate(STRUCTURE)]
    + [Category(c.id, c.name, "object") for c in OBJECTS.values()]
    + [Category(len(STRUCTURE) + len(_TABLE) + 1 + i, n, "structure") for i, n in enumerate(LATER_STRUCTURE)],
    key=lambda c: c.id))
CATEGORY_IDS: dict[str, int] = {c.name: c.id for c in CATEGORIES}

#: Categories other objects can stand on or in (they have support surfaces in their mesh).
SUPPORTS: frozenset[str] = frozenset(
    s for c in OBJECTS.values() for p in c.placements for s in p.supports
)


def category(name: str) -> ObjectCategory:
    """Look up an object category by name; unknown names raise with a suggestion."""
    try:
        return OBJECTS[name]
    except KeyError:
        raise UnknownNameError("object category", name, OBJECTS) from None


def check() -> None:
    """Verify the table's internal references (run by the tests)."""
    for c in OBJECTS.values():
        for p in c.placements:
            if p.mode not in PLACEMENT_MODES:
                raise ValueError(f"{c.name}: placement mode {p.mode!r} not in {PLACEMENT_MODES}")
            for s in p.supports:
                category(s)
            if (p.mode == "on") != bool(p.supports):
                raise ValueError(f"{c.name}: only 'on' placements name supports")
        for col in c.colors + c.secondary:
            if col not in COLORS:
                raise ValueError(f"{c.name}: colour {col!r} not in COLORS")
