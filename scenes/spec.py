"""`ApartmentSpec`: what apartment to generate, validated before any work starts."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from scenes.errors import SpecError, UnknownNameError, did_you_mean
from scenes.room_types import ROOM_TYPES, room_type

#: Rooms a floor may hold at most (beyond that a single corridor spine gets implausibly long).
MAX_ROOMS_PER_FLOOR = 16
MAX_FLOORS = 5


@dataclass(frozen=True)
class ApartmentSpec:
    """Everything that decides an apartment; the same spec always gives the same bytes.

    Fields left as ``None`` are drawn from `seed`, so ``ApartmentSpec(seed=7)`` is a complete,
    varied apartment.

    Attributes
    ----------
    seed : int
        Seed of every random choice (>= 0).
    floors : int or None
        Number of floors, 1 to 5; each floor of a multi-floor building gets a staircase room.
    rooms : int or None
        Total number of rooms over all floors, corridors and staircases included
        (``len(scene.rooms)``). Exclusive with `program`.
    program : tuple of str or None
        Room types to build, e.g. ``("kitchen", "bedroom", "bathroom")``; corridors and
        staircases are added where the layout needs them. Exclusive with `rooms`.
    footprint : tuple of float or None
        (width x, depth y) of every floor in metres; ``None`` sizes it to the program.
    multifunctional_share : float
        Probability that a room able to serve two functions does (a bedroom that is also a home
        office), in [0, 1].
    clutter : float
        Amount of small optional items (cups, books, bottles), in [0, 1]; 0.5 is a lived-in home.
    floor_height : float
        Floor-to-ceiling height in metres, 2.2 to 4.0.
    slab_thickness : float
        Thickness of the slab between floors in metres, 0.1 to 0.5.
    wall_thickness : float
        Wall thickness in metres, 0.06 to 0.4.
    door_width : float
        Clear width of door openings in metres, 0.7 to 1.4.
    """

    seed: int = 0
    floors: int | None = None
    rooms: int | None = None
    program: tuple[str, ...] | None = None
    footprint: tuple[float, float] | None = None
    multifunctional_share: float = 0.15
    clutter: float = 0.5
    floor_height: float = 2.7
    slab_thickness: float = 0.2
    wall_thickness: float = 0.12
    door_width: float = 0.9

    def __post_init__(self) -> None:
        if self.program is not None and not isinstance(self.program, tuple):
            object.__setattr__(self, "program", tuple(self.program))
        if self.footprint is not None and not isinstance(self.footprint, tuple):
            object.__setattr__(self, "footprint", tuple(self.footprint))
        self.validate()

    def validate(self) -> None:
        """Raise `SpecError` naming the first bad field; checks that need no layout work."""
        _integer("seed", self.seed, 0, 2**63 - 1)
        if self.floors is not None:
            _integer("floors", self.floors, 1, MAX_FLOORS)
        if self.rooms is not None:
            _integer("rooms", self.rooms, 1, MAX_ROOMS_PER_FLOOR * (self.floors or MAX_FLOORS))
        if self.rooms is not None and self.program is not None:
            raise SpecError("rooms", self.rooms, "give either rooms or program, not both")
        _number("multifunctional_share", self.multifunctional_share, 0.0, 1.0)
        _number("clutter", self.clutter, 0.0, 1.0)
        _number("floor_height", self.floor_height, 2.2, 4.0)
        _number("slab_thickness", self.slab_thickness, 0.1, 0.5)
        _number("wall_thickness", self.wall_thickness, 0.06, 0.4)
        _number("door_width", self.door_width, 0.7, 1.4)
        if self.footprint is not None:
            if len(self.footprint) != 2:
                raise SpecError("footprint", self.footprint, "must be (width, depth) in metres")
            for v in self.footprint:
                _number("footprint", v, 2.0, 200.0, shown=self.footprint)
        floors = self.floors or 1
        if self.rooms is not None and floors > 1 and self.rooms < 2 * floors:
            raise SpecError("rooms", self.rooms, f"a {floors}-floor building needs a staircase and one more room "
                                                 f"on each floor: rooms >= {2 * floors}")
        if self.program is not None:
            if not self.program:
                raise SpecError("program", self.program, "must name at least one room type")
            for i, name in enumerate(self.program):
                if not isinstance(name, str) or not name.strip():
                    raise SpecError("program", self.program, f"entry {i + 1} is empty: name one room type per "
                                                             f"entry, separated by single commas (kitchen,bedroom)")
                if name not in ROOM_TYPES:
                    raise SpecError("program", self.program, f"unknown room type {name!r}."
                                    f"{did_you_mean(name, ROOM_TYPES)} Known: {', '.join(sorted(ROOM_TYPES))}")
            for name in self.program:
                t = room_type(name)
                if t.unique and self.program.count(name) > 1:
                    raise SpecError("program", self.program, f"at most one {name} per apartment")
            if len(self.program) > MAX_ROOMS_PER_FLOOR * floors:
                raise SpecError("program", self.program, f"{len(self.program)} rooms on {floors} floor(s); "
                                f"at most {MAX_ROOMS_PER_FLOOR} per floor")
            if self.footprint is not None:
                need = sum(room_type(n).min_area for n in self.program) + (
                    room_type("staircase").min_area * floors if floors > 1 else 0.0)
                have = self.footprint[0] * self.footprint[1] * floors
                if need > have:
                    raise SpecError("footprint", self.footprint, f"{have:.1f} m^2 over {floors} floor(s) cannot hold "
                                    f"the program, whose rooms need at least {need:.1f} m^2")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field (tuples become lists)."""
        d = asdict(self)
        for k in ("program", "footprint"):
            if d[k] is not None:
                d[k] = list(d[k])
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ApartmentSpec:
        """Inverse of `to_dict`; unknown keys raise with the valid ones."""
        names = {f.name for f in fields(cls)}
        for k in data:
            if k not in names:
                raise SpecError(k, data[k], f"not a spec field.{did_you_mean(k, names)} Fields: {', '.join(sorted(names))}")
        return cls(**data)

    def with_seed(self, seed: int) -> ApartmentSpec:
        return replace(self, seed=seed)


def _integer(field: str, value: Any, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(field, value, f"must be an integer in [{lo}, {hi}]")
    if not lo <= value <= hi:
        raise SpecError(field, value, f"must be in [{lo}, {hi}]")


def _number(field: str, value: Any, lo: float, hi: float, shown: Any = None) -> None:
    shown = value if shown is None else shown
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(field, shown, f"must be a finite number in [{lo}, {hi}]")
    if not lo <= value <= hi:
        raise SpecError(field, shown, f"must be in [{lo}, {hi}]")


#: Named presets: plain entries, each smoke-tested.
PRESETS: dict[str, ApartmentSpec] = {
    "tiny": ApartmentSpec(floors=1, rooms=3, clutter=0.3),
    "small": ApartmentSpec(floors=1, rooms=6),
    "two-floor": ApartmentSpec(floors=2, rooms=12),
    "large": ApartmentSpec(floors=3, rooms=24),
}


def preset(name: str, **overrides: Any) -> ApartmentSpec:
    """A named preset with fields overridden, e.g. ``preset("small", seed=3)``."""
    if name not in PRESETS:
        raise UnknownNameError("preset", name, PRESETS)
    return replace(PRESETS[name], **overrides)
