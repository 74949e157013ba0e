"""The pybullet world: robot collisions, occupancy grids and ray-cast depth, against the scene records."""

import dataclasses

import numpy as np
import pytest
import trimesh
from shapely.geometry import Point, Polygon

from scenes.structure import APPROACH
from sensors.camera import camera
from simharness.errors import HarnessError, UsageError
from simharness.sim.robot import RobotConfig, T_world_camera
from simharness.sim.world import World

ROBOT = RobotConfig()
# In seed 3's ground-floor corridor strip: an x with plain wall on the south side (y0, the
# bathroom's wall east of the hall, clear of its pictures), and one with plain wall on the north
# side (y1, the kitchen's).
SOUTH_X, NORTH_X = 13.2, 6.4


@pytest.fixture(scope="module")
def world(two_floor):
    with World(two_floor) as w:
        yield w


def _room(scene, floor_id, label):
    return next(r for r in scene.rooms if r.floor == floor_id and r.label == label)


def _strip(scene) -> tuple[float, float, float, float]:
    """Bounds of the ground-floor corridor's strip along x (its widest part; a hall may hang off it)."""
    poly = Polygon(_room(scene, "F0", "corridor").polygon)
    ys = sorted({y for _, y in poly.exterior.coords})
    def across(a: float, b: float) -> tuple[float, float, float, float]:
        x0, _, x1, _ = poly.intersection(Polygon([(-1e3, a + 1e-6), (1e3, a + 1e-6), (1e3, b - 1e-6),
                                                   (-1e3, b - 1e-6)])).bounds
        return x0, a, x1, b

    return max((across(a, b) for a, b in zip(ys, ys[1:])), key=lambda r: r[2] - r[0])


def _cell(grid, origin, xy, res=0.05):
    j, i = (int(v) for v in np.floor((np.asarray(xy) - origin) / res))
    return grid[i, j]


def _approach_points(door, room):
    """Points on a door's centre line inside `room`, from the wall face to where a robot in the
    approach zone still keeps its radius off the zone's far edge."""
    x, y = door.center[:2]
    poly = Polygon(room.polygon)
    # The room's side of the wall line (rooms need not be rectangles: an L's inner corner has doors too).
    probe = (lambda s: Point(x, y + s * 0.2)) if door.axis == "x" else (lambda s: Point(x + s * 0.2, y))
    sign = 1.0 if poly.contains(probe(1.0)) else -1.0
    face = Point(x, y).distance(poly.exterior)
    if door.axis == "x":
        return [(x, y + sign * (face + d)) for d in np.linspace(0.0, APPROACH - ROBOT.radius - 0.05, 8)]
    return [(x + sign * (face + d), y) for d in np.linspace(0.0, APPROACH - ROBOT.radius - 0.05, 8)]


def _with_box(scene, xy, size, floor_index):
    """`scene` plus a box object of `size` (x, y, z) standing on floor `floor_index` at `xy`."""
    floor = next(f for f in scene.floors if f.index == floor_index)
    room = next(r for r in scene.rooms if r.floor == floor.id)
    T = np.eye(4)
    T[:3, 3] = (xy[0], xy[1], floor.elevation + size[2] / 2)
    box = dataclasses.replace(scene.objects[0], id="O999", instance_id=999, room=room.id, support="floor",
                              T_world_object=T, extents=np.array(size, float))
    meshes = {**scene.object_meshes, "O999": trimesh.creation.box(extents=size)}
    meshes["O999"].visual.vertex_colors = np.full((8, 4), 200, np.uint8)
    return dataclasses.replace(scene, objects=scene.objects + (box,), object_meshes=meshes)


# -- robot collisions ---------------------------------------------------------------------------

def test_the_middle_of_an_empty_corridor_is_free_and_inside_a_wall_is_not(two_floor, world):
    corridor = _room(two_floor, "F0", "corridor")
    assert not [o for o in two_floor.objects if o.room == corridor.id and o.placement != "wall_mounted"]
    x0, y0, x1, y1 = _strip(two_floor)
    middle = ((x0 + x1) / 2, (y0 + y1) / 2)
    assert world.collisions(*middle, 0.3, 0, ROBOT) == []
    wall = next(w for w in two_floor.walls if w.floor == "F0" and w.aabb[0][2] == 0.0
                and w.aabb[1][0] - w.aabb[0][0] > 1.0)
    centre = ((wall.aabb[0][0] + wall.aabb[1][0]) / 2, (wall.aabb[0][1] + wall.aabb[1][1]) / 2)
    hits = world.collisions(*centre, 0.0, 0, ROBOT)
    assert any(h.startswith("F0/wall/") for h in hits)
    assert world.robot_collides(*centre, 0.0, 0, ROBOT)


