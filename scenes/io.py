"""scene.json and scene.glb: writing and reading a scene (the format: docs/scene-format.md).

Writes are atomic (a temporary file renamed into place), so a crash never leaves half a file, and
byte-stable: floats are rounded to 1e-6 m and keys keep a fixed order, so the same scene always
gives the same bytes.
"""

from __future__ import annotations

import io
import json
import os
import stat
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from scenes.catalog import Category
from scenes.errors import SceneFormatError
from scenes.model import Building, Door, Floor, Room, Scene, SceneObject, Stair, Wall, Window
from scenes.validate import SCHEMA, validate_meshes, validate_scene

DECIMALS = 6


def _umask_mode() -> int:
    mask = os.umask(0o022)  # read the umask by setting it, and put it back at once (at import)
    os.umask(mask)
    return 0o666 & ~mask


#: The mode a plain open() gives a new file; written files get it, not mkstemp's 0600.
_FILE_MODE = _umask_mode()


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The scene.json document of `scene`."""
    return {
        "schema": SCHEMA,
        "seed": scene.seed,
        "spec": scene.spec,
        "plan": scene.plan,
        "categories": [{"id": c.id, "name": c.name, "kind": c.kind} for c in scene.categories],
        "building": {"id": scene.building.id, "label": scene.building.label},
        "floors": [{"id": f.id, "index": f.index, "elevation": f.elevation, "height": f.height} for f in scene.floors],
        "rooms": [{"id": r.id, "floor": r.floor, "label": r.label, "labels": list(r.labels),
                   "polygon": [list(p) for p in r.polygon], "multifunctional": r.multifunctional,
                   "description": r.description, "floor_material": r.floor_material,
                   "wall_material": r.wall_material} for r in scene.rooms],
        "doors": [{"id": d.id, "rooms": list(d.rooms), "center": list(d.center), "width": d.width,
                   "height": d.height, "axis": d.axis, "floor": d.floor, "kind": d.kind} for d in scene.doors],
        "windows": [{"id": w.id, "room": w.room, "floor": w.floor, "center": list(w.center), "width": w.width,
                     "height": w.height, "sill": w.sill, "axis": w.axis} for w in scene.windows],
        "stairs": [{"id": s.id, "rooms": list(s.rooms), "aabb": [list(s.aabb[0]), list(s.aabb[1])],
                    "opening": [list(s.opening[0]), list(s.opening[1])]} for s in scene.stairs],
        "walls": [{"floor": w.floor, "aabb": [list(w.aabb[0]), list(w.aabb[1])]} for w in scene.walls],
        "structure": [{"node": k, "category": scene.structure_category(k), "floor": k.split("/")[0]}
                      for k in scene.structure_meshes],
        "objects": [{
            "id": o.id, "instance_id": o.instance_id, "category": o.category, "room": o.room,
            "T_world_object": o.T_world_object.tolist(), "extents": o.extents.tolist(),
            "aabb": o.aabb.tolist(), "support": o.support, "relation": o.relation, "color": o.color,
            "rgb": list(o.rgb), "affordances": list(o.affordances), "operable": o.operable, "state": o.state,
            "placement": o.placement, "material": o.material} for o in scene.objects],
    }


def dumps(scene: Scene) -> bytes:
    """scene.json bytes: one-space indent, numbers rounded, a trailing newline."""
    return (json.dumps(_clean(scene_to_dict(scene)), indent=1) + "\n").encode()


def glb_bytes(scene: Scene) -> bytes:
    """scene.glb bytes: one node per object named by its id, merged structure nodes ``F0/wall``..."""
    s = trimesh.Scene()
    for name, mesh in scene.structure_meshes.items():
        s.add_geometry(mesh, node_name=name, geom_name=name)
    for o in scene.objects:
        s.add_geometry(scene.object_meshes[o.id], node_name=o.id, geom_name=o.id, transform=o.T_world_object)
    return s.export(file_type="glb")


def write_scene(scene: Scene, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write scene.json and scene.glb into `out_dir` (created if needed); returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"scene.json": out / "scene.json", "scene.glb": out / "scene.glb"}
    atomic_write(paths["scene.glb"], glb_bytes(scene))
    atomic_write(paths["scene.json"], dumps(scene))
    return paths


def atomic_write(path: str | os.PathLike, data: bytes) -> None:
    """Write `data` to `path` through a temporary file in the same folder and a rename; a failure (a
    full disk, a folder in the way) is an `OSError` naming `path`, not the temporary file."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as e:
        raise OSError(e.errno, e.strerror or str(e), str(path)) from None
    os.fchmod(fd, _FILE_MODE)  # the user's umask, not mkstemp's 0600
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise OSError(e.errno, e.strerror or str(e), str(path)) from None
        raise


#: The largest scene.json and scene.glb read, in bytes: a large apartment's are a few megabytes, and
#: a bound keeps a wrong path (a device, a disk image) from being read until memory runs out.
MAX_JSON_BYTES = 256 << 20
MAX_GLB_BYTES = 2 << 30
#: The first bytes of a binary glTF (scene.glb).
GLB_MAGIC = b"glTF"


