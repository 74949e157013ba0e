"""Tests of scenes.placement: furniture arranged by use, on rooms of any rectilinear shape.

Headings are measured on the object's +y axis, its front (scenes.meshes; test_meshes checks that
chairs, couches, beds and TVs are built facing +y).
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter

import numpy as np
import pytest
import shapely
from scipy import ndimage
from shapely.geometry import LineString, Point, Polygon, box

from scenes import ApartmentSpec
from scenes.errors import ScenesError
from scenes.floorplan import Rect
from scenes.placement import (RoomSite, arrange, decorate, furnish, interior_polygon, sample_contents,
                              wall_runs)

# Free things that may stand at any angle; everything else is aligned to the walls.
ANY_YAW = {"potted plant", "backpack", "teddy bear", "sports ball", "suitcase", "umbrella", "handbag", "box",
           "skateboard", "tennis racket", "baseball bat"}
GROUP_REACH = 0.6  # a chair this close to a dining table belongs to its group
MAX_ERROR = 30.0  # degrees


# -- the checks -------------------------------------------------------------------------------


def footprint(o) -> Polygon:
    w, d = o.extents[0] / 2, o.extents[1] / 2
    local = np.array([[-w, -d], [w, -d], [w, d], [-w, d]])
    return Polygon(local @ o.T_world_object[:2, :2].T + o.T_world_object[:2, 3])


def heading_error(o, target) -> float:
    """Degrees between the object's front (+y) and the direction from its centre to `target` (2,)."""
    v = np.asarray(target, float) - o.T_world_object[:2, 3]
    f = o.T_world_object[:2, 1]
    return math.degrees(math.acos(np.clip(v @ f / np.linalg.norm(v), -1.0, 1.0)))


def back_gap(o, walls) -> float:
    """Largest distance (m) from points along the object's back edge to the wall faces `walls` (shapely)."""
    T = o.T_world_object
    back = T[:2, 3] - T[:2, 1] * o.extents[1] / 2
    side = T[:2, 0] * o.extents[0] / 2 * 0.9
    return max(walls.distance(Point(*p)) for p in (back, back + side, back - side))


def arrangement_problems(objects, walls) -> list[str]:
    """What breaks the arrangement rules among one room's objects; `walls` are its wall faces (shapely)."""
    out = []
    tables = [o for o in objects if o.category == "dining table"]
    chairs = [o for o in objects if o.category == "chair"]
    for t in tables:
        for c in chairs:
            if footprint(c).distance(footprint(t)) < GROUP_REACH:
                err = heading_error(c, t.T_world_object[:2, 3])
                if err > MAX_ERROR:
                    out.append(f"chair at {c.T_world_object[:2, 3].round(2)} is {err:.0f} deg off its table")
    couches = [o for o in objects if o.category == "couch"]
    for tv in (o for o in objects if o.category == "tv"):
        for c in couches:
            a, b = heading_error(tv, c.T_world_object[:2, 3]), heading_error(c, tv.T_world_object[:2, 3])
            if a > MAX_ERROR or b > MAX_ERROR:
                out.append(f"tv and couch do not face each other ({a:.0f}, {b:.0f} deg)")
    for bed in (o for o in objects if o.category == "bed"):
        gap = back_gap(bed, walls)
        if gap > 0.02:
            out.append(f"bed's back is {gap:.3f} m from the wall")
    for o in objects:
        yaw = math.atan2(o.T_world_object[1, 0], o.T_world_object[0, 0])
        if o.category not in ANY_YAW and abs(yaw / (math.pi / 2) - round(yaw / (math.pi / 2))) > 1e-6:
            out.append(f"{o.category} at yaw {math.degrees(yaw):.1f} is not aligned to the walls")
    return out


def scene_problems(scene) -> list[str]:
    floor_of = {r.id: r.floor for r in scene.rooms}
    walls = {f.id: shapely.union_all([box(*w.aabb[0][:2], *w.aabb[1][:2]) for w in scene.walls if w.floor == f.id])
             for f in scene.floors}
    by_room: dict[str, list] = {}
    for o in scene.objects:
        by_room.setdefault(o.room, []).append(o)
    return [f"seed {scene.seed} {rid}: {p}" for rid, objs in by_room.items()
            for p in arrangement_problems(objs, walls[floor_of[rid]])] + window_problems(scene)


