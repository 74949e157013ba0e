"""Walls, floors, ceilings, doors, windows and stairs of a floorplan: their records, meshes and keep-outs.

Meshes are merged per floor, category and material (on a software rasteriser every mesh is a draw
call) and keyed ``"F0/wall/sage_paint"``, ``"F0/floor/oak_parquet"``, ``"F0/ceiling"``,
``"F0/door"``, ``"F0/window"``, ``"F0/stairs"``: the category is always the key's second part.
Floors and walls carry their room's material name in the key and its mean colour in the vertex
colours; each face of a wall has the paint of the room on its side (the `walls` records stay
full-thickness boxes).
Faces that meet are never coplanar-overlapping (floors and ceilings are thin plates that leave the
slab between them empty; a wall's mesh stops at the face of a wall it abuts, and at a corner the
wall along x closes the corner), so depth and label images have no z-fighting.

Walls stand on every cell edge between two rooms and on the footprint's outline, never between two
cells of one room. Openings cut them: a door leaves a lintel above it, an open-plan opening leaves
nothing (the two rooms share one space), a window leaves a sill wall below and a lintel above and
holds a frame (structure category ``"window"``). Window glass is left out: it would show in depth
and label images as a wall, where depth cameras see through it. The entrance is a framed door
with its leaf closed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray

from scenes.catalog import COLORS
from scenes.errors import FloorplanError
from scenes.floorplan import (DOOR_HEIGHT, DoorPlan, FloorLayout, Layout, Rect, WindowPlan, shared, side_of)
from scenes.materials import material
from scenes.model import Door, Stair, Wall, Window
from scenes.spec import ApartmentSpec

JAMB = 0.05  # door and window frame width inside the opening, on each side
LEAF = 0.04  # door leaf thickness
PLATE = 0.02  # thickness of the floor and ceiling plates
RAIL = 0.04  # stairwell railing thickness
RAIL_HEIGHT = 0.95
APPROACH = 0.9  # depth of the free zone in front of a door
RISER = 0.18  # target step height

_FACADES = ("white_paint", "cream_paint", "light_grey_paint")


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
        each of its doors and openings; furniture keeps off them and they must stay connected.
    """

    walls: list[Wall] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    windows: list[Window] = field(default_factory=list)
    stairs: list[Stair] = field(default_factory=list)
    meshes: dict[str, trimesh.Trimesh] = field(default_factory=dict)
    keepouts: dict[tuple[int, int], list[Rect]] = field(default_factory=dict)
    approaches: dict[tuple[int, int], list[Rect]] = field(default_factory=dict)


@dataclass(frozen=True)
class _Cut:
    """An opening in a wall line: along [lo, hi]; the wall stays below `bottom` and above `top` (m over the floor)."""

    lo: float
    hi: float
    bottom: float
    top: float


def build_structure(spec: ApartmentSpec, plan: Layout, room_ids: list[list[str]], rng: np.random.Generator,
                    finishes: list[list[tuple[str, str]]] | None = None) -> Structure:
    """Build walls, plates, door and window frames, leaves and stairs for every floor of `plan`.

    `finishes` names each room's (floor, wall) materials, per floor and room; without it every
    floor is oak parquet and every wall white paint. Each wall's two faces take the paint of the
    room on their side (a wall's mesh is two half-thickness boxes); outer faces get one facade paint.
    """
    t = spec.wall_thickness
    h = spec.floor_height
    out = Structure()
    facade = str(rng.choice(_FACADES))
    for fl in plan.floors:
        fid = f"F{fl.index}"
        for i in range(len(fl.rooms)):
            out.keepouts[(fl.index, i)] = []
            out.approaches[(fl.index, i)] = []
        cuts = _cuts(fl, h)
        lines = _wall_lines(fl)
        lined = _place_walls(out, fl, fid, lines, cuts, h, t)
        door_parts = _place_doors(out, fl, fid, room_ids[fl.index], lines, cuts, h, t, rng)
        window_parts = _place_windows(out, fl, fid, room_ids[fl.index], t)
        here = finishes[fl.index] if finishes is not None else [("oak_parquet", "white_paint")] * len(fl.rooms)
        wall_parts = _wall_meshes(fl, lined, [f[1] for f in here], facade, t)
        floor_parts, ceiling_parts = _plates(plan, fl, [f[0] for f in here], h)
        stair_parts = _place_stairs(out, spec, plan, fl, room_ids)
        groups = [(f"wall/{m}", p) for m, p in sorted(wall_parts.items())] + [
            (f"floor/{m}", p) for m, p in sorted(floor_parts.items())] + [
            ("ceiling", ceiling_parts), ("door", door_parts), ("window", window_parts), ("stairs", stair_parts)]
        for name, parts in groups:
            if parts:
                out.meshes[f"{fid}/{name}"] = _merged(parts)
    return out


