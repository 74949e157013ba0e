import itertools

import networkx as nx
import numpy as np
import pytest
from shapely.geometry import LinearRing, LineString, Polygon, box

from scenes import ApartmentSpec
from scenes.floorplan import door_interval, layout, outline
from scenes.floorplan.doors import _OFF_NEIGHBOUR
from scenes.program import sample_program
from scenes.room_types import room_type

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together


def _layout(seed, **kw):
    spec = ApartmentSpec(seed=seed, **kw)
    rng = np.random.default_rng([seed, 1])
    return spec, layout(spec, sample_program(spec, rng), rng)


@pytest.mark.parametrize("seed", range(1, 51))
def test_cells_tile_the_outline_without_overlap(seed):
    spec, plan = _layout(seed)
    outlines = [Polygon(outline(fl)) for fl in plan.floors]
    # A floor above lies within the floor below (a smaller one leaves a roof terrace), never overhangs it.
    assert all(below.buffer(1e-9).covers(above) for below, above in zip(outlines, outlines[1:]))
    assert outlines[0].bounds == pytest.approx((0.0, 0.0, plan.width, plan.depth))
    assert plan.to_dict()["outlines"][0] == [[round(x, 4), round(y, 4)] for x, y in outline(plan.floors[0])]
    for fl, out in zip(plan.floors, outlines):
        cells = [c for _, c in fl.cells]
        assert sum(c.area for c in cells) == pytest.approx(out.area, rel=1e-9)
        assert out.area <= plan.width * plan.depth + 1e-9
        for a, b in itertools.combinations(cells, 2):
            overlap_x = min(a.x1, b.x1) - max(a.x0, b.x0)
            overlap_y = min(a.y1, b.y1) - max(a.y0, b.y0)
            assert overlap_x <= 1e-9 or overlap_y <= 1e-9, (a, b)
        for c in cells:
            assert out.buffer(1e-9).covers(box(c.x0, c.y0, c.x1, c.y1))


def test_outline_and_room_polygons_are_counter_clockwise_rectilinear(scenes_1_50):
    for scene in scenes_1_50:
        polys = [r.polygon for r in scene.rooms] + [tuple(map(tuple, o)) for o in scene.plan["outlines"]]
        for p in polys:
            ring = LinearRing(p)
            assert ring.is_ccw and Polygon(p).is_valid, (scene.seed, p)
            for (x0, y0), (x1, y1) in zip(p, p[1:] + p[:1]):
                assert abs(x0 - x1) < 1e-9 or abs(y0 - y1) < 1e-9, (scene.seed, p)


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
        inside = [d for d in scene.doors if d.kind != "entrance"]
        g.add_edges_from(d.rooms for d in inside)
        g.add_edges_from(s.rooms for s in scene.stairs)
        assert nx.is_connected(g), scene.seed
        # Doors join rooms of one floor; stairs join staircases of adjacent floors.
        floor = {r.id: r.floor for r in scene.rooms}
        assert all(floor[a] == floor[b] == d.floor for d in inside for a, b in [d.rooms])
        for s in scene.stairs:
            lo, hi = (scene.room(i) for i in s.rooms)
            assert (lo.label, hi.label) == ("staircase", "staircase")
            assert int(hi.floor[1:]) == int(lo.floor[1:]) + 1


def test_doors_sit_in_walls_shared_by_their_rooms(scenes_1_50):
    """Both rooms' polygons run along the whole opening, half a wall away (on the line for open plan)."""
    t = 0.12
    for scene in scenes_1_50:
        for d in scene.doors:
            x, y = d.center[:2]
            half = d.width / 2
            for rid in d.rooms:
                if rid == "outside":
                    continue
                poly = Polygon(scene.room(rid).polygon).buffer(1e-6, join_style="mitre")
                hits = []
                for off in (-t / 2, 0.0, t / 2):
                    seg = ((x - half, y + off), (x + half, y + off)) if d.axis == "x" else \
                        ((x + off, y - half), (x + off, y + half))
                    hits.append(poly.covers(LineString(seg)))
                assert any(hits), (scene.seed, d.id, rid, d.kind)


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
    spec, big = _layout(5, floors=1, rooms=8)
    _, small = _layout(5, floors=1, rooms=3)
    assert [r.type for r in big.floors[0].rooms].count("corridor") == 1
    assert "corridor" not in [r.type for r in small.floors[0].rooms]
    fl = big.floors[0]
    ci = next(i for i, r in enumerate(fl.rooms) if r.type == "corridor")
    joined = {frozenset((d.a, d.b)) for d in fl.doors}
    # Every room with room for a door in a corridor wall opens onto it, unless carved out of a host
    # (it opens into the host) or opening off a neighbour (a dining room off the kitchen).
    off = []
    for i, r in enumerate(fl.rooms):
        if i == ci:
            continue
        if r.host is not None:
            assert frozenset((i, r.host)) in joined
        elif door_interval(fl, ci, i, spec) is not None and frozenset((i, ci)) not in joined:
            off.append(r.type)
            assert any(i in pair and ci not in pair for pair in joined), r.type
    assert set(off) <= _OFF_NEIGHBOUR
    degree = {i: sum(i in pair for pair in joined) for i in range(len(fl.rooms))}
    assert max(degree, key=degree.get) == ci


def test_program_is_built_as_given():
    spec, plan = _layout(2, program=("kitchen", "living_room", "bedroom", "bathroom", "closet", "garage"))
    types = sorted(r.type for r in plan.floors[0].rooms)
    assert types == sorted(["kitchen", "living_room", "bedroom", "bathroom", "closet", "garage", "corridor"])


