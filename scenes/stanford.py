"""Loader for the Stanford 3D Scene Graph dataset (Armeni et al., ICCV 2019): its rooms and objects.

Two forms of a building are read. The official ``3DSceneGraph_<Name>.npz`` holds a pickled dict
(``np.load(path, allow_pickle=True)["output"].item()``) with ``building``, ``room`` and ``object``
sections, the last two keyed by id; unpickling can run arbitrary code, so it is refused unless the
caller vouches for the file with ``trust_pickle=True``. A ``<Name>.scn`` (or ``.json``) JSON dump holds
the same records as lists, ``{"building": {...}, "rooms": [...], "objects": [...]}``, and is always
allowed. Both give a `StanfordBuilding`; keys the loader does not use (``voxel_coords``,
``tactile_texture``, ...) are ignored. Coordinates and sizes are in the dataset's frame, metres.
"""

from __future__ import annotations

import json
import os
import pickle
import re
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scenes.errors import SceneFormatError, ScenesError

SUFFIXES = (".npz", ".scn", ".json")
NPZ_PREFIX = "3DSceneGraph_"

Vec3 = tuple[float, float, float]


class UntrustedPickleError(ScenesError):
    """An .npz building was to be loaded without ``trust_pickle=True``; unpickling can run code."""


@dataclass(frozen=True)
class StanfordRoom:
    """A room of a building.

    Attributes
    ----------
    id : int
        The dataset's room id, unique within its building.
    label : str
        Its ``scene_category``, normalised: lower case, runs of spaces and dashes as ``"_"``
        (``"Living Room"`` -> ``"living_room"``); ``""`` when the data has none.
    floor : str
        Its ``floor_number``, a letter such as ``"A"``.
    location : (x, y, z) float
        Centre of the room, metres.
    size : (dx, dy, dz) float
        Extent of the room along each axis, metres.
    volume : float
        The dataset's room volume, cubic metres.
    """

    id: int
    label: str
    floor: str
    location: Vec3
    size: Vec3
    volume: float


@dataclass(frozen=True)
class StanfordObject:
    """An object instance of a building.

    Attributes
    ----------
    id : int
        The dataset's object id, unique within its building.
    category : str
        Its ``class_`` (a COCO name), stripped and lower case, spaces kept: ``"dining table"``.
    room : int or None
        The ``parent_room`` id; None when unassigned. It may name a room the building lacks.
    location : (x, y, z) float
        Centre of the object, metres.
    size : (dx, dy, dz) float
        Extent of the object along each axis, metres.
    affordances : tuple of str
        Its ``action_affordance`` entries, e.g. ``("sit on", "move")``; empty when missing.
    materials : tuple of str
        Its ``material`` entries, e.g. ``("wood",)``; empty when missing.
    """

    id: int
    category: str
    room: int | None
    location: Vec3
    size: Vec3
    affordances: tuple[str, ...]
    materials: tuple[str, ...]


@dataclass(frozen=True)
class StanfordBuilding:
    """One building of the dataset.

    Attributes
    ----------
    name : str
        The building's ``name`` (a Gibson model name such as ``"Allensville"``), else its file stem
        without the ``3DSceneGraph_`` prefix.
    rooms : tuple of StanfordRoom
        Sorted by id.
    objects : tuple of StanfordObject
        Sorted by id.
    """

    name: str
    rooms: tuple[StanfordRoom, ...]
    objects: tuple[StanfordObject, ...]

    def objects_in(self, room_id: int) -> tuple[StanfordObject, ...]:
        """The objects whose ``room`` is `room_id`, sorted by id."""
        return tuple(o for o in self.objects if o.room == room_id)

    def evaluation_rooms(self) -> tuple[StanfordRoom, ...]:
        """Rooms with a label and at least one object: the set the paper evaluates room labels on."""
        occupied = {o.room for o in self.objects}
        return tuple(r for r in self.rooms if r.label and r.id in occupied)


