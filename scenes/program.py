"""Room programs: which rooms each floor of a building holds, drawn from the spec and a seed.

The program decides the room-type shares of generated homes; `scenes.floorplan` lays a program
out and never adds or drops rooms, so the shares drawn here are the shares generated. They are
calibrated against the Stanford 3D Scene Graph homes (`scenes.reference`, checked by
``simharness generate --stats``): corridors, halls and staircases are rooms of the program
(14%, 3% and 8% of real rooms), bathrooms are the most common room (17%), one kitchen serves a
dwelling.

Default buildings: 1 to 4 floors (40%, 40%, 17%, 3%), 4 to 10 rooms on a one-floor flat and 7 to
9 per floor of a house (fewer leave a house floor of a corridor, a staircase and four rooms or
less, whose door graphs fall into a handful of shapes), so a typical default scene has 6 to 24
rooms (14.5 on average, against 20.8 in the reference buildings: smaller homes keep a default
scene cheap to render and tour). A spec that gives the rooms of a house spreads them over its
floors nearly evenly, each floor within one room of an even share.
"""

from __future__ import annotations

import numpy as np

from scenes.room_types import ROOM_TYPES, room_type
from scenes.spec import MAX_ROOMS_PER_FLOOR, ApartmentSpec

CORRIDOR_MIN_ROOMS = 5  # a floor with this many rooms (staircase included) gets a corridor

#: Default number of floors and its probabilities.
FLOOR_CHOICES = ((1, 0.40), (2, 0.40), (3, 0.17), (4, 0.03))
#: Default rooms (staircase and corridor included), inclusive ranges: a flat, and each floor of a house.
FLAT_ROOMS = (4, 10)
HOUSE_FLOOR_ROOMS = (7, 9)

# How public a room is: lower ranks go to lower floors and become hubs.
_PUBLIC_RANK = {
    "garage": 0, "lobby": 0, "living_room": 1, "kitchen": 1, "dining_room": 1, "pantry_room": 1,
    "television_room": 2, "utility_room": 2, "storage_room": 3, "exercise_room": 3, "home_office": 3,
    "playroom": 3, "empty_room": 3, "bathroom": 4, "closet": 5, "childs_room": 5, "bedroom": 5,
}
# Weight factors of the ground floor of a house (few bedrooms) and of its upper floors (no living areas).
_GROUND_FACTOR = {4: 0.6, 5: 0.25}
_UPPER_FACTOR = {0: 0.0, 1: 0.1, 2: 0.5}
# A dwelling has several bedrooms, bathrooms and closets, but a second dining room or office is rarer.
_REPEAT_FACTOR = 0.2
_REPEATABLE = frozenset({"bedroom", "bathroom", "closet"})


