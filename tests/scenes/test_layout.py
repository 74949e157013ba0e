"""Layouts like real homes: footprints and rooms that are not rectangles, open plan,
loops, en-suites, an entrance, windows, proportions; and containment on L-shaped rooms."""

import dataclasses
from collections import Counter

import networkx as nx
import numpy as np
import pytest
from shapely.geometry import LinearRing, LineString, Polygon, box

from scenes import ApartmentSpec, generate
from scenes.collision import containment
from scenes.floorplan import DOOR_HEIGHT
from scenes.model import Wall

T = 0.12  # the default wall thickness


def _non_rectangular(points) -> bool:
    p = Polygon(points)
    return abs(p.area - p.envelope.area) > 0.01 * p.envelope.area


def _span(x, y, axis, half, offset=0.0) -> LineString:
    """An opening's span along its wall line (shifted across it by `offset`)."""
    if axis == "x":
        return LineString([(x - half, y + offset), (x + half, y + offset)])
    return LineString([(x + offset, y - half), (x + offset, y + half)])


def _floor_graph(scene, floor) -> nx.Graph:
    g = nx.Graph()
    g.add_nodes_from(r.id for r in scene.rooms if r.floor == floor.id)
    g.add_edges_from(d.rooms for d in scene.doors if d.floor == floor.id and d.kind != "entrance")
    return g


def _outline(scene, floor) -> LinearRing:
    return LinearRing(scene.plan["outlines"][floor.index])


def test_footprints_and_rooms_are_not_all_rectangles(scenes_1_50):
    outlines = [o for s in scenes_1_50 for o in s.plan["outlines"]]
    rooms = [r for s in scenes_1_50 for r in s.rooms]
    bent_floors = sum(map(_non_rectangular, outlines))
    bent_rooms = [r for r in rooms if _non_rectangular(r.polygon)]
    assert bent_floors >= 0.4 * len(outlines), (bent_floors, len(outlines))
    assert len(bent_rooms) >= 0.15 * len(rooms), (len(bent_rooms), len(rooms))
    kinds = Counter(r.label for r in bent_rooms)
    # Corridors with a leg (L or T) and hosts around a carved closet or en-suite both occur, and so
    # do straight corridors.
    assert kinds["corridor"] > 0 and kinds["bedroom"] + kinds["childs_room"] + kinds["kitchen"] > 0
    assert any(r.label == "corridor" and not _non_rectangular(r.polygon) for r in rooms)
    # Outlines of several shapes: L (6 corners), T and U (8), stepped (more).
    assert {len(o) for o in outlines} >= {4, 6, 8}


def test_room_proportions_are_not_strips(scenes_1_50):
    aspects = []
    for r in (r for s in scenes_1_50 for r in s.rooms):
        x0, y0, x1, y1 = r.bounds
        aspects.append(max(x1 - x0, y1 - y0) / min(x1 - x0, y1 - y0))
    assert np.median(aspects) <= 1.6
    baths = [r for s in scenes_1_50 for r in s.rooms if r.label == "bathroom"]
    bath_aspects = [max(r.bounds[2] - r.bounds[0], r.bounds[3] - r.bounds[1])
                    / min(r.bounds[2] - r.bounds[0], r.bounds[3] - r.bounds[1]) for r in baths]
    assert np.median(bath_aspects) <= 1.8


def _walls_in_openings(scene) -> list[tuple[str, tuple]]:
    """(opening id, wall box) for every wall box that reaches into the gap of an open-plan opening."""
    out = []
    floors = {f.id: f for f in scene.floors}
    for d in (d for d in scene.doors if d.kind == "opening"):
        f = floors[d.floor]
        x, y, _ = d.center
        half = d.width / 2 - 1e-3
        lo = np.array([x - half, y - T / 2, f.elevation + 1e-3] if d.axis == "x" else
                      [x - T / 2, y - half, f.elevation + 1e-3])
        hi = np.array([x + half, y + T / 2, f.elevation + f.height - 1e-3] if d.axis == "x" else
                      [x + T / 2, y + half, f.elevation + f.height - 1e-3])
        out += [(d.id, w.aabb) for w in scene.walls if w.floor == d.floor
                and np.all(np.asarray(w.aabb[0]) < hi) and np.all(lo < np.asarray(w.aabb[1]))]
    return out


