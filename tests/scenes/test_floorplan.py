import itertools

import networkx as nx
import numpy as np
import pytest

from scenes import ApartmentSpec
from scenes.floorplan import layout
from scenes.program import sample_program
from scenes.room_types import room_type


def _layout(seed, **kw):
    spec = ApartmentSpec(seed=seed, **kw)
    rng = np.random.default_rng([seed, 1])
    return spec, layout(spec, sample_program(spec, rng), rng)


@pytest.mark.parametrize("seed", range(1, 51))
def test_cells_tile_the_footprint_without_overlap(seed):
    spec, plan = _layout(seed)
    for fl in plan.floors:
        cells = [r.cell for r in fl.rooms]
        assert sum(c.area for c in cells) == pytest.approx(plan.width * plan.depth, rel=1e-9)
        for a, b in itertools.combinations(cells, 2):
            overlap_x = min(a.x1, b.x1) - max(a.x0, b.x0)
            overlap_y = min(a.y1, b.y1) - max(a.y0, b.y0)
            assert overlap_x <= 1e-9 or overlap_y <= 1e-9, (a, b)
        for c in cells:
            assert c.x0 >= -1e-9 and c.y0 >= -1e-9 and c.x1 <= plan.width + 1e-9 and c.y1 <= plan.depth + 1e-9


def test_no_room_below_its_minimum_size(scenes_1_50):
    small = []
    for scene in scenes_1_50:
        for r in scene.rooms:
            t = room_type(r.label)
            x0, y0, x1, y1 = r.bounds
            if r.area < t.min_area - 1e-6 or min(x1 - x0, y1 - y0) < t.min_side - 1e-6:
                small.append((scene.seed, r.id, r.label, round(r.area, 2), round(min(x1 - x0, y1 - y0), 2)))
    assert small == []


def test_every_room_reachable_through_doors_and_stairs(scenes_1_50):
    for scene in scenes_1_50:
        g = nx.Graph()
        g.add_nodes_from(r.id for r in scene.rooms)
        g.add_edges_from(d.rooms for d in scene.doors)
        g.add_edges_from(s.rooms for s in scene.stairs)
        assert nx.is_connected(g), scene.seed
        # Doors join rooms of one floor; stairs join staircases of adjacent floors.
        floor = {r.id: r.floor for r in scene.rooms}
        assert all(floor[a] == floor[b] for a, b in (d.rooms for d in scene.doors))
        for s in scene.stairs:
            lo, hi = (scene.room(i) for i in s.rooms)
            assert (lo.label, hi.label) == ("staircase", "staircase")
            assert int(hi.floor[1:]) == int(lo.floor[1:]) + 1


def test_doors_sit_in_walls_shared_by_their_rooms(scenes_1_50):
    t = 0.12
    for scene in scenes_1_50:
        for d in scene.doors:
            a, b = (scene.room(i).bounds for i in d.rooms)
            x, y = d.center[:2]
            if d.axis == "x":  # wall along x at y: one room below, one above, both spanning the opening
                assert {round(a[3] + t / 2, 6), round(a[1] - t / 2, 6)} & {round(y, 6)}
                for r in (a, b):
                    assert r[0] <= x - d.width / 2 and x + d.width / 2 <= r[2]
            else:
                for r in (a, b):
                    assert r[1] <= y - d.width / 2 and y + d.width / 2 <= r[3]


def test_multi_floor_buildings_stack_their_staircases(scenes_1_50):
    multi = [s for s in scenes_1_50 if len(s.floors) > 1]
    assert multi, "seeds 1..50 hold no multi-floor building"
    for scene in multi:
        stairs = [r for r in scene.rooms if r.label == "staircase"]
        assert len(stairs) == len(scene.floors)
        assert len({r.polygon for r in stairs}) == 1  # the same rectangle on every floor
        assert len(scene.stairs) == len(scene.floors) - 1
        elev = sorted(f.elevation for f in scene.floors)
        assert np.allclose(np.diff(elev), 2.9)


def test_corridor_when_the_program_needs_one():
    _, big = _layout(5, floors=1, rooms=8)
    _, small = _layout(5, floors=1, rooms=3)
    assert [r.type for r in big.floors[0].rooms].count("corridor") == 1
    assert "corridor" not in [r.type for r in small.floors[0].rooms]
    corridor = next(r for r in big.floors[0].rooms if r.type == "corridor")
    # Every room opens onto the corridor or onto the room it was carved from.
    doors = big.floors[0].doors
    ci = big.floors[0].rooms.index(corridor)
    for i, r in enumerate(big.floors[0].rooms):
        if i != ci:
            other = ci if r.host is None else r.host
            assert any({d.a, d.b} == {i, other} for d in doors)


def test_program_is_built_as_given():
    spec, plan = _layout(2, program=("kitchen", "living_room", "bedroom", "bathroom", "closet", "garage"))
    types = sorted(r.type for r in plan.floors[0].rooms)
    assert types == sorted(["kitchen", "living_room", "bedroom", "bathroom", "closet", "garage", "corridor"])