def _cuts(fl: FloorLayout, h: float) -> dict[tuple[str, float], list[_Cut]]:
    """The openings of every wall line, {(axis, coord): [_Cut, ...]}: doors with their jambs, windows."""
    cuts: dict[tuple[str, float], list[_Cut]] = {}
    for d in fl.doors:
        key = (d.axis, round(d.coord, 6))
        if d.kind == "opening":
            cuts.setdefault(key, []).append(_Cut(d.center - d.width / 2, d.center + d.width / 2, 0.0, h))
        else:
            cuts.setdefault(key, []).append(
                _Cut(d.center - d.width / 2 - JAMB, d.center + d.width / 2 + JAMB, 0.0, DOOR_HEIGHT))
    for w in fl.windows:
        cuts.setdefault((w.axis, round(w.coord, 6)), []).append(
            _Cut(w.center - w.width / 2 - JAMB, w.center + w.width / 2 + JAMB, w.sill, w.sill + w.height))
    return cuts


def _place_walls(out: Structure, fl: FloorLayout, fid: str,
                 lines: dict[tuple[str, float], list[tuple[float, float]]],
                 cuts: dict[tuple[str, float], list[_Cut]], h: float,
                 t: float) -> list[tuple[str, float, Wall, tuple[float, float]]]:
    """Append the floor's wall records, cut by the openings, to `out.walls`.

    Returns (axis, coord, wall, span) per new record: its line and its mesh's extent along it
    (see `_end`).
    """
    z0 = fl.elevation
    first = len(out.walls)
    line_of = []
    spans = []
    for (axis, coord), segments in sorted(lines.items()):
        here = sorted(cuts.get((axis, coord), []), key=lambda c: c.lo)
        placed = 0
        for lo, hi in segments:
            inside = [c for c in here if lo < c.lo and c.hi < hi]
            placed += len(inside)
            edges = [lo - t / 2] + [v for c in inside for v in (c.lo, c.hi)] + [hi + t / 2]
            ends = (lo + _end(lines, axis, coord, lo, t), hi - _end(lines, axis, coord, hi, t))
            for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
                out.walls.append(_wall(fid, axis, coord, a, b, z0, z0 + h, t))
                spans.append((ends[0] if k == 0 else a, ends[1] if b == edges[-1] else b))
            for c in inside:
                if c.bottom > 0:
                    out.walls.append(_wall(fid, axis, coord, c.lo, c.hi, z0, z0 + c.bottom, t))
                    spans.append((c.lo, c.hi))
                if c.top < h:
                    out.walls.append(_wall(fid, axis, coord, c.lo, c.hi, z0 + c.top, z0 + h, t))
                    spans.append((c.lo, c.hi))
        line_of += [(axis, coord)] * (len(out.walls) - first - len(line_of))
        if placed != len(here):
            raise FloorplanError(f"floor {fl.index}: an opening on the wall line {axis} = {coord:.3f} falls "
                                 f"outside its walls {segments}")
    return [(axis, coord, w, span) for (axis, coord), w, span in zip(line_of, out.walls[first:], spans)]