def test_the_wall_check_finds_a_wall_left_in_an_opening(scenes_1_50):
    scene = next(s for s in scenes_1_50 if any(d.kind == "opening" for d in s.doors))
    d = next(d for d in scene.doors if d.kind == "opening")
    f = next(f for f in scene.floors if f.id == d.floor)
    x, y, _ = d.center
    stub = ((x - 0.1, y - T / 2, f.elevation), (x + 0.1, y + T / 2, f.elevation + 0.5)) if d.axis == "x" else \
        ((x - T / 2, y - 0.1, f.elevation), (x + T / 2, y + 0.1, f.elevation + 0.5))
    broken = dataclasses.replace(scene, walls=scene.walls + (Wall(f.id, stub),))
    assert _walls_in_openings(scene) == []
    assert _walls_in_openings(broken) == [(d.id, stub)]


def test_open_plan_openings_leave_no_wall_between_their_rooms(scenes_1_50):
    wall_free = wide = 0
    dwellings = open_plan = 0
    for scene in scenes_1_50:
        floors = {f.id: f for f in scene.floors}
        assert _walls_in_openings(scene) == [], scene.seed
        for d in (d for d in scene.doors if d.kind == "opening"):
            f = floors[d.floor]
            assert d.height == pytest.approx(f.height)
            a, b = (Polygon(scene.room(i).polygon) for i in d.rooms)
            shared = a.intersection(b)
            if shared.length > 0:  # no wall at all: the two interiors meet along the whole gap
                assert shared.length == pytest.approx(d.width, abs=1e-5)
                assert a.intersection(b).area == pytest.approx(0.0, abs=1e-9)
                wall_free += 1
            else:
                wide += 1
        labels = {r.label for r in scene.rooms}
        if {"kitchen", "living_room"} <= labels:
            dwellings += 1
            joined = {"kitchen", "dining_room", "living_room"}
            open_plan += any(d.kind == "opening" and any(scene.room(i).label in joined for i in d.rooms)
                             and all(scene.room(i).label in joined | {"lobby", "corridor"} for i in d.rooms)
                             for d in scene.doors)
    assert wall_free > 10 and wide > 5
    assert open_plan >= 0.3 * dwellings


def test_every_ground_floor_has_a_closed_entrance_in_an_exterior_wall(scenes_1_50):
    for scene in scenes_1_50:
        ground = next(f for f in scene.floors if f.index == 0)
        entrances = [d for d in scene.doors if d.kind == "entrance"]
        assert [(d.floor, d.rooms[1]) for d in entrances] == [(ground.id, "outside")], scene.seed
        d = entrances[0]
        x, y, _ = d.center
        assert _outline(scene, ground).buffer(1e-4).covers(_span(x, y, d.axis, d.width / 2)), scene.seed
        inside = Polygon(scene.room(d.rooms[0]).polygon).buffer(1e-6)
        assert inside.covers(_span(x, y, d.axis, d.width / 2, T / 2)) or \
            inside.covers(_span(x, y, d.axis, d.width / 2, -T / 2))
        # The leaf is closed: a box of the door mesh fills the opening.
        parts = scene.structure_meshes[f"{ground.id}/door"].split(only_watertight=False)
        along = 0 if d.axis == "x" else 1
        assert any(np.isclose(p.bounds[0][along], (x, y)[along] - d.width / 2, atol=1e-6)
                   and np.isclose(p.bounds[1][along], (x, y)[along] + d.width / 2, atol=1e-6)
                   and p.bounds[0][1 - along] <= (y, x)[along] <= p.bounds[1][1 - along] for p in parts)
    assert {d.rooms[0] for s in scenes_1_50 for d in s.doors if d.kind == "entrance"}  # recorded rooms
    kinds = Counter(s.room(d.rooms[0]).label for s in scenes_1_50 for d in s.doors if d.kind == "entrance")
    assert len(kinds) >= 2  # a hall, a corridor or the living room


