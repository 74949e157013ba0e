"""Tests of scenes.meshes: box contract, budgets, surface/geometry agreement, look-alikes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from trimesh.collision import CollisionManager
from trimesh.ray.ray_triangle import RayMeshIntersector

from scenes.meshes import BUILDERS, CATEGORIES, ObjectModel, Surface, build_object

PRIMARY, SECONDARY = (180, 90, 60), (60, 60, 70)

NOMINAL: dict[str, tuple[float, float, float]] = {
    "bed": (1.6, 2.05, 0.95), "chair": (0.46, 0.5, 0.9), "couch": (2.0, 0.9, 0.85),
    "dining table": (1.6, 0.9, 0.75), "toilet": (0.4, 0.68, 0.78), "sink": (0.6, 0.48, 0.88),
    "tv": (1.0, 0.2, 0.65), "laptop": (0.33, 0.24, 0.22), "mouse": (0.06, 0.11, 0.035),
    "remote": (0.05, 0.18, 0.022), "keyboard": (0.44, 0.14, 0.03), "cell phone": (0.075, 0.15, 0.009),
    "microwave": (0.5, 0.38, 0.3), "oven": (0.6, 0.6, 0.9), "toaster": (0.28, 0.18, 0.2),
    "refrigerator": (0.7, 0.7, 1.8), "potted plant": (0.45, 0.45, 0.9), "book": (0.16, 0.24, 0.035),
    "clock": (0.3, 0.05, 0.3), "vase": (0.14, 0.14, 0.3), "scissors": (0.08, 0.2, 0.015),
    "teddy bear": (0.25, 0.2, 0.3), "hair drier": (0.25, 0.1, 0.22), "toothbrush": (0.02, 0.19, 0.02),
    "bowl": (0.16, 0.16, 0.07), "cup": (0.11, 0.085, 0.1), "bottle": (0.075, 0.075, 0.28),
    "wine glass": (0.075, 0.075, 0.18), "banana": (0.2, 0.06, 0.04), "apple": (0.08, 0.08, 0.085),
    "orange": (0.08, 0.08, 0.08), "cake": (0.24, 0.24, 0.1), "backpack": (0.32, 0.2, 0.45),
    "umbrella": (0.1, 0.1, 0.9), "handbag": (0.3, 0.14, 0.25), "suitcase": (0.45, 0.25, 0.65),
    "sports ball": (0.22, 0.22, 0.22), "tennis racket": (0.27, 0.68, 0.03), "skateboard": (0.2, 0.8, 0.1),
    "bicycle": (0.6, 1.75, 1.05), "motorcycle": (0.8, 2.1, 1.1), "car": (1.8, 4.4, 1.45),
    "bench": (1.2, 0.4, 0.45), "baseball bat": (0.07, 0.85, 0.07), "desk": (1.2, 0.6, 0.75),
    "bookshelf": (0.8, 0.3, 1.8), "shelf": (1.0, 0.45, 1.8), "cabinet": (0.9, 0.45, 0.9),
    "counter": (1.8, 0.6, 0.9), "nightstand": (0.45, 0.4, 0.55), "wardrobe": (1.0, 0.6, 2.0),
    "tv stand": (1.4, 0.4, 0.5), "coffee table": (1.0, 0.55, 0.42), "washing machine": (0.6, 0.6, 0.85),
    "bathtub": (1.7, 0.75, 0.55), "treadmill": (0.8, 1.8, 1.3), "box": (0.5, 0.4, 0.35),
    "picture": (0.6, 0.03, 0.45), "mirror": (0.6, 0.03, 0.8), "towel": (0.5, 0.06, 0.7),
    "radiator": (0.8, 0.1, 0.6), "coat rack": (0.9, 0.3, 1.1), "shoe rack": (0.8, 0.3, 0.5),
    "console table": (1.0, 0.35, 0.8), "keys": (0.09, 0.05, 0.02), "waste bin": (0.28, 0.28, 0.35),
    "laundry basket": (0.5, 0.36, 0.55), "bath mat": (0.8, 0.5, 0.012), "toilet paper": (0.16, 0.13, 0.13),
    "umbrella stand": (0.25, 0.25, 0.6),
}
# Second forms of categories that change shape with their extents.
VARIANTS: dict[str, tuple[float, float, float]] = {
    "book": (0.035, 0.18, 0.24), "tv": (1.1, 0.06, 0.65), "laptop": (0.33, 0.23, 0.02),
    "clock": (0.15, 0.08, 0.18), "potted plant": (0.18, 0.18, 0.3), "teddy bear": (0.4, 0.35, 0.5),
}
FACTORS = ((1.0, 1.0, 1.0), (0.8, 1.1, 0.9), (1.2, 0.9, 1.15))
# Appearance states each category accepts besides None (those the object catalog draws).
STATES: dict[str, tuple[str, ...]] = {
    **{c: ("on", "off") for c in ("tv", "microwave", "oven", "toaster", "washing machine", "treadmill", "hair drier")},
    **{c: ("closed", "open") for c in ("laptop", "book", "backpack", "handbag", "suitcase", "cabinet", "wardrobe",
                                       "box")},
    **{c: ("empty", "full") for c in ("bowl", "cup", "wine glass", "bottle", "bathtub")},
    "toilet": ("lid closed", "lid open"), "sink": ("tap off", "tap on"), "cell phone": ("locked", "ringing"),
    "banana": ("ripe", "unripe"), "cake": ("whole", "sliced"), "umbrella": ("closed",), "car": ("parked",),
}
SURFACE_COUNTS = {
    "bed": 1, "couch": 1, "dining table": 1, "sink": 2, "bench": 1, "desk": 1, "bookshelf": 6, "shelf": 4,
    "cabinet": 1, "counter": 1, "nightstand": 1, "tv stand": 1, "coffee table": 1, "washing machine": 1, "box": 1,
    "shoe rack": 1, "console table": 1,
}


def _cases() -> list[tuple[str, tuple[float, ...]]]:
    out = []
    for category in CATEGORIES:
        for base in (NOMINAL[category], *([VARIANTS[category]] if category in VARIANTS else [])):
            out += [(category, tuple(float(b * f) for b, f in zip(base, fac))) for fac in FACTORS]
    return out


CASES = _cases()
IDS = [f"{c}-{'x'.join(f'{v:.3f}' for v in e)}" for c, e in CASES]


def _build(category: str, extents, state: str | None = None) -> ObjectModel:
    return build_object(category, extents, PRIMARY, SECONDARY, state)


def _probe(x: float, y: float, size: float, z0: float, z1: float) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=(size, size, z1 - z0),
                                transform=trimesh.transformations.translation_matrix((x, y, (z0 + z1) / 2)))


def surface_violations(model: ObjectModel, surfaces: tuple[Surface, ...] | None = None) -> list[str]:
    """Check surfaces against the mesh with exact collision; returns what is wrong (empty when consistent).

    For each surface, probe boxes at the rect's four corners (footprint inside the rect) and centre:
    standing 1 mm above ``z`` they must not touch the mesh, both 0.1 m tall (or 0.9 clearance) and as tall
    as the clearance allows (up to 1 mm under the next board, or 3 m for an open top); moved 5 mm below
    ``z`` they must hit it, and
    for a finite clearance a probe 4 mm taller than the clearance must hit the board above.
    """
    manager = CollisionManager()
    manager.add_object("object", model.mesh)
    problems = []
    for k, sf in enumerate(model.surfaces if surfaces is None else surfaces):
        x0, y0, x1, y1 = sf.rect
        size = min(0.05, x1 - x0, y1 - y0)
        a, b = size / 2, size / 2
        spots = [(x0 + a, y0 + b), (x1 - a, y0 + b), (x0 + a, y1 - b), (x1 - a, y1 - b), ((x0 + x1) / 2, (y0 + y1) / 2)]
        heights = [min(0.1, 0.9 * sf.clearance), sf.clearance - 0.002 if math.isfinite(sf.clearance) else 3.0]
        for x, y in spots:
            for height in heights:
                if manager.in_collision_single(_probe(x, y, size, sf.z + 0.001, sf.z + 0.001 + height)):
                    problems.append(f"surface {k}: probe {height:.3f} m tall at ({x:.3f}, {y:.3f}) hits the mesh")
            if not manager.in_collision_single(_probe(x, y, size, sf.z - 0.005, sf.z - 0.005 + heights[0])):
                problems.append(f"surface {k}: probe 5 mm below at ({x:.3f}, {y:.3f}) hits nothing")
            if math.isfinite(sf.clearance) and not manager.in_collision_single(
                    _probe(x, y, size, sf.z + 0.001, sf.z + sf.clearance + 0.005)):
                problems.append(f"surface {k}: nothing above the clearance at ({x:.3f}, {y:.3f})")
    return problems


def _first_hit_z(mesh: trimesh.Trimesh, origin, direction) -> float:
    locations, _, _ = RayMeshIntersector(mesh).intersects_location([origin], [direction])
    assert len(locations), f"ray from {origin} along {direction} misses the mesh"
    dist = (locations - np.asarray(origin)) @ np.asarray(direction, float)
    return float(locations[np.argmin(dist), 2])


def _first_hit_colour(mesh: trimesh.Trimesh, origin, direction) -> tuple[int, ...]:
    locations, _, tri = RayMeshIntersector(mesh).intersects_location([origin], [direction])
    face = tri[np.argmin((locations - np.asarray(origin)) @ np.asarray(direction, float))]
    return tuple(int(v) for v in mesh.visual.vertex_colors[mesh.faces[face][0], :3])


# --- registry and API ---------------------------------------------------------------------


def test_registry_lists_the_70_categories_sorted():
    assert len(BUILDERS) == 70
    assert CATEGORIES == tuple(sorted(BUILDERS))
    assert set(CATEGORIES) == set(NOMINAL)


def test_unknown_category_names_the_value_and_suggests_the_nearest():
    with pytest.raises(ValueError) as info:
        _build("dinning table", (1.6, 0.9, 0.75))
    message = str(info.value)
    assert "'dinning table'" in message
    assert "Did you mean 'dining table'?" in message


@pytest.mark.parametrize("category, state", [("tv", "open"), ("chair", "on"), ("laptop", "on")])
def test_invalid_state_is_rejected(category, state):
    with pytest.raises(ValueError, match=repr(state)):
        _build(category, NOMINAL[category], state)


@pytest.mark.parametrize("extents", [(1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 0.0, 1.0), (1.0, math.nan, 1.0)])
def test_malformed_extents_are_rejected(extents):
    with pytest.raises(ValueError, match="extents"):
        _build("box", extents)


def test_malformed_colour_is_rejected():
    with pytest.raises(ValueError, match="primary"):
        build_object("box", (0.5, 0.4, 0.35), (300, 0, 0), SECONDARY)


# --- mesh contract ----------------------------------------------------------------------------


@pytest.mark.parametrize("category, extents", CASES, ids=IDS)
def test_mesh_fills_its_box_with_colours_within_budget(category, extents):
    model = _build(category, extents)
    mesh, half = model.mesh, np.asarray(extents) / 2
    np.testing.assert_allclose(mesh.bounds, np.stack((-half, half)), rtol=0, atol=1e-6)
    colours = mesh.visual.vertex_colors
    assert colours.shape == (len(mesh.vertices), 4) and colours.dtype == np.uint8
    assert np.all(colours[:, 3] == 255)
    assert 12 <= len(mesh.faces) <= 3000
    assert np.all(np.isfinite(mesh.vertices))
    assert mesh.faces.min() == 0 and mesh.faces.max() == len(mesh.vertices) - 1


@pytest.mark.parametrize("category", CATEGORIES)
def test_building_is_deterministic(category):
    a, b = _build(category, NOMINAL[category]), _build(category, NOMINAL[category])
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
    assert np.array_equal(a.mesh.faces, b.mesh.faces)
    assert np.array_equal(a.mesh.visual.vertex_colors, b.mesh.visual.vertex_colors)
    assert a.surfaces == b.surfaces


@pytest.mark.parametrize("category, states", [("tv", ("on", "off")), ("microwave", ("on", "off")),
                                              ("oven", ("on", "off")), ("toaster", ("on", "off")),
                                              ("washing machine", ("on", "off")), ("treadmill", ("on", "off"))])
def test_states_change_colours_only(category, states):
    a, b = (_build(category, NOMINAL[category], s) for s in states)
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
    assert not np.array_equal(a.mesh.visual.vertex_colors, b.mesh.visual.vertex_colors)


def test_laptop_form_follows_its_extents():
    open_ = _build("laptop", (0.33, 0.24, 0.22), "open")
    closed = _build("laptop", (0.33, 0.23, 0.02), "closed")
    # an open lid leaves the front of the base low; a closed laptop is full height everywhere
    assert _first_hit_z(open_.mesh, (0.0, 0.1, 1.0), (0, 0, -1)) < -0.22 / 2 + 0.03
    assert _first_hit_z(closed.mesh, (0.0, 0.1, 1.0), (0, 0, -1)) == pytest.approx(0.01, abs=1e-6)


@pytest.mark.parametrize("category, state", [(c, s) for c, states in STATES.items() for s in states])
def test_every_state_keeps_the_box_and_the_surfaces(category, state):
    for base in (NOMINAL[category], *([VARIANTS[category]] if category in VARIANTS else [])):
        for extents in (base, tuple(b * f for b, f in zip(base, FACTORS[1]))):
            model = _build(category, extents, state)
            half = np.asarray(extents) / 2
            np.testing.assert_allclose(model.mesh.bounds, np.stack((-half, half)), rtol=0, atol=1e-6)
            assert len(model.mesh.faces) <= 3000
            if (category, state) != ("box", "open"):
                assert model.surfaces == _build(category, extents).surfaces
            assert surface_violations(model) == []


def test_an_open_box_takes_items_inside_instead_of_on_top():
    (inside,) = _build("box", (0.5, 0.4, 0.35), "open").surfaces
    assert inside.relation == "in" and inside.clearance == math.inf
    assert inside.z == pytest.approx(-0.175 + 0.006)
    assert _first_hit_z(_build("box", (0.5, 0.4, 0.35), "open").mesh, (0.0, 0.0, 1.0), (0, 0, -1)) < -0.16


# A laptop's open/closed form follows its extents (see test_laptop_form_follows_its_extents).
@pytest.mark.parametrize("category", [c for c, states in STATES.items() if len(states) == 2 and c != "laptop"])
def test_the_two_states_look_different(category):
    a, b = (_build(category, NOMINAL[category], s).mesh for s in STATES[category])
    same_shape = a.vertices.shape == b.vertices.shape and np.array_equal(a.vertices, b.vertices)
    assert not (same_shape and np.array_equal(a.visual.vertex_colors, b.visual.vertex_colors))


# --- surfaces -----------------------------------------------------------------------------------


@pytest.mark.parametrize("category, extents", CASES, ids=IDS)
def test_surfaces_agree_with_the_geometry(category, extents):
    model = _build(category, extents)
    half = np.asarray(extents) / 2
    assert len(model.surfaces) == SURFACE_COUNTS.get(category, 0)
    for sf in model.surfaces:
        x0, y0, x1, y1 = sf.rect
        assert -half[0] <= x0 < x1 <= half[0] and -half[1] <= y0 < y1 <= half[1]
        assert -half[2] < sf.z <= half[2] + 1e-9
        assert sf.relation in ("on", "in") and sf.clearance > 0.05
    assert surface_violations(model) == []


def test_a_surface_five_centimetres_too_low_is_caught():
    model = _build("dining table", NOMINAL["dining table"])
    (good,) = model.surfaces
    bad = Surface(good.z - 0.05, good.rect, good.clearance, good.relation)
    problems = surface_violations(model, (bad,))
    assert len(problems) == 10 and all("hits the mesh" in p for p in problems)  # 5 spots x 2 probe heights


def test_a_surface_floating_in_the_air_is_caught():
    model = _build("dining table", NOMINAL["dining table"])
    (good,) = model.surfaces
    problems = surface_violations(model, (Surface(good.z + 0.05, good.rect, good.clearance, good.relation),))
    assert len(problems) == 5 and all("hits nothing" in p for p in problems)


def test_table_top_is_the_whole_top_inset_2cm():
    (sf,) = _build("dining table", (1.6, 0.9, 0.75)).surfaces
    assert sf.z == pytest.approx(0.375)
    assert sf.rect == pytest.approx((-0.78, -0.43, 0.78, 0.43))
    assert sf.clearance == math.inf and sf.relation == "on"


def test_bookshelf_has_five_compartments_and_an_open_top():
    surfaces = _build("bookshelf", (0.8, 0.3, 1.8)).surfaces
    inside = [s for s in surfaces if s.relation == "in"]
    assert len(inside) == 5 and all(math.isfinite(s.clearance) for s in inside)
    zs = [s.z for s in inside]
    assert zs == sorted(zs) and zs[0] < -0.7
    assert all(0.25 < s.clearance < 0.4 for s in inside)
    (top,) = [s for s in surfaces if s.relation == "on"]
    assert top.z == pytest.approx(0.9) and top.clearance == math.inf
    # inside the 2 cm side panels and in front of the back panel, inset 1 cm
    assert inside[0].rect == pytest.approx((-0.37, -0.13, 0.37, 0.14))


def test_shelf_boards_avoid_the_corner_posts():
    surfaces = _build("shelf", (1.0, 0.45, 1.8)).surfaces
    assert [s.clearance == math.inf for s in surfaces] == [False, False, False, True]
    assert surfaces[-1].z == pytest.approx(0.9)
    for s in surfaces:
        assert s.rect[0] >= -0.5 + 0.03 and s.rect[2] <= 0.5 - 0.03


def test_sink_surfaces_flank_the_faucet_behind_the_basin():
    left, right = _build("sink", (0.6, 0.48, 0.88)).surfaces
    assert left.z == right.z and left.rect[2] < 0 < right.rect[0]
    assert left.rect[1] == right.rect[1] and left.rect[1] < -0.2
    assert 0.06 <= left.rect[3] - left.rect[1] <= 0.1


# --- look-alikes ------------------------------------------------------------------------------


@pytest.mark.parametrize("category, depth", [("cup", 0.5), ("bowl", 0.5), ("vase", 0.5), ("wine glass", 0.3),
                                             ("bathtub", 0.5), ("sink", 0.15)])
def test_hollow_objects_are_open_at_the_top(category, depth):
    w, d, h = NOMINAL[category]
    x = -w / 2 + d / 2 if category == "cup" else 0.0  # the cup's body sits at -x, its handle at +x
    mesh = _build(category, (w, d, h)).mesh
    assert _first_hit_z(mesh, (x, 0.0, h), (0, 0, -1)) < h / 2 - depth * h


def test_chair_stands_on_four_legs_under_its_seat():
    w, d, h = NOMINAL["chair"]
    mesh = _build("chair", (w, d, h)).mesh
    section = mesh.section(plane_origin=(0, 0, -h / 2 + 0.1 * h), plane_normal=(0, 0, 1))
    planar, to_3d = section.to_2D()
    legs = planar.polygons_full
    assert len(legs) == 4
    for leg in legs:
        cx, cy = trimesh.transform_points([[*leg.centroid.coords[0], 0.0]], to_3d)[0][:2]
        assert abs(cx) > 0.35 * w and abs(cy) > 0.35 * d
        assert leg.area < 0.05 * w * d
    seat_underside = _first_hit_z(mesh, (0.0, 0.0, -h), (0, 0, 1)) + h / 2
    assert 0.4 * h < seat_underside < 0.51 * h
    # the backrest is at -y, reaching the full height; the seat is in front of it
    assert _first_hit_z(mesh, (0.0, -d / 2 + 0.005, h), (0, 0, -1)) == pytest.approx(h / 2)
    assert _first_hit_z(mesh, (0.0, d / 4, h), (0, 0, -1)) + h / 2 == pytest.approx(0.51 * h, abs=1e-6)


def test_bed_mattress_is_55cm_up_with_the_headboard_at_minus_y():
    w, d, h = NOMINAL["bed"]
    model = _build("bed", (w, d, h))
    (mattress,) = model.surfaces
    assert mattress.z + h / 2 == pytest.approx(0.55, abs=0.02)
    assert mattress.rect[1] > -d / 2 + 0.4  # the pillow band at the head end is excluded
    assert _first_hit_z(model.mesh, (0.0, -d / 2 + 0.01, h), (0, 0, -1)) == pytest.approx(h / 2)


def test_refrigerator_is_tall():
    w, d, h = (_build("refrigerator", NOMINAL["refrigerator"]).mesh.extents)
    assert h / w > 2


def test_tv_screen_faces_plus_y_and_lights_up():
    w, d, h = NOMINAL["tv"]
    on, off = (_build("tv", (w, d, h), s).mesh for s in ("on", "off"))
    front_on = _first_hit_colour(on, (0.0, 1.0, 0.6 * h / 2), (0, -1, 0))
    front_off = _first_hit_colour(off, (0.0, 1.0, 0.6 * h / 2), (0, -1, 0))
    back = _first_hit_colour(on, (0.0, -1.0, 0.6 * h / 2), (0, 1, 0))
    assert sum(front_on) > 450 and sum(front_off) < 60
    assert back == PRIMARY


def test_clock_form_follows_its_proportions():
    wall, table = (_build("clock", e).mesh for e in ((0.3, 0.05, 0.3), (0.15, 0.08, 0.18)))
    # a wall clock is a bare disk (its box corners are empty); a table clock stands on a base
    assert len(RayMeshIntersector(wall).intersects_location([(0.14, 1.0, -0.14)], [(0, -1, 0)])[0]) == 0
    assert _first_hit_z(table, (0.0, 0.035, 1.0), (0, 0, -1)) == pytest.approx(-0.09 + 0.14 * 0.18, abs=1e-6)


def test_wall_tv_is_a_bare_panel_and_a_standing_tv_has_a_foot():
    wall, standing = _build("tv", (1.1, 0.06, 0.65)).mesh, _build("tv", (1.0, 0.2, 0.65)).mesh
    assert _first_hit_z(wall, (0.0, 0.0, 1.0), (0, 0, -1)) == pytest.approx(0.325)
    foot = _first_hit_z(standing, (0.0, 0.09, 1.0), (0, 0, -1))  # in front of the thin panel
    assert foot == pytest.approx(-0.325 + 0.015, abs=1e-6)


def test_toilet_cistern_is_at_the_back():
    w, d, h = NOMINAL["toilet"]
    mesh = _build("toilet", (w, d, h)).mesh
    assert _first_hit_z(mesh, (0.0, -d / 2 + 0.05, h), (0, 0, -1)) == pytest.approx(h / 2)
    assert _first_hit_z(mesh, (0.0, d / 4, h), (0, 0, -1)) < 0.0  # into the bowl, below mid-height


def test_couch_seat_is_between_the_armrests():
    w, d, h = NOMINAL["couch"]
    (seat,) = _build("couch", (w, d, h)).surfaces
    assert seat.z + h / 2 == pytest.approx(0.53 * h)
    assert seat.rect[0] > -w / 2 + 0.1 * w and seat.rect[2] < w / 2 - 0.1 * w
    assert seat.rect[1] > -d / 2 + 0.2 * d


@pytest.mark.parametrize("category", ["chair", "couch", "bed", "toilet"])
def test_backs_are_at_minus_y(category):
    # Placement turns an object's +y toward what it faces (a chair to its table, a couch to its TV).
    e = np.array(NOMINAL[category])
    v = build_object(category, e, PRIMARY, SECONDARY, None).mesh.vertices
    tall = v[:, 2] > v[:, 2].min() + 0.85 * e[2]  # backrest, headboard, cistern
    assert v[tall, 1].mean() < -0.5 * e[1] / 2


@pytest.mark.parametrize("extents", [NOMINAL["tv"], VARIANTS["tv"]])
def test_tv_screens_face_plus_y(extents):
    e = np.array(extents)
    mesh = build_object("tv", e, PRIMARY, SECONDARY, "off").mesh
    v, rgb = mesh.vertices, mesh.visual.vertex_colors[:, :3]
    screen = np.all(rgb == (14, 15, 18), axis=1)  # the switched-off screen's colour
    panel = v[:, 2] > v[:, 2].min() + 0.1 * e[2]  # above the foot of a standing TV
    assert screen.any() and v[screen, 1].max() >= v[panel & ~screen, 1].max()


def test_wall_decor_hangs_off_its_back_and_stands_out_to_the_front():
    # Placement hangs these with their back (-y) on the wall face: the brackets and the rail touch
    # it, the radiator's ribs and the coats stand out into the room.
    for category in ("radiator", "coat rack", "toilet paper"):
        e = np.array(NOMINAL[category])
        v = _build(category, e).mesh.vertices
        assert v[:, 1].min() == pytest.approx(-e[1] / 2) and v[:, 1].max() == pytest.approx(e[1] / 2)
    rad = _build("radiator", NOMINAL["radiator"]).mesh
    # Rays at mid-height from the room side meet ribs at the front face and the panel between them.
    xs = np.linspace(-0.3, 0.3, 61)
    locations, rays, _ = RayMeshIntersector(rad).intersects_location(
        np.column_stack((xs, np.ones_like(xs), np.zeros_like(xs))), np.tile((0.0, -1.0, 0.0), (len(xs), 1)))
    front = np.array([locations[rays == k, 1].max() for k in range(len(xs))])
    assert np.isclose(front, 0.05).sum() >= 10 and (front < 0.05 - 0.02).sum() >= 10
    coats = _build("coat rack", NOMINAL["coat rack"]).mesh
    # The rail on the wall is the top; a coat in front hangs from below it to below the box's middle.
    assert _first_hit_z(coats, (-0.3375, -0.14, 1.0), (0, 0, -1)) == pytest.approx(0.55, abs=1e-6)
    assert _first_hit_z(coats, (-0.3375, 0.1, 1.0), (0, 0, -1)) < 0.55 - 0.02
    assert _first_hit_z(coats, (-0.3375, 0.1, -1.0), (0, 0, 1)) < 0.0


def test_a_shoe_rack_and_a_console_table_take_keys_on_top():
    for category in ("shoe rack", "console table"):
        e = NOMINAL[category]
        (top,) = _build(category, e).surfaces
        assert top.z == pytest.approx(e[2] / 2) and top.clearance == math.inf
        assert top.rect[2] - top.rect[0] >= NOMINAL["keys"][0] and top.rect[3] - top.rect[1] >= NOMINAL["keys"][1]
