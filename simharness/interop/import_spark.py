"""Spark-DSG JSON (as Hydra writes it, and as `sg_pipeline.spark_export` writes ours) -> our graph records.

Layers are mapped by Spark-DSG's names: PLACES -> places (1), OBJECTS -> objects (2), ROOMS ->
rooms (3), BUILDINGS -> building (5); other layers (AGENTS, mesh places, partitions) are counted
as unmapped and left out. Node ids keep their index: ``p12`` -> ``P12``, ``O3`` -> ``O3``.

- Labels: a node's ``name``, or where that is empty, its ``semantic_label`` looked up in the
  graph's labelspace of its layer (metadata ``labelspaces``, keyed by layer name or ``_l<layer>p0``
  as Hydra keys them), else the label id as text; then through the label map (their label -> our
  category), when given. An object with neither is "unknown".
- Objects: position; ``bbox.aabb`` from the bounding box (its centre and dimensions).
- Places: position, ``clearance`` = ``distance``, ``room`` = the room that is its parent.
- Rooms: position, label (None when empty); ``polygon``, ``votes``, ``description``,
  ``direct_label``, ``stairs``, ``cues``, ``by_cues`` from metadata where the exporter put them (graphs of Hydra have none: they are
  scored by the clearance discs of their places). An object without a room parent gets the room
  of the place it hangs from (Hydra links objects to places).
- Floors: Spark-DSG has none. Our exporter keeps them in the graph metadata (``floors``) and
  they come back as floor nodes; for a graph without them the rooms' floor is taken from the
  places' height (``floor_heights``: one floor at the lowest place less 1 m, Hydra's places lie
  about a metre above the floor) and floors are not scored.

Edge kinds come from the edge metadata ``kind``; without one, same-layer edges are "adjacent"
and edges across layers "parent".
"""

from __future__ import annotations

import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sg_pipeline.graph import Layer, SceneGraph
from simharness.errors import UsageError

#: Spark-DSG layer name -> (our layer, our id prefix, node kind).
LAYER_MAP: dict[str, tuple[Layer, str, str]] = {
    "PLACES": (Layer.PLACES, "P", "place"),
    "OBJECTS": (Layer.OBJECTS, "O", "object"),
    "ROOMS": (Layer.ROOMS, "R", "room"),
    "BUILDINGS": (Layer.BUILDING, "B", "building"),
}
#: Hydra's places sit about this far above the floor they are on (m).
PLACE_HEIGHT = 1.0


@dataclass
class ImportReport:
    """What an import kept and left out.

    Attributes
    ----------
    layers : dict of str to int
        Nodes per our layer name ("places", "objects", "rooms", "floors", "building").
    unmapped : dict of str to int
        Nodes of source layers with no counterpart here, by source layer.
    relabelled : int
        Labels changed by the label map.
    """

    layers: dict[str, int] = field(default_factory=dict)
    unmapped: dict[str, int] = field(default_factory=dict)
    relabelled: int = 0


#: Room metadata our exporter writes that comes back onto the room node as it is.
_ROOM_FIELDS = ("polygon", "direct_label", "area", "floor", "stairs", "cues", "by_cues")


def _spark():
    try:
        import spark_dsg
    except ImportError as e:
        raise UsageError(f"reading Spark-DSG files needs the spark_dsg package ({e}): pip install spark-dsg, "
                         "or install this project with its [spark] extra") from None
    return spark_dsg


def _labelspaces(meta: dict, layer_ids: dict[str, int]) -> dict[str, dict[int, str]]:
    """Layer name -> {label: name} from the graph metadata."""
    out: dict[str, dict[int, str]] = {}
    for key, value in (meta.get("labelspaces") or {}).items():
        m = re.fullmatch(r"_l(\d+)p\d+", str(key))
        # Mapped names first: some spark_dsg releases give AGENTS the id of OBJECTS.
        names = sorted(layer_ids, key=lambda n: n not in LAYER_MAP)
        name = next((n for n in names if m and int(m.group(1)) == layer_ids[n]), str(key))
        pairs = value.items() if isinstance(value, dict) else value
        try:
            out[name] = {int(k): str(v) for k, v in pairs}
        except (TypeError, ValueError):
            raise UsageError(f"Spark-DSG metadata labelspaces[{key!r}] is not a list of [label, name] pairs") from None
    return out