def load_building(path: str | os.PathLike, *, trust_pickle: bool = False) -> StanfordBuilding:
    """Read one building from an official ``.npz`` (needs `trust_pickle`) or a ``.scn``/``.json`` dump."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise SceneFormatError(f"{path}: suffix {path.suffix!r} is not a building file; valid: {', '.join(SUFFIXES)}")
    if not path.is_file():
        raise SceneFormatError(f"no building file at {path}")
    if suffix == ".npz":
        return _read_npz(path, trust_pickle)
    return _read_json(path)


def find_buildings(directory: str | os.PathLike) -> list[Path]:
    """Building files directly in `directory` or one subfolder down (``tiny/``, ``medium/``), sorted by name."""
    directory = Path(directory)
    if not directory.is_dir():
        raise SceneFormatError(f"{directory} is not a directory")
    patterns = [f"*{s}" for s in SUFFIXES] + [f"*/*{s}" for s in SUFFIXES]
    found = {p for pattern in patterns for p in directory.glob(pattern) if p.is_file()}
    if not found:
        raise SceneFormatError(f"no building files in {directory}: looked for {', '.join(patterns)}")
    return sorted(found, key=lambda p: (p.name, p))


def load_dataset(directory: str | os.PathLike, *, trust_pickle: bool = False) -> list[StanfordBuilding]:
    """Every building `find_buildings` finds in `directory`, sorted by building name."""
    buildings = [load_building(p, trust_pickle=trust_pickle) for p in find_buildings(directory)]
    return sorted(buildings, key=lambda b: b.name)


def _read_npz(path: Path, trust_pickle: bool) -> StanfordBuilding:
    # Refuse before np.load: with allow_pickle=True even opening a non-zip file unpickles it.
    if not trust_pickle:
        raise UntrustedPickleError(
            f"{path} holds a pickle, and loading a pickle can run arbitrary code. Pass trust_pickle=True "
            "(CLI flag --trust-pickle) only for files you trust, or load its .scn JSON dump instead")
    # latin1 is numpy's advice for pickles written by Python 2; Python 3 pickles are unaffected.
    unreadable = (OSError, ValueError, EOFError, zipfile.BadZipFile, pickle.UnpicklingError)
    # Opened here rather than by np.load, which leaves its handle open when a broken archive fails.
    with open(path, "rb") as f:
        try:
            archive = np.load(f, allow_pickle=True, encoding="latin1")
        except unreadable as e:
            raise SceneFormatError(f"{path} is not a readable .npz archive: {e}") from None
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise SceneFormatError(f"{path} is not an .npz archive: it holds a {type(archive).__name__}")
        with archive:
            if "output" not in archive.files:
                raise SceneFormatError(f"{path} has no 'output' array; it holds {archive.files}")
            try:
                output = archive["output"]  # the pickle is read here, not at np.load
            except unreadable as e:
                raise SceneFormatError(f"{path}: its 'output' array cannot be read: {e}") from None
    if output.dtype != object or output.size != 1:
        raise SceneFormatError(f"{path}: 'output' is a {output.dtype} array of shape {output.shape}, "
                               "not one pickled dict")
    doc = output.item()
    if not isinstance(doc, dict):
        raise SceneFormatError(f"{path}: 'output' holds a {type(doc).__name__}, not a dict")
    rooms = _section(doc, "room", dict, path)
    objects = _section(doc, "object", dict, path)
    return _building(path, doc.get("building"), _keyed(rooms, "room", path), _keyed(objects, "object", path))


def _read_json(path: Path) -> StanfordBuilding:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise SceneFormatError(f"{path} cannot be read: {e}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SceneFormatError(f"{path} is not JSON: {e}") from None
    if not isinstance(doc, dict):
        raise SceneFormatError(f"{path}: top level is a {type(doc).__name__}, not an object with 'rooms' and "
                               "'objects'")
    rooms = _section(doc, "rooms", list, path)
    objects = _section(doc, "objects", list, path)
    return _building(path, doc.get("building"), _listed(rooms, "room", path), _listed(objects, "object", path))


def _section(doc: dict, key: str, kind: type, path: Path):
    if key not in doc:
        raise SceneFormatError(f"{path} has no {key!r} section; it has {sorted(map(str, doc))}")
    value = doc[key]
    if not isinstance(value, kind):
        raise SceneFormatError(f"{path}: {key!r} is a {type(value).__name__}, not a {kind.__name__}")
    return value


def _keyed(section: dict, kind: str, path: Path) -> Iterator[tuple[str, int, dict]]:
    """(where, id, record) of an .npz section keyed by id; a record's own id must agree with its key."""
    for key, record in section.items():
        where = f"{path}: {kind} {key}"
        if not isinstance(record, dict):
            raise SceneFormatError(f"{where} is a {type(record).__name__}, not a dict")
        id_ = _int(key, where, "key")
        if "id" in record and _int(record["id"], where, "id") != id_:
            raise SceneFormatError(f"{where} has 'id' {_shown(record['id'])}, which differs from its key")
        yield where, id_, record