def read_bounded(path: Path, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file `path`, at most `limit`; `SceneFormatError` naming it otherwise."""
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            kind = "folder" if stat.S_ISDIR(info.st_mode) else "device, pipe or socket"
            raise SceneFormatError(f"{path} is a {kind}, not a {what}")
        if info.st_size > limit:
            raise SceneFormatError(f"{path} holds {info.st_size} bytes, more than a {what} may ({limit} bytes)")
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise SceneFormatError(f"no {what} at {path}") from None
    except OSError as e:
        raise SceneFormatError(f"cannot read {path}: {e.strerror or e}") from None
    if len(data) > limit:
        raise SceneFormatError(f"{path} grew past {limit} bytes while it was read")
    return data


def scene_json_path(path: str | os.PathLike) -> Path:
    """The scene.json a scene path names: the path itself, or the scene.json of a folder."""
    path = Path(path)
    return path / "scene.json" if path.is_dir() else path


def read_scene_doc(path: str | os.PathLike) -> dict:
    """The scene.json of `path` (the file or its folder) as a document, checked (`scenes.validate`).

    The one reader of scene.json: `read_scene` makes its records from this document, and readers
    that want the document itself (the ground-truth graph) take it from here.
    """
    json_path = scene_json_path(path)
    data = read_bounded(json_path, MAX_JSON_BYTES, "scene file")
    if data.startswith(GLB_MAGIC):
        raise SceneFormatError(f"{json_path} is a scene.glb (binary glTF, the meshes); give the scene.json beside "
                               f"it, or their folder")
    try:
        doc = json.loads(data)
    except ValueError as e:  # JSONDecodeError, or UnicodeDecodeError for bytes that are not text
        raise SceneFormatError(f"{json_path} is not JSON: {e}") from None
    validate_scene(doc, str(json_path))
    return doc


def read_scene(path: str | os.PathLike, *, meshes: bool = True) -> Scene:
    """Read a scene folder (or its scene.json), checked (`scenes.validate`); with `meshes`, also its
    scene.glb, which must be there."""
    json_path = scene_json_path(path)
    scene = scene_from_doc(read_scene_doc(json_path))
    if meshes:
        _read_meshes(scene, json_path.parent / "scene.glb")
    return scene


def scene_from_doc(doc: dict) -> Scene:
    """The records of a scene.json document that `read_scene_doc` checked (no meshes)."""
    return Scene(
        seed=doc["seed"], spec=doc["spec"], plan=doc.get("plan", {}),
        categories=tuple(Category(c["id"], c["name"], c["kind"]) for c in doc["categories"]),
        building=Building(doc["building"]["id"], doc["building"]["label"]),
        floors=tuple(Floor(f["id"], f["index"], f["elevation"], f["height"]) for f in doc["floors"]),
        rooms=tuple(Room(r["id"], r["floor"], r["label"], tuple(r["labels"]), tuple(map(tuple, r["polygon"])),
                         r["multifunctional"], r["description"], r.get("floor_material", "oak_parquet"),
                         r.get("wall_material", "white_paint")) for r in doc["rooms"]),
        doors=tuple(Door(d["id"], tuple(d["rooms"]), tuple(d["center"]), d["width"], d["height"], d["axis"],
                         d["floor"], d.get("kind", "door")) for d in doc["doors"]),
        windows=tuple(Window(w["id"], w["room"], w["floor"], tuple(w["center"]), w["width"], w["height"], w["sill"],
                             w["axis"]) for w in doc.get("windows", [])),
        stairs=tuple(Stair(s["id"], tuple(s["rooms"]), tuple(map(tuple, s["aabb"])), tuple(map(tuple, s["opening"])))
                     for s in doc.get("stairs", [])),
        walls=tuple(Wall(w["floor"], tuple(map(tuple, w["aabb"]))) for w in doc.get("walls", [])),
        objects=tuple(SceneObject(
            id=o["id"], instance_id=o["instance_id"], category=o["category"], room=o["room"],
            T_world_object=np.array(o["T_world_object"], float), extents=np.array(o["extents"], float),
            aabb=np.array(o["aabb"], float), support=o["support"], relation=o["relation"], color=o["color"],
            rgb=tuple(o.get("rgb", (128, 128, 128))), affordances=tuple(o["affordances"]), operable=o["operable"],
            state=o["state"], placement=o.get("placement", ""), material=o.get("material", "plastic"))
            for o in doc["objects"]),
    )


def _read_meshes(scene: Scene, glb: Path) -> None:
    """scene.glb's meshes into `scene`: objects in their own frames, structure in the world's."""
    data = read_bounded(glb, MAX_GLB_BYTES, "scene.glb (the scene's meshes, beside its scene.json)")
    objects = {o.id for o in scene.objects}
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type="glb", force="scene")
        for node in loaded.graph.nodes_geometry:
            T, geom = loaded.graph[node]
            mesh = loaded.geometry.get(geom)
            if not isinstance(mesh, trimesh.Trimesh):
                raise SceneFormatError(f"{glb}: node {node!r} holds a {type(mesh).__name__}, not a triangle mesh")
            if node in objects:
                scene.object_meshes[node] = mesh  # in its object frame; T is its pose
            else:
                m = mesh.copy()
                m.apply_transform(T)
                scene.structure_meshes[node] = m
    except SceneFormatError:
        raise
    except Exception as e:  # noqa: BLE001 - the glTF loader raises whatever damaged bytes lead it to
        raise SceneFormatError(f"{glb} is not a readable binary glTF ({type(e).__name__}: {e})") from None
    validate_meshes([o.id for o in scene.objects], scene.object_meshes, scene.structure_meshes, str(glb))


def _clean(x: Any) -> Any:
    """Round floats and turn numpy values into plain JSON types, recursively."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (float, np.floating)):
        v = round(float(x), DECIMALS)
        return 0.0 if v == 0 else v  # no "-0.0": the same number, the same bytes
    if isinstance(x, np.integer):
        return int(x)
    return x