def read_spark(path: str | os.PathLike, label_map: dict[str, str] | None = None) -> tuple[SceneGraph, ImportReport]:
    """Read a Spark-DSG file into a `SceneGraph`; see the module docstring for the mapping."""
    sd = _spark()
    path = Path(path)
    try:
        dsg = sd.DynamicSceneGraph.load(str(path))
    except Exception as e:  # spark_dsg raises RuntimeError or its parsers' errors on a bad file
        raise UsageError(f"{path}: not a Spark-DSG file that spark_dsg can load ({type(e).__name__}: {e})") from None
    meta = dsg.metadata.get() or {}
    keys = {str(k): (int(v.layer), int(v.partition)) for k, v in dsg.layer_names.items()}
    layer_ids = {name: key[0] for name, key in keys.items()}
    spaces = _labelspaces(meta, layer_ids)
    label_map = label_map or {}
    report = ImportReport()
    graph = SceneGraph()
    ids: dict[int, str] = {}  # Spark-DSG node key -> our id
    mapped = {keys[name] for name in LAYER_MAP if name in keys}
    for name, key in sorted(keys.items(), key=lambda kv: kv[1]):
        if name not in LAYER_MAP:
            # Some spark_dsg releases name a layer twice (AGENTS and OBJECTS are both 2): count
            # only layers that no mapped name stands for.
            if key not in mapped and dsg.has_layer(*key) and dsg.get_layer(*key).num_nodes():
                report.unmapped[name] = dsg.get_layer(*key).num_nodes()
            continue
        if not dsg.has_layer(*key):
            continue
        layer, prefix, kind = LAYER_MAP[name]
        for node in sorted(dsg.get_layer(*key).nodes, key=lambda n: sd.NodeSymbol(n.id.value).category_id):
            a = node.attributes
            nid = f"{prefix}{sd.NodeSymbol(node.id.value).category_id}"
            ids[node.id.value] = nid
            data = dict(a.metadata.get() or {})
            attrs: dict = {}
            label = str(a.name) if getattr(a, "name", "") else None
            if label is None and getattr(a, "semantic_label", a.NO_SEMANTIC_LABEL) != a.NO_SEMANTIC_LABEL:
                # Without a labelspace entry the label id itself, which the label map may name.
                label = spaces.get(name, {}).get(int(a.semantic_label), str(int(a.semantic_label)))
            if label is None and layer == Layer.OBJECTS:
                label = "unknown"  # an object with neither name nor label: scored as no class of ours
            if label is not None and label in label_map:
                report.relabelled += label_map[label] != label
                label = label_map[label]
            if layer == Layer.OBJECTS:
                bb = a.bounding_box
                dims, centre = np.asarray(bb.dimensions, float), np.asarray(bb.world_P_center, float)
                bbox = {"aabb": [(centre - dims / 2).tolist(), (centre + dims / 2).tolist()]} if bb.is_valid() else {}
                attrs = {"label": label, "bbox": {**bbox, **(data.get("obb") or {})},
                         "description": data.get("description", ""), "attributes": data.get("attributes", {}),
                         "operable": bool(data.get("operable", False))}
            elif layer == Layer.ROOMS:
                kept = {k: data[k] for k in _ROOM_FIELDS if data.get(k) is not None}
                attrs = {"label": label, "votes": data.get("votes", {}), "description": data.get("description", ""),
                         **kept}
            elif layer == Layer.PLACES:
                attrs = {"clearance": float(a.distance)}
                if data.get("floor") is not None:
                    attrs["floor"] = int(data["floor"])
            elif label is not None:
                attrs = {"label": label, "description": data.get("description", "")}
            graph.add_node(nid, layer, kind, np.asarray(a.position, float), **attrs)

    floor_of_room = _add_floors(graph, meta)
    object_place: dict[str, str] = {}
    for edge in dsg.edges:  # intra- and inter-layer
        _add_edge(graph, ids, edge, object_place)
    g = graph.g
    for obj, place in object_place.items():
        room = g.nodes[place].get("room")
        if room and not any(g.nodes[n]["layer"] == Layer.ROOMS for n in g.neighbors(obj)):
            graph.add_edge(room, obj, "parent")
    for room, floor in floor_of_room.items():
        if room in g:
            graph.add_edge(room, floor, "parent")
    if not any(g.nodes[n]["layer"] == Layer.FLOORS for n in g):
        places = [g.nodes[n]["position"][2] for n in g if g.nodes[n]["layer"] == Layer.PLACES]
        if places:
            g.graph["floor_heights"] = [round(min(places) - PLACE_HEIGHT, 6)]
    counts = Counter(Layer(d["layer"]).name.lower() for _, d in g.nodes(data=True))
    report.layers = {k: counts.get(k, 0) for k in ("places", "objects", "rooms", "floors", "building")}
    return graph, report


def _add_floors(graph: SceneGraph, meta: dict) -> dict[str, str]:
    """Floor nodes from our exporter's metadata; room id -> floor id."""
    rooms: dict[str, str] = {}
    for f in meta.get("floors") or []:
        fid = str(f["id"])
        graph.add_node(fid, Layer.FLOORS, "floor", f["position"], index=f.get("index"), elevation=f.get("elevation"),
                       description=f.get("description"))
        if f.get("building") and f["building"] in graph.g:
            graph.add_edge(f["building"], fid, "parent")
        rooms.update({str(r): fid for r in f.get("rooms") or []})
    for e in meta.get("floor_edges") or []:
        extra = {k: v for k, v in e.items() if k not in ("source", "target", "kind")}
        graph.add_edge(e["source"], e["target"], e.get("kind", "adjacent"), **extra)
    return rooms


def _add_edge(graph: SceneGraph, ids: dict[int, str], edge, object_place: dict[str, str]) -> None:
    a, b = ids.get(edge.source), ids.get(edge.target)
    if a is None or b is None:
        return  # an edge to a layer that is not mapped
    g = graph.g
    la, lb = g.nodes[a]["layer"], g.nodes[b]["layer"]
    data = dict(edge.info.metadata.get() or {})
    kind = data.pop("kind", "adjacent" if la == lb else "parent")
    if {la, lb} == {Layer.ROOMS, Layer.PLACES}:
        place, room = (a, b) if la == Layer.PLACES else (b, a)
        g.nodes[place]["room"] = room
        return  # a place's room is its attribute in our graphs
    if {la, lb} == {Layer.OBJECTS, Layer.PLACES}:
        obj, place = (a, b) if la == Layer.OBJECTS else (b, a)
        object_place[obj] = place
    if {la, lb} == {Layer.ROOMS, Layer.BUILDING}:
        return  # through the floor in our graphs (or, without floors, not linked)
    data.pop("floor", None)
    graph.add_edge(a, b, kind, **data)
