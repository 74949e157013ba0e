"""The lounge group: a couch facing a TV across a coffee table, armchairs at the table's ends."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from scenes.catalog import category
from scenes.placement.contents import first_variant
from scenes.placement.occupancy import Occupancy
from scenes.placement.single import SinglePlacer
from scenes.placement.site import (GAP, GROUP_TRIES, MAX_HEADING, WALL_GAP, Placed, Pose, WallRun, beside,
                                   footprint, local_to_world, wall_pose, wall_scan)

VIEW = (1.2, 6.0)  # (min, max) free distance from the couch's front to the TV's front (m)
VIEW_BEST = 3.3  # the wall-to-wall distance a couch and its TV are most often found at (m)


@dataclass
class _Lounge:
    """A lounge group's pieces, built before any is placed, and what its attempts share.

    Attributes
    ----------
    couch : Placed
    on_stand, on_wall : Placed or None
        The TV built to stand on its stand (None without a TV or a stand) and to hang on the wall
        (None without a TV).
    base, table : Placed or None
        The TV stand and the coffee table, None where the room has none.
    chairs : list of Placed
        The armchairs.
    gap : float
        Couch front to coffee table (m).
    z_tv : float
        Height of a wall-hung TV's centre over the floor (m).
    chairs_placed : int
        Armchairs that stood in the last attempt run.
    """

    couch: Placed
    on_stand: Placed | None
    on_wall: Placed | None
    base: Placed | None
    table: Placed | None
    chairs: list[Placed]
    gap: float
    z_tv: float
    chairs_placed: int = 0


def lounge_group(room: Occupancy, single: SinglePlacer, tv: bool, stand: bool, coffee: bool, n_chairs: int,
                 rng: np.random.Generator) -> int:
    """A couch facing a TV on the opposite wall across a coffee table; armchairs at the table's ends.

    A TV on its stand is tried first, then on the wall (its stand then stands elsewhere).
    Without a TV pose facing the couch, the TV is left out (the stand then stands against a
    wall elsewhere); where the couch finds no place at all, the others stand on their own.
    Returns the number of armchairs placed.
    """
    couch = first_variant(category("couch"), rng, "wall")
    if couch is None:
        return 0
    lg = _Lounge(
        couch,
        on_stand=first_variant(category("tv"), rng, "on") if tv and stand else None,
        on_wall=first_variant(category("tv"), rng, "wall_mounted") if tv else None,
        base=first_variant(category("tv stand"), rng) if stand else None,
        table=first_variant(category("coffee table"), rng) if coffee else None,
        chairs=[first_variant(category("chair"), rng) for _ in range(n_chairs)],
        gap=float(rng.choice([0.45, 0.4, 0.55])),
        z_tv=1.3 + float(rng.uniform(-0.1, 0.1)))
    if _lounge_facing(room, single, lg, rng) or _lounge_alone(room, single, lg, rng):
        return lg.chairs_placed
    # No couch at all: its companions stand as they would in a room without one.
    for name, wanted in (("tv stand", stand), ("coffee table", coffee), ("tv", tv)):
        if wanted:
            single.place(category(name), rng)
    return 0


def _lounge_facing(room: Occupancy, single: SinglePlacer, lg: _Lounge, rng: np.random.Generator) -> bool:
    """The couch facing its TV (on the stand, else on the wall), or False where no pair of walls lets it."""
    couch = lg.couch
    configs = [(lg.on_stand, lg.base), (lg.on_wall, None)] if lg.on_stand is not None else [(lg.on_wall, lg.base)]
    for screen, stood in configs:
        far = stood if stood is not None else screen
        if far is None:
            continue
        full = 1 + (screen is not None) + (stood is not None) + (lg.table is not None) + len(lg.chairs)
        pairs = [(a, b) for a in room.runs for b in room.runs
                 if float(a.n @ b.n) < -0.99 and _couch_span(a, b, couch, far) is not None]
        if pairs:
            # A couch looks at a TV a few metres away, not across a whole open-plan floor.
            sep = np.array([float((b.p0 - a.p0) @ a.n) for a, b in pairs])
            weights = np.exp(-(((sep - VIEW_BEST) / 1.0) ** 2)) + 1e-9
            # Most tries near the usual distance, the last ones at any (an odd room may have no such pair).
            picks = np.concatenate([rng.choice(len(pairs), size=GROUP_TRIES, p=weights / weights.sum()),
                                    rng.integers(len(pairs), size=GROUP_TRIES // 2)])
            uv = rng.random((len(picks), 2))
            if room.best_of((_facing(room, lg, *pairs[k], float(u), float(v), screen, stood)
                             for k, (u, v) in zip(picks, uv)), full):
                if lg.base is not None and stood is None:
                    single.place(category("tv stand"), rng)
                return True
    return False


def _facing(room: Occupancy, lg: _Lounge, a: WallRun, b: WallRun, u: float, v: float, screen: Placed | None,
            base: Placed | None) -> Callable[[], int]:
    """An attempt: the couch on run `a` (`u`: where in its span) facing `base`, or else `screen`, on
    run `b` (`v`: where in the stretch that still faces the couch), the TV on its stand or hung."""
    far = base if base is not None else screen

    def run() -> int:
        lg.chairs_placed = 0
        poses = _facing_poses(room, lg.couch, a, b, u, v, far)
        if poses is None:
            return 0
        c, f, corridor = poses
        if base is not None and screen is not None and not room.below_sills(
                footprint(*f, base.extents), 2 * GAP + base.extents[2] + screen.extents[2]):
            return 0  # the TV on its stand would stand in front of a window
        if not room.try_floor(lg.couch, *c):
            return 0
        if base is not None and not room.try_floor(base, *f):
            return 0
        if screen is not None and not (room.on_support(screen, base) if base is not None
                                       else room.hang(screen, f[0], f[1], f[2], lg.z_tv)):
            return 0
        got = 2 + (base is not None) + _lounge_members(room, lg)
        room.keep.append(corridor)
        return got

    return run


def _facing_poses(room: Occupancy, couch: Placed, a: WallRun, b: WallRun, u: float, v: float,
                  far: Placed) -> tuple[Pose, Pose, Polygon] | None:
    """(couch pose, pose of `far`, the free view between them) for `_facing`, or None where they
    would not face each other within `VIEW` and `MAX_HEADING` or a wall corner stands between them."""
    w_far, d_far = far.extents[0], far.extents[1]
    c_lo, c_hi = _couch_span(a, b, couch, far)
    s_couch = c_lo + u * (c_hi - c_lo)
    c = a.pose(s_couch, couch.extents[1])
    # The TV anywhere along its wall that still faces the couch (v: where in that stretch).
    reach = math.tan(MAX_HEADING) * (float((b.p0 - a.p0) @ a.n) - couch.extents[1] / 2 - d_far / 2)
    s_proj = b.along(np.array(c[:2]))
    s_lo = max(s_proj - reach, WALL_GAP + w_far / 2)
    s_hi = min(s_proj + reach, b.length - WALL_GAP - w_far / 2)
    if s_hi < s_lo:
        return None
    s_far = s_lo + v * (s_hi - s_lo)
    f = b.pose(s_far, d_far)
    sep = float((np.array(f[:2]) - np.array(c[:2])) @ a.n)
    off = float(abs((np.array(f[:2]) - np.array(c[:2])) @ a.t))
    view = sep - couch.extents[1] / 2 - d_far / 2
    if not VIEW[0] <= view <= VIEW[1] or math.atan2(off, sep) > MAX_HEADING:
        return None
    lo = min(s_couch - couch.extents[0] / 2, a.along(b.p0 + b.t * (s_far - w_far / 2)),
             a.along(b.p0 + b.t * (s_far + w_far / 2)))
    hi = max(s_couch + couch.extents[0] / 2, a.along(b.p0 + b.t * (s_far - w_far / 2)),
             a.along(b.p0 + b.t * (s_far + w_far / 2)))
    front = a.p0 + a.n * (WALL_GAP + couch.extents[1])
    span = [front + a.t * lo, front + a.t * hi]
    corridor = Polygon([*span, span[1] + a.n * (view - 0.02), span[0] + a.n * (view - 0.02)])
    if not room.poly.contains(corridor):
        return None  # a wall corner stands between them
    return c, f, corridor


def _lounge_alone(room: Occupancy, single: SinglePlacer, lg: _Lounge, rng: np.random.Generator) -> bool:
    """No TV faces the couch: a couch alone against a wall; its stand goes elsewhere, its TV nowhere."""
    couch = lg.couch
    poses = [p for p in (wall_pose(room.runs, couch, rng) for _ in range(GROUP_TRIES)) if p]

    def alone(pose: Pose) -> Callable[[], int]:
        def run() -> int:
            lg.chairs_placed = 0
            if not room.try_floor(couch, *pose):
                return 0
            return 1 + _lounge_members(room, lg)
        return run

    if room.best_of((alone(p) for p in poses), 1 + (lg.table is not None) + len(lg.chairs)) or \
            room.best_of((alone(p) for p in wall_scan(room.runs, couch, rng)), 1):
        if lg.base is not None:
            single.place(category("tv stand"), rng)
        return True
    return False


def _lounge_members(room: Occupancy, lg: _Lounge) -> int:
    """Coffee table and armchairs in front of the placed couch; returns how many stood."""
    couch, table = lg.couch, lg.table
    got = 0
    if table is not None:
        x, y = local_to_world(couch, 0.0, couch.extents[1] / 2 + lg.gap + table.extents[1] / 2)
        if room.try_floor(table, x, y, couch.yaw):
            got += 1
    placed_chairs = 0
    for k, chair in enumerate(lg.chairs):
        sgn = 1.0 if k == 0 else -1.0
        if table is not None and any(p is table for p in room.placed):
            lx = sgn * (table.extents[0] / 2 + 0.3 + chair.extents[1] / 2)
            x, y = local_to_world(table, lx, 0.0)
            cand = (x, y, table.yaw + sgn * math.pi / 2)
        else:
            cand = beside(couch, chair, sgn, 0.15)
        if room.try_floor(chair, *cand):
            placed_chairs += 1
    lg.chairs_placed = placed_chairs
    return got + placed_chairs


def _couch_span(a: WallRun, b: WallRun, couch: Placed, far: Placed) -> tuple[float, float] | None:
    """Where along run `a` the couch's centre may lie to face `far` (a TV or its stand) on run `b`."""
    sep = float((b.p0 - a.p0) @ a.n)
    if sep <= 0 or a.length < couch.extents[0] + 2 * WALL_GAP or b.length < far.extents[0] + 2 * WALL_GAP:
        return None
    reach = math.tan(MAX_HEADING) * (sep - couch.extents[1] / 2 - far.extents[1] / 2)
    ends = sorted(a.along(b.p0 + b.t * s) for s in (WALL_GAP + far.extents[0] / 2,
                                                    b.length - WALL_GAP - far.extents[0] / 2))
    lo = max(WALL_GAP + couch.extents[0] / 2, ends[0] - reach)
    hi = min(a.length - WALL_GAP - couch.extents[0] / 2, ends[1] + reach)
    return (lo, hi) if hi >= lo else None