def _listed(section: list, kind: str, path: Path) -> Iterator[tuple[str, int, dict]]:
    """(where, id, record) of a JSON section, a list of records that carry their own ids."""
    for i, record in enumerate(section):
        if not isinstance(record, dict):
            raise SceneFormatError(f"{path}: {kind} at index {i} is a {type(record).__name__}, not an object")
        if "id" not in record:
            raise SceneFormatError(f"{path}: {kind} at index {i} has no 'id'")
        where = f"{path}: {kind} {record['id']}"
        yield where, _int(record["id"], where, "id"), record


def _building(path: Path, building, rooms, objects) -> StanfordBuilding:
    if building is None:
        building = {}
    if not isinstance(building, dict):
        raise SceneFormatError(f"{path}: 'building' is a {type(building).__name__}, not a dict")
    name = building.get("name")
    if name is not None and not isinstance(name, str):
        raise SceneFormatError(f"{path}: building 'name' {_shown(name)} is not a string")
    name = (name or "").strip() or path.stem.removeprefix(NPZ_PREFIX)
    return StanfordBuilding(
        name=name,
        rooms=_sorted_unique([_room(*r) for r in rooms], "room", path),
        objects=_sorted_unique([_object(*o) for o in objects], "object", path))


def _sorted_unique(records: list, kind: str, path: Path) -> tuple:
    records = sorted(records, key=lambda r: r.id)
    for a, b in zip(records, records[1:]):
        if a.id == b.id:
            raise SceneFormatError(f"{path}: {kind} id {a.id} appears more than once")
    return tuple(records)


def _room(where: str, id_: int, record: dict) -> StanfordRoom:
    label = record.get("scene_category")
    if label is not None and not isinstance(label, str):
        raise SceneFormatError(f"{where} has 'scene_category' {_shown(label)}, not a string or None")
    floor = _required(record, "floor_number", where)
    if isinstance(floor, (int, np.integer)) and not isinstance(floor, bool):
        floor = str(floor)  # a numbered floor reads the same as a lettered one
    if not isinstance(floor, str):
        raise SceneFormatError(f"{where} has 'floor_number' {_shown(floor)}, not a string such as 'A'")
    volume = _required(record, "volume", where)
    if isinstance(volume, bool) or not isinstance(volume, (int, float, np.integer, np.floating)):
        raise SceneFormatError(f"{where} has 'volume' {_shown(volume)}, not a number")
    return StanfordRoom(
        id=id_, label="_".join(re.findall(r"[^\s\-]+", (label or "").lower())), floor=floor.strip(),
        location=_vec3(record, "location", where), size=_vec3(record, "size", where), volume=float(volume))


def _object(where: str, id_: int, record: dict) -> StanfordObject:
    category = _required(record, "class_", where)
    if not isinstance(category, str) or not category.strip():
        raise SceneFormatError(f"{where} has 'class_' {_shown(category)}, not a non-empty string such as 'chair'")
    room = record.get("parent_room")
    return StanfordObject(
        id=id_, category=category.strip().lower(), room=None if room is None else _int(room, where, "parent_room"),
        location=_vec3(record, "location", where), size=_vec3(record, "size", where),
        affordances=_strings(record, "action_affordance", where), materials=_strings(record, "material", where))


def _shown(value) -> str:
    """`value` as a message shows it: numpy scalars and arrays as the Python values they hold."""
    if isinstance(value, (np.generic, np.ndarray)):
        value = value.tolist()
    return repr(value)


def _required(record: dict, key: str, where: str):
    if key not in record:
        raise SceneFormatError(f"{where} has no {key!r}")
    return record[key]


def _int(value, where: str, key: str) -> int:
    """An id given as an int, a numpy int or a string of digits."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, str) and re.fullmatch(r"\s*[0-9]+\s*", value):
        return int(value)
    raise SceneFormatError(f"{where} has {key!r} {_shown(value)}, not an integer id")


def _vec3(record: dict, key: str, where: str) -> Vec3:
    value = _required(record, key, where)
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        v = None
    if v is None or v.size != 3:
        raise SceneFormatError(f"{where} has {key!r} {_shown(value)}, not 3 numbers")
    return (float(v[0]), float(v[1]), float(v[2]))


def _strings(record: dict, key: str, where: str) -> tuple[str, ...]:
    """A list of names (a list, tuple or array; one bare string counts as a list of one); None entries dropped."""
    value = record.get(key)
    if value is None:
        return ()
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple, np.ndarray)):
        raise SceneFormatError(f"{where} has {key!r} {_shown(value)}, not a list of strings")
    out = []
    for entry in value:
        if entry is None:
            continue
        if not isinstance(entry, str):
            raise SceneFormatError(f"{where} has {key!r} entry {_shown(entry)}, not a string")
        if entry.strip():
            out.append(entry.strip())
    return tuple(out)
