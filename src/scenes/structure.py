"""Walls, floors, ceilings, doors and stairs of a floorplan: their records, meshes and keep-outs.

Meshes are merged per floor and category (on a software rasteriser every mesh is a draw call) and
keyed ``"F0/wall"``, ``"F0/floor"``, ``"F0/ceiling"``, ``"F0/door"``, ``"F0/stairs"``.
Faces that meet are never coplanar-overlapping (floors and ceilings are thin plates that leave the
slab between them empty), so depth and label images have no z-fighting.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from scenes.catalog import COLORS
from scenes.floorplan import DOOR_HEIGHT, FloorLayout, Layout, Rect
from scenes.model import Door, Stair, Wall
from scenes.spec import ApartmentSpec

JAMB = 0.05  # door frame width inside the opening, on each side
LEAF = 0.04  # door leaf thickness
PLATE = 0.02  # thickness of the floor and ceiling plates
RAIL = 0.04  # stairwell railing thickness
RAIL_HEIGHT = 0.95
APPROACH = 0.9  # depth of the free zone in front of a door
RISER = 0.18  # target step height

_WALL_COLORS = ("white", "cream", "light grey", "beige")
_WOOD_FLOORS = ("oak", "walnut", "brown", "beige")
_TILE_FLOORS = ("light grey", "white", "grey", "dark grey")
_TILED = frozenset({"bathroom", "kitchen", "utility_room", "pantry_room", "garage", "lobby", "staircase",
                    "storage_room", "corridor"})


@dataclass
class Structure:
    """The built structure of a building.

    Attributes
    ----------
    keepouts : dict
        ``(floor index, room index) -> list of Rect`` that furniture must not cover: open door
        leaves, stair flights and stairwells.
    approaches : dict
        ``(floor index, room index) -> list of Rect``: the free zone inside the room in front of
        each of its doors; furniture keeps off them and they must stay connected.
    """

    walls: list[Wall] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    stairs: list[Stair] = field(default_factory=list)
    meshes: dict[str, trimesh.Trimesh] = field(default_factory=dict)
    keepouts: dict[tuple[int, int], list[Rect]] = field(default_factory=dict)
    approaches: dict[tuple[int, int], list[Rect]] = field(default_factory=dict)


def build_structure(spec: ApartmentSpec, plan: Layout, room_ids: list[list[str]], rng: np.random.Generator) -> Structure:
    """Build walls, plates, door frames and leaves and stairs for every floor of `plan`."""
    t = spec.wall_thickness
    h = spec.floor_height
    out = Structure()
    wall_rgb = COLORS[str(rng.choice(_WALL_COLORS))]
    door_id = stair_id = 0
    for fl in plan.floors:
        fid = f"F{fl.index}"
        z0 = fl.elevation
        for i in range(len(fl.rooms)):
            out.keepouts[(fl.index, i)] = []
            out.approaches[(fl.index, i)] = []
        wall_parts, door_parts, stair_parts = [], [], []
        openings: dict[tuple[str, float], list[tuple[float, float]]] = {}
        for d in fl.doors:
            openings.setdefault((d.axis, round(d.coord, 6)), []).append(
                (d.center - d.width / 2 - JAMB, d.center + d.width / 2 + JAMB))
            ids = (room_ids[fl.index][d.a], room_ids[fl.index][d.b])
            along = (d.center, d.coord) if d.axis == "x" else (d.coord, d.center)
            out.doors.append(Door(f"D{door_id}", ids, _r((along[0], along[1], z0 + DOOR_HEIGHT / 2)), d.width,
                                  DOOR_HEIGHT, d.axis, fid))
            door_id += 1
            door_parts += _door_frame(d, z0, t)
            leaf = _door_leaf(fl, d, t, rng)
            for side in (d.a, d.b):
                out.approaches[(fl.index, side)].append(_approach(fl.rooms[side].cell, d, t))
            if leaf is not None:
                room, rect = leaf
                door_parts.append(_box((rect.x0, rect.y0, z0 + 0.01), (rect.x1, rect.y1, z0 + DOOR_HEIGHT - 0.01),
                                       COLORS["oak"]))
                out.keepouts[(fl.index, room)].append(rect)
        for (axis, coord), segments in sorted(_wall_lines([r.cell for r in fl.rooms]).items()):
            for lo, hi in segments:
                cuts = sorted(o for o in openings.get((axis, coord), []) if lo < o[0] and o[1] < hi)
                edges = [lo - t / 2] + [v for c in cuts for v in c] + [hi + t / 2]
                for a, b in zip(edges[::2], edges[1::2]):
                    out.walls.append(_wall(fid, axis, coord, a, b, z0, z0 + h, t))
                for a, b in cuts:
                    out.walls.append(_wall(fid, axis, coord, a, b, z0 + DOOR_HEIGHT, z0 + h, t))
        wall_parts = [_box(w.aabb[0], w.aabb[1], wall_rgb) for w in out.walls if w.floor == fid]

        stair = fl.stair
        hole_here = stair.hole if stair is not None else None
        above = plan.floors[fl.index + 1].stair if fl.index + 1 < len(plan.floors) else None
        hole_above = above.hole if above is not None else None
        floor_parts = []
        for r in fl.rooms:
            rgb = COLORS[str(rng.choice(_TILE_FLOORS if r.type in _TILED else _WOOD_FLOORS))]
            pieces = r.cell.minus(hole_here) if hole_here is not None else [r.cell]
            floor_parts += [_box((p.x0, p.y0, z0 - PLATE), (p.x1, p.y1, z0), rgb) for p in pieces]
        ceiling = Rect(0.0, 0.0, plan.width, plan.depth)
        ceil_pieces = ceiling.minus(hole_above) if hole_above is not None else [ceiling]
        ceiling_parts = [_box((p.x0, p.y0, z0 + h), (p.x1, p.y1, z0 + h + PLATE), COLORS["white"]) for p in ceil_pieces]

        if stair is not None:
            keep = out.keepouts[(fl.index, stair.room)]
            rise = spec.floor_height + spec.slab_thickness
            if stair.flight is not None:
                stair_parts += _flight(stair.flight, z0, rise)
                lower, upper = room_ids[fl.index][stair.room], room_ids[fl.index + 1][above.room]
                f, hole = stair.flight, above.hole
                out.stairs.append(Stair(f"S{stair_id}", (lower, upper), (_r((f.x0, f.y0, z0)), _r((f.x1, f.y1, z0 + rise))),
                                        (_r((hole.x0, hole.y0)), _r((hole.x1, hole.y1)))))
                stair_id += 1
                keep.append(f)
            if stair.hole is not None:
                rails = _railings(stair.hole, fl.rooms[stair.room].cell.shrink(t / 2))
                stair_parts += [_box((r.x0, r.y0, z0), (r.x1, r.y1, z0 + RAIL_HEIGHT), COLORS["dark grey"]) for r in rails]
                keep.append(Rect(stair.hole.x0, stair.hole.y0, stair.hole.x1, stair.hole.y1))
                keep += rails
        for name, parts in (("wall", wall_parts), ("floor", floor_parts), ("ceiling", ceiling_parts),
                            ("door", door_parts), ("stairs", stair_parts)):
            if parts:
                out.meshes[f"{fid}/{name}"] = trimesh.util.concatenate(parts)
    return out


def _wall_lines(cells: list[Rect]) -> dict[tuple[str, float], list[tuple[float, float]]]:
    """Maximal wall segments on every cell edge line: {(axis, coord): [(lo, hi), ...]}."""
    raw: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for c in cells:
        for key, iv in ((("x", c.y0), (c.x0, c.x1)), (("x", c.y1), (c.x0, c.x1)),
                        (("y", c.x0), (c.y0, c.y1)), (("y", c.x1), (c.y0, c.y1))):
            raw.setdefault((key[0], round(key[1], 6)), []).append(iv)
    out = {}
    for key, ivs in raw.items():
        merged: list[list[float]] = []
        for lo, hi in sorted(ivs):
            if merged and lo <= merged[-1][1] + 1e-6:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        out[key] = [(a, b) for a, b in merged]
    return out


def _wall(fid: str, axis: str, coord: float, a: float, b: float, z0: float, z1: float, t: float) -> Wall:
    if axis == "x":
        lo, hi = (a, coord - t / 2, z0), (b, coord + t / 2, z1)
    else:
        lo, hi = (coord - t / 2, a, z0), (coord + t / 2, b, z1)
    return Wall(fid, (_r(lo), _r(hi)))


def _r(v) -> tuple[float, ...]:
    """Rounded as scene.json stores it, so records read back compare equal."""
    return tuple(round(float(x), 6) for x in v)


def _along(d, lo: float, hi: float, across_lo: float, across_hi: float) -> Rect:
    """A rectangle given along and across a door's wall line."""
    if d.axis == "x":
        return Rect(lo, across_lo, hi, across_hi)
    return Rect(across_lo, lo, across_hi, hi)