def test_windows_sit_in_exterior_walls_split_around_them(scenes_1_50):
    exterior = windowed = 0
    for scene in scenes_1_50:
        floors = {f.id: f for f in scene.floors}
        for w in scene.windows:
            f = floors[w.floor]
            x, y, _ = w.center
            assert _outline(scene, f).buffer(1e-4).covers(_span(x, y, w.axis, w.width / 2)), (scene.seed, w.id)
            room = Polygon(scene.room(w.room).polygon).buffer(1e-6)
            assert any(room.covers(_span(x, y, w.axis, w.width / 2, s * T / 2)) for s in (-1, 1))
            bottom, top = f.elevation + w.sill, f.elevation + w.sill + w.height
            assert w.center[2] == pytest.approx((bottom + top) / 2)
            # A sill wall below the opening, a lintel above it, nothing across it.
            assert _wall_spans(scene, w) == [(round(f.elevation, 6), round(bottom, 6)),
                                             (round(top, 6), round(f.elevation + f.height, 6))], (scene.seed, w.id)
        for f in scene.floors:
            ring = _outline(scene, f).buffer(T / 2 + 1e-4)
            for r in (r for r in scene.rooms if r.floor == f.id):
                if ring.intersection(Polygon(r.polygon).exterior).length > 0.3:
                    exterior += 1
                    windowed += any(w.room == r.id for w in scene.windows)
        assert all(scene.structure_category(k) == "window" for k in scene.structure_meshes if "/window" in k)
    assert windowed >= 0.8 * exterior, (windowed, exterior)


def _wall_spans(scene, w) -> list[tuple[float, float]]:
    """(bottom, top) of the wall boxes on a window's wall line that span its whole width."""
    x, y, _ = w.center
    along = 0 if w.axis == "x" else 1
    c = (x, y)[along]
    line = [wall for wall in scene.walls if wall.floor == w.floor
            and wall.aabb[0][1 - along] < (y, x)[along] < wall.aabb[1][1 - along]
            and wall.aabb[0][along] <= c - w.width / 2 and c + w.width / 2 <= wall.aabb[1][along]]
    return sorted((round(lo[2], 6), round(hi[2], 6)) for lo, hi in (wall.aabb for wall in line))


def test_window_checks_fail_on_a_missing_sill_wall_and_a_window_in_an_inner_wall(two_floor):
    w = two_floor.windows[0]
    spans = _wall_spans(two_floor, w)
    sill = next(wall for wall in two_floor.walls if (round(wall.aabb[0][2], 6), round(wall.aabb[1][2], 6)) == spans[0]
                and wall.floor == w.floor and _wall_spans(dataclasses.replace(
                    two_floor, walls=tuple(x for x in two_floor.walls if x is not wall)), w) != spans)
    broken = dataclasses.replace(two_floor, walls=tuple(x for x in two_floor.walls if x is not sill))
    assert len(spans) == 2 and len(_wall_spans(broken, w)) == 1
    inner = next(d for d in two_floor.doors if d.kind == "door")
    fake = dataclasses.replace(two_floor.windows[0], center=(inner.center[0], inner.center[1], 1.5), axis=inner.axis,
                               floor=inner.floor)
    f = next(f for f in two_floor.floors if f.id == inner.floor)
    x, y, _ = fake.center
    assert not _outline(two_floor, f).buffer(1e-4).covers(_span(x, y, fake.axis, fake.width / 2))


def test_staircases_stack_and_stand_where_the_plan_puts_them(scenes_1_50):
    sides = set()
    for scene in (s for s in scenes_1_50 if len(s.floors) > 1):
        stairs = sorted((r for r in scene.rooms if r.label == "staircase"), key=lambda r: r.floor)
        assert len({r.polygon for r in stairs}) == 1
        for s in scene.stairs:
            (x0, y0), (x1, y1) = s.opening
            lo, hi = s.aabb
            assert lo[0] - 1e-6 <= x0 < x1 <= hi[0] + 1e-6 and lo[1] - 1e-6 <= y0 < y1 <= hi[1] + 1e-6
        width = scene.plan["footprint"][0]
        x_lo, _, x_hi, _ = stairs[0].bounds
        sides.add("west" if x_lo < 0.1 else "east" if x_hi > width - 0.1 else "inside")
    assert {"west", "east"} <= sides