def _place_doors(out: Structure, fl: FloorLayout, fid: str, room_ids: list[str],
                 lines: dict[tuple[str, float], list[tuple[float, float]]], cuts: dict[tuple[str, float], list[_Cut]],
                 h: float, t: float, rng: np.random.Generator) -> list[_Box]:
    """Append the floor's door records, approaches and leaf keep-outs to `out`; returns the door meshes.

    `room_ids` are this floor's. Only a door's leaf draws from `rng`, in door order.
    """
    z0 = fl.elevation
    parts = []
    for d in fl.doors:
        height = h if d.kind == "opening" else DOOR_HEIGHT
        along = (d.center, d.coord) if d.axis == "x" else (d.coord, d.center)
        rooms = tuple("outside" if i < 0 else room_ids[i] for i in (d.a, d.b))
        out.doors.append(Door(f"D{len(out.doors)}", rooms, _r((along[0], along[1], z0 + height / 2)),
                              round(d.width, 6), height, d.axis, fid, d.kind))
        for side in (d.a, d.b):
            if side >= 0:
                out.approaches[(fl.index, side)].append(_approach(fl, side, d, t))
        if d.kind == "opening":
            continue
        parts += _door_frame(d, z0, t)
        if d.kind == "entrance":
            r = _along(d, d.center - d.width / 2, d.center + d.width / 2, d.coord - LEAF / 2, d.coord + LEAF / 2)
            parts.append(_box((r.x0, r.y0, z0 + 0.01), (r.x1, r.y1, z0 + DOOR_HEIGHT - 0.01), COLORS["oak"]))
            continue
        leaf = _door_leaf(fl, d, t, lines, cuts, rng)
        if leaf is not None:
            room, rect = leaf
            parts.append(_box((rect.x0, rect.y0, z0 + 0.01), (rect.x1, rect.y1, z0 + DOOR_HEIGHT - 0.01),
                              COLORS["oak"]))
            out.keepouts[(fl.index, room)].append(rect)
    return parts


def _place_windows(out: Structure, fl: FloorLayout, fid: str, room_ids: list[str], t: float) -> list[_Box]:
    """Append the floor's window records to `out.windows`; returns their frames' meshes."""
    z0 = fl.elevation
    parts = []
    for w in fl.windows:
        along = (w.center, w.coord) if w.axis == "x" else (w.coord, w.center)
        out.windows.append(Window(f"W{len(out.windows)}", room_ids[w.room], fid,
                                  _r((along[0], along[1], z0 + w.sill + w.height / 2)), round(w.width, 6),
                                  round(w.height, 6), round(w.sill, 6), w.axis))
        parts += _window_frame(w, z0, t)
    return parts


def _wall_meshes(fl: FloorLayout, lined: list[tuple[str, float, Wall, tuple[float, float]]], paints: list[str],
                 facade: str, t: float) -> dict[str, list[_Box]]:
    """The floor's wall face boxes by paint; `paints` is each room's wall material."""
    wall_parts: dict[str, list[_Box]] = {}
    for axis, coord, w, span in lined:
        if span[1] - span[0] < 1e-9:
            continue  # a stub inside the wall it abuts
        for name, lo, hi in _wall_faces(fl, w, span, axis, coord, t, paints, facade):
            wall_parts.setdefault(name, []).append(_box(lo, hi, material(name).rgb))
    return wall_parts


def _plates(plan: Layout, fl: FloorLayout, floorings: list[str],
            h: float) -> tuple[dict[str, list[_Box]], list[_Box]]:
    """(floor plates by material, ceiling plates) of the floor, less the stairwells here and above.

    `floorings` is each room's floor material.
    """
    z0 = fl.elevation
    hole_here = fl.stair.hole if fl.stair is not None else None
    above = plan.floors[fl.index + 1].stair if fl.index + 1 < len(plan.floors) else None
    hole_above = above.hole if above is not None else None
    floor_parts: dict[str, list[_Box]] = {}
    for i, cell in fl.cells:
        name = floorings[i]
        rgb = material(name).rgb
        pieces = cell.minus(hole_here) if hole_here is not None else [cell]
        floor_parts.setdefault(name, []).extend(
            _box((p.x0, p.y0, z0 - PLATE), (p.x1, p.y1, z0), rgb) for p in pieces)
    ceiling_parts = []
    for _, cell in fl.cells:
        pieces = cell.minus(hole_above) if hole_above is not None else [cell]
        ceiling_parts += [_box((p.x0, p.y0, z0 + h), (p.x1, p.y1, z0 + h + PLATE), COLORS["white"]) for p in pieces]
    return floor_parts, ceiling_parts