def sample_program(spec: ApartmentSpec, rng: np.random.Generator) -> list[list[tuple[str, str | None]]]:
    """Room types per floor, as (type, secondary type or None), staircases and corridors included.

    A given ``spec.program`` is built as it stands (two kitchens if it names two); otherwise the
    dwelling gets one kitchen and one living room on its ground floor, a bathroom on every floor,
    at least one bedroom, and the rest drawn by `RoomType.weight`. Rooms that open off a host
    (closets, pantries: `RoomType.hosts`) are drawn only onto floors that already hold a host.
    """
    if spec.floors is not None:
        floors = spec.floors
    elif spec.program is not None:
        floors = 1  # a given program is one flat unless floors says otherwise
    else:
        n, p = zip(*FLOOR_CHOICES)
        floors = int(rng.choice(n, p=p))
        if spec.rooms is not None:
            floors = max(1, min(floors, spec.rooms // 4))  # every floor keeps a few rooms besides its staircase
    if spec.program is not None:
        per_floor = _assign_floors(list(spec.program), floors)
        auto = [["staircase"] if floors > 1 and "staircase" not in f else [] for f in per_floor]
        counts = [len(f) + len(a) for f, a in zip(per_floor, auto)]
        corridor = max(counts) >= CORRIDOR_MIN_ROOMS
        types = [a + f + (["corridor"] if corridor and "corridor" not in f else []) for f, a in zip(per_floor, auto)]
    else:
        counts = _room_counts(spec, floors, rng)
        # One corridor per floor, on every floor or none (the layout runs its corridors on one line).
        corridor = max(counts) >= CORRIDOR_MIN_ROOMS
        used: list[str] = []
        types = []
        for i, n in enumerate(counts):
            fixed = (["staircase"] if floors > 1 else []) + (["corridor"] if corridor else [])
            chosen = _sample_types(n - len(fixed), i, floors, used, rng)
            used += chosen
            types.append(fixed + chosen)
    share = spec.multifunctional_share
    program = []
    for f in types:
        rooms = []
        for name in f:
            mixes = ROOM_TYPES[name].mixes
            secondary = str(rng.choice(mixes)) if mixes and rng.random() < share else None
            rooms.append((name, secondary))
        program.append(rooms)
    return program


def _room_counts(spec: ApartmentSpec, floors: int, rng: np.random.Generator) -> list[int]:
    if spec.rooms is not None:
        total = spec.rooms
        counts = [total // floors + (1 if i < total % floors else 0) for i in range(floors)]
        # The floors of a house rarely hold the same number of rooms: a few rooms move between
        # floors, each floor staying within one room of an even share and keeping its staircase
        # and one more room. Lower floors hold the more (a floor above may be shorter, one below
        # would be left with a hall).
        lo, hi = max(2, total // floors - 1), min(MAX_ROOMS_PER_FLOOR, -(-total // floors) + 1)
        for _ in range(int(rng.integers(0, floors + 1)) if floors > 1 else 0):
            a, b = (int(v) for v in rng.choice(floors, 2, replace=False))
            if counts[a] > lo and counts[b] < hi:
                counts[a] -= 1
                counts[b] += 1
        return sorted(counts, reverse=True)
    lo, hi = FLAT_ROOMS if floors == 1 else HOUSE_FLOOR_ROOMS
    return [int(rng.integers(lo, hi + 1)) for _ in range(floors)]


def _assign_floors(program: list[str], floors: int) -> list[list[str]]:
    """Spread a flat program over floors: public rooms low, private rooms high, counts even."""
    per = [[] for _ in range(floors)]
    for name in program:
        if room_type(name).ground_only:
            per[0].append(name)
    rest = sorted((n for n in program if not room_type(n).ground_only), key=lambda n: _PUBLIC_RANK.get(n, 3))
    for name in rest:
        low = min(len(p) for p in per)
        candidates = [i for i, p in enumerate(per) if len(p) == low]
        per[candidates[0] if _PUBLIC_RANK.get(name, 3) <= 2 else candidates[-1]].append(name)
    return per


def _sample_types(k: int, floor: int, floors: int, used: list[str], rng: np.random.Generator) -> list[str]:
    """`k` room types for one floor (its staircase and corridor aside)."""
    if floors == 1:
        must = ["living_room", "kitchen", "bathroom", "bedroom", "dining_room"]
    elif floor == 0:
        must = ["living_room", "kitchen", "bathroom", "dining_room"]
    else:
        must = ["bedroom", "bathroom"]
    chosen = must[:k]
    names = sorted(n for n, t in ROOM_TYPES.items() if t.weight > 0)
    factor = {} if floors == 1 else _GROUND_FACTOR if floor == 0 else _UPPER_FACTOR
    while len(chosen) < k:
        here = set(chosen)
        w = np.array([_weight(n, floor, here, used + chosen, factor) for n in names])
        chosen.append(names[int(rng.choice(len(names), p=w / w.sum()))])
    return chosen


def _weight(name: str, floor: int, here: set[str], used: list[str], factor: dict[int, float]) -> float:
    t = ROOM_TYPES[name]
    if (t.ground_only and floor > 0) or (t.unique and name in used):
        return 0.0
    if t.hosts and name != "bathroom" and not here & set(t.hosts):
        return 0.0  # a closet or pantry opens off a room of its own floor
    repeat = _REPEAT_FACTOR if name in used and name not in _REPEATABLE else 1.0
    return t.weight * factor.get(_PUBLIC_RANK.get(name, 3), 1.0) * repeat
