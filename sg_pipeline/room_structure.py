"""What a map says of a room beyond its objects: size, shape, doors, stairs, floor, neighbours.

Lobbies, corridors, closets and staircases have few objects that say what they are; a person
tells them by their shape and their place in the home, and so does a robot's map. `room_structures`
reads the cues of every room from a scene graph as graph.json holds it, whichever made it: the
pipeline's own graph (``contact`` on its ``adjacent`` edges, the width along which two rooms touch,
and ``stairs`` from `sg_pipeline.stairs`), or a ground-truth graph whose ``adjacent`` edges name
the ``kinds`` of their passages (``door``, ``opening``, ``stairs``). `structure_text` writes the
cues as the structure prompts show them.

Shape: the rectangle with the room's area and perimeter (`equivalent_rectangle`), so an L-shaped
corridor is as long and narrow as it is to walk, where a bounding box would call it square.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import shapely

from sg_pipeline.graph import Layer, SceneGraph

#: Metres of contact up to which two rooms are joined by a door (doors are 0.7 to 1.0 m wide; the
#: boundary through a doorway runs a little longer on a jagged map), beyond which by an opening.
OPENING_WIDTH_M = 1.4
#: Object categories named per neighbouring room in a prompt, at most.
NEIGHBOUR_OBJECTS = 6


@dataclass(frozen=True)
class RoomStructure:
    """A room's cues beyond its objects.

    Attributes
    ----------
    area : float
        Square metres of its outline.
    length : float
        Metres: the long side of the rectangle with the room's area and perimeter.
    width : float
        Metres: that rectangle's short side.
    doors : int
        Rooms on the same floor reached from it through a door.
    openings : int
        Rooms on the same floor it opens onto with no wall between (open plan).
    stairs : bool or None
        Whether a flight of stairs stands in it (or opens onto it from below); None where the map
        cannot say.
    floor : int
        Index of its floor, 0 the lowest.
    floors : int
        Floors of the home.
    neighbours : tuple of tuple of str
        Per room it is joined to by a door or an opening, the sorted names of the object
        categories in that room.
    """

    area: float
    length: float
    width: float
    doors: int
    openings: int
    stairs: bool | None
    floor: int
    floors: int
    neighbours: tuple[tuple[str, ...], ...] = ()

    @property
    def elongation(self) -> float:
        """Length over width, >= 1."""
        return self.length / self.width if self.width > 0 else 1.0


def equivalent_rectangle(polygon) -> tuple[float, float]:
    """(length, width) in metres of the rectangle with the area and perimeter of the (k, 2) polygon
    (world x, y metres); a square of the same area for a shape more compact than any rectangle."""
    poly = shapely.Polygon(np.asarray(polygon, np.float64).reshape(-1, 2))
    area, half = poly.area, poly.length / 2
    if area <= 0:
        return 0.0, 0.0
    disc = half * half - 4 * area
    if disc <= 0:
        side = math.sqrt(area)
        return side, side
    root = math.sqrt(disc)
    return (half + root) / 2, (half - root) / 2


def _passages(edge: dict, opening_width: float) -> tuple[int, int]:
    """(doors, openings) an ``adjacent`` edge stands for: by the kinds it names, else its contact."""
    kinds = edge.get("kinds")
    if kinds is not None:
        if "door" in kinds:
            return 1, 0
        return (0, 1) if "opening" in kinds else (0, 0)
    contact = edge.get("contact")
    return (0, 1) if contact is not None and contact > opening_width else (1, 0)


def room_structures(graph: SceneGraph, opening_width: float = OPENING_WIDTH_M) -> dict[str, RoomStructure]:
    """Room id -> its `RoomStructure`, for every room of `graph` (see the module docstring)."""
    g = graph.g
    rooms = graph.nodes(Layer.ROOMS)
    floors = max(len(graph.nodes(Layer.FLOORS)), 1 + max((int(r.get("floor") or 0) for r in rooms), default=0))
    objects: dict[str, list[str]] = {r["id"]: [] for r in rooms}
    for o in graph.nodes(Layer.OBJECTS):
        for n in g.neighbors(o["id"]):
            if n in objects and g.edges[o["id"], n].get("kind") == "parent":
                objects[n].append(o.get("label") or "object")
    out = {}
    for r in rooms:
        doors = openings = 0
        neighbours = []
        for n in sorted(g.neighbors(r["id"])):
            e = g.edges[r["id"], n]
            if n not in objects or e.get("kind") != "adjacent":
                continue
            d, o = _passages(e, opening_width)
            doors, openings = doors + d, openings + o
            if d or o:
                neighbours.append(tuple(sorted(set(objects[n]))))
        poly = r.get("polygon") or []
        length, width = equivalent_rectangle(poly) if len(poly) >= 3 else (0.0, 0.0)
        area = float(shapely.Polygon(poly).area) if len(poly) >= 3 else float(r.get("area") or 0.0)
        stairs = r.get("stairs")
        out[r["id"]] = RoomStructure(round(area, 6), round(length, 6), round(width, 6), doors, openings,
                                     None if stairs is None else bool(stairs), int(r.get("floor") or 0), floors,
                                     tuple(sorted(neighbours)))
    return out


def _floor_name(floor: int, floors: int) -> str:
    if floors <= 1:
        return "the only floor of the home"
    return ("the ground floor" if floor == 0 else f"floor {floor} above the ground floor") + f", of {floors} floors"


def _neighbour(objects: tuple[str, ...]) -> str:
    if not objects:
        return "a room with no objects seen"
    shown = list(objects[:NEIGHBOUR_OBJECTS])
    more = len(objects) - len(shown)
    return "a room with " + ", ".join(shown) + (f" and {more} more" if more else "")


def structure_text(s: RoomStructure) -> str:
    """The structure cues as the structure prompts list them, one line each."""
    stairs = {True: "yes", False: "none seen", None: "unknown"}[s.stairs]
    counts = Counter(s.neighbours)
    nbrs = "; ".join(_neighbour(objs) + (f" ({n} such rooms)" if n > 1 else "") for objs, n in sorted(counts.items()))
    return "\n".join([
        f"Floor area: {s.area:.1f} square metres.",
        f"Shape: about {s.length:.1f} m long and {s.width:.1f} m wide (elongation {s.elongation:.1f}).",
        f"Doors to other rooms: {s.doors}; open-plan openings to other rooms: {s.openings}.",
        f"Stairs in the room: {stairs}.",
        f"Floor: {_floor_name(s.floor, s.floors)}.",
        f"Next to: {nbrs or 'no other room'}.",
    ])
