"""Doors: which rooms a floor's doors join, and where in their shared wall each one goes.

Every room with a corridor wall opens onto the corridor, except some that open off a neighbour
instead (a dining room off the kitchen, a study off the living room); a room carved out of a host
opens into it (a front corner may open onto the corridor instead). The rest join the floor's doors
by a growing tree from the corridor or the most public room; then kitchens, dining and living rooms
side by side get an open-plan opening (no wall at all between them), some of them open wide onto
the corridor or hall, and some neighbours get a second door (loops). Each of these choices is drawn
per room or per neighbouring pair (`_second_door_p`), so floors of one room count rarely share a
door graph. The ground floor gets an entrance from outside.
"""

from __future__ import annotations

import numpy as np

from scenes.errors import FloorplanError
from scenes.floorplan.plan import (DOOR_MARGIN, _PUBLIC, STAIR_RUN, DoorPlan, FloorLayout, RoomPlan,
                                   exterior, shared_between)
from scenes.room_types import ROOM_TYPES
from scenes.spec import ApartmentSpec

_HUB_ORDER = ("living_room", "lobby", "kitchen", "dining_room", "television_room")
_OPEN_PLAN = frozenset({"living_room", "kitchen", "dining_room"})
_HALLS = frozenset({"lobby", "corridor"})
_ENTRANCE_ORDER = ("lobby", "corridor", "living_room", "kitchen", "dining_room", "television_room")
_OFF_NEIGHBOUR = frozenset({"dining_room", "kitchen", "home_office", "television_room", "playroom", "bedroom",
                            "childs_room", "living_room", "utility_room", "exercise_room", "staircase",
                            "bathroom", "closet", "storage_room", "empty_room"})
_PRIVATE_SMALL = frozenset({"bathroom", "closet", "pantry_room", "storage_room", "corridor"})
# Probabilities that a kitchen, dining or living room pair shares one space (no wall), and that
# one of them opens wide onto a hall: together about half of all homes get an open-plan living area.
_OPEN_PLAN_P = 0.22
_WIDE_P = 0.12
_SECOND_DOOR = frozenset({"living_room", "kitchen", "dining_room", "television_room", "home_office", "playroom",
                          "lobby", "utility_room", "exercise_room"})


def door_interval(floor: FloorLayout, a: int, b: int, spec: ApartmentSpec,
                  width: float | None = None) -> tuple[str, float, float, float] | None:
    """Where the centre of a door (of `width`, default the spec's) between rooms a and b may go:
    (axis, coord, lo, hi) on the longest wall they share that has room, or None."""
    t = spec.wall_thickness
    w = spec.door_width if width is None else width
    best = None
    for axis, coord, lo, hi in shared_between(floor, a, b):
        half = w / 2 + t / 2 + DOOR_MARGIN + 0.05
        lo, hi = lo + half, hi - half
        ok = True
        for i in (a, b):
            r = floor.rooms[i]
            if r.type != "staircase":
                continue
            c = r.bbox
            if axis == "y":
                # Doors on a staircase's side walls must open onto its landing, clear of the flight.
                lo = max(lo, c.y0 + t / 2 + STAIR_RUN + w / 2 + 0.1)
            elif abs(coord - c.y0) < 1e-6:
                ok = False  # the flight fills the staircase's back
        if ok and hi >= lo and (best is None or hi - lo > best[3] - best[2]):
            best = (axis, coord, lo, hi)
    return best


def _doors(floor: FloorLayout, spec: ApartmentSpec, door_need: float, rng: np.random.Generator) -> list[DoorPlan]:
    rooms = floor.rooms
    if len(rooms) == 1:
        return []
    types = [r.type for r in rooms]
    ci = types.index("corridor") if "corridor" in types else None
    joined: dict[tuple[int, int], str] = {}
    _host_doors(floor, spec, ci, joined, rng)
    off = _corridor_doors(floor, spec, ci, joined, rng) if ci is not None else set()
    _join_the_rest(floor, spec, ci, off, joined, rng)
    kinds = _open_plan_and_second_doors(floor, spec, joined, rng)
    return [_door_plan(floor, spec, a, b, kind, rng) for (a, b), kind in kinds.items()]


def _hub(rooms: list[RoomPlan]) -> int:
    for name in ("corridor",) + _HUB_ORDER:
        for i, r in enumerate(rooms):
            if r.type == name:
                return i
    return max(range(len(rooms)), key=lambda i: rooms[i].bbox.area)


