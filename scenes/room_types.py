"""Room types: the 19 scene categories of the Stanford 3D Scene Graph data, their sizes and contents.

Each type says how big it may be, where in a building it goes, which rooms it can be mixed with
(multi-functional rooms), and its object distribution: which categories, how likely, how many.
Rules marked ``clutter`` are the small, optional things whose likelihood the spec's clutter level
scales; furniture is not scaled. The tables aim at the statistics of real homes: about three to
six objects in a furnished room, corridors, closets and staircases nearly empty.
"""

from __future__ import annotations

from dataclasses import dataclass

from scenes.errors import UnknownNameError


@dataclass(frozen=True)
class ObjectRule:
    """One line of a room's object distribution.

    Attributes
    ----------
    category : str
        An object category of `scenes.catalog`.
    p : float
        Probability that the room holds this category at all, in [0, 1].
    count : tuple of int
        (min, max) number of instances when present, sampled uniformly.
    clutter : bool
        Small optional item: `p` is scaled by the spec's clutter level.
    requires : str or None
        Drawn only where the room already holds this category (an earlier rule): a kitchen's
        chairs come with its table, never on their own.
    """

    category: str
    p: float
    count: tuple[int, int] = (1, 1)
    clutter: bool = False
    requires: str | None = None


@dataclass(frozen=True)
class RoomType:
    """A room type and everything the generator needs to build one.

    Attributes
    ----------
    name : str
        Stanford 3DSG ``scene_category`` name, e.g. ``"living_room"``.
    min_area : float
        Smallest floor area in m^2 (the floorplan never goes below it).
    min_side : float
        Smallest side length in metres.
    area : tuple of float
        (low, high) typical area in m^2; targets are sampled uniformly in it.
    weight : float
        Relative frequency among the rooms a program draws freely (`scenes.program`); 0: never
        drawn, the program places it by rule (corridors, staircases, the kitchen).
    ground_only : bool
        Only on the ground floor (garage, lobby).
    unique : bool
        At most one per apartment.
    hosts : tuple of str
        Room types this one may open into instead of the corridor (a closet off a bedroom).
    mixes : tuple of str
        Types this room may also serve as, making it multi-functional.
    objects : tuple of ObjectRule
        Its object distribution.
    max_objects : int or None
        Cap on the number of objects (corridors and staircases stay nearly empty).
    pictures : tuple of int
        (min, max) framed pictures on its walls, drawn uniformly and on top of the cap: real homes
        hang pictures in halls and on stairs as in living rooms, and the camera sees them where no
        furniture stands (they are none of the Stanford 3DSG classes the calibration counts).
    decor : tuple of ObjectRule
        Fixtures and household things of the halls, bathrooms and bare walls (radiators, coat
        racks, shoe racks, bins, laundry baskets), placed after all else where the furniture
        leaves room and on top of the cap: none of them is a reference class, so they leave the
        calibration's counts as they are, while a camera close to a wall sees what real walls hold.
    """

    name: str
    min_area: float
    min_side: float
    area: tuple[float, float]
    weight: float
    objects: tuple[ObjectRule, ...]
    ground_only: bool = False
    unique: bool = False
    hosts: tuple[str, ...] = ()
    mixes: tuple[str, ...] = ()
    max_objects: int | None = None
    pictures: tuple[int, int] = (2, 4)
    decor: tuple[ObjectRule, ...] = ()

    @property
    def title(self) -> str:
        """Human wording of the name: ``"living room"``, ``"child's room"``."""
        return "child's room" if self.name == "childs_room" else self.name.replace("_", " ")


def _r(category: str, p: float, lo: int = 1, hi: int | None = None, clutter: bool = False,
       requires: str | None = None) -> ObjectRule:
    return ObjectRule(category, p, (lo, lo if hi is None else hi), clutter, requires)