def test_the_margin_decides_near_misses(two_floor, world):
    x0, y0, x1, y1 = _strip(two_floor)
    x = SOUTH_X
    assert not any(abs(d.center[0] - x) < 0.9 and abs(d.center[1] - y0) < 0.2 for d in two_floor.doors)
    assert world.collisions(x, y0 + ROBOT.radius + 2 * world.margin, 0.0, 0, ROBOT) == []
    assert world.robot_collides(x, y0 + ROBOT.radius + world.margin / 2, 0.0, 0, ROBOT)


def test_a_pose_overlapping_a_bed_collides_with_it(two_floor, world):
    # The first of these big floor-standing pieces the apartment holds (layouts decide which rooms it has).
    bed = next(o for c in ("bed", "couch", "dining table") for o in two_floor.objects if o.category == c)
    k = next(f.index for f in two_floor.floors if f.id == two_floor.room(bed.room).floor)
    T = bed.T_world_object
    side = T[:2, 0]  # the bed's own x axis, in the world
    edge = bed.extents[0] / 2
    assert bed.id in world.collisions(*T[:2, 3], 0.0, k, ROBOT)
    assert bed.id in world.collisions(*(T[:2, 3] + side * (edge + ROBOT.radius - 0.05)), 0.0, k, ROBOT)
    assert bed.id not in world.collisions(*(T[:2, 3] + side * (edge + ROBOT.radius + 0.05)), 0.0, k, ROBOT)


def test_the_stairs_block_the_lower_floor_and_the_stairwell_the_upper(two_floor, world):
    s = two_floor.stairs[0]
    (x0, y0), (x1, y1) = s.opening
    hole = ((x0 + x1) / 2, (y0 + y1) / 2)
    assert f"F0/stairs/{s.id}" in world.collisions(*hole, 0.0, 0, ROBOT)
    assert f"F1/stairwell/{s.id}" in world.collisions(*hole, 0.0, 1, ROBOT)
    # The flight under the upper floor's slab is not an obstacle up there.
    beyond = ((s.aabb[0][0] + s.aabb[1][0]) / 2, s.aabb[1][1] - 0.05)
    assert f"F0/stairs/{s.id}" not in world.collisions(*beyond, 0.0, 1, ROBOT)


def test_bad_floor_index_names_the_valid_floors(world):
    with pytest.raises(UsageError, match=r"floor_index = 7: the scene has floors \[0, 1\]"):
        world.robot_collides(1.0, 1.0, 0.0, 7, ROBOT)


def test_a_closed_world_says_so(two_floor):
    w = World(two_floor)
    w.close()
    w.close()
    with pytest.raises(HarnessError, match="the world is closed"):
        w.robot_collides(3.0, 5.8, 0.0, 0, ROBOT)


# -- occupancy ------------------------------------------------------------------------------------

def test_occupancy_marks_walls_and_furniture(two_floor, world):
    grid, origin = world.occupancy(0, 0.05, 0.0)
    walls = [w for w in two_floor.walls if w.floor == "F0"]
    lo = np.min([w.aabb[0][:2] for w in walls], axis=0)
    assert np.allclose(origin, lo)
    assert grid.dtype == bool and grid.ndim == 2
    wall = next(w for w in walls if w.aabb[1][0] - w.aabb[0][0] > 1.0 and w.aabb[0][2] == 0.0)
    assert _cell(grid, origin, ((wall.aabb[0][0] + wall.aabb[1][0]) / 2, (wall.aabb[0][1] + wall.aabb[1][1]) / 2))
    for o in two_floor.objects:
        if o.support == "floor" and two_floor.room(o.room).floor == "F0":
            assert _cell(grid, origin, o.T_world_object[:2, 3]), o.id
    x0, y0, x1, y1 = _strip(two_floor)
    assert not _cell(grid, origin, ((x0 + x1) / 2, (y0 + y1) / 2))
    inflated, _ = world.occupancy(0, 0.05)  # by the robot's radius
    assert inflated.sum() > grid.sum()
    assert _cell(inflated, origin, (SOUTH_X, y0 + ROBOT.radius - 0.03))
    assert not _cell(inflated, origin, (SOUTH_X, y0 + ROBOT.radius + 0.03))


