"""A ground-truth scene graph: graph.json built from scene.json instead of from sensor data.

The graph a perfect pipeline would write: every object of scene.json as a layer-2 node (its
category as label, its box, a description and attributes in the form the pipeline's LLM gives
them), every room (label, all labels, description, polygon), every floor and the building, with
``parent`` edges up the hierarchy, ``on`` / ``in`` edges between objects (``subject`` names the
object that is on or in the other, since graph.json's edges are undirected) and ``adjacent`` edges
between rooms joined by a door, an opening or a flight of stairs (``via`` names it, ``kinds`` says
which: ``door``, ``opening``, ``stairs``). A room a flight of stairs starts or ends in has
``stairs`` True, so `sg_pipeline.room_structure` reads the same cues from it as from a built graph. Node ids are
the scene's own (``O17``, ``R3``, ``F0``, ``B0``), so an answer on this graph is a ground-truth id.

It reads ground truth, so it lives in the harness; it takes scene.json as the document
`scenes.io.read_scene_doc` reads and checks, and ignores fields it does not know, so it follows the
generator as it grows.
"""

from __future__ import annotations

import numpy as np

from sg_pipeline.graph import Layer, SceneGraph

#: Door kinds whose two rooms a person can walk between (an entrance leads outside).
WALKABLE_DOORS = ("door", "opening")


def human(label: str) -> str:
    """``"living_room"`` -> ``"living room"``."""
    return label.replace("_", " ")


def object_description(o: dict, names: dict[str, str]) -> str:
    """The sentence an object summary gives: colour, class, where it stands, state, what it is for."""
    words = " ".join(w for w in (o.get("color"), o.get("material")) if w)
    text = f"A {words + ' ' if words else ''}{o['category']}"
    if o.get("relation") and o.get("support") in names:
        text += f" {o['relation']} the {names[o['support']]}"
    if o.get("state"):
        text += f", {o['state']}"
    affs = list(o.get("affordances") or [])
    if affs:
        text += ". It can be used to " + ", ".join(affs[:-1]) + (" or " if len(affs) > 1 else "") + affs[-1]
    return text + "."


def room_adjacency(doc: dict) -> dict[str, set[str]]:
    """Room id -> rooms reachable in one move: through a door or opening, or up or down a flight."""
    adj: dict[str, set[str]] = {r["id"]: set() for r in doc.get("rooms", [])}
    pairs = [d["rooms"] for d in doc.get("doors", []) if d.get("kind", "door") in WALKABLE_DOORS]
    pairs += [s["rooms"] for s in doc.get("stairs", [])]
    for a, b in pairs:
        if a in adj and b in adj:
            adj[a].add(b)
            adj[b].add(a)
    return adj


def gt_graph(doc: dict) -> SceneGraph:
    """The scene graph of a scene.json document (see the module docstring)."""
    g = SceneGraph()
    g.g.graph.update(source="ground truth", seed=doc.get("seed"))
    floors = {f["id"]: f for f in doc["floors"]}
    names = {o["id"]: o["category"] for o in doc["objects"]}
    b = doc.get("building") or {"id": "B0", "label": "building"}
    centre = np.zeros(3)
    rooms_xy = {r["id"]: np.asarray(r["polygon"], float).mean(axis=0) for r in doc["rooms"]}
    if rooms_xy:
        centre[:2] = np.mean(list(rooms_xy.values()), axis=0)
    g.add_node(b["id"], Layer.BUILDING, "building", centre, label=b.get("label", "building"), description=None)
    for f in doc["floors"]:
        xy = [rooms_xy[r["id"]] for r in doc["rooms"] if r["floor"] == f["id"]] or [centre[:2]]
        g.add_node(f["id"], Layer.FLOORS, "floor", [*np.mean(xy, axis=0), f["elevation"]], index=f["index"],
                   elevation=f["elevation"], label=f"floor {f['index']}", description=None)
        g.add_edge(f["id"], b["id"], "parent")
    with_stairs = {room for s in doc.get("stairs", []) for room in s["rooms"]}
    for r in doc["rooms"]:
        f = floors[r["floor"]]
        g.add_node(r["id"], Layer.ROOMS, "room", [*rooms_xy[r["id"]], f["elevation"]], floor=f["index"],
                   polygon=r["polygon"], label=r["label"], labels=list(r.get("labels") or [r["label"]]),
                   description=r.get("description"), votes={}, stairs=r["id"] in with_stairs)
        g.add_edge(r["id"], r["floor"], "parent")
    for a, nbrs in room_adjacency(doc).items():
        for c in sorted(nbrs):
            if a < c:
                doors = [d for d in doc.get("doors", []) if set(d["rooms"]) == {a, c}]
                flights = [s for s in doc.get("stairs", []) if set(s["rooms"]) == {a, c}]
                g.add_edge(a, c, "adjacent", via=[d["id"] for d in doors + flights],
                           kinds=sorted({d.get("kind", "door") for d in doors} | ({"stairs"} if flights else set())))
    for o in doc["objects"]:
        aabb = np.asarray(o["aabb"], float)
        state = o.get("state")
        preds = [f"the {o['category']} is {o['relation']} the {names[o['support']]}"] \
            if o.get("relation") and o.get("support") in names else []
        g.add_node(o["id"], Layer.OBJECTS, "object", aabb.mean(axis=0), label=o["category"],
                   bbox={"aabb": aabb.tolist(), "center": aabb.mean(axis=0).tolist(),
                         "extents": list(o.get("extents") or (aabb[1] - aabb[0]).tolist())},
                   description=object_description(o, names),
                   attributes={"state": state, "predicates": preds, "affordances": list(o.get("affordances") or []),
                               "attributes": [w for w in (o.get("color"), o.get("material")) if w]},
                   operable=bool(o.get("operable")))
        g.add_edge(o["id"], o["room"], "parent")
    for o in doc["objects"]:
        if o.get("relation") and o.get("support") in names:
            g.add_edge(o["id"], o["support"], o["relation"], subject=o["id"])
    return g
