"""Export a `SceneGraph` to Spark-DSG JSON, the format Hydra's tools open.

Spark-DSG (``pip install spark-dsg``, the ``[spark]`` extra) is the scene graph library of
Hydra. Its standard layers are OBJECTS = 2, PLACES = 3, ROOMS = 4 and BUILDINGS = 5; ours put
places below objects and add a floor layer between rooms and the building. The mapping:

==========  =================  ==============  ===============================================
ours        Spark-DSG layer    `NodeSymbol`    attributes
==========  =================  ==============  ===============================================
P places    PLACES (3)         ``p<i>``        `PlaceNodeAttributes`: position, distance =
                                               clearance; metadata floor, room
O objects   OBJECTS (2)        ``O<i>``        `ObjectNodeAttributes`: position, name = label,
                                               semantic_label = index in ``graph["labels"]``,
                                               bounding_box = the AABB; metadata description,
                                               attributes, operable, obb
R rooms     ROOMS (4)          ``R<i>``        `RoomNodeAttributes`: position, name = label or
                                               "", semantic_label in the room labelspace;
                                               metadata description, votes, floor, floor_id,
                                               floor_elevation, direct_label, area, polygon,
                                               stairs, cues, by_cues
F floors    none               none            recorded in metadata (see below)
B building  BUILDINGS (5)      ``B<i>``        `SemanticNodeAttributes`: position, name =
                                               label; metadata description, floors
==========  =================  ==============  ===============================================

Spark-DSG has no floor layer, and adding one at a custom layer id would make Hydra's tools
(which walk BUILDINGS -> ROOMS -> PLACES/OBJECTS) miss the rooms. So floors are dropped as
nodes and kept as data: each room's metadata says its floor (``floor``, ``floor_id``,
``floor_elevation``), the building's metadata and the graph metadata list the floors
(``floors``: id, index, elevation, description, position, building, rooms), and the graph
metadata keeps floor-floor edges (``floor_edges``).

Edges: same-layer edges are copied (place adjacency, object relations, room adjacency);
object-room edges are copied with the room as parent; each place's ``room`` attribute becomes a
room -> place parent edge (Hydra links rooms to places); room -> floor -> building becomes
building -> room. Every edge's metadata holds its ``kind`` and its other attributes. Spark-DSG
calls the node of the higher layer the parent and expects one parent per node
(`SceneGraphNode.has_parent` is False for a node with two), so an export that would give a node
two parents is refused.

Our graph is undirected, so an "on" or "in" relation keeps no direction here either; each edge
is written from its parent, or, within a layer, from the lower id.

The object labelspace (``graph["labels"]``) and the room labelspace (the sorted room labels
present) are stored with `DynamicSceneGraph.set_labelspace`, under the graph metadata key
``labelspaces`` where Hydra keeps them; ``room_labels`` repeats the room one as a list.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sensors.dataset import atomic_write
from sg_pipeline.errors import PipelineError
from sg_pipeline.graph import SCHEMA, Layer, SceneGraph

if TYPE_CHECKING:
    import spark_dsg

#: Our node id prefix -> (Spark-DSG layer name, `NodeSymbol` category), as Hydra names them.
SPARK_LAYERS: dict[str, tuple[str, str]] = {
    "P": ("PLACES", "p"),
    "O": ("OBJECTS", "O"),
    "R": ("ROOMS", "R"),
    "B": ("BUILDINGS", "B"),
}

# A NodeSymbol packs its category character into the top byte of a 64-bit key, so a larger
# index silently wraps (NodeSymbol("p", 2**56) prints as "p0") and would collide with another node.
_MAX_INDEX = 2**56 - 1

# Our layer of each id prefix, the floors included, to check a node's "layer" attribute.
_LAYER_OF_PREFIX = {"P": Layer.PLACES, "O": Layer.OBJECTS, "R": Layer.ROOMS, "F": Layer.FLOORS, "B": Layer.BUILDING}

# Spark-DSG layer ids, to orient an edge from its parent (the higher layer).
_SPARK_LAYER_ID = {"OBJECTS": 2, "PLACES": 3, "ROOMS": 4, "BUILDINGS": 5}


class SparkExportError(PipelineError, ValueError):
    """A graph (or a path) that cannot be written as Spark-DSG: bad id, bad attribute, refused edge."""


class SparkUnavailableError(PipelineError, ImportError):
    """The `spark_dsg` package is not installed."""


@dataclass(frozen=True)
class SparkExportSummary:
    """What `export_spark` wrote.

    Attributes
    ----------
    path : Path
        The Spark-DSG JSON file.
    objects, places, rooms, buildings : int
        Nodes in the Spark-DSG layers OBJECTS (2), PLACES (3), ROOMS (4) and BUILDINGS (5).
    floors : int
        Floors recorded in the metadata (Spark-DSG has no floor layer).
    edges : int
        Edges of the Spark-DSG graph, intra- and inter-layer.
    """

    path: Path
    objects: int
    places: int
    rooms: int
    buildings: int
    floors: int
    edges: int


def _spark() -> Any:
    """Import `spark_dsg` on first use, so that `sg_pipeline` works without it."""
    try:
        import spark_dsg
    except ImportError as e:
        raise SparkUnavailableError(
            f"exporting to Spark-DSG needs the spark_dsg package ({e}): "
            "pip install spark-dsg, or install this project with its [spark] extra") from None
    return spark_dsg


def node_symbol(node_id: str) -> spark_dsg.NodeSymbol:
    """The Spark-DSG `NodeSymbol` of one of our node ids: ``P12`` -> ``p12``, ``O3`` -> ``O3``.

    Parameters
    ----------
    node_id : str
        A place (``P<i>``), object (``O<i>``), room (``R<i>``) or building (``B<i>``) id.

    Returns
    -------
    spark_dsg.NodeSymbol

    Raises
    ------
    SparkExportError
        For a floor id (Spark-DSG has no floor layer), an id of an unknown layer, or an index
        that is not a decimal integer below 2**56.
    SparkUnavailableError
        When `spark_dsg` is not installed.
    """
    category, index = _parse_id(node_id)
    return _spark().NodeSymbol(category, index)


def export_spark(graph: SceneGraph, path: str | os.PathLike) -> SparkExportSummary:
    """Write `graph` as a Spark-DSG JSON file that `spark_dsg.DynamicSceneGraph.load` opens.

    The mesh is not exported. The file is written atomically (a temporary file beside it,
    then a rename) and is byte-identical for equal graphs: floats are rounded to 6 decimals
    as graph.json rounds them, so a graph and its graph.json read back export the same.

    Parameters
    ----------
    graph : SceneGraph
        The graph; see the module docstring for the mapping.
    path : str or os.PathLike
        The output file; it must end in ".json" (Spark-DSG picks its format by the suffix).

    Returns
    -------
    SparkExportSummary
        Node counts per Spark-DSG layer, floors recorded and edge count.

    Raises
    ------
    SparkExportError
        For a path not ending in ".json", a node id of an unknown layer, a malformed
        attribute, a place whose room is not a room node, a node that would get two parents, or
        a node or edge that spark_dsg refuses.
    SparkUnavailableError
        When `spark_dsg` is not installed.
    """
    path = Path(path)
    if path.suffix != ".json":
        raise SparkExportError(f"Spark-DSG path {str(path)!r} must end in '.json': "
                               "spark_dsg picks JSON or binary by the suffix")
    sd = _spark()
    h = _hierarchy(graph.g)
    dsg = _dynamic_scene_graph(sd, graph.g, h)
    _save(dsg, path)
    counts = {name: dsg.get_layer(name).num_nodes() for name in _SPARK_LAYER_ID}
    return SparkExportSummary(path=path, objects=counts["OBJECTS"], places=counts["PLACES"],
                              rooms=counts["ROOMS"], buildings=counts["BUILDINGS"], floors=len(h.floors),
                              edges=dsg.num_edges())


@dataclass
class _Hierarchy:
    """Our graph rearranged for Spark-DSG, which has no floor layer.

    Attributes
    ----------
    by_layer : dict
        Our layer -> its node ids, in `_order`.
    spark_edges : list of (str, str, dict)
        The Spark-DSG edges (source, target, data), each from its parent (see `_oriented`).
    floor_edges : list of dict
        Floor-floor edges, kept in the graph metadata.
    room_floor, floor_building : dict
        Room id -> its floor id; floor id -> its building id.
    floors : list of dict
        Per floor, the record kept in the metadata (see the module docstring).
    """

    by_layer: dict[Layer, list[str]]
    spark_edges: list[tuple[str, str, dict]] = field(default_factory=list)
    floor_edges: list[dict] = field(default_factory=list)
    room_floor: dict[str, str] = field(default_factory=dict)
    floor_building: dict[str, str] = field(default_factory=dict)
    floors: list[dict] = field(default_factory=list)


def _hierarchy(g: Any) -> _Hierarchy:
    """Check every node, sort nodes and edges, and replace the floors by metadata and parent edges."""
    for node_id, data in g.nodes(data=True):
        _check_node(node_id, data)
    h = _Hierarchy({layer: sorted((n for n, d in g.nodes(data=True) if d["layer"] == layer), key=_order)
                    for layer in Layer})
    _split_edges(g, h)
    _parent_edges(g, h)
    h.spark_edges.sort(key=lambda e: (_order(e[0]), _order(e[1])))
    _check_single_parents(h.spark_edges)
    h.floors = [_floor_record(g, h, floor) for floor in h.by_layer[Layer.FLOORS]]
    return h


def _split_edges(g: Any, h: _Hierarchy) -> None:
    """Copy the edges without a floor; record those with one as links and metadata."""
    edges = sorted((_canonical(a, b) + (dict(d),) for a, b, d in g.edges(data=True)),
                   key=lambda e: (_order(e[0]), _order(e[1])))
    for a, b, d in edges:
        pair = {a[:1], b[:1]}
        if "F" not in pair:
            h.spark_edges.append(_oriented(a, b, d))
        elif pair == {"F"}:
            h.floor_edges.append({"source": a, "target": b, **_plain(d, f"edge {a}-{b}")})
        elif pair == {"R", "F"}:
            room, floor = (a, b) if a[:1] == "R" else (b, a)
            _link(h.room_floor, room, floor, "floor")
        elif pair == {"F", "B"}:
            floor, building = (a, b) if a[:1] == "F" else (b, a)
            _link(h.floor_building, floor, building, "building")
        else:
            raise SparkExportError(f"edge {a}-{b} ({d.get('kind')!r}) joins a floor to a node of layer "
                                   f"{g.nodes[a if b[:1] == 'F' else b]['layer']}: a floor joins only rooms, "
                                   "floors and buildings")


def _parent_edges(g: Any, h: _Hierarchy) -> None:
    """Room -> place edges from each place's room, building -> room edges through the floors."""
    rooms = set(h.by_layer[Layer.ROOMS])
    for place in h.by_layer[Layer.PLACES]:
        room = g.nodes[place].get("room")
        if room is None:
            continue
        if room not in rooms:
            raise SparkExportError(f"place {place} has room {room!r}, which is not a room node of the graph "
                                   f"(rooms: {sorted(rooms, key=_order)})")
        h.spark_edges.append((room, place, {"kind": "parent"}))
    for room in h.by_layer[Layer.ROOMS]:
        floor = h.room_floor.get(room)
        if floor is not None and floor in h.floor_building:
            # The floor has no Spark-DSG node: the building becomes the room's parent.
            h.spark_edges.append((h.floor_building[floor], room, {"kind": "parent", "floor": floor}))


