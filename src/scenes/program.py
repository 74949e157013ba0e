"""Room programs: which rooms each floor of a building holds, drawn from the spec and a seed.

The program decides the room-type shares of generated homes (calibrated against the Stanford 3D
Scene Graph statistics, see `scenes.stats`); `scenes.floorplan` then lays a program out.
"""

from __future__ import annotations

import numpy as np

from scenes.room_types import ROOM_TYPES, room_type
from scenes.spec import ApartmentSpec

CORRIDOR_MIN_ROOMS = 5  # a floor with this many rooms (staircase included) gets a corridor

# How public a room is: lower ranks go to lower floors and become hubs.
_PUBLIC_RANK = {
    "garage": 0, "lobby": 0, "living_room": 1, "kitchen": 1, "dining_room": 1, "pantry_room": 1,
    "television_room": 2, "utility_room": 2, "storage_room": 3, "exercise_room": 3, "home_office": 3,
    "playroom": 3, "empty_room": 3, "bathroom": 4, "closet": 5, "childs_room": 5, "bedroom": 5,
}


def sample_program(spec: ApartmentSpec, rng: np.random.Generator) -> list[list[tuple[str, str | None]]]:
    """Room types per floor, as (type, secondary type or None), staircases and corridors included."""
    if spec.floors is not None:
        floors = spec.floors
    elif spec.program is not None:
        floors = 1  # a given program is one flat unless floors says otherwise
    else:
        floors = int(rng.choice([1, 2, 3], p=[0.62, 0.32, 0.06]))
    if spec.program is not None:
        per_floor = _assign_floors(list(spec.program), floors)
        auto = [["staircase"] if floors > 1 and "staircase" not in f else [] for f in per_floor]
        counts = [len(f) + len(a) for f, a in zip(per_floor, auto)]
        corridor = max(counts) >= CORRIDOR_MIN_ROOMS
        types = [a + f + (["corridor"] if corridor and "corridor" not in f else []) for f, a in zip(per_floor, auto)]
    else:
        total = spec.rooms if spec.rooms is not None else floors * int(rng.integers(4, 10))
        counts = [total // floors + (1 if i < total % floors else 0) for i in range(floors)]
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
    if floors == 1:
        must = ["living_room", "kitchen", "bathroom", "bedroom"]
    elif floor == 0:
        must = ["living_room", "kitchen", "bathroom"]
    else:
        must = ["bedroom", "bathroom", "bedroom"]
    chosen = must[:k]
    names = sorted(n for n, t in ROOM_TYPES.items() if t.weight > 0)
    while len(chosen) < k:
        w = np.array([
            0.0 if (ROOM_TYPES[n].ground_only and floor > 0) or (ROOM_TYPES[n].unique and n in used + chosen)
            else ROOM_TYPES[n].weight for n in names])
        chosen.append(names[int(rng.choice(len(names), p=w / w.sum()))])
    return chosen