def window_problems(scene, reach: float = 0.35) -> list[str]:
    """Furniture in front of a window that rises above its sill, or hangs across it."""
    elevation = {f.id: f.elevation for f in scene.floors}
    out = []
    for w in scene.windows:
        (cx, cy, _), half = w.center, w.width / 2
        zone = box(cx - half, cy - reach, cx + half, cy + reach) if w.axis == "x" else \
            box(cx - reach, cy - half, cx + reach, cy + half)
        for o in (o for o in scene.objects if o.room == w.room and o.support in ("floor", "wall")):
            bottom, top = o.aabb[0][2] - elevation[w.floor], o.aabb[1][2] - elevation[w.floor]
            over = top > w.sill if o.support == "floor" else bottom < w.sill + w.height and top > w.sill
            if over and footprint(o).intersects(zone):
                out.append(f"seed {scene.seed} {w.room}: {o.category} {o.id} blocks window {w.id}")
    return out


# -- a hand-made L-shaped room ------------------------------------------------------------------

L_SHAPE = Polygon([(0, 0), (6, 0), (6, 3), (3, 3), (3, 6), (0, 6)])
OPEN_EDGE = ((6.0, 0.0), (6.0, 3.0))  # open plan toward a kitchen: no wall
WINDOWS = [("x", 6.05, 0.8, 2.4, 0.9), ("y", -0.05, 1.0, 2.5, 0.9)]
APPROACHES = [Rect(4.2, 0.0, 5.5, 0.9), Rect(0.0, 4.4, 0.9, 5.7)]


def l_site(kind: str = "living_room", secondary: str | None = "dining_room", interior=L_SHAPE) -> RoomSite:
    return RoomSite("R0", kind, secondary, interior, 0.0, 2.6, keepouts=[Rect(3.35, 0.0, 4.25, 0.04)],
                    approaches=list(APPROACHES), openings=[("x", -0.05, 4.4, 5.3), ("y", -0.05, 4.6, 5.5)],
                    open_edges=[OPEN_EDGE], windows=list(WINDOWS))


def l_walls() -> LineString:
    """The L-shaped room's wall faces: its boundary less the open edge."""
    return LineString(L_SHAPE.exterior.coords).difference(LineString(OPEN_EDGE).buffer(1e-6))


def walk_problems(site: RoomSite, placed, radius: float = 0.2, cell: float = 0.05) -> list[str]:
    """An independent grid check: a disc robot reaches every door zone from every other."""
    poly = interior_polygon(site)
    x0, y0, x1, y1 = poly.bounds
    gx, gy = np.meshgrid(np.arange(x0, x1, cell) + cell / 2, np.arange(y0, y1, cell) + cell / 2)
    free = shapely.contains_xy(poly, gx, gy)
    walls = LineString(poly.exterior.coords).difference(
        shapely.union_all([LineString(e).buffer(1e-3) for e in site.open_edges]))
    for ob in [walls] + [footprint(p) for p in placed if p.support == "floor"]:
        free &= ~shapely.contains_xy(ob.buffer(radius), gx, gy)
    labels, _ = ndimage.label(free)
    comps = [set(np.unique(labels[(gx > a.x0) & (gx < a.x1) & (gy > a.y0) & (gy < a.y1) & free]).tolist())
             for a in site.approaches]
    if any(not c for c in comps) or not set.intersection(*comps):
        return [f"door zones not connected: {comps}"]
    return []


LIVING = ["couch", "tv", "tv stand", "coffee table", "dining table", "chair", "chair", "chair", "chair", "chair",
          "bookshelf", "cabinet", "potted plant", "book", "vase", "remote", "clock"]
SEEDS = range(20)


@pytest.fixture(scope="module")
def living():
    return [arrange(l_site(), LIVING, np.random.default_rng(s)) for s in SEEDS]