def _floor_record(g: Any, h: _Hierarchy, floor: str) -> dict:
    d = g.nodes[floor]
    return _plain({
        "id": floor, "index": d.get("index"), "elevation": d.get("elevation"),
        "description": d.get("description"), "position": d["position"],
        "building": h.floor_building.get(floor),
        "rooms": [r for r in h.by_layer[Layer.ROOMS] if h.room_floor.get(r) == floor],
    }, f"floor {floor}")


def _dynamic_scene_graph(sd: Any, g: Any, h: _Hierarchy) -> Any:
    """The Spark-DSG graph: nodes layer by layer, then edges, metadata and labelspaces."""
    object_labels = [str(v) for v in g.graph.get("labels") or []]
    room_labels = sorted({str(g.nodes[r]["label"]) for r in h.by_layer[Layer.ROOMS]
                          if g.nodes[r].get("label") is not None})
    floor_by_id = {f["id"]: f for f in h.floors}
    dsg = sd.DynamicSceneGraph()
    for place in h.by_layer[Layer.PLACES]:
        _add(dsg, place, _place_attributes(sd, place, g.nodes[place]))
    for obj in h.by_layer[Layer.OBJECTS]:
        _add(dsg, obj, _object_attributes(sd, obj, g.nodes[obj], object_labels))
    for room in h.by_layer[Layer.ROOMS]:
        floor = floor_by_id.get(h.room_floor.get(room, ""))
        _add(dsg, room, _room_attributes(sd, room, g.nodes[room], floor, room_labels))
    for building in h.by_layer[Layer.BUILDING]:
        _add(dsg, building, _building_attributes(sd, building, g.nodes[building], h.floors))

    for source, target, d in h.spark_edges:
        info = sd.EdgeAttributes()
        info.metadata.set(_plain(d, f"edge {source}-{target}"))
        if not dsg.insert_edge(node_symbol(source), node_symbol(target), info):
            raise SparkExportError(f"spark_dsg refused edge {source}-{target} ({d.get('kind')!r}): an edge "
                                   "joins two distinct nodes, once")

    dsg.metadata.add(_plain({"source_schema": g.graph.get("schema", SCHEMA), "floors": h.floors,
                             "floor_edges": h.floor_edges, "room_labels": room_labels}, "graph metadata"))
    if object_labels:
        dsg.set_labelspace(sd.Labelspace(dict(enumerate(object_labels))), "OBJECTS")
    if room_labels:
        dsg.set_labelspace(sd.Labelspace(dict(enumerate(room_labels))), "ROOMS")
    return dsg


