"""The `SceneGraph`: a NetworkX graph with the layers of the paper, and its graph.json form.

Node ids say their layer, as in Spark-DSG: ``P12`` place (layer 1), ``O3`` object (layer 2),
``R1`` room (3), ``F0`` floor (4), ``B0`` building (5). An edge joins nodes of the same or of
adjacent layers only. graph.json is NetworkX node-link JSON with ``graph.schema`` =
"sg_pipeline.graph/1"; the mesh and the object point clouds are files beside it, referenced by
relative path.
"""

from __future__ import annotations

import json
import os
import tempfile
from enum import IntEnum
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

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
    """A graph that breaks the format: bad layer, an edge across non-adjacent layers, bad file."""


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
        fd, tmp = tempfile.mkstemp(prefix=".graph.", dir=path.parent)
        with os.fdopen(fd, "w") as f:
            json.dump(self.to_json(), f, indent=1)
            f.write("\n")
        os.replace(tmp, path)

    @classmethod
    def read(cls, path: str | os.PathLike) -> SceneGraph:
        path = Path(path)
        try:
            doc = json.loads(path.read_text())
        except FileNotFoundError:
            raise GraphError(f"no graph file at {path}") from None
        except json.JSONDecodeError as e:
            raise GraphError(f"{path} is not JSON: {e}") from None
        schema = doc.get("graph", {}).get("schema")
        if schema != SCHEMA:
            raise GraphError(f"{path}: graph.schema {schema!r} is not {SCHEMA!r}")
        g = nx.node_link_graph(doc, edges="edges")
        for n, d in g.nodes(data=True):
            d["id"] = n  # node_link_graph keeps the id as the node key only
            for key in ("layer", "kind", "position"):
                if key not in d:
                    raise GraphError(f"{path}: node {n!r} has no {key!r}")
        return cls(g)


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