def _place_stairs(out: Structure, spec: ApartmentSpec, plan: Layout, fl: FloorLayout,
                  room_ids: list[list[str]]) -> list[_Box]:
    """Append the floor's stair record and keep-outs (flight, stairwell, railings) to `out`; returns their meshes."""
    stair = fl.stair
    if stair is None:
        return []
    z0 = fl.elevation
    parts = []
    keep = out.keepouts[(fl.index, stair.room)]
    rise = spec.floor_height + spec.slab_thickness
    above = plan.floors[fl.index + 1].stair if fl.index + 1 < len(plan.floors) else None
    if stair.flight is not None:
        parts += _flight(stair.flight, z0, rise)
        lower, upper = room_ids[fl.index][stair.room], room_ids[fl.index + 1][above.room]
        f, hole = stair.flight, above.hole
        out.stairs.append(Stair(f"S{len(out.stairs)}", (lower, upper),
                                (_r((f.x0, f.y0, z0)), _r((f.x1, f.y1, z0 + rise))),
                                (_r((hole.x0, hole.y0)), _r((hole.x1, hole.y1)))))
        keep.append(f)
    if stair.hole is not None:
        rails = _railings(stair.hole, fl.rooms[stair.room].bbox.shrink(spec.wall_thickness / 2))
        parts += [_box((r.x0, r.y0, z0), (r.x1, r.y1, z0 + RAIL_HEIGHT), COLORS["dark grey"]) for r in rails]
        keep.append(Rect(stair.hole.x0, stair.hole.y0, stair.hole.x1, stair.hole.y1))
        keep += rails
    return parts


def _wall_lines(fl: FloorLayout) -> dict[tuple[str, float], list[tuple[float, float]]]:
    """Maximal wall segments on every cell edge line, {(axis, coord): [(lo, hi), ...]}, less the
    stretches where two cells of one room meet."""
    raw: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for _, c in fl.cells:
        for key, iv in ((("x", c.y0), (c.x0, c.x1)), (("x", c.y1), (c.x0, c.x1)),
                        (("y", c.x0), (c.y0, c.y1)), (("y", c.x1), (c.y0, c.y1))):
            raw.setdefault((key[0], round(key[1], 6)), []).append(iv)
    joins: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for r in fl.rooms:
        for k, a in enumerate(r.cells):
            for b in r.cells[k + 1:]:
                s = shared(a, b)
                if s is not None:
                    joins.setdefault((s[0], round(s[1], 6)), []).append((s[2], s[3]))
    out = {}
    for key, ivs in raw.items():
        merged: list[list[float]] = []
        for lo, hi in sorted(ivs):
            if merged and lo <= merged[-1][1] + 1e-6:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        segs = [(a, b) for a, b in merged]
        for cut in joins.get(key, []):
            segs = [p for lo, hi in segs for p in _minus((lo, hi), cut)]
        if segs:
            out[key] = segs
    return out


def _end(lines: dict[tuple[str, float], list[tuple[float, float]]], axis: str, coord: float, at: float,
         t: float) -> float:
    """How far a wall mesh's end stops short of its line's end `at` (negative: reaches past it).

    A wall that abuts a wall running through stops at that wall's face, and at a corner the wall
    along x closes the corner square: were both to reach past, an end face would lie in the other
    wall's face plane and its paint flicker through the other room's paint there."""
    other = "y" if axis == "x" else "x"
    through = corner = False
    for lo, hi in lines.get((other, round(at, 6)), []):
        if lo < coord - 1e-6 and hi > coord + 1e-6:
            through = True
        elif abs(lo - coord) < 1e-6 or abs(hi - coord) < 1e-6:
            corner = True
    return t / 2 if through or (corner and axis == "y") else -t / 2


def _wall_faces(fl: FloorLayout, w: Wall, span: tuple[float, float], axis: str, coord: float, t: float,
                paints: list[str], facade: str) -> list[tuple[str, tuple[float, ...], tuple[float, ...]]]:
    """A wall box, `span` long along its line, as half-thickness boxes, one per side, cut where the
    room on that side changes: (material, lo, hi) each; a side with no room is the facade."""
    lo, hi = np.asarray(w.aabb[0], float), np.asarray(w.aabb[1], float)
    along = 0 if axis == "x" else 1
    across = 1 - along
    lo[along], hi[along] = span
    out = []
    for sign in (-1, 1):
        # Cell edges on this line whose cell lies on this side: (lo, hi, room).
        runs = []
        for i, c in fl.cells:
            for e_axis, e_coord, e_lo, e_hi, side in _cell_edges(c):
                if e_axis == axis and abs(e_coord - coord) < 1e-6 and side == sign:
                    runs.append((e_lo, e_hi, i))
        cuts = sorted({lo[along], hi[along]} | {v for a, b, _ in runs for v in (a, b) if lo[along] < v < hi[along]})
        for a, b in zip(cuts, cuts[1:]):
            mid = (a + b) / 2
            near = min(runs, key=lambda r: max(r[0] - mid, mid - r[1], 0.0), default=None)
            name = facade if near is None or max(near[0] - mid, mid - near[1]) > t else paints[near[2]]
            p, q = lo.copy(), hi.copy()
            p[along], q[along] = a, b
            if sign < 0:
                q[across] = coord
            else:
                p[across] = coord
            out.append((name, tuple(p), tuple(q)))
    return out


