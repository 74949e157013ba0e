"""The `SceneGraph`: a NetworkX graph with the layers of the paper, and its graph.json form.

Node ids say their layer, as in Spark-DSG: ``P12`` place (layer 1), ``O3`` object (layer 2),
``R1`` room (3), ``F0`` floor (4), ``B0`` building (5). An edge joins nodes of the same or of
adjacent layers only. graph.json is NetworkX node-link JSON with ``graph.schema`` =
"sg_pipeline.graph/1"; the mesh and the object point clouds are files beside it, referenced by
relative path.
"""

from __future__ import annotations

import json
import math
import os
from enum import IntEnum
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from sensors.dataset import atomic_write
from sensors.files import read_bounded
from sg_pipeline.errors import PipelineError

SCHEMA = "sg_pipeline.graph/1"


class Layer(IntEnum):
    PLACES = 1
    OBJECTS = 2
    ROOMS = 3
    FLOORS = 4
    BUILDING = 5


_PREFIX = {Layer.PLACES: "P", Layer.OBJECTS: "O", Layer.ROOMS: "R", Layer.FLOORS: "F", Layer.BUILDING: "B"}


class GraphError(PipelineError, ValueError):
    """A graph that breaks the format (`validate`): bad layer, an edge across non-adjacent layers, bad file."""