def _place_attributes(sd: Any, place: str, d: dict) -> Any:
    attrs = sd.PlaceNodeAttributes()
    _common(attrs, place, d)
    if d.get("clearance") is not None:
        attrs.distance = _number(d["clearance"], place, "clearance")
    attrs.metadata.set(_plain({"floor": d.get("floor"), "room": d.get("room")}, f"place {place}"))
    return attrs


def _object_attributes(sd: Any, obj: str, d: dict, object_labels: list[str]) -> Any:
    attrs = sd.ObjectNodeAttributes()
    _common(attrs, obj, d)
    if d.get("label") is not None:
        attrs.name = str(d["label"])
        if attrs.name in object_labels:
            attrs.semantic_label = object_labels.index(attrs.name)
    bbox = d.get("bbox") or {}
    if bbox.get("aabb") is not None:
        attrs.bounding_box = _aabb(sd, obj, bbox["aabb"])
    meta = {k: d[k] for k in ("description", "attributes", "operable") if k in d}
    obb = {k: bbox[k] for k in ("center", "extents", "yaw") if k in bbox}
    if obb:
        meta["obb"] = obb
    attrs.metadata.set(_plain(meta, f"object {obj}"))
    return attrs


def _room_attributes(sd: Any, room: str, d: dict, floor: dict | None, room_labels: list[str]) -> Any:
    """A room's attributes; `floor` is the record of its floor (None without one)."""
    attrs = sd.RoomNodeAttributes()
    _common(attrs, room, d)
    label = d.get("label")
    attrs.name = "" if label is None else str(label)
    if label is not None:
        attrs.semantic_label = room_labels.index(str(label))
    index = d.get("floor")
    if floor is not None and index is not None and floor["index"] is not None and index != floor["index"]:
        raise SparkExportError(f"room {room} has floor {index!r} but its parent {floor['id']} has index "
                               f"{floor['index']!r}: they must agree")
    attrs.metadata.set(_plain({
        "description": d.get("description"), "votes": d.get("votes", {}),
        "floor": index if index is not None else (floor or {}).get("index"),
        "floor_id": (floor or {}).get("id"), "floor_elevation": (floor or {}).get("elevation"),
        "direct_label": d.get("direct_label"), "area": d.get("area"), "polygon": d.get("polygon"),
        "stairs": d.get("stairs"), "cues": d.get("cues"), "by_cues": d.get("by_cues"),
    }, f"room {room}"))
    return attrs


