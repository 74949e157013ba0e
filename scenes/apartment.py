"""`generate`: from an `ApartmentSpec` to a verified, furnished `Scene`.

Random streams are split by purpose and by room (``default_rng([seed, stream, ...])``), so a change
to how one room is furnished does not reshuffle the floorplan or the other rooms.
"""

from __future__ import annotations

import numpy as np

from scenes.catalog import CATEGORIES, COLORS, category
from scenes.collision import verify
from scenes.errors import PlacementError
from scenes.floorplan import Layout, layout, room_polygon
from scenes.materials import floor_material, object_material, wall_material
from scenes.program import sample_program
from scenes.model import Building, Floor, Room, Scene, SceneObject
from scenes.placement import Placed, RoomSite, furnish
from shapely.geometry import Polygon
from scenes.room_types import room_type
from scenes.spec import ApartmentSpec
from scenes.structure import Structure, build_structure

_PLAN, _STRUCTURE, _FURNISH, _MATERIALS = 1, 2, 3, 4


def generate(spec: ApartmentSpec, *, check: bool = True) -> Scene:
    """Generate the apartment that `spec` describes.

    Parameters
    ----------
    spec : ApartmentSpec
        What to build; validated on construction.
    check : bool
        Verify the result with exact mesh collision and support checks (`scenes.collision`) and
        raise `PlacementError` on any problem. Only statistics over many seeds turn it off.
    """
    rng = np.random.default_rng([spec.seed, _PLAN])
    program = sample_program(spec, rng)
    plan = layout(spec, program, rng)
    room_ids, n = [], 0
    for fl in plan.floors:
        room_ids.append([f"R{n + i}" for i in range(len(fl.rooms))])
        n += len(fl.rooms)
    finish_rng = np.random.default_rng([spec.seed, _MATERIALS])
    finishes = [[(floor_material(r.type, finish_rng), wall_material(r.type, finish_rng)) for r in fl.rooms]
                for fl in plan.floors]
    structure = build_structure(spec, plan, room_ids, np.random.default_rng([spec.seed, _STRUCTURE]),
                                finishes)

    floors, rooms, objects, meshes = [], [], [], {}
    for fl in plan.floors:
        fid = f"F{fl.index}"
        floors.append(Floor(fid, fl.index, round(fl.elevation, 6), spec.floor_height))
        for i, r in enumerate(fl.rooms):
            rid = room_ids[fl.index][i]
            labels = (r.type,) if r.secondary is None else (r.type, r.secondary)
            poly = tuple((round(x, 6), round(y, 6)) for x, y in room_polygon(fl, i, spec.wall_thickness))
            rooms.append(Room(rid, fid, r.type, labels, poly, r.secondary is not None,
                              _describe(r.type, r.secondary, fl, i, plan), *finishes[fl.index][i]))
            site = RoomSite(
                rid, r.type, r.secondary, Polygon(poly), fl.elevation, spec.floor_height,
                keepouts=structure.keepouts[(fl.index, i)], approaches=structure.approaches[(fl.index, i)],
                openings=_openings(structure, fid, rid), open_edges=_open_edges(structure, fid, rid, poly),
                windows=[(w.axis, w.center[1] if w.axis == "x" else w.center[0],
                          (w.center[0] if w.axis == "x" else w.center[1]) - w.width / 2,
                          (w.center[0] if w.axis == "x" else w.center[1]) + w.width / 2, w.sill)
                         for w in structure.windows if w.room == rid])
            placed = furnish(site, spec.clutter, np.random.default_rng([spec.seed, _FURNISH, fl.index, i]))
            first = len(objects) + 1
            made_of = np.random.default_rng([spec.seed, _MATERIALS, fl.index, i])
            for k, p in enumerate(placed):
                obj = _record(p, first + k, rid, first, object_material(p.category, made_of))
                objects.append(obj)
                meshes[obj.id] = p.model.mesh
    scene = Scene(
        seed=spec.seed, spec=spec.to_dict(), plan=plan.to_dict(), categories=CATEGORIES,
        building=Building("B0", "house" if len(floors) > 1 else "apartment"),
        floors=tuple(floors), rooms=tuple(rooms), doors=tuple(structure.doors), stairs=tuple(structure.stairs),
        walls=tuple(structure.walls), objects=tuple(objects), windows=tuple(structure.windows), object_meshes=meshes,
        structure_meshes=structure.meshes)
    if check:
        problems = verify(scene, spec.wall_thickness)
        if problems:
            raise PlacementError(f"seed {spec.seed}: {len(problems)} placement problem(s): "
                                 + "; ".join(map(str, problems[:5])))
    return scene


def _openings(structure: Structure, fid: str, rid: str) -> list[tuple[str, float, float, float]]:
    out = []
    for d in structure.doors:
        if d.floor == fid and rid in d.rooms:
            along = d.center[0] if d.axis == "x" else d.center[1]
            coord = d.center[1] if d.axis == "x" else d.center[0]
            out.append((d.axis, coord, along - d.width / 2, along + d.width / 2))
    return out


def _open_edges(structure: Structure, fid: str, rid: str,
                polygon) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The boundary segments of room `rid` where an open-plan opening leaves no wall at all (its
    polygon reaches the wall's centre line there; a wide gap in a wall leaves the polygon on the face)."""
    out = []
    for d in structure.doors:
        if d.floor == fid and rid in d.rooms and d.kind == "opening":
            x, y = d.center[0], d.center[1]
            line = y if d.axis == "x" else x
            if not any(abs((py if d.axis == "x" else px) - line) < 1e-6 for px, py in polygon):
                continue
            half = d.width / 2
            out.append(((x - half, y), (x + half, y)) if d.axis == "x" else ((x, y - half), (x, y + half)))
    return out


def _record(p: Placed, n: int, room_id: str, first: int, material: str) -> SceneObject:
    cat = category(p.category)
    T = p.T_world_object
    v = p.model.mesh.vertices @ T[:3, :3].T + T[:3, 3]
    support = p.support if not p.support.startswith("#") else f"O{first + int(p.support[1:])}"
    return SceneObject(
        id=f"O{n}", instance_id=n, category=p.category, room=room_id, T_world_object=T,
        extents=np.asarray(p.extents, float), aabb=np.array([v.min(axis=0), v.max(axis=0)]),
        support=support, relation=p.relation, color=p.color, rgb=COLORS[p.color],
        affordances=cat.affordances, operable=cat.operable, state=p.state, placement=p.mode, material=material)


def _describe(kind: str, secondary: str | None, fl, i: int, plan: Layout) -> str:
    t = room_type(kind)
    if secondary is not None:
        return f"A {t.title} that also serves as a {room_type(secondary).title}."
    if kind == "corridor":
        n = sum(1 for d in fl.doors if i in (d.a, d.b) and d.b >= 0)
        return f"A corridor that connects {n} rooms of floor {fl.index}."
    if kind == "staircase":
        ends = [f for f in (fl.index - 1, fl.index + 1) if 0 <= f < len(plan.floors)]
        return f"A staircase between floors {' and '.join(map(str, sorted(ends + [fl.index])))}."
    return f"A {t.title}."