def _floor_graphs(floors):
    graphs = []
    for fl in floors:
        g = nx.Graph()
        g.add_nodes_from(range(len(fl.rooms)))
        g.add_edges_from((d.a, d.b) for d in fl.doors if d.b >= 0)
        graphs.append(g)
    return graphs


def test_floors_of_one_room_count_rarely_share_a_door_graph():
    # Seeds 1-60 of the default spec: the door graphs of floors of each room count fall into many
    # isomorphism classes (the realism target: >= 60 classes per 100 floors over all sizes, seeds 1-200).
    by_size = {}
    for seed in range(1, 61):
        _, plan = _layout(seed)
        for g in _floor_graphs(plan.floors):
            by_size.setdefault(g.number_of_nodes(), []).append(g)
    for n, gs in by_size.items():
        if len(gs) < 15:
            continue
        classes = []
        for g in gs:
            if not any(nx.is_isomorphic(g, h) for h in classes):
                classes.append(g)
        assert len(classes) >= 0.3 * len(gs), (n, len(classes), len(gs))


def test_rooms_of_sparse_floors_keep_their_size_and_leave_the_rest_to_a_hall():
    # A floor of few rooms under a footprint another floor needs stretched them (an 11 x 5 m
    # bedroom); now no room of a corridor floor grows past OVERSIZE times its type's largest area.
    from scenes.floorplan import OVERSIZE
    oversized = []
    for seed in range(1, 41):
        s, p = _layout(seed)
        t = s.wall_thickness
        for fl in p.floors:
            if not p.corridor:
                continue
            for r in fl.rooms:
                rt = room_type(r.type)
                most = OVERSIZE * rt.area[1] * (1.25 if r.secondary else 1.0)
                if len(r.cells) != 1 or r.host is not None or most < 16.0 or r.type in ("corridor", "staircase"):
                    continue  # small rooms keep a square-ish shape in a deep band
                c = r.cells[0]
                short, long = sorted((c.w - t, c.h - t))
                # A little over when the rest is too narrow for a hall (under 1.6 m over the band).
                if (long - 1.6) * short > most + 1e-6:
                    oversized.append((seed, fl.index, r.type, round(c.w, 2), round(c.h, 2)))
    assert oversized == []


def _corridor(fl):
    return next(i for i, r in enumerate(fl.rooms) if r.type == "corridor")


def test_corridors_may_end_short_of_the_floor_with_rooms_across_the_strip_beyond():
    # Not every corridor runs the full width. Beyond its end one band's rooms take the
    # strip's depth (a room across the hall's end); the other band's rooms there open off them or
    # off their neighbours, never onto the corridor (they meet it at a corner at most).
    corridor_floors = short = 0
    for seed in range(1, 41):
        spec, plan = _layout(seed)
        for fl in plan.floors:
            if not plan.corridor:
                continue
            corridor_floors += 1
            ci = _corridor(fl)
            strip = fl.rooms[ci].cells[0]
            band0 = [c for _, c in fl.cells if c.y1 <= strip.y0 + 1e-9]
            lo, hi = min(c.x0 for c in band0), max(c.x1 for c in band0)
            if strip.x0 < lo + 1e-9 and strip.x1 > hi - 1e-9:
                continue
            short += 1
            def out_of_reach(c):
                return c.x1 <= strip.x0 + 1e-9 or c.x0 >= strip.x1 - 1e-9

            across = [i for i, r in enumerate(fl.rooms) if any(
                out_of_reach(c) and c.y0 < strip.y0 + 1e-9 and c.y1 > strip.y1 - 1e-9 for c in r.cells)]
            beyond = [i for i, r in enumerate(fl.rooms) if i not in across and all(map(out_of_reach, r.cells))]
            assert across, (seed, fl.index)
            doors = {frozenset((d.a, d.b)) for d in fl.doors}
            assert not any(frozenset((ci, i)) in doors for i in beyond), (seed, fl.index)
    assert short >= 0.15 * corridor_floors, (short, corridor_floors)


def test_upper_floors_shrink_to_their_rooms_instead_of_holding_big_halls():
    # A house floor of small rooms under the footprint its ground floor needs left 30-100 m^2 of
    # corridor "hall" (seeds 1-60: corridors took 37% of an upper floor's area on average, 64% at
    # most); now such a floor is shorter (a roof terrace over the rest), its staircase in place.
    shares, smaller = [], 0
    for seed in range(1, 61):
        spec, plan = _layout(seed)
        outlines = [Polygon(outline(fl)) for fl in plan.floors]
        for fl, o, below in zip(plan.floors[1:], outlines[1:], outlines):
            smaller += o.area < below.area - 1e-6
            corridor = sum(c.area for r in fl.rooms if r.type == "corridor" for c in r.cells)
            shares.append(corridor / o.area)
        stairs = {tuple(fl.rooms[fl.stair.room].bbox.__dict__.values()) for fl in plan.floors if fl.stair}
        assert len(stairs) <= 1, seed
    assert smaller >= 0.3 * len(shares), (smaller, len(shares))
    assert float(np.mean(shares)) <= 0.25 and max(shares) <= 0.4, (np.mean(shares), max(shares))


def test_a_corridor_cut_at_both_ends_keeps_its_middle():
    # Large seed 29 once cut its corridor past the other cut (an inverted strip, no polygon).
    from scenes.floorplan.corridor import _CUT_KEEP
    from scenes.spec import preset
    widths = []
    for seed in range(1, 41):
        spec = preset("large", seed=seed)
        rng = np.random.default_rng([seed, 1])
        plan = layout(spec, sample_program(spec, rng), rng)
        widths += [fl.rooms[_corridor(fl)].cells[0].w for fl in plan.floors]
    assert min(widths) >= _CUT_KEEP - 1e-9, min(widths)