def _door_frame(d, z0: float, t: float) -> list[trimesh.Trimesh]:
    c, half, rgb = d.center, d.width / 2, COLORS["white"]
    depth = (d.coord - t / 2 - 0.01, d.coord + t / 2 + 0.01)
    parts = []
    for lo, hi in ((c - half - JAMB, c - half), (c + half, c + half + JAMB)):
        r = _along(d, lo, hi, *depth)
        parts.append(_box((r.x0, r.y0, z0), (r.x1, r.y1, z0 + DOOR_HEIGHT), rgb))
    r = _along(d, c - half, c + half, *depth)
    parts.append(_box((r.x0, r.y0, z0 + DOOR_HEIGHT - JAMB), (r.x1, r.y1, z0 + DOOR_HEIGHT), rgb))
    return parts


def _door_leaf(fl: FloorLayout, d, t: float, rng: np.random.Generator) -> tuple[int, Rect] | None:
    """An open leaf folded flat against the wall of room ``d.b``, where that wall is long enough."""
    cell = fl.rooms[d.b].cell
    inner = cell.shrink(t / 2)
    lo_room, hi_room = (inner.x0, inner.x1) if d.axis == "x" else (inner.y0, inner.y1)
    # Which side of the wall line room b lies on decides where its wall face is.
    b_center = (cell.y0 + cell.y1) / 2 if d.axis == "x" else (cell.x0 + cell.x1) / 2
    sign = 1.0 if b_center > d.coord else -1.0
    face = d.coord + sign * t / 2
    across = (face, face + sign * LEAF) if sign > 0 else (face + sign * LEAF, face)
    e0, e1 = d.center - d.width / 2 - JAMB, d.center + d.width / 2 + JAMB
    sides = []
    if e0 - d.width - 0.02 >= lo_room:
        sides.append(_along(d, e0 - d.width, e0, min(across), max(across)))
    if e1 + d.width + 0.02 <= hi_room:
        sides.append(_along(d, e1, e1 + d.width, min(across), max(across)))
    if not sides:
        return None
    return d.b, sides[int(rng.integers(len(sides)))]


