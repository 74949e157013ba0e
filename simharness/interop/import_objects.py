"""A plain JSON of objects, for pipelines without rooms or a graph (ConceptGraphs, detectors, your own):

.. code-block:: json

    {"schema": "simharness.objects/1",
     "objects": [
       {"class": "chair", "box": {"center": [x, y, z], "extents": [dx, dy, dz], "yaw": 0.0}, "room": "kitchen"},
       {"class": "cup", "aabb": [[xmin, ymin, zmin], [xmax, ymax, zmax]]},
       {"class": "table", "points": [[x, y, z], ...]}
     ]}

Every object has ``class`` (the label, mapped through the label map when given) and one of
``box`` (centre, full extents and yaw about z, metres, world frame z up), ``aabb`` or ``points``
(its point cloud: the position is their mean and they are scored for point-cloud error); a box or
aabb may come with points too. ``room`` (optional) is the label of the room the pipeline put the
object in: it is scored as ``objects.room_label_accuracy`` (matched objects whose room label is
their true room's label) since there are no room shapes to score. Rooms and floors are not scored.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import trimesh

from sensors.files import read_bounded
from sg_pipeline.graph import Layer, SceneGraph
from simharness.errors import UsageError

SCHEMA = "simharness.objects/1"


def _vector(value, n: int, where: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (n,) or not np.isfinite(v).all():
        raise UsageError(f"{where} = {value!r}: must be {n} finite numbers")
    return v


def read_objects(path: str | os.PathLike, workdir: Path, label_map: dict[str, str] | None = None) -> SceneGraph:
    """The objects file at `path` as a graph of object nodes; point clouds go to `workdir`/objects/."""
    path = Path(path)
    try:
        doc = json.loads(read_bounded(path))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise UsageError(f"{path}: not a readable JSON objects file ({e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("objects"), list):
        raise UsageError(f"{path}: expected {{\"schema\": \"{SCHEMA}\", \"objects\": [...]}}")
    label_map = label_map or {}
    graph = SceneGraph()
    graph.g.graph["source"] = {"format": "objects", "schema": doc.get("schema", SCHEMA)}
    (workdir / "objects").mkdir(parents=True, exist_ok=True)
    for i, o in enumerate(doc["objects"]):
        where = f"{path.name} objects[{i}]"
        if not isinstance(o, dict) or not isinstance(o.get("class"), str) or not o["class"]:
            raise UsageError(f"{where}: needs a non-empty string 'class'")
        attrs: dict = {"label": label_map.get(o["class"], o["class"]), "description": "", "attributes": {},
                       "operable": False}
        centre = None
        if "box" in o:
            box = o["box"] if isinstance(o["box"], dict) else {}
            centre = _vector(box.get("center"), 3, f"{where}.box.center")
            ext = _vector(box.get("extents"), 3, f"{where}.box.extents")
            yaw = float(box.get("yaw", 0.0))
            if not math.isfinite(yaw) or (ext < 0).any():
                raise UsageError(f"{where}.box: extents must be >= 0 and yaw finite")
            c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
            half = np.array([c * ext[0] + s * ext[1], s * ext[0] + c * ext[1], ext[2]]) / 2
            attrs["bbox"] = {"aabb": [(centre - half).tolist(), (centre + half).tolist()], "center": centre.tolist(),
                             "extents": ext.tolist(), "yaw": yaw}
        elif "aabb" in o:
            lo = _vector((o["aabb"] or [None])[0], 3, f"{where}.aabb[0]")
            hi = _vector((o["aabb"] + [None, None])[1], 3, f"{where}.aabb[1]")
            if (hi < lo).any():
                raise UsageError(f"{where}.aabb: max {hi.tolist()} is below min {lo.tolist()}")
            centre = (lo + hi) / 2
            attrs["bbox"] = {"aabb": [lo.tolist(), hi.tolist()]}
        if "points" in o:
            pts = np.asarray(o["points"], dtype=float) if isinstance(o["points"], list) else np.zeros(0)
            if pts.ndim != 2 or pts.shape[1:] != (3,) or len(pts) == 0 or not np.isfinite(pts).all():
                raise UsageError(f"{where}.points: must be a non-empty list of [x, y, z] finite numbers")
            rel = f"objects/O{i}.ply"
            (workdir / rel).write_bytes(trimesh.PointCloud(pts).export(file_type="ply"))
            attrs["pointcloud"] = rel
            centre = pts.mean(axis=0) if centre is None else centre
            attrs.setdefault("bbox", {"aabb": [pts.min(axis=0).tolist(), pts.max(axis=0).tolist()]})
        if centre is None:
            raise UsageError(f"{where}: needs one of 'box', 'aabb' or 'points' to place it")
        if o.get("room") is not None:
            attrs["room_label"] = str(o["room"])
        graph.add_node(f"O{i}", Layer.OBJECTS, "object", centre, **attrs)
    return graph


def room_label_accuracy(scene, match) -> float | None:
    """Share of matched objects with a ``room_label`` equal to the label of their true room
    (None when no matched object has one)."""
    rooms = {r.id: r.label for r in scene.rooms}
    judged = [(match.nodes[r].get("room_label"), rooms[match.gt[c].room]) for r, c in match.pairs
              if match.nodes[r].get("room_label") is not None]
    return sum(a == b for a, b in judged) / len(judged) if judged else None
