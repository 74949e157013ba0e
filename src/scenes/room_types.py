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
    """

    category: str
    p: float
    count: tuple[int, int] = (1, 1)
    clutter: bool = False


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
        Relative frequency when a room program is sampled (0: only added by the layout).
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

    @property
    def title(self) -> str:
        """Human wording of the name: ``"living room"``, ``"child's room"``."""
        return "child's room" if self.name == "childs_room" else self.name.replace("_", " ")


def _r(category: str, p: float, lo: int = 1, hi: int | None = None, clutter: bool = False) -> ObjectRule:
    return ObjectRule(category, p, (lo, lo if hi is None else hi), clutter)


_TYPES: tuple[RoomType, ...] = (
    RoomType("bathroom", 3.0, 1.5, (4.0, 8.0), 7, (
        _r("toilet", 0.95), _r("sink", 0.95), _r("bathtub", 0.45), _r("cabinet", 0.2),
        _r("toothbrush", 0.5, 1, 2, True), _r("bottle", 0.5, 1, 3, True), _r("hair drier", 0.25, clutter=True),
        _r("cup", 0.2, clutter=True)),
        hosts=("bedroom", "childs_room")),
    RoomType("bedroom", 8.0, 2.5, (10.0, 16.0), 14, (
        _r("bed", 1.0), _r("nightstand", 0.6, 1, 2), _r("wardrobe", 0.6), _r("chair", 0.3), _r("desk", 0.15),
        _r("tv", 0.2), _r("book", 0.4, 1, 2, True), _r("clock", 0.3, clutter=True), _r("laptop", 0.2, clutter=True),
        _r("cell phone", 0.25, clutter=True), _r("potted plant", 0.2, clutter=True),
        _r("suitcase", 0.2, clutter=True), _r("backpack", 0.15, clutter=True), _r("teddy bear", 0.1, clutter=True),
        _r("handbag", 0.15, clutter=True)),
        mixes=("home_office", "television_room", "exercise_room", "storage_room")),
    RoomType("childs_room", 7.0, 2.4, (8.0, 12.0), 3.5, (
        _r("bed", 1.0), _r("teddy bear", 0.8, 1, 3), _r("desk", 0.5), _r("chair", 0.5), _r("bookshelf", 0.4),
        _r("nightstand", 0.3), _r("book", 0.6, 1, 4, True), _r("sports ball", 0.5, clutter=True),
        _r("skateboard", 0.2, clutter=True), _r("backpack", 0.4, clutter=True), _r("clock", 0.2, clutter=True)),
        mixes=("playroom",)),
    RoomType("closet", 1.2, 1.0, (1.5, 3.5), 6, (
        _r("suitcase", 0.4), _r("backpack", 0.3), _r("handbag", 0.3), _r("umbrella", 0.25), _r("shelf", 0.2),
        _r("box", 0.2)),
        hosts=("bedroom", "childs_room", "home_office", "living_room", "lobby"), max_objects=3),
    RoomType("corridor", 2.0, 1.0, (4.0, 20.0), 0, (
        _r("potted plant", 0.2), _r("bench", 0.1), _r("umbrella", 0.1), _r("clock", 0.15), _r("backpack", 0.05)),
        max_objects=2),
    RoomType("dining_room", 8.0, 2.6, (10.0, 16.0), 5, (
        _r("dining table", 1.0), _r("chair", 1.0, 2, 4), _r("cabinet", 0.3), _r("bowl", 0.35, 1, 2, True),
        _r("cup", 0.3, 1, 3, True), _r("wine glass", 0.3, 1, 3, True), _r("bottle", 0.2, clutter=True),
        _r("vase", 0.3, clutter=True), _r("potted plant", 0.2, clutter=True), _r("clock", 0.15, clutter=True)),
        mixes=("living_room", "kitchen")),
    RoomType("empty_room", 5.0, 2.0, (6.0, 12.0), 3, (
        _r("box", 0.25, 1, 2), _r("chair", 0.1), _r("potted plant", 0.05)), max_objects=2),
    RoomType("exercise_room", 8.0, 2.6, (10.0, 16.0), 2.5, (
        _r("treadmill", 0.7), _r("bench", 0.5), _r("sports ball", 0.5, 1, 2), _r("tennis racket", 0.3),
        _r("baseball bat", 0.2), _r("bicycle", 0.3), _r("bottle", 0.4, clutter=True), _r("tv", 0.3),
        _r("potted plant", 0.2, clutter=True), _r("clock", 0.2, clutter=True)),
        mixes=("television_room", "storage_room")),
    RoomType("garage", 15.0, 3.2, (18.0, 30.0), 2, (
        _r("car", 0.7), _r("bicycle", 0.6, 1, 2), _r("motorcycle", 0.2), _r("shelf", 0.6, 1, 2), _r("box", 0.5, 1, 3),
        _r("suitcase", 0.15), _r("skateboard", 0.15, clutter=True), _r("sports ball", 0.2, clutter=True),
        _r("bottle", 0.2, clutter=True)),
        ground_only=True, unique=True, mixes=("storage_room", "exercise_room", "utility_room")),
    RoomType("home_office", 6.0, 2.2, (7.0, 12.0), 5, (
        _r("desk", 1.0), _r("chair", 1.0), _r("laptop", 0.6, clutter=True), _r("keyboard", 0.5, clutter=True),
        _r("mouse", 0.5, clutter=True), _r("tv", 0.3), _r("bookshelf", 0.5), _r("book", 0.6, 1, 4, True),
        _r("cell phone", 0.3, clutter=True), _r("cup", 0.4, clutter=True), _r("potted plant", 0.3, clutter=True),
        _r("clock", 0.2, clutter=True), _r("scissors", 0.15, clutter=True), _r("cabinet", 0.2)),
        mixes=("bedroom", "storage_room")),
    RoomType("kitchen", 6.0, 2.2, (8.0, 14.0), 3, (
        _r("refrigerator", 0.95), _r("oven", 0.9), _r("counter", 1.0, 1, 2), _r("sink", 0.7),
        _r("microwave", 0.5, clutter=True), _r("toaster", 0.3, clutter=True), _r("bowl", 0.3, clutter=True),
        _r("cup", 0.3, 1, 2, True), _r("bottle", 0.3, clutter=True), _r("wine glass", 0.1, clutter=True),
        _r("banana", 0.15, clutter=True), _r("apple", 0.15, 1, 2, True), _r("orange", 0.1, clutter=True),
        _r("dining table", 0.2), _r("chair", 0.2, 2, 3), _r("potted plant", 0.1, clutter=True),
        _r("clock", 0.15, clutter=True), _r("cake", 0.05, clutter=True)),
        mixes=("dining_room",)),
    RoomType("living_room", 12.0, 3.0, (16.0, 28.0), 3, (
        _r("couch", 0.95), _r("coffee table", 0.6), _r("tv", 0.7), _r("tv stand", 0.5), _r("chair", 0.5, 1, 2),
        _r("bookshelf", 0.3), _r("book", 0.3, 1, 2, True), _r("potted plant", 0.4, 1, 2), _r("remote", 0.3, clutter=True),
        _r("vase", 0.2, clutter=True), _r("clock", 0.25, clutter=True), _r("laptop", 0.1, clutter=True),
        _r("cup", 0.15, clutter=True), _r("teddy bear", 0.05, clutter=True)),
        mixes=("dining_room", "television_room", "playroom", "home_office")),
    RoomType("lobby", 6.0, 2.0, (8.0, 15.0), 4, (
        _r("bench", 0.5), _r("couch", 0.3), _r("chair", 0.4, 1, 2), _r("potted plant", 0.6, 1, 2), _r("clock", 0.4),
        _r("umbrella", 0.3, clutter=True), _r("vase", 0.2, clutter=True), _r("cabinet", 0.2),
        _r("backpack", 0.1, clutter=True)),
        ground_only=True, unique=True, mixes=("living_room",)),
    RoomType("pantry_room", 1.5, 1.0, (2.0, 4.0), 2.5, (
        _r("shelf", 0.9, 1, 2), _r("bottle", 0.6, 1, 4, True), _r("bowl", 0.4, clutter=True),
        _r("banana", 0.3, clutter=True), _r("apple", 0.3, clutter=True), _r("orange", 0.3, clutter=True),
        _r("cake", 0.1, clutter=True), _r("box", 0.3)),
        hosts=("kitchen", "dining_room")),
    RoomType("playroom", 8.0, 2.6, (9.0, 14.0), 2.5, (
        _r("teddy bear", 0.8, 1, 3), _r("sports ball", 0.6, 1, 3), _r("bookshelf", 0.3), _r("book", 0.4, clutter=True),
        _r("chair", 0.4, 1, 2), _r("desk", 0.2), _r("skateboard", 0.3, clutter=True), _r("backpack", 0.2, clutter=True),
        _r("tv", 0.2), _r("couch", 0.2), _r("box", 0.3)),
        mixes=("childs_room", "television_room")),
    RoomType("staircase", 9.0, 2.3, (10.0, 12.0), 0, (
        _r("potted plant", 0.15), _r("clock", 0.1)), max_objects=1),
    RoomType("storage_room", 2.0, 1.2, (3.0, 6.0), 4, (
        _r("shelf", 0.8, 1, 2), _r("box", 0.7, 1, 4), _r("suitcase", 0.4), _r("bicycle", 0.15), _r("backpack", 0.2),
        _r("umbrella", 0.1), _r("bottle", 0.2, clutter=True), _r("cabinet", 0.2)),
        hosts=("garage", "bedroom", "kitchen"), mixes=("utility_room",)),
    RoomType("television_room", 9.0, 2.8, (10.0, 18.0), 3, (
        _r("tv", 1.0), _r("couch", 0.9), _r("tv stand", 0.6), _r("chair", 0.4, 1, 2), _r("coffee table", 0.5),
        _r("remote", 0.6, clutter=True), _r("potted plant", 0.3, clutter=True), _r("clock", 0.2, clutter=True),
        _r("bottle", 0.1, clutter=True), _r("cup", 0.2, clutter=True), _r("book", 0.2, clutter=True)),
        mixes=("living_room", "playroom")),
    RoomType("utility_room", 3.0, 1.5, (4.0, 7.0), 3, (
        _r("washing machine", 0.9), _r("sink", 0.4), _r("shelf", 0.5), _r("cabinet", 0.3),
        _r("bottle", 0.5, 1, 3, True), _r("box", 0.2), _r("umbrella", 0.1)),
        mixes=("storage_room", "pantry_room")),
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
