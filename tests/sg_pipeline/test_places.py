"""Tests of `sg_pipeline.places`: the 2D free map, the GVD graph, its connectivity and floors.

Synthetic occupancy grids give exact answers (a two-room box with a door, and the same box with
the door walled up, whose graph must fall apart); a rendered apartment checks places against the
ground-truth walls and objects.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from scipy import ndimage

from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.mesh_layer import FREE, OCCUPIED, MeshConfig, SemanticTSDF, VoxelGrid
from sg_pipeline.places import PlacesConfig, build_places, estimate_floors, floor_map, ridge, thin

VS = 0.05


def two_rooms(door: bool) -> VoxelGrid:
    """A 7 x 3 m room ([0.5, 7.5] x [0.5, 3.5], floor at z = 0) split at x = 4 by a wall with (or
    without) a 0.9 m door; unknown outside the walls."""
    nx_, ny_, nz = 160, 80, 40
    origin = np.array([0.0, 0.0, -VS])  # layer 0 holds the floor surface, [-0.05, 0)
    x = (np.arange(nx_) + 0.5) * VS
    y = (np.arange(ny_) + 0.5) * VS
    X, Y = np.meshgrid(x, y, indexing="ij")
    inside = (X > 0.5) & (X < 7.5) & (Y > 0.5) & (Y < 3.5)
    shell = (X > 0.4) & (X < 7.6) & (Y > 0.4) & (Y < 3.6) & ~inside
    wall = inside & (np.abs(X - 4.0) < 0.1)
    if door:
        wall &= np.abs(Y - 2.0) > 0.45
    states = np.zeros((nx_, ny_, nz), np.int8)
    states[inside & ~wall] = FREE
    states[shell | wall] = OCCUPIED
    states[:, :, 0][inside] = OCCUPIED
    return VoxelGrid(origin, VS, states)


def test_two_rooms_with_a_door_make_one_connected_graph():
    grid = two_rooms(door=True)
    cfg = PlacesConfig()
    g = build_places(grid, [0.0], cfg)
    G = g.to_networkx()
    assert len(g.positions) >= 6
    assert nx.is_connected(G)
    np.testing.assert_array_equal(g.positions[:, 2], 0.0)
    np.testing.assert_array_equal(g.floor, 0)
    # Every place and edge keeps the robot's clearance, and the clearance is the distance field's.
    assert g.clearance.min() >= cfg.min_clearance and g.edge_clearance.min() >= cfg.min_clearance
    fm = floor_map(grid, 0.0, cfg)
    cells = np.floor((g.positions[:, :2] - fm.origin) / fm.resolution).astype(int)
    assert fm.free[tuple(cells.T)].all()
    edt = ndimage.distance_transform_edt(fm.free, sampling=VS)
    np.testing.assert_allclose(g.clearance, edt[tuple(cells.T)])
    # Edge clearance never exceeds the clearance of its end nodes.
    assert np.all(g.edge_clearance <= np.minimum(*g.clearance[g.edges].T) + 1e-12)
    # Places lie inside the rooms, min_clearance from the walls (less half a cell: distances are
    # between cell centres), or in the door.
    p = g.positions
    margin = 0.5 + cfg.min_clearance - VS / 2 - 1e-9
    assert np.all((p[:, 0] > margin) & (p[:, 0] < 8 - margin) & (p[:, 1] > margin) & (p[:, 1] < 4 - margin))
    at_wall = np.abs(p[:, 0] - 4.0) < 0.1 + cfg.min_clearance - VS / 2 - 1e-6  # the wall is 0.2 m thick
    assert np.all(np.abs(p[at_wall, 1] - 2.0) < 0.45 - cfg.min_clearance + VS / 2 + 1e-9)
    path = nx.shortest_path(G, int(np.argmin(p[:, 0])), int(np.argmax(p[:, 0])))
    assert np.abs(p[path, 1] - 2.0).min() < 0.15  # the way between the rooms is through the door
    # Sparse: consecutive places about node_spacing apart, never much further.
    lengths = np.array([d["length"] for *_, d in G.edges(data=True)])
    assert lengths.max() <= 1.5 * cfg.node_spacing


def test_walled_up_door_splits_the_graph():
    g = build_places(two_rooms(door=False), [0.0])
    parts = list(nx.connected_components(g.to_networkx()))
    assert len(parts) == 2
    for part in parts:
        x = g.positions[sorted(part), 0]
        assert np.all(x < 4.0) or np.all(x > 4.0)


def test_ridge_is_the_medial_axis_of_a_corridor():
    # A 1 m wide corridor along x: its GVD is the centre line y = 0.5 m.
    free = np.zeros((60, 22), bool)
    free[1:-1, 1:-1] = True
    from sg_pipeline.places import FloorMap
    fm = FloorMap(np.zeros(2), VS, free, ndimage.distance_transform_edt(free, sampling=VS))
    cells = np.argwhere(thin(ridge(fm, 0.25)))
    x, y = ((cells + 0.5) * VS).T
    middle = (x > 0.6) & (x < 2.4)  # away from the corner bisectors at the ends
    assert middle.sum() >= 30
    assert np.all(np.abs(y[middle] - 0.55) <= VS)


def test_estimate_floors():
    poses = np.repeat(np.eye(4)[None], 6, axis=0)
    poses[:, 2, 3] = [1.2, 1.25, 1.18, 4.2, 4.22, 4.19]
    np.testing.assert_allclose(estimate_floors(poses, camera_height=1.2), [0.0, 3.0], atol=0.03)
    grid = two_rooms(door=True)
    poses2 = poses[:3].copy()
    poses2[:, :2, 3] = [[2.0, 2.0], [5.0, 2.0], [1.0, 1.0]]
    assert estimate_floors(poses2, free_space=grid)[0] == pytest.approx(-VS / 2)
    with pytest.raises(PipelineError, match="camera_height or free_space"):
        estimate_floors(poses2)
    with pytest.raises(PipelineError, match=r"poses are \(4, 4\)"):
        estimate_floors(np.eye(4))


def test_a_floor_seen_too_briefly_takes_the_camera_height_the_others_show():
    grid = two_rooms(door=True)  # 2 m of layers: a floor 3 m up has no surface in it at all
    poses = np.repeat(np.eye(4)[None], 4, axis=0)
    poses[:, :2, 3] = [[2.0, 2.0], [5.0, 2.0], [2.0, 2.0], [5.0, 3.0]]
    poses[:, 2, 3] = [1.2, 1.2, 4.2, 4.3]
    floor, upper = estimate_floors(poses, free_space=grid)
    assert floor == pytest.approx(-VS / 2) and upper == pytest.approx(4.25 - (1.2 + VS / 2))
    # With no floor seen anywhere there is no camera height to take: as before, an error naming them.
    grid.states[:, :, 0] = FREE
    with pytest.raises(PipelineError, match=r"no occupied voxel below the cameras at z 1\.20\.\.1\.20 m"):
        estimate_floors(poses, free_space=grid)


def test_guards():
    grid = two_rooms(door=True)
    with pytest.raises(PipelineError, match="band"):
        floor_map(grid, 10.0)
    with pytest.raises(ConfigError, match="integer multiple"):
        floor_map(grid, 0.0, PlacesConfig(resolution=0.07))
    with pytest.raises(ConfigError, match="min_clearance = -1"):
        PlacesConfig(min_clearance=-1)
    with pytest.raises(ConfigError, match="band"):
        PlacesConfig(band=(1.0, 0.5))
    with pytest.raises(PipelineError, match="no floor_heights"):
        build_places(grid)
    # A coarser map: blocks of 2 x 2 voxels.
    fm = floor_map(grid, 0.0, PlacesConfig(resolution=0.1))
    assert fm.resolution == pytest.approx(0.1) and fm.free.shape == (80, 40)


# --- a rendered apartment ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def apartment(generated, dataset_folder):
    from scenes import ApartmentSpec
    from sensors.dataset import DatasetReader

    # The session's dataset (tests/conftest.py): test_mesh_layer renders the same one.
    spec = ApartmentSpec(seed=1, floors=1, rooms=3)
    scene = generated.one(spec)
    reader = DatasetReader(dataset_folder(spec, (160, 120)))
    # Rays of every 2nd pixel at 160x120 match the ray density of the default every 4th at 320x240.
    tsdf = SemanticTSDF(MeshConfig(free_pixel_stride=2), reader.intrinsics, 1)
    for i in range(len(reader)):
        tsdf.integrate(reader.frame(i))
    return scene, tsdf.free_space()


def test_apartment_places(apartment, capsys):
    scene, grid = apartment
    cfg = PlacesConfig()
    g = build_places(grid, config=cfg)  # floors estimated from the camera poses
    assert len(g.floor_heights) == 1 and abs(g.floor_heights[0] - scene.floors[0].elevation) <= VS
    h = g.floor_heights[0]
    assert len(g.positions) >= 15
    assert g.clearance.min() >= cfg.min_clearance > 0
    # No place inside a true wall or object at the robot's heights.
    boxes = [np.array(w.aabb) for w in scene.walls] + [o.aabb for o in scene.objects]
    lo_z, hi_z = h + cfg.band[0], h + cfg.band[1]
    gap = np.full(len(g.positions), np.inf)
    for lo, hi in boxes:
        if hi[2] < lo_z or lo[2] > hi_z:
            continue
        out = np.maximum(np.maximum(lo[:2] - g.positions[:, :2], g.positions[:, :2] - hi[:2]), 0)
        gap = np.minimum(gap, np.linalg.norm(out, axis=1))
    assert np.all(gap > 0)
    # Clearance is the free map's distance field at the place.
    fm = floor_map(grid, h, cfg)
    cells = np.floor((g.positions[:, :2] - fm.origin) / fm.resolution).astype(int)
    np.testing.assert_allclose(g.clearance, ndimage.distance_transform_edt(fm.free, sampling=fm.resolution)[
        tuple(cells.T)])
    # Connected: the places are the region of cells with the robot's clearance that it drove through
    # (pockets seen over furniture, like the inside of the bathtub, are out of reach).
    region, _ = ndimage.label(fm.free & (fm.distance >= cfg.min_clearance), structure=np.ones((3, 3)))
    G = g.to_networkx()
    parts = list(nx.connected_components(G))
    regions = {int(region[tuple(cells[i])]) for i in range(len(cells))}
    assert len(parts) == len(regions) == 1 and nx.is_connected(G)
    cams = np.floor((grid.camera_poses[:, :2, 3] - fm.origin) / fm.resolution).astype(int)
    assert regions == {np.bincount(region[tuple(cams.T)]).argmax()}
    # Without the reachability filter the places are a superset: the filter only drops pockets out of
    # reach (this apartment of the new homes has none; the bathtub pocket of the old one made them a second part).
    every = build_places(grid, config=PlacesConfig(reachable_only=False))
    assert len(every.positions) >= len(g.positions) and nx.number_connected_components(every.to_networkx()) >= 1
    assert {tuple(p) for p in np.round(g.positions, 6)} <= {tuple(p) for p in np.round(every.positions, 6)}
    with capsys.disabled():
        print(f"\napartment places: {len(g.positions)} places, {len(g.edges)} edges, {len(parts)} components "
              f"({nx.number_connected_components(every.to_networkx())} without the reachability filter), floor at {h:.3f} m, clearance {g.clearance.min():.2f}.."
              f"{g.clearance.max():.2f} m, closest true wall/object {gap.min():.2f} m")