def test_wall_runs_of_an_l_shaped_room_leave_out_doors_and_open_edges():
    site = l_site()
    site.openings.append(("x", -0.05, 6.6, 7.5))  # on the line of the edge (0, 0)-(6, 0), but past its end
    runs, windows = wall_runs(site)
    got = sorted((tuple(np.round(r.p0, 3)), tuple(np.round(r.n, 3)), round(r.length, 3)) for r in runs)
    # Door cuts are widened by 0.1 m either side; the open east edge (6, 0)-(6, 3) has no run.
    assert got == sorted([
        ((0.0, 0.0), (0.0, 1.0), 4.3), ((5.4, 0.0), (0.0, 1.0), 0.6),
        ((6.0, 3.0), (-0.0, -1.0), 3.0), ((3.0, 3.0), (-1.0, 0.0), 3.0), ((3.0, 6.0), (-0.0, -1.0), 3.0),
        ((0.0, 6.0), (1.0, 0.0), 0.4), ((0.0, 4.5), (1.0, 0.0), 4.5)])
    assert [(tuple(np.round(z.bounds, 3)), s) for z, s in windows] == [
        ((0.8, 5.7, 2.4, 6.0), 0.9), ((0.0, 1.0, 0.3, 2.5), 0.9)]
    rect_runs, _ = wall_runs(RoomSite("R1", "bedroom", None, Rect(1.0, 2.0, 4.0, 5.0), 0.0, 2.6, [], [], []))
    assert sorted(round(r.yaw / (math.pi / 2)) % 4 for r in rect_runs) == [0, 1, 2, 3]


def test_a_rect_interior_is_its_box():
    rect = Rect(0.0, 0.0, 4.0, 3.5)
    site = RoomSite("R0", "bedroom", None, rect, 0.0, 2.6, [], [Rect(1.0, 0.0, 2.2, 0.9)], [("x", -0.05, 1.2, 2.0)])
    poly_site = RoomSite("R0", "bedroom", None, box(0.0, 0.0, 4.0, 3.5).reverse(), 0.0, 2.6, [],
                         [Rect(1.0, 0.0, 2.2, 0.9)], [("x", -0.05, 1.2, 2.0)])
    a = furnish(site, 0.5, np.random.default_rng(4))
    b = furnish(poly_site, 0.5, np.random.default_rng(4))
    assert [p.category for p in a] == [p.category for p in b] and len(a) >= 3
    assert all(np.array_equal(p.T_world_object, q.T_world_object) for p, q in zip(a, b))


def test_an_interior_that_is_no_simple_polygon_is_refused():
    bowtie = Polygon([(0, 0), (2, 2), (2, 0), (0, 2)])
    with pytest.raises(ScenesError, match=r"room R0: interior .* is not a simple polygon"):
        furnish(l_site(interior=bowtie), 0.5, np.random.default_rng(0))


def test_living_dining_groups_face_each_other_in_an_l_shaped_room(living):
    problems = [f"rng {s}: {p}" for s, placed in zip(SEEDS, living) for p in arrangement_problems(placed, l_walls())]
    assert problems == []
    counts = Counter(c for placed in living for c in {p.category for p in placed})
    # Every try keeps its couch and dining table; the TV faces the couch in nearly all of them.
    assert counts["couch"] == len(SEEDS) and counts["dining table"] == len(SEEDS)
    assert counts["tv"] >= 0.8 * len(SEEDS)
    chairs = [sum(p.category == "chair" for p in placed) for placed in living]
    assert min(chairs) >= 3
    for placed in living:
        stands = [p for p in placed if p.category == "tv stand"]
        for tv in (p for p in placed if p.category == "tv" and p.support != "wall"):
            assert placed[int(tv.support[1:])].category == "tv stand"
            assert tv.yaw == stands[0].yaw  # a TV faces the way its stand does


def test_l_shaped_room_keeps_doors_walkable_windows_free_and_open_edges_bare(living):
    site = l_site()
    zones = [box(a.x0, a.y0, a.x1, a.y1) for a in site.approaches] + [box(k.x0, k.y0, k.x1, k.y1)
                                                                         for k in site.keepouts]
    _, windows = wall_runs(site)
    open_line = LineString(OPEN_EDGE)
    for s, placed in zip(SEEDS, living):
        assert walk_problems(site, placed) == [], s
        for p in (p for p in placed if p.support == "floor"):
            fp = footprint(p)
            assert L_SHAPE.contains(fp), (s, p.category)
            assert not any(fp.intersects(z) for z in zones), (s, p.category)
            assert all(p.extents[2] < sill or not fp.intersects(z) for z, sill in windows), (s, p.category)
            if p.mode == "wall":
                assert back_gap(p, open_line) > 0.05, (s, p.category)  # nothing has its back to the open edge