def _cell_edges(c: Rect) -> list[tuple[str, float, float, float, int]]:
    """(axis, coord, lo, hi, side of the cell: +1 above/right of the line, -1 below/left)."""
    return [("x", c.y0, c.x0, c.x1, 1), ("x", c.y1, c.x0, c.x1, -1),
            ("y", c.x0, c.y0, c.y1, 1), ("y", c.x1, c.y0, c.y1, -1)]


def _minus(iv: tuple[float, float], cut: tuple[float, float]) -> list[tuple[float, float]]:
    lo, hi = iv
    if cut[1] <= lo + 1e-6 or cut[0] >= hi - 1e-6:
        return [iv]
    return [p for p in ((lo, cut[0]), (cut[1], hi)) if p[1] - p[0] > 1e-6]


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


def _door_frame(d: DoorPlan, z0: float, t: float) -> list[_Box]:
    c, half, rgb = d.center, d.width / 2, COLORS["white"]
    depth = (d.coord - t / 2 - 0.01, d.coord + t / 2 + 0.01)
    parts = []
    for lo, hi in ((c - half - JAMB, c - half), (c + half, c + half + JAMB)):
        r = _along(d, lo, hi, *depth)
        parts.append(_box((r.x0, r.y0, z0), (r.x1, r.y1, z0 + DOOR_HEIGHT), rgb))
    r = _along(d, c - half, c + half, *depth)
    parts.append(_box((r.x0, r.y0, z0 + DOOR_HEIGHT - JAMB), (r.x1, r.y1, z0 + DOOR_HEIGHT), rgb))
    return parts


def _window_frame(w: WindowPlan, z0: float, t: float) -> list[_Box]:
    """Jambs, sill board and head of a window, flush with the wall faces (no glass)."""
    c, half, rgb = w.center, w.width / 2, COLORS["white"]
    depth = (w.coord - t / 2, w.coord + t / 2)
    bottom, top = z0 + w.sill, z0 + w.sill + w.height
    parts = []
    for lo, hi in ((c - half - JAMB, c - half), (c + half, c + half + JAMB)):
        r = _along(w, lo, hi, *depth)
        parts.append(_box((r.x0, r.y0, bottom), (r.x1, r.y1, top), rgb))
    r = _along(w, c - half, c + half, *depth)
    parts.append(_box((r.x0, r.y0, bottom), (r.x1, r.y1, bottom + JAMB), rgb))
    parts.append(_box((r.x0, r.y0, top - JAMB), (r.x1, r.y1, top), rgb))
    return parts


def _door_leaf(fl: FloorLayout, d: DoorPlan, t: float, lines, cuts, rng: np.random.Generator) -> tuple[int, Rect] | None:
    """An open leaf folded flat against the wall of room ``d.b``, where a stretch of that wall is long enough."""
    sign = side_of(fl, d.b, d)
    cell = next(c for c in fl.rooms[d.b].cells if _edge_holds(c, d, sign))
    inner = cell.shrink(t / 2)
    lo_room, hi_room = (inner.x0, inner.x1) if d.axis == "x" else (inner.y0, inner.y1)
    key = (d.axis, round(d.coord, 6))
    seg = next((lo, hi) for lo, hi in lines[key] if lo < d.center < hi)
    lo_room, hi_room = max(lo_room, seg[0] + t / 2), min(hi_room, seg[1] - t / 2)
    others = [c for c in cuts.get(key, []) if not c.lo < d.center < c.hi]
    face = d.coord + sign * t / 2
    across = (face, face + sign * LEAF) if sign > 0 else (face + sign * LEAF, face)
    e0, e1 = d.center - d.width / 2 - JAMB, d.center + d.width / 2 + JAMB
    sides = []
    for a, b in ((e0 - d.width, e0), (e1, e1 + d.width)):
        if a - 0.02 >= lo_room and b + 0.02 <= hi_room and not any(a < c.hi + 0.02 and c.lo - 0.02 < b for c in others):
            sides.append(_along(d, a, b, min(across), max(across)))
    if not sides:
        return None
    return d.b, sides[int(rng.integers(len(sides)))]