def test_en_suites_walk_in_closets_loops_and_rooms_with_several_doors(scenes_1_50):
    baths = en_suite = only_bedroom = closets_off_bedrooms = 0
    floors = loops = stars = eligible = 0
    doors_per_room = Counter()
    for scene in scenes_1_50:
        label = {r.id: r.label for r in scene.rooms}
        label["outside"] = "outside"
        for r in scene.rooms:
            mine = [d for d in scene.doors if r.id in d.rooms]
            doors_per_room[min(len(mine), 3)] += 1
            others = {label[i] for d in mine for i in d.rooms if i != r.id}
            if r.label == "bathroom":
                baths += 1
                en_suite += bool(others & {"bedroom", "childs_room"})
                only_bedroom += others <= {"bedroom", "childs_room"} and bool(others)
            if r.label == "closet" and others <= {"bedroom", "childs_room"} and others:
                closets_off_bedrooms += 1
        for f in scene.floors:
            g = _floor_graph(scene, f)
            floors += 1
            loops += not nx.is_forest(g)
            if g.number_of_nodes() >= 3:
                eligible += 1
                stars += nx.is_tree(g) and max(dict(g.degree).values()) == g.number_of_nodes() - 1
    assert en_suite >= 0.25 * baths and only_bedroom > 0
    assert closets_off_bedrooms > 0
    assert loops >= 0.3 * floors and stars <= 0.3 * eligible
    assert doors_per_room[2] + doors_per_room[3] >= 0.2 * sum(doors_per_room.values())


def test_containment_uses_the_room_polygon_not_its_bounding_box(scenes_1_50):
    """An object moved into the notch of an L-shaped room (inside its bounding box) is found."""
    for scene in scenes_1_50:
        for r in (r for r in scene.rooms if _non_rectangular(r.polygon)):
            poly = Polygon(r.polygon)
            notch = box(*poly.bounds).difference(poly)
            for o in (o for o in scene.objects if o.room == r.id and o.support == "floor"):
                half = o.extents[:2].max() / 2 + 0.02
                spot = notch.buffer(-half)
                if spot.is_empty:
                    continue
                p = spot.representative_point()
                T_new = o.T_world_object.copy()
                T_new[:2, 3] = (p.x, p.y)
                v = scene.object_meshes[o.id].vertices @ T_new[:3, :3].T + T_new[:3, 3]
                moved = dataclasses.replace(o, T_world_object=T_new, aabb=np.array([v.min(axis=0), v.max(axis=0)]))
                broken = dataclasses.replace(scene, objects=tuple(moved if q.id == o.id else q for q in scene.objects))
                x0, y0, x1, y1 = r.bounds
                assert x0 <= moved.aabb[0][0] and moved.aabb[1][0] <= x1  # its bounding box test would pass
                assert y0 <= moved.aabb[0][1] and moved.aabb[1][1] <= y1
                assert not [p for p in containment(scene) if p.a == o.id]
                assert [p.kind for p in containment(broken) if p.a == o.id] == ["outside_room"]
                return
    pytest.fail("no L-shaped room with a floor object that fits its notch in seeds 1-50")


def test_door_heights_and_kinds(two_floor):
    kinds = Counter(d.kind for d in two_floor.doors)
    assert set(kinds) <= {"door", "opening", "entrance"} and kinds["entrance"] == 1
    for d in two_floor.doors:
        if d.kind != "opening":
            assert d.height == DOOR_HEIGHT


def test_a_one_floor_flat_of_three_rooms_steps_its_footprint():
    scenes = [generate(ApartmentSpec(seed=s, floors=1, rooms=3)) for s in range(1, 6)]
    assert any(_non_rectangular(s.plan["outlines"][0]) for s in scenes)