def test_bed_with_nightstands_and_desk_with_chair():
    site = l_site("bedroom", None)
    wanted = ["bed", "nightstand", "nightstand", "wardrobe", "desk", "chair", "bookshelf"]
    for s in range(12):
        placed = arrange(site, wanted, np.random.default_rng(s))
        assert arrangement_problems(placed, l_walls()) == [], s
        bed = next(p for p in placed if p.category == "bed")
        stands = [p for p in placed if p.category == "nightstand"]
        assert len(stands) >= 1
        for n in stands:
            assert n.yaw == bed.yaw and footprint(n).distance(footprint(bed)) < 0.1
            assert back_gap(n, l_walls()) <= 0.02
        desk = next(p for p in placed if p.category == "desk")
        chair = next(p for p in placed if p.category == "chair")
        assert heading_error(chair, desk.center[:2]) < 1e-6 and footprint(chair).distance(footprint(desk)) < 0.1


def test_a_room_holds_one_of_each_big_piece():
    for kind, secondary in (("kitchen", "dining_room"), ("living_room", "television_room"),
                            ("bedroom", "home_office"), ("dining_room", "kitchen")):
        site = RoomSite("R0", kind, secondary, Rect(0, 0, 5, 4), 0.0, 2.6, [], [], [])
        for s in range(200):
            counts = Counter(sample_contents(site, 1.0, np.random.default_rng(s)))
            assert max(counts[c] for c in ("dining table", "couch", "tv", "desk", "bed", "coffee table")) <= 1


# -- over generated apartments ------------------------------------------------------------------


@pytest.fixture(scope="module")
def apartments(generated):
    """Seeds 1-100 of the default spec, unverified; the session's verified seeds 1-50 among them."""
    return generated.seeds(range(1, 101), check=False)


def test_groups_face_each_other_and_beds_touch_walls_over_seeds_1_to_100(apartments):
    assert [p for s in apartments for p in scene_problems(s)] == []
    rooms: dict[tuple[int, str], set[str]] = {}
    for s in apartments:
        for o in s.objects:
            rooms.setdefault((s.seed, o.room), set()).add(o.category)
    # The checks above had something to check: dining groups, TVs with couches, beds.
    assert sum("dining table" in c and "chair" in c for c in rooms.values()) >= 20
    assert sum("tv" in c and "couch" in c for c in rooms.values()) >= 40
    assert sum("bed" in c for c in rooms.values()) >= 100


def test_the_checks_fail_on_a_flipped_chair_a_turned_tv_and_a_bed_off_the_wall(apartments):
    import dataclasses

    def turned(o, yaw: float = 0.0, shift: float = 0.0):
        T = o.T_world_object.copy()
        c, s = math.cos(yaw), math.sin(yaw)
        T[:2, :2] = np.array([[c, -s], [s, c]]) @ T[:2, :2]
        T[:2, 3] += shift * T[:2, 1]
        return dataclasses.replace(o, T_world_object=T)

    for category, change in (("chair", dict(yaw=math.pi)), ("tv", dict(yaw=math.pi / 2)), ("bed", dict(shift=0.1))):
        scene = next(s for s in apartments if _in_group(s, category))
        target = _in_group(scene, category)
        broken = dataclasses.replace(scene, objects=tuple(turned(o, **change) if o.id == target else o
                                                          for o in scene.objects))
        assert scene_problems(scene) == []
        assert len(scene_problems(broken)) == 1, category


def _in_group(scene, category: str) -> str | None:
    """Id of an object of `category` that the checks look at (a dining chair, a TV with a couch, a bed)."""
    by_room: dict[str, list] = {}
    for o in scene.objects:
        by_room.setdefault(o.room, []).append(o)
    for objs in by_room.values():
        cats = {o.category for o in objs}
        for o in objs:
            if o.category != category:
                continue
            if category == "bed" or (category == "tv" and "couch" in cats):
                return o.id
            if category == "chair" and any(t.category == "dining table" and
                                           footprint(o).distance(footprint(t)) < GROUP_REACH for t in objs):
                return o.id
    return None


