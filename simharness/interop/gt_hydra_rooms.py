"""Ground-truth rooms for Hydra's room evaluation: the room bounding-box YAML.

Hydra's evaluator (``hydra_eval``'s `loadBoundingBoxesFromYaml`) reads an optional ``angle``
(degrees about z, applied to every box) and ``rooms``: a list whose position is the room index,
each entry a list of boxes ``{pos: [x, y, z], scale: [sx, sy, sz]}`` (centre and full size,
metres, world frame). Our rooms are rectilinear polygons in a z-up world, so ``angle`` is 0 and
each room is the boxes of `room_boxes.rectangles`, from its floor's elevation up by the floor's
height. ``room_ids`` and ``room_labels`` (ignored by Hydra) say which of our rooms each index is.
"""

from __future__ import annotations

from scenes.model import Scene
from simharness.interop.room_boxes import rectangles


def hydra_rooms_yaml(scene: Scene) -> bytes:
    """The YAML text, rooms in scene.json order."""
    floors = {f.id: f for f in scene.floors}
    lines = ["# Ground-truth room boxes for Hydra's room evaluation, from simharness scene.json",
             f"# (seed {scene.seed}); rooms[i] is room_ids[i]. Boxes: centre pos and full scale, metres.",
             "angle: 0.0", "rooms:"]
    for room in scene.rooms:
        f = floors[room.floor]
        lines.append(f"  # {room.id} ({room.label})")
        boxes = rectangles(room.polygon, f"room {room.id}'s polygon")
        for x0, y0, x1, y1 in boxes:
            lines.append(f"  {'- ' if (x0, y0, x1, y1) == boxes[0] else '  '}- "
                         f"{{pos: [{(x0 + x1) / 2:.6f}, {(y0 + y1) / 2:.6f}, {f.elevation + f.height / 2:.6f}], "
                         f"scale: [{x1 - x0:.6f}, {y1 - y0:.6f}, {f.height:.6f}]}}")
    lines.append("room_ids: [" + ", ".join(repr(r.id) for r in scene.rooms) + "]")
    lines.append("room_labels: [" + ", ".join(repr(r.label) for r in scene.rooms) + "]")
    return "".join(line + "\n" for line in lines).encode()