def _edge_holds(c: Rect, d: DoorPlan, sign: int) -> bool:
    """Whether cell `c` (on side `sign` of the door's wall line) has the door in its edge."""
    if d.axis == "x":
        return abs((c.y0 if sign > 0 else c.y1) - d.coord) < 1e-6 and c.x0 - 1e-6 <= d.center <= c.x1 + 1e-6
    return abs((c.x0 if sign > 0 else c.x1) - d.coord) < 1e-6 and c.y0 - 1e-6 <= d.center <= c.y1 + 1e-6


def _approach(fl: FloorLayout, room: int, d: DoorPlan, t: float) -> Rect:
    """The free zone a person crosses in front of a door or opening, inside `room`."""
    sign = side_of(fl, room, d)
    face = d.coord + sign * t / 2
    far = face + sign * APPROACH
    if d.open_wall:
        lo, hi = d.center - d.width / 2, d.center + d.width / 2
    else:
        lo, hi = d.center - d.width / 2 - JAMB - 0.15, d.center + d.width / 2 + JAMB + 0.15
    return _along(d, lo, hi, min(face, far), max(face, far))


def _flight(f: Rect, z0: float, rise: float) -> list[_Box]:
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


#: An axis-aligned box of the structure: its corners lo (3,) and hi (3,), world frame, metres; its RGB.
_Box = tuple[NDArray[np.float64], NDArray[np.float64], tuple[int, int, int]]

_UNIT = trimesh.creation.box()  # the unit cube about the origin, as trimesh makes every box
_UNIT_VERTICES = _UNIT.vertices.view(np.ndarray).copy()
_UNIT_FACES = _UNIT.faces.view(np.ndarray).copy()
_UNIT_NORMALS = _UNIT.face_normals.view(np.ndarray).copy()


def _box(lo, hi, rgb) -> _Box:
    return np.asarray(lo, float), np.asarray(hi, float), rgb


def _merged(boxes: list[_Box]) -> trimesh.Trimesh:
    """One vertex-coloured mesh of `boxes`, in a few array operations, the very mesh that
    `trimesh.util.concatenate` makes of them built one by one (`_trimesh_box`): the same vertices to
    the bit (a box's corners are the unit cube's times its extents plus its centre, and trimesh leaves
    out a translation under 1e-8 m), faces, normals and metadata (the last box's), so scene.glb keeps
    its bytes. A box too thin for trimesh to keep the cube's normals goes the slow way, all of them."""
    lo, hi = np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes])
    extents, center = hi - lo, (lo + hi) / 2
    local = _UNIT_VERTICES[None] * extents[:, None, :]
    if not _normals_hold(local):
        return trimesh.util.concatenate([_trimesh_box(*b) for b in boxes])
    moved = np.abs(center).max(axis=1) >= 1e-8
    vertices = np.where(moved[:, None, None], local + center[:, None, :], local).reshape(-1, 3)
    faces = (_UNIT_FACES[None] + len(_UNIT_VERTICES) * np.arange(len(boxes))[:, None, None]).reshape(-1, 3)
    colors = np.repeat(np.array([[*b[2], 255] for b in boxes], np.uint8), len(_UNIT_VERTICES), axis=0)
    # concatenate copies a single mesh, cache (its normals) left behind, and merges several with theirs.
    normals = None if len(boxes) == 1 else np.tile(_UNIT_NORMALS, (len(boxes), 1))
    return trimesh.Trimesh(vertices=vertices, faces=faces, face_normals=normals,
                           visual=trimesh.visual.ColorVisuals(vertex_colors=colors),
                           metadata={"shape": "box", "extents": extents[-1].copy()}, process=False)


def _normals_hold(local: NDArray[np.float64]) -> bool:
    """Whether `trimesh.creation.box` keeps the unit cube's face normals on each box of `local`
    ((n, 8, 3) corners about the box centres, metres): it drops them where its triangles' own normals
    differ, on a box too thin for a face to have one."""
    check, valid = trimesh.triangles.normals(local[:, _UNIT_FACES].reshape(-1, 3, 3))
    compare = np.zeros((len(valid), 3))
    compare[valid] = check
    return bool(np.isclose(compare, np.tile(_UNIT_NORMALS, (len(local), 1))).all())


def _trimesh_box(lo: NDArray[np.float64], hi: NDArray[np.float64], rgb: tuple[int, int, int]) -> trimesh.Trimesh:
    m = trimesh.creation.box(extents=hi - lo)
    m.apply_translation((lo + hi) / 2)
    m.visual.vertex_colors = np.tile(np.array([*rgb, 255], np.uint8), (len(m.vertices), 1))
    return m