def test_the_window_check_fails_on_a_wardrobe_in_front_of_a_window(apartments):
    import dataclasses

    scene = next(s for s in apartments if s.windows)
    w = scene.windows[0]
    room = Polygon(scene.room(w.room).polygon)
    normal = np.array([0.0, 1.0]) if w.axis == "x" else np.array([1.0, 0.0])
    p = next(np.array(w.center[:2]) + sgn * 0.35 * normal for sgn in (1.0, -1.0)
             if room.contains(Point(*(np.array(w.center[:2]) + sgn * 0.35 * normal))))
    z0 = next(f.elevation for f in scene.floors if f.id == w.floor)
    T = np.eye(4)
    T[:3, 3] = [*p, z0 + 1.0]
    wardrobe = dataclasses.replace(scene.objects[0], id="O9999", room=w.room, category="wardrobe", support="floor",
                                   extents=np.array([0.6, 0.4, 2.0]), T_world_object=T,
                                   aabb=np.array([[*(p - 0.3), z0], [*(p + 0.3), z0 + 2.0]]))
    broken = dataclasses.replace(scene, objects=scene.objects + (wardrobe,))
    assert window_problems(scene) == []
    assert window_problems(broken) == [f"seed {scene.seed} {w.room}: wardrobe O9999 blocks window {w.id}"]


# -- decor: what halls, bathrooms and bare walls hold --------------------------------------------


def bathroom_site() -> RoomSite:
    """A 2.6 x 2.2 m bathroom, its door in the middle of the south wall, a window high on the east wall."""
    return RoomSite("R0", "bathroom", None, Rect(0.0, 0.0, 2.6, 2.2), 0.0, 2.6, keepouts=[Rect(0.05, 0.0, 0.85, 0.04)],
                    approaches=[Rect(0.85, 0.0, 1.75, 0.9)], openings=[("x", -0.05, 0.9, 1.7)],
                    windows=[("y", 2.65, 0.6, 1.6, 0.8)])


def test_toilet_paper_beside_the_toilet_and_a_mat_before_the_bath():
    near, mats = 0, 0
    for s in range(12):
        placed = decorate(bathroom_site(), ["toilet", "sink", "bathtub"], ["toilet paper", "bath mat", "radiator"],
                          np.random.default_rng(s))
        by = {p.category: p for p in placed}
        assert set(by) >= {"toilet", "sink"}, s
        if "toilet paper" in by:
            paper, toilet = by["toilet paper"], by["toilet"]
            # On the toilet's wall, beside it, at hand's height: its back and the toilet's in one line.
            assert paper.support == "wall" and paper.yaw == toilet.yaw
            assert paper.center[2] == pytest.approx(0.7)
            assert footprint(paper).distance(footprint(toilet)) == pytest.approx(0.12, abs=1e-6)
            near += 1
        if "bath mat" in by:
            mat = by["bath mat"]
            assert mat.support == "floor" and mat.center[2] < 0.02
            mats += any(footprint(mat).distance(footprint(by[f])) < 0.06 for f in ("bathtub", "sink") if f in by)
    assert near >= 10 and mats >= 6


def test_no_toilet_no_toilet_paper():
    for s in range(6):
        placed = decorate(bathroom_site(), ["sink"], ["toilet paper"], np.random.default_rng(s))
        assert [p.category for p in placed] == ["sink"]


def test_radiators_hang_low_and_stay_below_window_sills():
    under = 0
    for s in range(20):
        placed = decorate(l_site(), [], ["radiator"] * 4, np.random.default_rng(s))
        for p in placed:
            bottom, top = p.center[2] - p.extents[2] / 2, p.center[2] + p.extents[2] / 2
            assert p.category == "radiator" and p.support == "wall" and bottom >= 0.1 - 1e-9
            zones = wall_runs(l_site())[1]
            if any(footprint(p).intersects(zone) for zone, _ in zones):
                assert top <= min(sill for _, sill in zones) - 0.03
                under += 1
    assert under >= 5  # radiators do hang under windows, where real homes put them


