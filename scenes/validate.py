"""The one check of scene.json and scene.glb that every reader goes through.

`validate_scene` checks a scene.json document against the format (docs/scene-format.md): the schema,
the types and ranges of every field a reader uses, and the references between records (a room's
floor, an object's room, category and support, a door's rooms). `validate_meshes` checks what
scene.glb gave: one mesh per object, of finite vertices. Both raise `SceneFormatError` naming the
file, the field (``rooms[3].polygon[2][0]``) and what would be valid, so a command says exactly what
is wrong with a scene it is handed. Fields a reader does not know are ignored (new fields are added
to the format, never renamed).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from scenes.errors import SceneFormatError

SCHEMA = "simharness.scene/1"
#: Largest coordinate or size a scene may hold, in metres: far beyond any building, and small
#: enough that every sum and square scoring makes of them stays finite.
MAX_METRES = 1e6
DOOR_KINDS = ("door", "opening", "entrance")
CATEGORY_KINDS = ("object", "structure")
#: What a door's second room may be instead of a room id: the outside, for an entrance.
OUTSIDE = "outside"


class _Fault(Exception):
    """A field at fault: its path in the document and what is wrong with it."""

    def __init__(self, at: str, text: str) -> None:
        super().__init__(f"{at}: {text}")


def _shown(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v: Any, at: str, *, lo: float = -MAX_METRES, hi: float = MAX_METRES, positive: bool = False,
            unit: str = "m") -> float:
    """`v` as a finite number in [lo, hi] (above 0 where `positive`)."""
    if not _is_number(v) or not math.isfinite(v):
        raise _Fault(at, f"{_shown(v)} is not a finite number ({unit})")
    if positive and v <= 0:
        raise _Fault(at, f"{_shown(v)} must be > 0 ({unit})")
    if not lo <= v <= hi:
        raise _Fault(at, f"{_shown(v)} is out of range; valid: [{lo:g}, {hi:g}] {unit}")
    return float(v)


def _integer(v: Any, at: str, lo: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise _Fault(at, f"{_shown(v)} is not an integer >= {lo}")
    return v


def _text(v: Any, at: str, *, empty: bool = False, none: bool = False) -> str | None:
    if v is None and none:
        return None
    if not isinstance(v, str) or (not v and not empty):
        raise _Fault(at, f"{_shown(v)} is not a {'' if empty else 'non-empty '}string{' or null' if none else ''}")
    return v


def _flag(v: Any, at: str) -> bool:
    if not isinstance(v, bool):
        raise _Fault(at, f"{_shown(v)} is not true or false")
    return v


def _texts(v: Any, at: str) -> list[str]:
    if not isinstance(v, list):
        raise _Fault(at, f"{_shown(v)} is not a list of strings")
    for i, x in enumerate(v):
        _text(x, f"{at}[{i}]", empty=True)
    return v


def _point(v: Any, n: int, at: str) -> list[float]:
    if not isinstance(v, list) or len(v) != n:
        raise _Fault(at, f"{_shown(v)} is not {n} numbers")
    return [_number(x, f"{at}[{i}]") for i, x in enumerate(v)]


def _box(v: Any, n: int, at: str) -> None:
    """[[min], [max]] of `n` finite numbers each, max >= min."""
    if not isinstance(v, list) or len(v) != 2:
        raise _Fault(at, f"{_shown(v)} is not [[min], [max]]")
    lo, hi = _point(v[0], n, f"{at}[0]"), _point(v[1], n, f"{at}[1]")
    if any(a > b for a, b in zip(lo, hi)):
        raise _Fault(at, f"{_shown(v)}: max is below min")


def _one_of(v: Any, valid: Iterable[Any], at: str, what: str) -> Any:
    valid = tuple(valid)
    if not isinstance(v, (str, type(None))) or v not in valid:
        raise _Fault(at, f"{_shown(v)} is not a known {what}; valid: {', '.join(map(str, valid))}")
    return v


def _records(doc: dict, key: str, check: Callable[[dict, str], None], *, required: bool = True,
             empty: bool = True) -> list[dict]:
    """The list `doc[key]`, each record checked by ``check(record, path)``."""
    if key not in doc and not required:
        return []
    items = doc.get(key)
    if not isinstance(items, list):
        raise _Fault(key, f"{'missing' if key not in doc else _shown(items) + ' is not a list'}; expected a "
                          f"list of records")
    if not items and not empty:
        raise _Fault(key, "empty; a scene has at least one")
    for i, r in enumerate(items):
        if not isinstance(r, dict):
            raise _Fault(f"{key}[{i}]", f"{_shown(r)} is not an object")
        check(r, f"{key}[{i}]")
    return items


def _unique(items: list[dict], key: str, field: str = "id") -> set:
    seen: set = set()
    for i, r in enumerate(items):
        if r[field] in seen:
            raise _Fault(f"{key}[{i}].{field}", f"{_shown(r[field])} appears twice; {field}s must be unique")
        seen.add(r[field])
    return seen


def _ref(v: Any, known: set, at: str, what: str) -> None:
    if not isinstance(v, str) or v not in known:
        raise _Fault(at, f"{_shown(v)} is no {what} of the scene")


def validate_scene(doc: Any, where: str = "scene.json") -> None:
    """Check a scene.json document; `SceneFormatError` ``"<where>: <field>: <what is wrong>"``."""
    if not isinstance(doc, dict):
        raise SceneFormatError(f"{where} holds a JSON {type(doc).__name__}, not a scene object (schema {SCHEMA!r})")
    if doc.get("schema") != SCHEMA:
        raise SceneFormatError(f"{where}: schema {_shown(doc.get('schema'))} is not {SCHEMA!r}")
    try:
        _check(doc)
    except _Fault as e:
        raise SceneFormatError(f"{where}: {e}") from None


def _check(doc: dict) -> None:
    _integer(doc.get("seed"), "seed")
    for key in ("spec", "plan"):
        if key in doc and not isinstance(doc[key], dict):
            raise _Fault(key, f"{_shown(doc[key])} is not an object")
    if "spec" not in doc:
        raise _Fault("spec", "missing; expected the apartment spec (an object)")
    _check_plan(doc.get("plan", {}))
    categories = _records(doc, "categories", _check_category, empty=False)
    _unique(categories, "categories")
    _unique(categories, "categories", "name")
    building = doc.get("building")
    if not isinstance(building, dict):
        raise _Fault("building", f"{_shown(building)} is not an object {{id, label}}")
    _text(building.get("id"), "building.id")
    _text(building.get("label"), "building.label", empty=True)
    floors = _unique(_records(doc, "floors", _check_floor, empty=False), "floors")
    rooms = _records(doc, "rooms", _check_room, empty=False)
    room_ids = _unique(rooms, "rooms")
    for i, r in enumerate(rooms):
        _ref(r["floor"], floors, f"rooms[{i}].floor", "floor")
    _check_openings(doc, floors, room_ids)
    objects = _records(doc, "objects", _check_object)
    _unique(objects, "objects")
    _unique(objects, "objects", "instance_id")
    _check_object_refs(objects, {c["name"] for c in categories if c["kind"] == "object"}, room_ids)


def _check_plan(plan: dict) -> None:
    if plan.get("footprint") is not None:
        _point(plan["footprint"], 2, "plan.footprint")
    outlines = plan.get("outlines")
    if outlines is not None:
        if not isinstance(outlines, list):
            raise _Fault("plan.outlines", f"{_shown(outlines)} is not a list of outlines")
        for i, outline in enumerate(outlines):
            _polygon(outline, f"plan.outlines[{i}]")


def _check_category(c: dict, at: str) -> None:
    _integer(c.get("id"), f"{at}.id", lo=1)
    _text(c.get("name"), f"{at}.name")
    _one_of(c.get("kind"), CATEGORY_KINDS, f"{at}.kind", "category kind")


def _check_floor(f: dict, at: str) -> None:
    _text(f.get("id"), f"{at}.id")
    _integer(f.get("index"), f"{at}.index")
    _number(f.get("elevation"), f"{at}.elevation")
    _number(f.get("height"), f"{at}.height", positive=True)


def _polygon(v: Any, at: str) -> None:
    if not isinstance(v, list) or len(v) < 3:
        raise _Fault(at, f"{_shown(v)} is not a polygon of 3 or more [x, y] points")
    points = np.array([_point(p, 2, f"{at}[{i}]") for i, p in enumerate(v)])
    x, y = points[:, 0], points[:, 1]
    if not 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0:
        raise _Fault(at, "encloses no area; a room's outline is a simple polygon")


def _check_room(r: dict, at: str) -> None:
    _text(r.get("id"), f"{at}.id")
    _text(r.get("floor"), f"{at}.floor")
    _text(r.get("label"), f"{at}.label")
    _texts(r.get("labels"), f"{at}.labels")
    _polygon(r.get("polygon"), f"{at}.polygon")
    _flag(r.get("multifunctional"), f"{at}.multifunctional")
    _text(r.get("description"), f"{at}.description", empty=True, none=True)
    for key in ("floor_material", "wall_material"):
        if key in r:
            _text(r[key], f"{at}.{key}")


def _check_openings(doc: dict, floors: set, rooms: set) -> None:
    """Doors, windows, stairs and walls: their fields and the rooms and floors they name."""
    def door(d: dict, at: str) -> None:
        _text(d.get("id"), f"{at}.id")
        pair = d.get("rooms")
        if not isinstance(pair, list) or len(pair) != 2:
            raise _Fault(f"{at}.rooms", f"{_shown(pair)} is not two room ids [a, b]")
        _ref(pair[0], rooms, f"{at}.rooms[0]", "room")
        _ref(pair[1], rooms | {OUTSIDE}, f"{at}.rooms[1]", f"room (or {OUTSIDE!r})")
        _point(d.get("center"), 3, f"{at}.center")
        _number(d.get("width"), f"{at}.width", positive=True)
        _number(d.get("height"), f"{at}.height", positive=True)
        _one_of(d.get("axis"), ("x", "y"), f"{at}.axis", "axis")
        _ref(d.get("floor"), floors, f"{at}.floor", "floor")
        _one_of(d.get("kind", "door"), DOOR_KINDS, f"{at}.kind", "door kind")

    def window(w: dict, at: str) -> None:
        _text(w.get("id"), f"{at}.id")
        _ref(w.get("room"), rooms, f"{at}.room", "room")
        _ref(w.get("floor"), floors, f"{at}.floor", "floor")
        _point(w.get("center"), 3, f"{at}.center")
        for key in ("width", "height"):
            _number(w.get(key), f"{at}.{key}", positive=True)
        _number(w.get("sill"), f"{at}.sill")
        _one_of(w.get("axis"), ("x", "y"), f"{at}.axis", "axis")

    def stair(s: dict, at: str) -> None:
        _text(s.get("id"), f"{at}.id")
        pair = s.get("rooms")
        if not isinstance(pair, list) or len(pair) != 2:
            raise _Fault(f"{at}.rooms", f"{_shown(pair)} is not two room ids [lower, upper]")
        for k, room in enumerate(pair):
            _ref(room, rooms, f"{at}.rooms[{k}]", "room")
        _box(s.get("aabb"), 3, f"{at}.aabb")
        _box(s.get("opening"), 2, f"{at}.opening")

    def wall(w: dict, at: str) -> None:
        _ref(w.get("floor"), floors, f"{at}.floor", "floor")
        _box(w.get("aabb"), 3, f"{at}.aabb")

    _unique(_records(doc, "doors", door), "doors")
    _unique(_records(doc, "windows", window, required=False), "windows")
    _unique(_records(doc, "stairs", stair, required=False), "stairs")
    _records(doc, "walls", wall, required=False)


def _check_object(o: dict, at: str) -> None:
    _text(o.get("id"), f"{at}.id")
    _integer(o.get("instance_id"), f"{at}.instance_id", lo=1)
    _text(o.get("category"), f"{at}.category")
    _text(o.get("room"), f"{at}.room")
    T = o.get("T_world_object")
    if not isinstance(T, list) or len(T) != 4:
        raise _Fault(f"{at}.T_world_object", f"{_shown(T)} is not a 4x4 matrix")
    rows = [_point(row, 4, f"{at}.T_world_object[{i}]") for i, row in enumerate(T)]
    if rows[3] != [0.0, 0.0, 0.0, 1.0]:
        raise _Fault(f"{at}.T_world_object[3]", f"{_shown(T[3])} is not [0, 0, 0, 1] (a rigid pose)")
    extents = _point(o.get("extents"), 3, f"{at}.extents")
    if min(extents) < 0:
        raise _Fault(f"{at}.extents", f"{_shown(o['extents'])}: side lengths must be >= 0 (m)")
    _box(o.get("aabb"), 3, f"{at}.aabb")
    _text(o.get("support"), f"{at}.support")
    _one_of(o.get("relation"), ("on", "in", None), f"{at}.relation", "relation (or null)")
    _text(o.get("color"), f"{at}.color", empty=True)
    if "rgb" in o:
        rgb = o["rgb"]
        if not (isinstance(rgb, list) and len(rgb) == 3 and all(
                isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255 for c in rgb)):
            raise _Fault(f"{at}.rgb", f"{_shown(rgb)} is not 3 integers in [0, 255]")
    _texts(o.get("affordances"), f"{at}.affordances")
    _flag(o.get("operable"), f"{at}.operable")
    _text(o.get("state"), f"{at}.state", empty=True, none=True)
    for key in ("placement", "material"):
        if key in o:
            _text(o[key], f"{at}.{key}", empty=True)


def _check_object_refs(objects: list[dict], categories: set, rooms: set) -> None:
    ids = {o["id"] for o in objects}
    for i, o in enumerate(objects):
        if o["category"] not in categories:
            raise _Fault(f"objects[{i}].category", f"{_shown(o['category'])} is no object category of the scene's "
                                                  f"categories")
        _ref(o["room"], rooms, f"objects[{i}].room", "room")
        if o["support"] not in ("floor", "wall"):
            _ref(o["support"], ids - {o["id"]}, f"objects[{i}].support", "other object (or 'floor', 'wall')")


def validate_meshes(object_ids: Iterable[str], object_meshes: dict, structure_meshes: dict,
                    where: str = "scene.glb") -> None:
    """Check the meshes read from scene.glb: every object of scene.json has one, and every vertex is finite."""
    missing = [o for o in object_ids if o not in object_meshes]
    if missing:
        raise SceneFormatError(f"{where}: no mesh for object{'s' * (len(missing) > 1)} "
                               f"{', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''} of scene.json; "
                               f"scene.glb holds one node per object, named by its id")
    for name, mesh in {**object_meshes, **structure_meshes}.items():
        v = np.asarray(mesh.vertices)
        if not len(v) or not len(mesh.faces):
            raise SceneFormatError(f"{where}: mesh {name!r} has no triangles")
        faces = np.asarray(mesh.faces)
        if faces.min() < 0 or faces.max() >= len(v):
            raise SceneFormatError(f"{where}: mesh {name!r} has faces naming vertices it does not have")
        if not np.isfinite(v).all() or np.abs(v).max() > MAX_METRES:
            raise SceneFormatError(f"{where}: mesh {name!r} has vertices that are not finite numbers within "
                                   f"+-{MAX_METRES:g} m")
