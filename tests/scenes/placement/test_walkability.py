"""An independent walkability check on each floor's occupancy grid, built from scene.json records.

Obstacles: wall boxes, stair flights and stairwells, and every floor-standing object's oriented
footprint, all grown by the radius of a small robot. Every door and open-plan opening must be
reachable from every other of its floor (and so every room from every room, the staircases joining
the floors); the entrance from its inside.
"""

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import Point, Polygon, box

RADIUS = 0.15  # a small robot; placement keeps room for 0.2 m, the grid's own error is 0.05 m
CELL = 0.05


def _footprint(o) -> Polygon:
    w, d = o.extents[0] / 2, o.extents[1] / 2
    local = np.array([[-w, -d], [w, -d], [w, d], [-w, d]])
    return Polygon(local @ o.T_world_object[:2, :2].T + o.T_world_object[:2, 3])


def free_grid(scene, floor):
    w, d = scene.plan["footprint"]
    xs, ys = np.arange(0, w, CELL) + CELL / 2, np.arange(0, d, CELL) + CELL / 2
    gx, gy = np.meshgrid(xs, ys)
    free = np.ones(gx.shape, bool)
    obstacles = [box(*wall.aabb[0][:2], *wall.aabb[1][:2]) for wall in scene.walls
                 if wall.floor == floor.id and wall.aabb[0][2] <= floor.elevation + 1e-6]
    rooms = {r.id for r in scene.rooms if r.floor == floor.id}
    obstacles += [_footprint(o) for o in scene.objects if o.room in rooms and o.support == "floor"]
    for s in scene.stairs:
        if s.rooms[0] in rooms:
            obstacles.append(box(*s.aabb[0][:2], *s.aabb[1][:2]))
        if s.rooms[1] in rooms:
            obstacles.append(box(*s.opening[0], *s.opening[1]))
    for ob in obstacles:
        free &= ~shapely.contains_xy(ob.buffer(RADIUS), gx, gy)
    return free, gx, gy


def door_points(door, offset=0.45):
    x, y = door.center[:2]
    return [(x, y + s * offset) if door.axis == "x" else (x + s * offset, y) for s in (-1.0, 1.0)]


def unreachable_doors(scene):
    bad = []
    for floor in scene.floors:
        free, gx, gy = free_grid(scene, floor)
        labels, _ = ndimage.label(free)
        comps = {}
        for door in (d for d in scene.doors if d.floor == floor.id):
            points = door_points(door)
            if door.kind == "entrance":  # only its inside: the closed front door leads out of the grid
                inside = Polygon(scene.room(door.rooms[0]).polygon).buffer(0.1)
                points = [p for p in points if inside.contains(Point(p))]
                assert len(points) == 1, (scene.seed, door.id)
            for px, py in points:
                i, j = int(py / CELL), int(px / CELL)
                comps.setdefault(labels[i, j], []).append(door.id)
        if len(comps) > 1 or 0 in comps:
            bad.append((floor.id, {int(k): v for k, v in comps.items()}))
    return bad


def test_every_door_reachable_from_every_other(scenes_1_50):
    problems = [(s.seed, p) for s in scenes_1_50 for p in unreachable_doors(s)]
    assert problems == []


def test_the_check_fails_when_a_doorway_is_walled_off(two_floor):
    import dataclasses

    door = two_floor.doors[0]
    blocker = dataclasses.replace(two_floor.objects[0], room=door.rooms[0], support="floor",
                                  extents=np.array([2.0, 2.0, 1.0]))
    T = np.eye(4)
    T[:2, 3] = door_points(door)[0]
    blocker = dataclasses.replace(blocker, T_world_object=T)
    broken = dataclasses.replace(two_floor, objects=two_floor.objects + (blocker,))
    assert unreachable_doors(two_floor) == []
    assert unreachable_doors(broken) != []