def _host_doors(floor: FloorLayout, spec: ApartmentSpec, ci: int | None, joined: dict[tuple[int, int], str],
                rng: np.random.Generator) -> None:
    """A door for every carved room: into its host, or (a hall closet) onto the corridor `ci`."""
    rooms = floor.rooms
    for i, r in enumerate(rooms):
        if r.host is not None:
            if (r.corner == "front" and ci is not None and r.type != "bathroom" and rng.random() < 0.5
                    and door_interval(floor, ci, i, spec) is not None):
                joined[(ci, i)] = "door"  # a hall closet: the corner opens onto the corridor, not into its host
                continue
            if door_interval(floor, i, r.host, spec) is None:
                raise FloorplanError(f"floor {floor.index}: no room for a door between {r.type} and its host "
                                     f"{rooms[r.host].type}")
            joined[(i, r.host)] = "door"  # the leaf folds into the host


def _corridor_doors(floor: FloorLayout, spec: ApartmentSpec, ci: int, joined: dict[tuple[int, int], str],
                    rng: np.random.Generator) -> set[int]:
    """Doors onto the corridor `ci`; returns the rooms that open off a neighbour instead."""
    rooms = floor.rooms
    n = len(rooms)
    types = [r.type for r in rooms]
    off: set[int] = set()
    for i, r in enumerate(rooms):
        if i == ci or (r.host is not None and not (r.corner == "front" and r.type == "bathroom")):
            continue
        # Some rooms open only off a neighbour (a dining room off the kitchen, a study off the
        # living room), as in real flats; the tree below then reaches them through it.
        if r.host is None and r.type in _OFF_NEIGHBOUR and rng.random() < 0.6 and any(
                j != ci and rooms[j].host is None and _may_lead(types[j], r.type)
                and door_interval(floor, i, j, spec) is not None for j in range(n) if j != i):
            off.add(i)
            continue
        if door_interval(floor, ci, i, spec) is not None:
            joined[(ci, i)] = "door"
    return off


def _join_the_rest(floor: FloorLayout, spec: ApartmentSpec, ci: int | None, off: set[int],
                   joined: dict[tuple[int, int], str], rng: np.random.Generator) -> None:
    """Doors, one at a time, from the rooms the hub reaches to those it does not, until it reaches all."""
    rooms = floor.rooms
    n = len(rooms)
    types = [r.type for r in rooms]
    hub = _hub(rooms)
    while True:
        comp = _component(hub, n, joined)
        missing = [i for i in range(n) if i not in comp]
        if not missing:
            break
        cands = []
        for u in sorted(comp):
            if rooms[u].host is not None:
                continue  # nothing is reached through a carved room
            for v in missing:
                if rooms[v].host is not None and rooms[v].host != u:
                    continue
                iv = door_interval(floor, u, v, spec)
                if iv is None:
                    continue
                hosts = ROOM_TYPES[types[v]].hosts
                cands.append(((v in off and u == ci, types[u] not in hosts, types[u] not in _PUBLIC), u, v))
        if not cands:
            raise FloorplanError(f"floor {floor.index}: rooms {types} cannot all be joined by doors")
        # A room with a host type among its neighbours opens off one of them; otherwise any
        # neighbour will do, a public one more often (real plans differ in which room leads on).
        best = min(c[0][:2] for c in cands)
        cands = [c for c in cands if c[0][:2] == best]
        w = np.array([2.0 if not c[0][2] else 1.0 for c in cands])
        _, u, v = cands[int(rng.choice(len(cands), p=w / w.sum()))]
        joined[(u, v)] = "door"


def _component(start: int, n: int, joined: dict[tuple[int, int], str]) -> set[int]:
    adj: dict[int, set[int]] = {i: set() for i in range(n)}
    for a, b in joined:
        adj[a].add(b)
        adj[b].add(a)
    seen, todo = {start}, [start]
    while todo:
        for v in adj[todo.pop()]:
            if v not in seen:
                seen.add(v)
                todo.append(v)
    return seen