_TYPES: tuple[RoomType, ...] = (
    RoomType("bathroom", 3.0, 1.5, (4.0, 8.0), 6.8, (
        _r("toilet", 0.85), _r("sink", 0.75), _r("bathtub", 0.45), _r("cabinet", 0.5),
        _r("potted plant", 0.42, 1, 2), _r("bottle", 0.3, 1, 3, True), _r("vase", 0.12), _r("cup", 0.06, clutter=True),
        _r("toothbrush", 0.5, 1, 2, True), _r("hair drier", 0.2, clutter=True), _r("mirror", 0.85),
        _r("towel", 0.9, 1, 2)),
        hosts=("bedroom", "childs_room"), pictures=(1, 3),
        decor=(_r("radiator", 0.8), _r("toilet paper", 0.9), _r("waste bin", 0.6),
               _r("laundry basket", 0.35), _r("bath mat", 0.55))),
    RoomType("bedroom", 8.0, 2.5, (10.0, 16.0), 9.8, (
        _r("bed", 0.93), _r("nightstand", 0.6, 1, 2), _r("wardrobe", 0.6), _r("cabinet", 0.3), _r("chair", 0.4),
        _r("desk", 0.15), _r("tv", 0.12), _r("bench", 0.05), _r("potted plant", 0.35, 1, 2), _r("vase", 0.2),
        _r("book", 0.2, 1, 4, True), _r("clock", 0.07, clutter=True), _r("laptop", 0.03, clutter=True),
        _r("cell phone", 0.03, clutter=True), _r("suitcase", 0.06, clutter=True), _r("backpack", 0.04, clutter=True),
        _r("teddy bear", 0.03, clutter=True), _r("handbag", 0.03, clutter=True), _r("bottle", 0.05, clutter=True),
        _r("cup", 0.04, clutter=True)),
        mixes=("home_office", "television_room", "exercise_room", "storage_room"), pictures=(3, 5),
        decor=(_r("radiator", 0.8, 1, 2), _r("laundry basket", 0.15), _r("waste bin", 0.15))),
    RoomType("childs_room", 7.0, 2.4, (8.0, 12.0), 8.8, (
        _r("bed", 0.9), _r("teddy bear", 0.5, 1, 3), _r("desk", 0.4), _r("chair", 0.4), _r("bookshelf", 0.4),
        _r("nightstand", 0.3), _r("book", 0.5, 1, 4, True), _r("sports ball", 0.2, clutter=True),
        _r("potted plant", 0.15), _r("tv", 0.08), _r("skateboard", 0.05, clutter=True),
        _r("backpack", 0.2, clutter=True), _r("clock", 0.1, clutter=True)),
        mixes=("playroom",),
        decor=(_r("radiator", 0.8), _r("waste bin", 0.1), _r("laundry basket", 0.1))),
    RoomType("closet", 1.2, 1.0, (1.5, 3.5), 22, (
        _r("handbag", 0.12, 1, 2), _r("suitcase", 0.1), _r("backpack", 0.07), _r("umbrella", 0.15), _r("shelf", 0.6),
        _r("box", 0.2), _r("book", 0.03, 1, 3)),
        hosts=("bedroom", "childs_room", "home_office", "living_room", "lobby"), max_objects=3, pictures=(0, 1),
        decor=(_r("coat rack", 0.45), _r("shoe rack", 0.3), _r("laundry basket", 0.1))),
    RoomType("corridor", 2.0, 1.0, (4.0, 20.0), 0, (
        _r("potted plant", 0.1, 1, 2), _r("bench", 0.04), _r("umbrella", 0.1), _r("clock", 0.02), _r("vase", 0.03),
        _r("chair", 0.03), _r("couch", 0.02), _r("backpack", 0.02)),
        max_objects=2, pictures=(3, 6),
        decor=(_r("radiator", 0.8, 1, 2), _r("coat rack", 0.35), _r("shoe rack", 0.3),
               _r("console table", 0.3), _r("umbrella stand", 0.12), _r("keys", 0.5))),
    RoomType("dining_room", 8.0, 2.6, (10.0, 16.0), 2.2, (
        _r("dining table", 1.0), _r("chair", 1.0, 2, 6), _r("cabinet", 0.45), _r("bowl", 0.35, 1, 3, True),
        _r("cup", 0.1, 1, 3, True), _r("wine glass", 0.3, 1, 4, True), _r("bottle", 0.15, 1, 2, True),
        _r("vase", 0.3, 1, 2, True), _r("potted plant", 0.35, 1, 2), _r("clock", 0.05, clutter=True),
        _r("book", 0.1, 1, 3, True)),
        mixes=("living_room", "kitchen"),
        decor=(_r("radiator", 0.8, 1, 2),)),
    RoomType("empty_room", 5.0, 2.0, (6.0, 12.0), 12, (
        _r("box", 0.2, 1, 2), _r("chair", 0.03), _r("potted plant", 0.02)), max_objects=2, pictures=(0, 1),
        decor=(_r("radiator", 0.8),)),
    RoomType("exercise_room", 8.0, 2.6, (10.0, 16.0), 3.3, (
        _r("treadmill", 0.7), _r("bench", 0.3), _r("sports ball", 0.3, 1, 2), _r("tennis racket", 0.2),
        _r("baseball bat", 0.1), _r("bicycle", 0.1), _r("bottle", 0.2, clutter=True), _r("tv", 0.2), _r("shelf", 0.3),
        _r("potted plant", 0.15, clutter=True), _r("chair", 0.1), _r("skateboard", 0.05, clutter=True)),
        mixes=("television_room", "storage_room"),
        decor=(_r("radiator", 0.6), _r("waste bin", 0.1))),
    RoomType("garage", 15.0, 3.2, (18.0, 30.0), 5.6, (
        _r("car", 0.7), _r("bicycle", 0.15, 1, 2), _r("motorcycle", 0.15), _r("shelf", 0.6, 1, 2), _r("box", 0.5, 1, 3),
        _r("suitcase", 0.05), _r("skateboard", 0.03, clutter=True), _r("sports ball", 0.05, clutter=True),
        _r("bottle", 0.05, clutter=True)),
        ground_only=True, unique=True, mixes=("storage_room", "exercise_room", "utility_room"), pictures=(0, 1)),
    RoomType("home_office", 6.0, 2.2, (7.0, 12.0), 20, (
        _r("desk", 0.9), _r("chair", 0.85, 1, 2), _r("bookshelf", 0.6), _r("cabinet", 0.3),
        _r("book", 0.55, 1, 8, True), _r("potted plant", 0.5, 1, 2), _r("keyboard", 0.3, clutter=True),
        _r("laptop", 0.12, clutter=True), _r("mouse", 0.3, clutter=True), _r("tv", 0.17), _r("vase", 0.2),
        _r("clock", 0.14, clutter=True), _r("cup", 0.1, clutter=True), _r("bottle", 0.1, clutter=True),
        _r("cell phone", 0.05, clutter=True), _r("handbag", 0.03, clutter=True), _r("scissors", 0.1, clutter=True)),
        mixes=("bedroom", "storage_room"),
        decor=(_r("radiator", 0.8), _r("waste bin", 0.6))),
    RoomType("kitchen", 6.0, 2.2, (8.0, 14.0), 0, (
        _r("refrigerator", 0.8), _r("oven", 0.88), _r("counter", 1.0, 1, 2), _r("sink", 0.88), _r("cabinet", 0.3),
        _r("microwave", 0.45, clutter=True), _r("toaster", 0.12, clutter=True), _r("bowl", 0.3, 1, 4, True),
        _r("cup", 0.15, 1, 3, True), _r("bottle", 0.3, 1, 3, True), _r("wine glass", 0.15, 1, 3, True),
        _r("banana", 0.1, clutter=True), _r("apple", 0.08, 1, 2, True), _r("orange", 0.06, clutter=True),
        _r("potted plant", 0.6, 1, 3), _r("vase", 0.15), _r("dining table", 0.25),
        _r("chair", 1.0, 2, 4, requires="dining table"),
        _r("book", 0.1, 1, 3, True), _r("clock", 0.05, clutter=True), _r("laptop", 0.03, clutter=True),
        _r("cake", 0.03, clutter=True), _r("towel", 0.4)),
        mixes=("dining_room",), pictures=(0, 2),
        decor=(_r("radiator", 0.6), _r("waste bin", 0.7))),
    RoomType("living_room", 12.0, 3.0, (16.0, 28.0), 4, (
        _r("couch", 0.95, 1, 2), _r("coffee table", 0.7), _r("tv", 0.4), _r("tv stand", 0.4), _r("chair", 0.72, 1, 3),
        _r("bookshelf", 0.45), _r("cabinet", 0.35), _r("book", 0.45, 1, 10, True), _r("potted plant", 0.6, 1, 3),
        _r("vase", 0.55, 1, 2), _r("bowl", 0.16, clutter=True), _r("remote", 0.1, clutter=True),
        _r("clock", 0.08, clutter=True), _r("laptop", 0.04, clutter=True), _r("cup", 0.05, clutter=True),
        _r("bottle", 0.05, clutter=True), _r("teddy bear", 0.03, clutter=True)),
        mixes=("dining_room", "television_room", "playroom", "home_office"), pictures=(2, 4),
        decor=(_r("radiator", 0.8, 1, 2), _r("console table", 0.1))),
    RoomType("lobby", 6.0, 2.0, (8.0, 15.0), 75, (
        _r("bench", 0.2), _r("couch", 0.06), _r("chair", 0.12, 1, 2), _r("potted plant", 0.25, 1, 2),
        _r("clock", 0.05), _r("umbrella", 0.3, clutter=True), _r("vase", 0.08), _r("cabinet", 0.25),
        _r("backpack", 0.05, clutter=True), _r("handbag", 0.05, clutter=True)),
        ground_only=True, unique=True, mixes=("living_room",),
        decor=(_r("radiator", 0.7, 1, 2), _r("coat rack", 0.6), _r("shoe rack", 0.5),
               _r("console table", 0.35), _r("umbrella stand", 0.3), _r("keys", 0.6))),
    RoomType("pantry_room", 1.5, 1.0, (2.0, 4.0), 10, (
        _r("shelf", 0.9, 1, 2), _r("bottle", 0.35, 1, 3, True), _r("bowl", 0.1, clutter=True),
        _r("apple", 0.05, clutter=True), _r("orange", 0.05, clutter=True), _r("banana", 0.05, clutter=True),
        _r("box", 0.3)),
        hosts=("kitchen", "dining_room"), pictures=(0, 0)),
    RoomType("playroom", 8.0, 2.6, (9.0, 14.0), 4.2, (
        _r("teddy bear", 0.5, 1, 4), _r("sports ball", 0.4, 1, 3), _r("bookshelf", 0.4), _r("book", 0.4, 1, 6, True),
        _r("chair", 0.5, 1, 3), _r("dining table", 0.3), _r("desk", 0.15), _r("skateboard", 0.1, clutter=True),
        _r("backpack", 0.2, clutter=True), _r("tv", 0.2), _r("couch", 0.2), _r("potted plant", 0.3), _r("box", 0.3)),
        mixes=("childs_room", "television_room"),
        decor=(_r("radiator", 0.8),)),
    RoomType("staircase", 9.0, 2.3, (10.0, 12.0), 0, (
        _r("potted plant", 0.1), _r("clock", 0.03), _r("vase", 0.03)), max_objects=1, pictures=(3, 5),
        decor=(_r("radiator", 0.7),)),
    RoomType("storage_room", 2.0, 1.2, (3.0, 6.0), 7, (
        _r("shelf", 0.8, 1, 2), _r("box", 0.7, 1, 4), _r("suitcase", 0.15), _r("bicycle", 0.05), _r("backpack", 0.05),
        _r("umbrella", 0.1), _r("bench", 0.07), _r("refrigerator", 0.03), _r("book", 0.05, 1, 4, True),
        _r("cabinet", 0.2)),
        hosts=("garage", "bedroom", "kitchen"), mixes=("utility_room",), pictures=(0, 1)),
    RoomType("television_room", 9.0, 2.8, (10.0, 18.0), 6.8, (
        _r("tv", 1.0), _r("couch", 0.9, 1, 2), _r("tv stand", 0.6), _r("chair", 0.7, 1, 3), _r("coffee table", 0.6),
        _r("bookshelf", 0.45), _r("potted plant", 0.6, 1, 3), _r("book", 0.5, 1, 8, True), _r("vase", 0.5),
        _r("remote", 0.3, clutter=True), _r("bowl", 0.2, clutter=True), _r("cup", 0.2, clutter=True),
        _r("bottle", 0.2, clutter=True), _r("clock", 0.1, clutter=True), _r("laptop", 0.1, clutter=True)),
        mixes=("living_room", "playroom"),
        decor=(_r("radiator", 0.8, 1, 2),)),
    RoomType("utility_room", 3.0, 1.5, (4.0, 7.0), 22, (
        _r("washing machine", 0.9), _r("sink", 0.55), _r("shelf", 0.5), _r("cabinet", 0.3),
        _r("bottle", 0.25, 1, 3, True), _r("box", 0.2), _r("umbrella", 0.1), _r("potted plant", 0.1),
        _r("towel", 0.4)),
        mixes=("storage_room", "pantry_room"), pictures=(1, 2),
        decor=(_r("radiator", 0.5), _r("laundry basket", 0.6), _r("waste bin", 0.2))),
)

ROOM_TYPES: dict[str, RoomType] = {t.name: t for t in _TYPES}

#: The 19 scene categories of the Stanford 3D Scene Graph data, in its alphabetical order.
STANFORD_ROOM_TYPES: tuple[str, ...] = tuple(sorted(ROOM_TYPES))

#: Small rooms that are pleasant only when they are small.
SMALL_TYPES = frozenset({"closet", "pantry_room", "storage_room", "utility_room", "bathroom"})


def room_type(name: str) -> RoomType:
    """Look up a room type by its name; unknown names raise with a suggestion."""
    try:
        return ROOM_TYPES[name]
    except KeyError:
        raise UnknownNameError("room type", name, ROOM_TYPES) from None