def _building_attributes(sd: Any, building: str, d: dict, floors: list[dict]) -> Any:
    attrs = sd.SemanticNodeAttributes()
    _common(attrs, building, d)
    if d.get("label") is not None:
        attrs.name = str(d["label"])
    attrs.metadata.set(_plain({
        "description": d.get("description"),
        "floors": [f for f in floors if f["building"] == building],
    }, f"building {building}"))
    return attrs


def _save(dsg: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    # spark_dsg writes only to a path, and writes JSON for a ".json" one: it writes into a scratch
    # folder, and the package's one atomic writer puts the bytes in place.
    with tempfile.TemporaryDirectory(prefix=".spark.", dir=path.parent) as scratch:
        tmp = Path(scratch) / "spark.json"
        dsg.save(str(tmp), include_mesh=False)
        atomic_write(path, tmp.read_bytes())


def _parse_id(node_id: Any) -> tuple[str, int]:
    """(NodeSymbol category, index) of a place, object, room or building id."""
    if not isinstance(node_id, str) or not node_id:
        raise SparkExportError(f"node id {node_id!r} is not a non-empty string like 'P3', 'O3', 'R1' or 'B0'")
    prefix, tail = node_id[:1], node_id[1:]
    if prefix == "F":
        raise SparkExportError(f"node id {node_id!r} is a floor: Spark-DSG has no floor layer "
                               "(floors are exported as metadata); valid prefixes are P, O, R and B")
    if prefix not in SPARK_LAYERS:
        raise SparkExportError(f"node id {node_id!r} has prefix {prefix!r} of no known layer: "
                               "valid prefixes are P (places), O (objects), R (rooms) and B (building)")
    if not (tail.isascii() and tail.isdigit()) or int(tail) > _MAX_INDEX:
        raise SparkExportError(f"node id {node_id!r} has index {tail!r}: it must be a decimal integer "
                               f"from 0 to {_MAX_INDEX}")
    return SPARK_LAYERS[prefix][1], int(tail)


def _check_node(node_id: Any, data: dict) -> None:
    if not isinstance(node_id, str) or node_id[:1] not in _LAYER_OF_PREFIX:
        raise SparkExportError(f"node id {node_id!r} has a prefix of no known layer: valid prefixes are "
                               "P (places), O (objects), R (rooms), F (floors) and B (building)")
    if node_id[:1] != "F":
        _parse_id(node_id)
    layer = _LAYER_OF_PREFIX[node_id[:1]]
    if data.get("layer") != layer:
        raise SparkExportError(f"node {node_id} has layer {data.get('layer')!r}: its prefix "
                               f"{node_id[:1]!r} says layer {int(layer)}")


def _order(node_id: str) -> tuple[int, int, str]:
    """Sort key: by layer (ours), then by index, so that P2 comes before P10."""
    tail = node_id[1:]
    return (int(_LAYER_OF_PREFIX[node_id[:1]]), int(tail) if tail.isdigit() else 0, node_id)


def _canonical(a: str, b: str) -> tuple[str, str]:
    # nx.Graph reports an undirected edge in either orientation; sort it so the output is stable.
    return (a, b) if _order(a) <= _order(b) else (b, a)


def _oriented(a: str, b: str, data: dict) -> tuple[str, str, dict]:
    """(source, target, data): the parent (the higher Spark-DSG layer) first, else the lower id."""
    la, lb = (_SPARK_LAYER_ID[SPARK_LAYERS[n[:1]][0]] for n in (a, b))
    return (b, a, data) if lb > la else (a, b, data)


def _link(links: dict[str, str], child: str, parent: str, what: str) -> None:
    if links.get(child, parent) != parent:
        raise SparkExportError(f"{child} has two {what}s, {links[child]} and {parent}: it must have one")
    links[child] = parent


def _check_single_parents(edges: list[tuple[str, str, dict]]) -> None:
    # Spark-DSG's has_parent()/get_parent() give nothing for a node of two parents, so Hydra's
    # tools would treat it as an orphan: refuse instead of writing such a graph.
    parents: dict[str, str] = {}
    for source, target, _ in edges:
        if SPARK_LAYERS[source[:1]][0] == SPARK_LAYERS[target[:1]][0]:
            continue
        if target in parents:
            raise SparkExportError(f"{target} would have two Spark-DSG parents, {parents[target]} and {source}: "
                                   "a node has at most one parent in a higher layer")
        parents[target] = source


def _common(attrs: Any, node_id: str, data: dict) -> None:
    try:
        position = np.asarray(data["position"], dtype=float)
    except (TypeError, ValueError):
        position = np.zeros(0)  # not numbers: reported below
    if position.shape != (3,):
        raise SparkExportError(f"node {node_id} has position {data['position']!r}: it must be 3 numbers (m)")
    attrs.position = np.array(_plain(position, f"node {node_id} position"), dtype=float)


def _add(dsg: Any, node_id: str, attrs: Any) -> None:
    layer = SPARK_LAYERS[node_id[:1]][0]
    if not dsg.add_node(layer, node_symbol(node_id), attrs):
        raise SparkExportError(f"spark_dsg refused node {node_id} in layer {layer}: its symbol "
                               f"{node_symbol(node_id).str()} is taken (ids like 'P01' and 'P1' collide)")


def _aabb(sd: Any, node_id: str, aabb: Any) -> Any:
    try:
        lo_hi = np.asarray(aabb, dtype=float)
    except (TypeError, ValueError):
        lo_hi = np.zeros(0)  # not numbers: reported below
    if lo_hi.shape != (2, 3) or not np.all(lo_hi[1] >= lo_hi[0]):
        raise SparkExportError(f"object {node_id} has bbox.aabb {aabb!r}: it must be [[minx, miny, minz], "
                               "[maxx, maxy, maxz]] of finite numbers with max >= min")
    lo_hi = np.array(_plain(lo_hi, f"object {node_id} bbox.aabb"), dtype=float)
    return sd.BoundingBox(lo_hi[1] - lo_hi[0], (lo_hi[0] + lo_hi[1]) / 2)


def _number(value: Any, node_id: str, key: str) -> float:
    v = _plain(value, f"node {node_id} {key}")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SparkExportError(f"node {node_id} has {key} {value!r}: it must be a number")
    return float(v)


def _plain(x: Any, where: str) -> Any:
    """`x` as JSON types, floats rounded to 6 decimals as graph.json rounds them.

    The rounding makes a graph export like its graph.json read back; spark_dsg stores metadata as
    JSON text, so a value that is not JSON (a set, NaN, an object) is refused here with its place.
    """
    if x is None or isinstance(x, (bool, str)):
        return x
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        if not math.isfinite(x):
            raise SparkExportError(f"{where} holds {float(x)!r}: only finite numbers are valid")
        v = round(float(x), 6)
        return 0.0 if v == 0 else v
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            if isinstance(k, (bool, np.bool_)) or not isinstance(k, (str, int, np.integer)):
                raise SparkExportError(f"{where} has key {k!r}: valid keys are strings (or integers)")
            out[str(k)] = _plain(v, where)  # json.dumps writes an integer key as its string too
        return out
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v, where) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    raise SparkExportError(f"{where} holds {x!r} of type {type(x).__name__}: valid values are JSON types "
                           "(None, bool, number, str, list, dict)")