class SceneGraph:
    """A layered scene graph over `networkx.Graph`."""

    def __init__(self, graph: nx.Graph | None = None) -> None:
        self.g = graph if graph is not None else nx.Graph(schema=SCHEMA)
        self.g.graph.setdefault("schema", SCHEMA)

    @staticmethod
    def node_id(layer: Layer, index: int) -> str:
        return f"{_PREFIX[Layer(layer)]}{index}"

    def add_node(self, node_id: str, layer: Layer, kind: str, position, **attrs: Any) -> None:
        """Add a node; `position` is (3,) metres, world frame."""
        if node_id[:1] != _PREFIX[Layer(layer)]:
            raise GraphError(f"node id {node_id!r} does not start with {_PREFIX[Layer(layer)]!r} of layer {layer}")
        p = [float(v) for v in np.asarray(position, float).reshape(3)]
        self.g.add_node(node_id, id=node_id, layer=int(layer), kind=kind, position=p, **attrs)

    def add_edge(self, a: str, b: str, kind: str, **attrs: Any) -> None:
        la, lb = self.g.nodes[a]["layer"], self.g.nodes[b]["layer"]
        if abs(la - lb) > 1:
            raise GraphError(f"edge {a}-{b} ({kind}) joins layers {la} and {lb}: only the same or adjacent layers")
        self.g.add_edge(a, b, kind=kind, **attrs)

    def nodes(self, layer: Layer) -> list[dict]:
        return [d for _, d in sorted(self.g.nodes(data=True), key=lambda kv: _order(kv[0])) if d["layer"] == layer]

    def to_json(self) -> dict:
        doc = nx.node_link_data(self.g, edges="edges")
        # "id" first, whatever order the attributes came in: a graph read back writes the same bytes.
        doc["nodes"] = [{"id": n["id"], **{k: v for k, v in n.items() if k != "id"}}
                        for n in sorted(doc["nodes"], key=lambda n: _order(n["id"]))]
        doc["edges"] = sorted(doc["edges"], key=lambda e: (_order(e["source"]), _order(e["target"]), e["kind"]))
        return _plain(doc)

    def write(self, path: str | os.PathLike) -> None:
        """graph.json, atomically and byte-stable (rounded floats, sorted nodes and edges)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, (json.dumps(self.to_json(), indent=1) + "\n").encode())

    @classmethod
    def read(cls, path: str | os.PathLike) -> SceneGraph:
        """Read and check a graph.json (`validate`); `GraphError` names the file and what is wrong."""
        path = Path(path)
        try:
            doc = json.loads(read_bounded(path))
        except FileNotFoundError:
            raise GraphError(f"no graph file at {path}") from None
        except IsADirectoryError:
            raise GraphError(f"{path} is a folder; give its graph.json") from None
        except OSError as e:
            raise GraphError(f"cannot read {path}: {e.strerror or e}") from None
        except ValueError as e:  # JSONDecodeError, or UnicodeDecodeError for bytes that are not text
            raise GraphError(f"{path} is not JSON: {e}") from None
        validate(doc, path)
        g = nx.node_link_graph(doc, directed=False, multigraph=False, edges="edges")
        for n, d in g.nodes(data=True):
            d["id"] = n  # node_link_graph keeps the id as the node key only
        return cls(g)


def _check_by_cues(by_cues: Any, where: str) -> None:
    """A room's labels per prompt variant: null, or cue name -> {polled_label, direct_label: a room
    type or null, votes: label -> count, ...}."""
    if by_cues is None:
        return
    if not isinstance(by_cues, dict):
        raise GraphError(f"{where} has by_cues {by_cues!r}; expected prompt variant -> its labels, or null")
    for cue, fields in by_cues.items():
        if not isinstance(fields, dict):
            raise GraphError(f"{where} has by_cues.{cue} {fields!r}; expected an object of polled_label, "
                             f"direct_label and votes")
        for key in ("polled_label", "direct_label"):
            if fields.get(key) is not None and not isinstance(fields[key], str):
                raise GraphError(f"{where} has by_cues.{cue}.{key} {fields[key]!r}; expected a room type or null")
        votes = fields.get("votes")
        if votes is not None and not (isinstance(votes, dict) and all(
                isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in votes.values())):
            raise GraphError(f"{where} has by_cues.{cue}.votes {votes!r}; expected label -> count")


#: Largest coordinate or distance (m) a graph.json may hold: far beyond any building, and small enough
#: that every sum and square a reader makes of them stays finite (1e308 overflowed in scoring).
MAX_METRES = 1e6


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= MAX_METRES


def _point(v: Any, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(_finite(x) for x in v)


def _file_inside(rel: Any, folder: Path) -> bool:
    """Whether `rel` is a relative path that stays inside `folder` (no absolute path, no way out by ..)."""
    if not isinstance(rel, str) or not rel or Path(rel).is_absolute():
        return False
    root = folder.resolve()
    return (root / rel).resolve().is_relative_to(root)


def validate(doc: Any, path: str | os.PathLike = "graph.json") -> None:
    """Check a graph.json document against the format (docs/formats.md); `GraphError` names the first fault.

    The one check of graph.json that scoring, export and every reader go through: the schema;
    an undirected simple graph; ``nodes`` and ``edges`` lists; unique string ids whose prefix says their layer; layers 1-5;
    a kind; positions of 3 finite numbers (every coordinate and distance within +-`MAX_METRES`); an object's label (a string) and bbox.aabb (min <= max);
    a room's label (a string or null), polygon (3 or more finite [x, y] points), votes and by_cues (each
    prompt variant's labels and votes); finite place
    clearances and floor elevations; edges between existing nodes of the same or adjacent layers;
    and files (``graph.mesh``, an object's ``pointcloud``) named relative to the graph's folder,
    inside it.
    """
    path = Path(path)
    where = str(path)
    if not isinstance(doc, dict):
        raise GraphError(f"{where} holds a JSON {type(doc).__name__}, not a graph object "
                         f"(NetworkX node-link JSON with graph.schema {SCHEMA!r})")
    meta = doc.get("graph")
    schema = meta.get("schema") if isinstance(meta, dict) else None
    if schema != SCHEMA:
        raise GraphError(f"{where}: graph.schema {schema!r} is not {SCHEMA!r}")
    for key in ("directed", "multigraph"):
        if doc.get(key, False) is not False:
            raise GraphError(f"{where}: {key!r} is {doc[key]!r}; a scene graph is an undirected simple graph "
                             f"({key}: false)")
    for key in ("nodes", "edges"):
        if not isinstance(doc.get(key), list):
            raise GraphError(f"{where}: {key!r} is {type(doc.get(key)).__name__}; expected a list "
                             f"(node-link JSON with 'nodes' and 'edges')")
    folder = path.parent
    if "mesh" in meta and meta["mesh"] is not None and not _file_inside(meta["mesh"], folder):
        raise GraphError(f"{where}: graph.mesh {meta['mesh']!r} must be a path relative to the graph's folder, "
                         f"inside it")
    labels = meta.get("labels", [])
    if not (isinstance(labels, list) and all(isinstance(v, str) for v in labels)):
        raise GraphError(f"{where}: graph.labels {labels!r} must be a list of class names (the mesh's label map)")
    heights = meta.get("floor_heights", [])
    if not (isinstance(heights, list) and all(_finite(h) for h in heights)):
        raise GraphError(f"{where}: graph.floor_heights {heights!r} must be a list of finite numbers (m)")
    layers: dict[str, int] = {}
    for i, n in enumerate(doc["nodes"]):
        _check_node(n, i, where, folder, layers)
    for i, e in enumerate(doc["edges"]):
        if not isinstance(e, dict):
            raise GraphError(f"{where}: edges[{i}] is {type(e).__name__} {e!r}; expected an object")
        a, b = e.get("source"), e.get("target")
        for end in (a, b):
            if not isinstance(end, str) or end not in layers:
                raise GraphError(f"{where}: edges[{i}] joins {a!r} and {b!r}: {end!r} is no node of the graph")
        if a == b:
            raise GraphError(f"{where}: edges[{i}] joins {a!r} to itself")
        if not isinstance(e.get("kind"), str) or not e["kind"]:
            raise GraphError(f"{where}: edge {a}-{b} has kind {e.get('kind')!r}; expected a name such as "
                             f"'parent' or 'adjacent'")
        if abs(layers[a] - layers[b]) > 1:
            raise GraphError(f"{where}: edge {a}-{b} ({e['kind']}) joins layers {layers[a]} and {layers[b]}: only "
                             f"the same or adjacent layers")


def _check_node(n: Any, i: int, where: str, folder: Path, layers: dict[str, int]) -> None:
    if not isinstance(n, dict):
        raise GraphError(f"{where}: nodes[{i}] is {type(n).__name__} {n!r}; expected an object")
    node_id = n.get("id")
    if not isinstance(node_id, str) or not node_id:
        raise GraphError(f"{where}: nodes[{i}] has id {node_id!r}; expected a string such as 'O3'")
    if node_id in layers:
        raise GraphError(f"{where}: node id {node_id!r} appears twice; ids must be unique")
    layer = n.get("layer")
    if isinstance(layer, bool) or not isinstance(layer, int) or layer not in set(Layer):
        raise GraphError(f"{where}: node {node_id!r} has layer {layer!r}; valid layers are 1 (places), 2 (objects), "
                         f"3 (rooms), 4 (floors) and 5 (building)")
    prefix = _PREFIX[Layer(layer)]
    if not node_id.startswith(prefix):
        raise GraphError(f"{where}: node {node_id!r} is in layer {layer}, whose ids start with {prefix!r}")
    layers[node_id] = layer
    if not isinstance(n.get("kind"), str):
        raise GraphError(f"{where}: node {node_id!r} has kind {n.get('kind')!r}; expected a string")
    if not _point(n.get("position"), 3):
        raise GraphError(f"{where}: node {node_id!r} has position {n.get('position')!r}; expected 3 finite numbers "
                         f"[x, y, z] (m, within +-{MAX_METRES:g})")
    if layer == Layer.OBJECTS:
        if not isinstance(n.get("label"), str):
            raise GraphError(f"{where}: object {node_id!r} has label {n.get('label')!r}; expected a class name")
        aabb = (n.get("bbox") or {}).get("aabb") if isinstance(n.get("bbox") or {}, dict) else None
        if "bbox" in n and not (isinstance(aabb, list) and len(aabb) == 2 and all(_point(c, 3) for c in aabb)
                                and all(lo <= hi for lo, hi in zip(*aabb))):
            raise GraphError(f"{where}: object {node_id!r} has bbox.aabb {aabb!r}; expected [[minx, miny, minz], "
                             f"[maxx, maxy, maxz]] of finite numbers, max >= min")
        cloud = n.get("pointcloud")
        if cloud is not None and not _file_inside(cloud, folder):
            raise GraphError(f"{where}: object {node_id!r} has pointcloud {cloud!r}; expected a path relative to the "
                             f"graph's folder, inside it")
    elif layer == Layer.ROOMS:
        if n.get("label") is not None and not isinstance(n["label"], str):
            raise GraphError(f"{where}: room {node_id!r} has label {n['label']!r}; expected a room type or null")
        poly = n.get("polygon")
        if poly is not None and not (isinstance(poly, list) and len(poly) >= 3 and all(_point(p, 2) for p in poly)):
            raise GraphError(f"{where}: room {node_id!r} has polygon {poly!r}; expected 3 or more finite [x, y] "
                             f"points (m), or none")
        votes = n.get("votes")
        if votes is not None and not (isinstance(votes, dict) and all(
                isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in votes.values())):
            raise GraphError(f"{where}: room {node_id!r} has votes {votes!r}; expected label -> count")
        _check_by_cues(n.get("by_cues"), f"{where}: room {node_id!r}")
    elif layer == Layer.PLACES:
        c = n.get("clearance")
        if c is not None and not (_finite(c) and c >= 0):
            raise GraphError(f"{where}: place {node_id!r} has clearance {c!r}; expected a finite number >= 0 (m)")
        f = n.get("floor")
        if f is not None and (isinstance(f, bool) or not isinstance(f, int)):
            raise GraphError(f"{where}: place {node_id!r} has floor {f!r}; expected a floor index (an integer)")
        if n.get("room") is not None and not isinstance(n["room"], str):
            raise GraphError(f"{where}: place {node_id!r} has room {n['room']!r}; expected a room's id or null")
    elif layer == Layer.FLOORS:
        e = n.get("elevation")
        if e is not None and not _finite(e):
            raise GraphError(f"{where}: floor {node_id!r} has elevation {e!r}; expected a finite number (m)")


def _order(node_id: str) -> tuple[int, int, str]:
    layer = {v: k for k, v in _PREFIX.items()}.get(node_id[:1], 9)
    tail = node_id[1:]
    return (int(layer), int(tail) if tail.isdigit() else 0, node_id)


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (float, np.floating)):
        v = round(float(x), 6)
        return 0.0 if v == 0 else v
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x