def test_deep_decor_leaves_a_narrow_corridor_walkable():
    # A 1.1 m corridor with a door at each end: coat racks (0.3 m deep) and radiators stand out from
    # the wall, so they must leave the robot its way through.
    site = RoomSite("R0", "corridor", None, Rect(0.0, 0.0, 6.0, 1.1), 0.0, 2.6, keepouts=[],
                    approaches=[Rect(0.0, 0.1, 0.9, 1.0), Rect(5.1, 0.1, 6.0, 1.0)],
                    openings=[("y", -0.05, 0.1, 1.0), ("y", 6.05, 0.1, 1.0)])
    hung = 0
    for s in range(10):
        placed = decorate(site, [], ["coat rack", "coat rack", "radiator", "radiator"], np.random.default_rng(s))
        hung += len(placed)
        # The independent check counts floor things only: what stands out from the wall counts as one.
        deep = [dataclasses.replace(p, support="floor") for p in placed if p.extents[1] > 0.08]
        assert walk_problems(site, deep, radius=0.22) == [], s
    assert hung >= 10


def test_decor_leaves_the_furniture_where_it_stood():
    with_decor, rooms = 0, 0
    for site in (bathroom_site(), l_site("corridor", None), l_site("bedroom", None)):
        for s in range(8):
            placed = furnish(site, 0.5, np.random.default_rng(s))
            rng = np.random.default_rng(s)
            plain = arrange(site, sample_contents(site, 0.5, rng), rng)
            assert [(p.category, tuple(p.center), p.yaw) for p in placed[:len(plain)]] == \
                [(p.category, tuple(p.center), p.yaw) for p in plain]
            with_decor += len(placed) > len(plain)
            rooms += 1
    assert with_decor >= rooms // 2


# -- kitchens -------------------------------------------------------------------------------------


def narrow_kitchen() -> RoomSite:
    """A 2.4 m wide kitchen open along its whole north side (open plan), its door in the south wall."""
    return RoomSite("R0", "kitchen", None, Rect(0.0, 0.0, 2.4, 4.2), 0.0, 2.6, keepouts=[Rect(0.05, 0.0, 0.85, 0.04)],
                    approaches=[Rect(0.0, 0.0, 1.1, 0.9), Rect(0.0, 3.3, 2.4, 4.2)],
                    openings=[("x", -0.05, 0.1, 0.9), ("x", 4.25, 0.0, 2.4)], open_edges=[((2.4, 4.2), (0.0, 4.2))])


def test_a_wide_opening_leaves_a_narrow_kitchen_its_walls():
    # The opening keeps a passage through its middle and a strip along it clear, not its whole
    # 0.9 m deep zone: the fridge, oven and sink all find a wall (15 sinks of 20 with the whole zone).
    got = Counter()
    for s in range(20):
        placed = arrange(narrow_kitchen(), ["refrigerator", "oven", "counter", "counter", "sink"],
                         np.random.default_rng(s))
        got.update(p.category for p in placed)
        for p in placed:
            fp = footprint(p)
            assert fp.bounds[3] <= 4.2 - 0.45 + 1e-9 or fp.intersection(box(0.6, 3.3, 1.8, 4.2)).area == 0, s
            assert fp.distance(LineString([(0.0, 4.2), (2.4, 4.2)])) >= 0.45 - 1e-9, (s, p.category)
        assert walk_problems(narrow_kitchen(), placed) == [], s
    assert got["refrigerator"] == 20 and got["oven"] >= 18 and got["sink"] >= 18 and got["counter"] == 40


def test_kitchen_chairs_come_with_their_table():
    site = RoomSite("R0", "kitchen", None, Rect(0, 0, 4, 3.5), 0.0, 2.6, [], [], [])
    tables = 0
    for s in range(300):
        counts = Counter(sample_contents(site, 0.5, np.random.default_rng(s)))
        assert counts["chair"] == 0 or (counts["dining table"] == 1 and 2 <= counts["chair"] <= 4), s
        tables += counts["dining table"]
    assert 50 <= tables <= 100  # a quarter of kitchens eat in


def test_no_kitchen_has_chairs_without_a_table_over_seeds_1_to_100(apartments):
    lonely = []
    for scene in apartments:
        for r in scene.rooms:
            cats = Counter(o.category for o in scene.objects if o.room == r.id)
            if r.label == "kitchen" and cats["chair"] and not cats["dining table"]:
                lonely.append((scene.seed, r.id, cats["chair"]))
    assert lonely == []