def _approach(cell: Rect, d, t: float) -> Rect:
    """The free zone a person crosses in front of a door, inside the room of `cell`."""
    mid = (cell.y0 + cell.y1) / 2 if d.axis == "x" else (cell.x0 + cell.x1) / 2
    sign = 1.0 if mid > d.coord else -1.0
    face = d.coord + sign * t / 2
    far = face + sign * APPROACH
    lo, hi = d.center - d.width / 2 - JAMB - 0.15, d.center + d.width / 2 + JAMB + 0.15
    return _along(d, lo, hi, min(face, far), max(face, far))


def _flight(f: Rect, z0: float, rise: float) -> list[trimesh.Trimesh]:
    """Solid steps from the flight's north end (bottom) rising toward its south end."""
    n = max(2, int(round(rise / RISER)))
    going = f.h / n
    rgb = COLORS["grey"]
    return [_box((f.x0, f.y1 - (i + 1) * going, z0), (f.x1, f.y1 - i * going, z0 + (i + 1) * rise / n), rgb)
            for i in range(n)]


def _railings(hole: Rect, inner: Rect) -> list[Rect]:
    """Rails along the stairwell's edges that face the room (not those along walls)."""
    rails = [Rect(hole.x0, hole.y1, hole.x1, hole.y1 + RAIL)]
    if hole.x0 - inner.x0 < 1e-6:
        rails.append(Rect(hole.x1, hole.y0, hole.x1 + RAIL, hole.y1 + RAIL))
    else:
        rails.append(Rect(hole.x0 - RAIL, hole.y0, hole.x0, hole.y1 + RAIL))
    return rails


def _box(lo, hi, rgb) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    m = trimesh.creation.box(extents=hi - lo)
    m.apply_translation((lo + hi) / 2)
    m.visual.vertex_colors = np.tile(np.array([*rgb, 255], np.uint8), (len(m.vertices), 1))
    return m