def _open_plan_and_second_doors(floor: FloorLayout, spec: ApartmentSpec, joined: dict[tuple[int, int], str],
                                rng: np.random.Generator) -> dict[tuple[int, int], str]:
    """The `joined` pairs, some made wall-free (open plan), with second doors added: pair -> kind."""
    rooms = floor.rooms
    n = len(rooms)
    types = [r.type for r in rooms]
    t = spec.wall_thickness
    kinds: dict[tuple[int, int], str] = dict(joined)
    for a in range(n):
        for b in range(a + 1, n):
            ta, tb = types[a], types[b]
            if rooms[a].host is not None or rooms[b].host is not None:
                continue
            ivs = shared_between(floor, a, b)
            if not ivs:
                continue
            pair = {ta, tb}
            if pair <= _OPEN_PLAN or (len(pair & _OPEN_PLAN) == 1 and "lobby" in pair):
                longest = max(ivs, key=lambda s: s[3] - s[2])
                if longest[3] - longest[2] - t >= 1.8 and rng.random() < _OPEN_PLAN_P:
                    for k in ((a, b), (b, a)):
                        kinds.pop(k, None)
                    kinds[(a, b)] = "wall-free"
                    continue
            if (a, b) in joined or (b, a) in joined:
                continue
            p = _second_door_p(pair)
            if p > 0.0 and rng.random() < p and door_interval(floor, a, b, spec) is not None:
                kinds[(a, b)] = "door"
    return kinds


def _door_plan(floor: FloorLayout, spec: ApartmentSpec, a: int, b: int, kind: str,
               rng: np.random.Generator) -> DoorPlan:
    """The door between rooms `a` and `b`: a wall-free opening, a wide opening, or a door."""
    t = spec.wall_thickness
    types = [r.type for r in floor.rooms]
    if kind == "wall-free":
        axis, coord, lo, hi = max(shared_between(floor, a, b), key=lambda s: s[3] - s[2])
        return DoorPlan(a, b, axis, coord, (lo + hi) / 2, hi - lo - t, "opening", open_wall=True)
    pair = {types[a], types[b]}
    if pair & _HALLS and pair & _OPEN_PLAN and rng.random() < _WIDE_P:
        width = float(rng.uniform(1.4, 2.2))
        iv = door_interval(floor, a, b, spec, width)
        if iv is not None:
            axis, coord, lo, hi = iv
            return DoorPlan(a, b, axis, coord, float(rng.uniform(lo, hi)), width, "opening")
    axis, coord, lo, hi = door_interval(floor, a, b, spec)
    return DoorPlan(a, b, axis, coord, float(rng.uniform(lo, hi)), spec.door_width)


def _may_lead(via: str, room: str) -> bool:
    """Whether a room of type `room` may open only off a neighbour of type `via`."""
    if room == "bathroom":
        return via in ("bedroom", "childs_room")  # an en-suite bathroom
    return via not in ("staircase", "bathroom", "closet", "pantry_room", "storage_room")


def _second_door_p(pair: set[str]) -> float:
    """Probability that two neighbouring rooms not yet joined get a door between them (a loop)."""
    if "bathroom" in pair and pair & {"bedroom", "childs_room"} and len(pair) == 2:
        return 0.5  # an en-suite bathroom that also opens onto the hall, or a shared one
    if "corridor" in pair:
        # A room that opens off a neighbour may still have a door onto the corridor too.
        return 0.4 if not pair & _PRIVATE_SMALL - {"corridor"} else 0.25
    if "staircase" in pair:
        return 0.2 if pair & _PUBLIC else 0.0
    if pair <= _PRIVATE_SMALL:
        return 0.0
    if pair & {"closet", "storage_room", "pantry_room"}:
        return 0.25  # a closet or store room that opens off a room beside it as well
    if "bathroom" in pair:
        return 0.1
    if pair & _SECOND_DOOR:
        return 0.5
    if pair <= {"bedroom", "childs_room"}:
        return 0.2  # connecting bedrooms are rarer
    return 0.35


def _entrance(floor: FloorLayout, spec: ApartmentSpec, door_need: float, rng: np.random.Generator) -> DoorPlan:
    """The front door: in an exterior wall of the hall, the corridor or the most public room that has one."""
    t = spec.wall_thickness
    rank = {n: k for k, n in enumerate(_ENTRANCE_ORDER)}
    order = sorted(range(len(floor.rooms)), key=lambda i: (rank.get(floor.rooms[i].type, len(rank)), i))
    half = spec.door_width / 2 + t / 2 + DOOR_MARGIN + 0.05
    for i in order:
        r = floor.rooms[i]
        if r.type == "staircase" or r.host is not None:
            continue
        ivs = [(axis, coord, lo + half, hi - half) for axis, coord, lo, hi, _ in exterior(floor, i)
               if hi - lo >= 2 * half]
        if ivs:
            axis, coord, lo, hi = ivs[int(rng.integers(len(ivs)))]
            return DoorPlan(i, -1, axis, coord, float(rng.uniform(lo, hi)), spec.door_width, "entrance")
    raise FloorplanError(f"floor {floor.index}: no exterior wall has room for an entrance door")