def _blocked_approaches(scene, world):
    bad = []
    for f in scene.floors:
        grid, origin = world.occupancy(f.index)
        # The entrance is closed: its leaf stands in the opening.
        for d in (d for d in scene.doors if d.floor == f.id and d.kind != "entrance"):
            for rid in d.rooms:
                bad += [(d.id, rid) for p in _approach_points(d, scene.room(rid)) if _cell(grid, origin, p)]
    return sorted(set(bad))


def test_occupancy_leaves_door_approach_zones_free(two_floor, world):
    assert _blocked_approaches(two_floor, world) == []
    door = next(d for d in two_floor.doors[2:] if d.kind == "door")
    inside = _approach_points(door, two_floor.room(door.rooms[1]))[4]
    broken = _with_box(two_floor, inside, (0.4, 0.4, 0.8), 0)
    with World(broken) as w:
        assert (door.id, door.rooms[1]) in _blocked_approaches(broken, w)


def test_clearance_is_the_exact_distance_and_decides_the_collision_test(two_floor, world):
    """Cell centres' distances to the obstacle footprints: shapely's (within 1e-9 m), 0 inside an
    obstacle (the occupancy grid's cells), and the robot collides at a centre exactly when its
    distance is at most radius + margin (checked on the centres within 2 cm of that, both ways)."""
    import shapely

    robot = RobotConfig()
    gap, origin = world.clearance(1, 0.05, robot=robot)
    occupied, same = world.occupancy(1, 0.05, 0.0, robot=robot)
    assert gap.shape == occupied.shape and np.array_equal(origin, same) and gap.max() == 1.0
    assert np.array_equal(gap == 0.0, occupied)
    rng = np.random.default_rng(0)
    i, j = np.divmod(rng.choice(gap.size, 2000, replace=False), gap.shape[1])
    x, y = origin[0] + (j + 0.5) * 0.05, origin[1] + (i + 0.5) * 0.05
    truth = np.minimum(shapely.distance(world.footprints(1, robot), shapely.points(x, y)), 1.0)
    assert np.abs(truth - gap[i, j]).max() < 1e-9
    keep = robot.radius + world.margin
    near = np.flatnonzero(np.abs(gap[i, j] - keep) < 0.02)[:60]
    assert len(near) >= 20
    hits = [world.robot_collides(x[n], y[n], 0.4, 1, robot) for n in near]
    assert hits == [bool(gap[i[n], j[n]] <= keep) for n in near] and any(hits) and not all(hits)
    with pytest.raises(UsageError, match="cap = 0"):
        world.clearance(1, 0.05, 0)


def test_occupancy_rejects_bad_values(world):
    with pytest.raises(UsageError, match="resolution = 0"):
        world.occupancy(0, 0)
    with pytest.raises(UsageError, match="inflate = -0.1"):
        world.occupancy(0, 0.05, -0.1)


# -- ray-cast depth ------------------------------------------------------------------------------

def test_ray_depth_facing_a_wall_is_the_distance_to_it(two_floor, world):
    x0, y0, x1, y1 = _strip(two_floor)
    x, y = NORTH_X, (y0 + y1) / 2
    assert all(abs(d.center[0] - x) > 1.0 for d in two_floor.doors if abs(d.center[1] - y1) < 0.2)
    level = RobotConfig(camera_pitch_deg=0.0)
    T = T_world_camera(x, y, np.pi / 2, 0.0, level)  # facing +y, straight at the wall face y = y1
    assert np.allclose(T[:3, 2], (0.0, 1.0, 0.0)) and np.allclose(T[:3, 1], (0.0, 0.0, -1.0))
    intr = camera("femto-bolt", (160, 144))
    depth = world.ray_depth(T, intr)
    assert depth.shape == (144, 160) and depth.dtype == np.float32
    assert np.abs(depth - (y1 - y)).max() < 1e-3
    assert not np.abs(depth - (y1 - y + 0.002)).max() < 1e-3  # a 2 mm error is caught
    coarse = world.ray_depth(T, intr, stride=7)
    assert coarse.shape == (21, 23) and np.array_equal(coarse, depth[::7, ::7])


def test_ray_depth_sees_meshes_not_the_stairwell_blocker(two_floor, world):
    s = two_floor.stairs[0]
    (x0, y0), (x1, y1) = s.opening
    down = RobotConfig(camera_pitch_deg=-90.0)
    upper = two_floor.floors[1].elevation
    T = T_world_camera((x0 + x1) / 2, (y0 + y1) / 2, 0.0, upper, down)
    intr = camera("femto-bolt", (32, 28))
    centre = world.ray_depth(T, intr)[14, 16]
    # Through the hole onto the flight's steps, below the upper floor's surface.
    assert down.camera_height < centre < down.camera_height + upper


def test_ray_depth_is_zero_beyond_the_far_plane(two_floor, world):
    x0, y0, x1, y1 = _strip(two_floor)
    T = T_world_camera(NORTH_X, y1 - 0.6, np.pi / 2, 0.0, RobotConfig(camera_pitch_deg=0.0))
    intr = camera("femto-bolt", (16, 16))
    assert np.allclose(world.ray_depth(T, intr, zfar=0.7), 0.6, atol=1e-3)
    assert np.all(world.ray_depth(T, intr, zfar=0.5) == 0.0)
    with pytest.raises(UsageError, match="stride = 0"):
        world.ray_depth(T, intr, stride=0)


def test_a_scene_read_back_from_disk_builds_the_same_world(two_floor, world, tmp_path):
    from scenes.io import read_scene, write_scene

    write_scene(two_floor, tmp_path)
    with World(read_scene(tmp_path)) as again:
        assert [o.name for o in again.obstacles] == [o.name for o in world.obstacles]
        assert np.allclose([o.center for o in again.obstacles], [o.center for o in world.obstacles], atol=1e-6)
        assert np.allclose([o.half_extents for o in again.obstacles], [o.half_extents for o in world.obstacles],
                           atol=1e-6)


def test_structure_that_is_not_made_of_boxes_is_refused(two_floor):
    ball = trimesh.creation.icosphere(radius=0.2)
    ball.apply_translation((3.0, 5.8, 1.0))
    doors = trimesh.util.concatenate([two_floor.structure_meshes["F0/door"], ball])
    broken = dataclasses.replace(two_floor, structure_meshes={**two_floor.structure_meshes, "F0/door": doors})
    with pytest.raises(HarnessError, match="structure mesh 'F0/door': a part with bounds .* is not an axis-aligned box"):
        World(broken)


def test_ray_cast_instances_are_the_rendered_instance_image(generated, rendered):
    """sim.raycast.InstanceRays against the instance images of the session's rendered flat (EGL),
    whole and through a window."""
    from scenes import ApartmentSpec
    from sensors.dataset import DatasetReader
    from simharness.sim.raycast import InstanceRays
    from simharness.sim.render_dataset import RenderConfig

    spec = ApartmentSpec(seed=1, floors=1, rooms=3)  # test_places and test_mesh_layer read the same dataset
    reader = DatasetReader(rendered.get(spec, (160, 120), RenderConfig(renderer="egl", robot=RobotConfig(fps=1.0))))
    labels = [reader.labels(i).instance for i in range(len(reader))]
    i = int(np.argmax([len(np.unique(x)) for x in labels]))  # the frame that sees the most objects
    rays = InstanceRays(generated.one(spec))
    T = reader.frame(i).T_world_camera
    cast = rays.image(T, reader.intrinsics)
    window = rays.image(T, reader.intrinsics, (40, 20, 120, 90))
    assert cast.dtype == np.uint16 and cast.shape == (120, 160) and len(np.unique(cast)) >= 4
    assert (cast == labels[i]).mean() > 0.98
    assert np.array_equal(window[20:90, 40:120], cast[20:90, 40:120]) and window.sum() == window[20:90, 40:120].sum()
    assert not rays.image(T, reader.intrinsics, (170, 0, 190, 10)).any()  # a window off the image casts nothing
    assert not rays.image(T, reader.intrinsics, zfar=0.1).any()  # nothing within 10 cm
