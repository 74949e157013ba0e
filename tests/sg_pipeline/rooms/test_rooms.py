"""Tests of `sg_pipeline.rooms`: the structure map, the clearance filtration, the two room rules,
the watershed, polygons, adjacency and `RoomSegmentation.room_at`.

Hand-built occupancy grids (0.05 m voxels, origin at 0) give exact answers: two 4 x 4 m rooms with
0.1 m walls side by side, a door in the wall between them (the wall above it, from 2.1 m, is the
lintel), a ceiling at 2.5 m, unknown space outside the building. Each guard is shown to change
the answer on an input built to break it: furniture that narrows a room, a door too wide to be one,
a band that reaches the lintel.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely

from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.mesh_layer import FREE, OCCUPIED, UNKNOWN, VoxelGrid
from sg_pipeline.rooms import RoomsConfig, segment_rooms, split_by_function, structure_map

VS = 0.05
NO_OBJECTS = np.zeros((0, 3), np.int64)
#: Interiors of the two rooms, metres: A = [0.6, 4.6) x [0.6, 4.6), B = [4.7, 8.7) x [0.6, 4.6);
#: the wall between them is x in [4.6, 4.7). The door is centred on y = 2.6.
A = (0.6, 4.6, 0.6, 4.6)
B = (4.7, 8.7, 0.6, 4.6)
INTERIOR = 16.0
DOOR_Y = 2.6


def c(m: float) -> int:
    """Metres -> voxel index (origin 0)."""
    return round(m / VS)


def storey(states: np.ndarray, floor_z: float, ceiling_z: float, x0: float, x1: float, y0: float, y1: float,
           walls: tuple[tuple[float, float | None], ...] = (), lintel: float = 2.1) -> None:
    """A box of interior [x0, x1) x [y0, y1) metres in `states`: 0.1 m walls all round, full height;
    the floor slab one voxel at `floor_z`, free space above it up to the occupied ceiling at
    `ceiling_z`. `walls` are (x, door width or None) partition walls at [x, x + 0.1) with a door
    centred on y = DOOR_Y, open from the floor up to `lintel` metres above it."""
    kf, kc, w = c(floor_z), c(ceiling_z), c(0.1)
    states[c(x0) - w:c(x1) + w, c(y0) - w:c(y1) + w, kf:kc + 1] = OCCUPIED
    states[c(x0):c(x1), c(y0):c(y1), kf + 1:kc] = FREE
    for x, door in walls:
        states[c(x):c(x) + w, c(y0):c(y1), kf:kc + 1] = OCCUPIED
        if door is not None:
            states[c(x):c(x) + w, c(DOOR_Y - door / 2):c(DOOR_Y + door / 2), kf + 1:kf + c(lintel)] = FREE


def two_rooms(door: float | None = 0.9, second_storey: bool = False, lintel: float = 2.1) -> np.ndarray:
    """States of rooms A and B joined by a door of width `door` metres (None: walled up); with
    `second_storey`, one open 8.1 x 4 m room above them, floor slab at 2.9 m, ceiling at 5.4 m."""
    states = np.full((216, 144, 112 if second_storey else 52), UNKNOWN, np.int8)
    storey(states, 0.0, 2.5, A[0], B[1], A[2], A[3], walls=((A[1], door),), lintel=lintel)
    if second_storey:
        storey(states, 2.9, 5.4, A[0], B[1], A[2], A[3])
    return states


def grid(states: np.ndarray) -> VoxelGrid:
    return VoxelGrid(np.zeros(3), VS, states)


def add_bench(states: np.ndarray, thickness: float = 0.2) -> np.ndarray:
    """A long low obstacle in room A (occupied up to 1.0 m) at x in [2.5, 2.5 + thickness), from the
    wall at y = 0.6 to y = 3.8: it leaves a 0.8 m gap to the wall at y = 4.6. Returns its occupied
    voxels' lattice indices."""
    box = (slice(c(2.5), c(2.5 + thickness)), slice(c(0.6), c(3.8)), slice(1, c(1.0)))
    states[box] = OCCUPIED
    return np.argwhere(states[box] == OCCUPIED) + [box[0].start, box[1].start, box[2].start]


def shoelace(poly: np.ndarray) -> float:
    x, y = poly.T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_two_rooms_joined_by_a_door():
    seg = segment_rooms(grid(two_rooms()), NO_OBJECTS, [0.0])
    assert [(r.index, r.floor, r.elevation) for r in seg.rooms] == [(0, 0, 0.0), (1, 0, 0.0)]
    assert seg.adjacency == [(0, 1)]
    door_half = 0.9 * 0.1 / 2  # each room takes its half of the doorway
    fr = seg.floors[0]
    assert fr.threshold is None  # persistence rule
    for r, (x0, x1, y0, y1) in zip(seg.rooms, (A, B)):
        assert r.area == pytest.approx(INTERIOR + door_half, rel=1e-9)
        assert (fr.labels == r.index).sum() * VS * VS == pytest.approx(r.area)
        # Born at the middle of the room, 2 m (40 cells) from the walls.
        assert r.clearance == pytest.approx(2.0)
        assert abs(r.peak[0] - (x0 + x1) / 2) <= VS and abs(r.peak[1] - (y0 + y1) / 2) <= VS
        # The polygon lies in the room (and its half of the doorway), counter-clockwise, of the room's area.
        p = r.polygon
        assert p.shape[1] == 2 and len(p) == 8  # a rectangle with a notch for the half doorway
        # Its outline is half a cell out from its cells, into the wall faces' cells.
        assert np.all((p[:, 0] >= min(x0, 4.65) - VS / 2 - 1e-9) & (p[:, 0] <= max(x1, 4.65) + VS / 2 + 1e-9))
        assert np.all((p[:, 1] >= y0 - VS / 2 - 1e-9) & (p[:, 1] <= y1 + VS / 2 + 1e-9))
        ring = shapely.Polygon(p)
        assert shoelace(p) == pytest.approx(r.area + ring.length * VS / 2, rel=0.01)
        assert shapely.contains_xy(shapely.Polygon(p), *r.peak)
        np.testing.assert_allclose(r.position, [(x0 + x1) / 2, (y0 + y1) / 2, 0.0], atol=0.11)
    # The older room never merges; the other dies at the door's saddle, 0.45 m (half its width).
    assert math.isinf(seg.rooms[0].persistence)
    assert seg.rooms[1].persistence == pytest.approx(2.0 - 0.45)
    # The boundary runs down the middle of the doorway.
    door = fr.labels[c(4.6):c(4.7), c(DOOR_Y - 0.45):c(DOOR_Y + 0.45)]
    assert (door[0] == 0).all() and (door[1] == 1).all()
    # Walls and unknown space are in no room; the clearance there is 0.
    assert (fr.labels[c(4.6):c(4.7), :c(DOOR_Y - 0.45)] == -1).all()
    assert (fr.labels[:c(0.6)] == -1).all() and (fr.clearance[:c(0.6)] == 0).all()
    assert set(np.unique(fr.labels).tolist()) == {-1, 0, 1}


def test_room_at():
    seg = segment_rooms(grid(two_rooms()), NO_OBJECTS, [0.0])
    pts = np.array([
        [2.0, 2.0], [1.0, 4.0],  # inside A
        [6.0, 2.0], [8.5, 0.7],  # inside B
        [4.62, 1.0],  # on the middle wall, nearer A's cells
        [4.68, 1.0],  # on the middle wall, nearer B's cells
        [0.55, 2.0], [8.75, 4.0],  # on outer walls
        [9.5, 2.0],  # outside the building, 0.85 m from B's cells
        [10.5, 2.0], [2.0, 6.5],  # unknown space more than 1 m from any room
        [-1.0, 2.0], [20.0, 2.0],  # outside the map
    ])
    assert seg.room_at(pts, 0).tolist() == [0, 0, 1, 1, 0, 1, 0, 1, 1, -1, -1, -1, -1]
    assert seg.room_at(pts[[0, 8]], 0, max_distance=0.5).tolist() == [0, -1]
    # Per-point floors; a floor the segmentation does not have gives -1.
    assert seg.room_at(pts[[0, 2, 2]], np.array([0, 0, 1])).tolist() == [0, 1, -1]
    assert seg.room_at(np.zeros((0, 2)), 0).tolist() == []


def test_structure_map_marks_walls_not_doorways_nor_labelled_objects():
    states = two_rooms()
    bench = add_bench(states)
    g = grid(states)
    s, seen = structure_map(g, NO_OBJECTS, 0.0)
    assert s.shape == seen.shape == states.shape[:2]
    # Observed: the building's footprint, walls included.
    assert seen.sum() == (c(B[1]) - c(A[0]) + 4) * (c(A[3]) - c(A[2]) + 4)
    x_wall, x_bench, y_door = c(4.6), c(2.55), c(DOOR_Y)
    assert s[x_wall, c(1.0)] and s[c(0.55), c(2.0)]  # partition and outer walls
    assert not s[x_wall, y_door] and not s[c(2.0), c(2.0)]  # the doorway (lintel above the band), the floor
    assert s[x_bench, c(2.0)]  # unlabelled furniture is structure
    s_obj, _ = structure_map(g, bench, 0.0)
    assert not s_obj[x_bench, c(2.0)]  # labelled, it is not
    assert s.sum() - s_obj.sum() == c(0.2) * c(3.2)  # exactly the bench's footprint is released
    # A band reaching the lintel closes the doorway.
    s_high, _ = structure_map(g, NO_OBJECTS, 0.0, RoomsConfig(band=(0.1, 2.3)))
    assert s_high[x_wall, y_door]
    # The band must overlap the grid.
    with pytest.raises(PipelineError, match=r"floor at 10\.000 m: its room band \(0\.1, 1\.9\) m lies outside"):
        structure_map(g, NO_OBJECTS, 10.0)
    with pytest.raises(PipelineError, match="lies outside the voxel grid's z range"):
        segment_rooms(g, NO_OBJECTS, [0.0, 10.0])


def test_labelled_furniture_does_not_split_a_room_unlabelled_furniture_does():
    states = two_rooms()
    bench = add_bench(states)
    seg = segment_rooms(grid(states), bench, [0.0])
    assert len(seg.rooms) == 2 and seg.adjacency == [(0, 1)]
    # The bench's footprint is free space of room A: the room keeps its whole area.
    assert [r.area for r in seg.rooms] == pytest.approx([INTERIOR + 0.045] * 2)
    assert seg.room_at([[2.6, 2.0], [2.0, 2.0], [3.0, 2.0]], 0).tolist() == [0, 0, 0]

    # Without the object labels the bench is structure and its 0.8 m gap reads as a door.
    seg = segment_rooms(grid(states), NO_OBJECTS, [0.0])
    assert len(seg.rooms) == 3
    # Room B (born at 2 m) is now the oldest; A's halves (1.9 m wide, born near 0.95 m) follow.
    assert seg.rooms[0].clearance == pytest.approx(2.0)
    assert all(0.95 - 1e-9 <= r.clearance <= 1.01 for r in seg.rooms[1:])
    west, east = seg.room_at([[1.5, 2.0], [3.5, 2.0]], 0)
    assert {int(west), int(east)} == {1, 2}
    assert seg.room_at([[6.0, 2.0]], 0).tolist() == [0]
    bench_area = 0.2 * 3.2
    assert sum(r.area for r in seg.rooms[1:]) == pytest.approx(INTERIOR + 0.045 - bench_area)
    assert seg.adjacency == sorted([(0, int(east)), (1, 2)])


def test_object_margin_claims_the_voxels_behind_a_labelled_surface():
    # A 0.15 m (3 voxel) bench whose labels cover only its two long faces: the middle voxels carry
    # no label. Grown by one voxel the labels claim them; with no margin they stay structure.
    states = two_rooms()
    bench = add_bench(states, thickness=0.15)
    faces = bench[bench[:, 0] != c(2.5) + 1]
    assert len(faces) == 2 * len(bench) // 3
    assert len(segment_rooms(grid(states), faces, [0.0]).rooms) == 2
    assert len(segment_rooms(grid(states), faces, [0.0], RoomsConfig(object_margin_voxels=0)).rooms) == 3
    assert len(segment_rooms(grid(states), bench, [0.0], RoomsConfig(object_margin_voxels=0)).rooms) == 2


def test_door_rule_merges_rooms_joined_by_an_opening_wider_than_a_door():
    wide = grid(two_rooms(door=1.6))  # saddle 0.8 m > max_door_clearance 0.55 m
    seg = segment_rooms(wide, NO_OBJECTS, [0.0])
    assert len(seg.rooms) == 1 and seg.adjacency == []
    assert seg.rooms[0].area == pytest.approx(2 * INTERIOR + 1.6 * 0.1)
    assert seg.room_at([[2.0, 2.0], [6.0, 2.0]], 0).tolist() == [0, 0]
    seg = segment_rooms(wide, NO_OBJECTS, [0.0], RoomsConfig(max_door_clearance=0.9))
    assert len(seg.rooms) == 2 and seg.adjacency == [(0, 1)]
    assert seg.rooms[1].persistence == pytest.approx(2.0 - 0.8)
    # The other way round: a 0.9 m door (saddle 0.45 m) above a 0.4 m limit is no door either.
    seg = segment_rooms(grid(two_rooms()), NO_OBJECTS, [0.0], RoomsConfig(max_door_clearance=0.4))
    assert len(seg.rooms) == 1


def test_band_below_the_lintel_keeps_doors_open():
    g = grid(two_rooms())
    seg = segment_rooms(g, NO_OBJECTS, [0.0])
    assert len(seg.rooms) == 2 and seg.adjacency == [(0, 1)]
    # A band reaching over 2.1 m takes in the lintel: the doorway becomes wall.
    seg = segment_rooms(g, NO_OBJECTS, [0.0], RoomsConfig(band=(0.1, 2.3)))
    assert len(seg.rooms) == 2 and seg.adjacency == []
    assert [r.area for r in seg.rooms] == pytest.approx([INTERIOR, INTERIOR])
    # The same as a walled-up door.
    seg = segment_rooms(grid(two_rooms(door=None)), NO_OBJECTS, [0.0])
    assert len(seg.rooms) == 2 and seg.adjacency == []
    # A lintel inside the default band (a 1.5 m high opening) closes the door as well.
    seg = segment_rooms(grid(two_rooms(lintel=1.5)), NO_OBJECTS, [0.0])
    assert len(seg.rooms) == 2 and seg.adjacency == []


def test_adjacency_needs_min_contact():
    g = grid(two_rooms())  # the rooms touch along the 0.9 m doorway
    assert segment_rooms(g, NO_OBJECTS, [0.0], RoomsConfig(min_contact=0.9)).adjacency == [(0, 1)]
    assert segment_rooms(g, NO_OBJECTS, [0.0], RoomsConfig(min_contact=0.95)).adjacency == []


def test_min_peak_min_persistence_and_min_area():
    g = grid(two_rooms())
    # Peaks of 2 m: a 2.05 m minimum leaves no room.
    assert segment_rooms(g, NO_OBJECTS, [0.0], RoomsConfig(min_peak=2.05)).rooms == []
    assert segment_rooms(g, NO_OBJECTS, [0.0], RoomsConfig(min_peak=2.0)).adjacency == [(0, 1)]
    # Room B lives 1.55 m: with 1.6 m required it is part of room A.
    seg = segment_rooms(g, NO_OBJECTS, [0.0], RoomsConfig(min_persistence=1.6))
    assert len(seg.rooms) == 1 and seg.rooms[0].area == pytest.approx(2 * INTERIOR + 0.09)
    # Rooms smaller than min_area after growing join no room: their cells stay unlabelled.
    seg = segment_rooms(g, NO_OBJECTS, [0.0], RoomsConfig(min_area=16.1))
    assert seg.rooms == [] and (seg.floors[0].labels == -1).all()
    assert seg.room_at([[2.0, 2.0]], 0).tolist() == [-1]


def test_plateau_rule():
    cfg = RoomsConfig(rule="plateau")
    seg = segment_rooms(grid(two_rooms()), NO_OBJECTS, [0.0], cfg)
    fr = seg.floors[0]
    assert len(seg.rooms) == 2 and seg.adjacency == [(0, 1)]
    assert [r.area for r in seg.rooms] == pytest.approx([INTERIOR + 0.045] * 2)
    # Thresholds from the 2 m peak down to one step, descending.
    np.testing.assert_allclose(fr.levels, np.arange(40, 0, -1) * 0.05)
    counts = dict(zip(np.round(fr.levels, 2).tolist(), fr.counts.tolist()))
    # Near the peaks the components are too small to count; two rooms down to the door's saddle; one below.
    assert [counts[v] for v in (2.0, 1.9, 1.85, 1.0, 0.5, 0.45, 0.1, 0.05)] == [0, 0, 2, 2, 2, 1, 1, 1]
    # Within (0.1, 1.0) the longest constant run is 2 rooms over [0.5, 1.0]: its lowest threshold.
    assert cfg.plateau_range[0] <= fr.threshold <= cfg.plateau_range[1]
    assert fr.threshold == pytest.approx(0.5)
    # The plateau rule reads the same for a door too wide for the persistence rule.
    seg = segment_rooms(grid(two_rooms(door=1.6)), NO_OBJECTS, [0.0], RoomsConfig(rule="plateau",
                                                                                  plateau_range=(0.85, 1.2)))
    assert len(seg.rooms) == 2 and seg.floors[0].threshold == pytest.approx(0.85)
    # Above the peaks there is no plateau: no threshold, no room.
    seg = segment_rooms(grid(two_rooms()), NO_OBJECTS, [0.0], RoomsConfig(rule="plateau", plateau_range=(2.5, 3.0)))
    assert seg.floors[0].threshold is None and seg.rooms == []


def test_two_floors():
    g = grid(two_rooms(second_storey=True))
    seg = segment_rooms(g, NO_OBJECTS, [0.0, 2.9])
    assert [(r.index, r.floor, r.elevation) for r in seg.rooms] == [(0, 0, 0.0), (1, 0, 0.0), (2, 1, 2.9)]
    assert [r.area for r in seg.rooms] == pytest.approx([INTERIOR + 0.045, INTERIOR + 0.045, 8.1 * 4.0])
    assert seg.rooms[2].position[2] == 2.9
    assert seg.adjacency == [(0, 1)]
    assert len(seg.floors) == 2
    assert set(np.unique(seg.floors[1].labels).tolist()) == {-1, 2}
    assert seg.room_at([[2.0, 2.0], [6.0, 2.0], [2.0, 2.0], [6.0, 2.0]], [0, 0, 1, 1]).tolist() == [0, 1, 2, 2]
    # Floors are numbered as given.
    seg = segment_rooms(g, NO_OBJECTS, [2.9, 0.0])
    assert [(r.floor, r.elevation) for r in seg.rooms] == [(0, 2.9), (1, 0.0), (1, 0.0)]
    assert seg.adjacency == [(1, 2)]
    # No floor heights, no rooms.
    seg = segment_rooms(g, NO_OBJECTS, [])
    assert seg.rooms == [] and seg.floors == [] and seg.adjacency == []


def test_nothing_observed_gives_no_rooms():
    g = grid(np.zeros((40, 40, 52), np.int8))
    seg = segment_rooms(g, NO_OBJECTS, [0.0])
    assert seg.rooms == [] and len(seg.floors[0].levels) == 0 and (seg.floors[0].labels == -1).all()
    assert seg.room_at([[1.0, 1.0]], 0).tolist() == [-1]


@pytest.mark.parametrize("kwargs, message", [
    ({"rule": "hydra"}, "RoomsConfig.rule = 'hydra': must be one of persistence, plateau"),
    ({"band": (1.9, 0.1)}, r"RoomsConfig.band = \(1.9, 0.1\): need 0 <= low < high"),
    ({"band": (-0.1, 1.9)}, r"RoomsConfig.band = \(-0.1, 1.9\)"),
    ({"band": (0.5, 0.5)}, r"RoomsConfig.band = \(0.5, 0.5\)"),
    ({"min_area": -1.0}, r"RoomsConfig.min_area = -1.0: must be >= 0"),
    ({"min_area": math.nan}, r"RoomsConfig.min_area = nan: must be >= 0"),
    ({"min_contact": -0.1}, r"RoomsConfig.min_contact = -0.1"),
    ({"min_persistence": math.inf}, r"RoomsConfig.min_persistence = inf"),
    ({"max_door_clearance": -0.5}, r"RoomsConfig.max_door_clearance = -0.5"),
    ({"min_peak": -0.3}, r"RoomsConfig.min_peak = -0.3"),
    ({"plateau_range": (1.0, 0.1)}, r"RoomsConfig.plateau_range = \(1.0, 0.1\): need 0 < low < high"),
    ({"plateau_range": (0.0, 1.0)}, r"RoomsConfig.plateau_range = \(0.0, 1.0\)"),
    ({"object_margin_voxels": -1}, r"RoomsConfig.object_margin_voxels = -1: must be an integer >= 0"),
    ({"object_margin_voxels": 1.5}, r"RoomsConfig.object_margin_voxels = 1.5: must be an integer >= 0"),
    ({"level_step": 0.0}, r"RoomsConfig.level_step = 0.0: must be in \[0.005, 1\] metres"),
    ({"level_step": 1e-9}, r"RoomsConfig.level_step = 1e-09: must be in \[0.005, 1\] metres"),
    ({"sliver_width": 1e9}, r"RoomsConfig.sliver_width = 1000000000.0: must be at most 2 metres"),
    ({"level_step": math.nan}, r"RoomsConfig.level_step = nan"),
    ({"sliver_width": -0.2}, r"RoomsConfig.sliver_width = -0.2: must be >= 0"),
    ({"min_sliver_area": math.nan}, r"RoomsConfig.min_sliver_area = nan: must be >= 0"),
    ({"min_split_area": -1.0}, r"RoomsConfig.min_split_area = -1.0: must be >= 0"),
    ({"min_function_objects": 0}, r"RoomsConfig.min_function_objects = 0: must be an integer >= 1"),
    ({"min_function_objects": 2.5}, r"RoomsConfig.min_function_objects = 2.5: must be an integer >= 1"),
])
def test_config_validation(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        RoomsConfig(**kwargs)


def test_valid_configs():
    assert RoomsConfig().rule == "persistence"
    RoomsConfig(band=(0.0, 0.1), min_area=0.0, object_margin_voxels=0, plateau_range=(0.05, 0.1))


def test_clearance_is_zero_against_the_grid_edge():
    states = np.zeros((100, 104, 52), np.int8)
    storey(states, 0.0, 2.5, 0.6, 4.6, 0.6, 4.6)
    states[:c(0.6), c(0.6):c(4.6), 1:c(2.5)] = FREE  # free space out to the grid's x = 0 boundary
    seg = segment_rooms(grid(states), NO_OBJECTS, [0.0])
    # The cell at x = 0 borders unobserved space (outside the grid): at most one cell of clearance.
    assert seg.floors[0].clearance[0, c(2.6)] <= VS + 1e-9


def test_the_plateau_rule_skips_one_component_runs_where_the_floor_splits():
    from sg_pipeline.rooms.segmentation import _plateau

    levels = np.round(np.arange(10, 0, -1) * 0.1, 9)  # 1.0 .. 0.1
    counts = np.array([0, 2, 2, 1, 1, 1, 1, 1, 1, 1])
    # The longest run is the single component below the doors' saddles; the rooms are the 2-run.
    assert _plateau(levels, counts, (0.05, 1.0)) == pytest.approx(0.8)
    # Where nothing ever splits, the single component is all there is.
    assert _plateau(levels, np.array([0, 0, 1, 1, 1, 1, 1, 1, 1, 1]), (0.05, 1.0)) == pytest.approx(0.1)
    assert _plateau(levels, np.zeros(10, int), (0.05, 1.0)) is None


def test_stray_voxels_of_depth_noise_are_not_structure():
    states = two_rooms()
    # Specks in room A, as depth noise leaves them: single voxels and tiny clumps at robot height.
    for x, y in ((1.5, 1.5), (2.6, 3.3), (3.4, 1.2), (1.2, 3.8), (2.0, 2.6), (3.8, 2.6), (2.6, 1.0)):
        states[c(x):c(x) + 2, c(y):c(y) + 2, c(0.5):c(0.6)] = OCCUPIED
    clean = segment_rooms(grid(two_rooms()), NO_OBJECTS, [0.0])
    noisy = segment_rooms(grid(states), NO_OBJECTS, [0.0])
    assert len(clean.rooms) == len(noisy.rooms) == 2
    assert [r.area for r in noisy.rooms] == pytest.approx([r.area for r in clean.rooms], abs=0.05)
    # Taken for structure, the specks carve room A into pockets that live 0.1 m (kept at that persistence),
    # and take its open middle: its peak falls from 2 m to under 1 m.
    raw = segment_rooms(grid(states), NO_OBJECTS, [0.0],
                        RoomsConfig(min_structure_voxels=1, min_structure_area=0.0, min_persistence=0.1))
    assert len(raw.rooms) > 2
    raw = segment_rooms(grid(states), NO_OBJECTS, [0.0], RoomsConfig(min_structure_voxels=1, min_structure_area=0.0))
    assert min(r.clearance for r in raw.rooms) < 1.0
    st, _ = structure_map(grid(states), NO_OBJECTS, 0.0, RoomsConfig(min_structure_voxels=1, min_structure_area=0.0))
    assert st[c(1.5), c(1.5)] and not structure_map(grid(states), NO_OBJECTS, 0.0)[0][c(1.5), c(1.5)]


def test_a_doubled_wall_with_a_thin_gap_is_one_wall():
    # Drifted poses draw the partition wall twice, 0.1 m apart: a copy at x in [4.8, 4.9) with the
    # door in it too, and a seen-free sliver between the two.
    states = two_rooms()
    w, kc = c(0.1), c(2.5)
    states[c(4.8):c(4.8) + w, c(A[2]):c(A[3]), 0:kc + 1] = OCCUPIED
    states[c(4.8):c(4.8) + w, c(DOOR_Y - 0.45):c(DOOR_Y + 0.45), 1:c(2.1)] = FREE
    sliver = (c(4.75), c(1.5))
    seg = segment_rooms(grid(states), NO_OBJECTS, [0.0])
    s, _ = structure_map(grid(states), NO_OBJECTS, 0.0)
    # One wall from x = 4.6 to 4.9 away from the door; the doorway stays open.
    assert s[c(4.6):c(4.9), c(1.5)].all() and not s[c(4.6):c(4.9), c(DOOR_Y)].any()
    assert len(seg.rooms) == 2 and seg.adjacency == [(0, 1)]
    assert seg.floors[0].labels[sliver] == -1
    # Each room is its interior and its half of the 0.3 m deep doorway, as if the wall were one.
    door_half = 0.9 * 0.15
    assert sorted(r.area for r in seg.rooms) == pytest.approx([3.8 * 4.0 + door_half, INTERIOR + door_half], abs=0.02)
    # Without the clean-up the sliver is free space that a room grows into along the wall.
    raw = segment_rooms(grid(states), NO_OBJECTS, [0.0], RoomsConfig(sliver_width=0.0))
    assert len(raw.rooms) == 2 and raw.floors[0].labels[sliver] >= 0
    assert sum(r.area for r in raw.rooms) - sum(r.area for r in seg.rooms) == pytest.approx(0.1 * 3.1, abs=0.02)


#: Open plan: rooms A and B as one 8.1 x 4 m space, no wall between them; a kitchen's objects at
#: its west end, a sitting area's at its east end (world (x, y) metres of their centres).
KITCHEN = [("refrigerator", (0.9, 4.2)), ("oven", (2.0, 4.3)), ("counter", (0.8, 2.0))]
LOUNGE = [("couch", (7.5, 2.6)), ("coffee table", (6.6, 2.6)), ("tv stand", (8.4, 1.0))]


def open_plan(objects, config: RoomsConfig = RoomsConfig()):
    states = np.full((216, 144, 52), UNKNOWN, np.int8)
    storey(states, 0.0, 2.5, A[0], B[1], A[2], A[3])
    seg = segment_rooms(grid(states), NO_OBJECTS, [0.0], config)
    xy = np.array([p for _, p in objects], np.float64).reshape(-1, 2)
    return seg, split_by_function(seg, xy, np.zeros(len(objects), np.int64), [n for n, _ in objects])


def test_an_open_plan_room_is_split_by_what_stands_in_it():
    whole, seg = open_plan(KITCHEN + LOUNGE + [("chair", (4.6, 1.0)), ("picture", (4.6, 4.6))])
    # One space to the filtration: no saddle at all between the two ends.
    assert len(whole.rooms) == 1 and whole.rooms[0].area == pytest.approx(8.1 * 4.0)
    assert [(r.index, r.floor) for r in seg.rooms] == [(0, 0), (1, 0)] and seg.adjacency == [(0, 1)]
    kitchen, lounge = seg.room_at(np.array([KITCHEN[0][1], LOUNGE[0][1]]), 0).tolist()
    assert {kitchen, lounge} == {0, 1}
    fr = seg.floors[0]
    # A straight cut across the space, midway between the two groups (the oven at x = 2.0, the coffee
    # table at 6.6) where the outline has no corner to take it.
    assert (fr.labels[c(0.6):c(4.3), c(0.6):c(4.6)] == kitchen).all()
    assert (fr.labels[c(4.3):c(8.7), c(0.6):c(4.6)] == lounge).all()
    assert sum(r.area for r in seg.rooms) == pytest.approx(whole.rooms[0].area)
    for r in seg.rooms:
        assert (fr.labels == r.index).sum() * VS * VS == pytest.approx(r.area)
        assert shapely.Polygon(r.polygon).area == pytest.approx(r.area, rel=0.05)
        assert r.clearance == pytest.approx(2.0) and r.persistence >= 0
    assert math.isinf(seg.rooms[0].persistence)  # the part holding the space's own peak keeps its persistence
    # A second call on the split rooms finds each of one function only: nothing more to split.
    again = split_by_function(seg, np.array([p for _, p in KITCHEN + LOUNGE]), np.zeros(6, np.int64),
                              [n for n, _ in KITCHEN + LOUNGE])
    assert len(again.rooms) == 2


def test_the_split_needs_two_functions_each_shown_twice_and_parts_of_min_split_area():
    # One couch in a kitchen is a kitchen with a couch: with a second lounge object it is two rooms.
    assert len(open_plan(KITCHEN + LOUNGE[:1])[1].rooms) == 1
    assert len(open_plan(KITCHEN + LOUNGE[:2])[1].rooms) == 2
    assert len(open_plan(KITCHEN + LOUNGE[:1], RoomsConfig(min_function_objects=1))[1].rooms) == 2
    # Objects that say nothing of a function (chairs, tables, TVs) never split.
    assert len(open_plan([("chair", (1.0, 1.0)), ("chair", (1.0, 2.0)), ("tv", (8.0, 2.0)), ("tv", (8.0, 3.0))])[1]
               .rooms) == 1
    # The kitchen's part (14.8 m^2, west of x = 4.3) is too small for a 15 m^2 minimum; the switch turns the
    # split off.
    assert sorted(round(r.area, 1) for r in open_plan(KITCHEN + LOUNGE)[1].rooms) == [14.8, 17.6]
    assert len(open_plan(KITCHEN + LOUNGE, RoomsConfig(min_split_area=15.0))[1].rooms) == 1
    assert len(open_plan(KITCHEN + LOUNGE, RoomsConfig(min_split_area=14.5))[1].rooms) == 2
    assert len(open_plan(KITCHEN + LOUNGE, RoomsConfig(split_open_plan=False))[1].rooms) == 1
    # The two groups must lie apart along x or y: a couch among the kitchen's objects leaves no
    # straight line between a kitchen and a sitting area.
    mixed = KITCHEN + [("couch", (1.5, 3.0)), ("coffee table", (7.5, 2.6)), ("tv stand", (8.4, 1.0))]
    assert len(open_plan(mixed)[1].rooms) == 1
    assert len(open_plan(mixed[:3] + mixed[4:])[1].rooms) == 2


def test_the_cut_falls_on_a_corner_of_the_outline_and_a_hall_beyond_the_objects_is_a_room():
    # L-shaped: the sitting area's half is 1 m shallower (a wall block at y >= 3.6 east of x = 4.6).
    states = np.full((216, 144, 52), UNKNOWN, np.int8)
    storey(states, 0.0, 2.5, A[0], B[1], A[2], A[3])
    states[c(4.6):c(8.8), c(3.6):c(4.7), :c(2.5) + 1] = OCCUPIED
    objs = KITCHEN + [("couch", (8.0, 2.0)), ("coffee table", (8.3, 1.2))]
    xy, floor, names = np.array([p for _, p in objs]), np.zeros(len(objs), np.int64), [n for n, _ in objs]
    seg = segment_rooms(grid(states), NO_OBJECTS, [0.0])
    assert len(seg.rooms) == 1
    fr = split_by_function(seg, xy, floor, names).floors[0]
    # At the corner, x = 4.6, not midway between the oven (x = 2.0) and the couch (x = 8.0).
    assert (fr.labels[c(4.55), c(0.6):c(3.6)] == 0).all() and (fr.labels[c(4.65), c(0.6):c(3.6)] == 1).all()
    fr = split_by_function(replace(seg, config=RoomsConfig(split_corner_step=1.5)), xy, floor, names).floors[0]
    assert (fr.labels[c(4.95), c(0.6):c(3.6)] == 0).all() and (fr.labels[c(5.05), c(0.6):c(3.6)] == 1).all()
    # A hall along the south side of the open plan, open onto it all along: the cells more than
    # 1.5 m south of every object (the counter at y = 3.6: y < 2.1) are a room of their own, 8.1 x 1.5 m.
    states = np.full((216, 144, 52), UNKNOWN, np.int8)
    storey(states, 0.0, 2.5, A[0], B[1], 0.6, 6.2)
    objs = [(n, (x, y + 1.6)) for n, (x, y) in KITCHEN + LOUNGE[:2]]
    whole = segment_rooms(grid(states), NO_OBJECTS, [0.0])
    xy, floor, names = np.array([p for _, p in objs]), np.zeros(len(objs), np.int64), [n for n, _ in objs]
    seg = split_by_function(whole, xy, floor, names)
    assert len(seg.rooms) == 3 and seg.adjacency == [(0, 1), (0, 2), (1, 2)]
    hall = seg.room_at(np.array([[4.6, 1.0]]), 0)[0]
    assert seg.rooms[hall].area == pytest.approx(8.1 * 1.5, rel=0.01)
    assert not set(seg.room_at(xy, 0).tolist()) & {hall}
    # Smaller than `min_split_area`, it joins the parts it touches.
    assert len(split_by_function(replace(whole, config=RoomsConfig(min_split_area=12.5)), xy, floor, names).rooms) == 2


def test_split_rooms_keep_walled_rooms_whole():
    # Two walled rooms, each with objects of one function: nothing to split, the rooms come back as they were.
    seg = segment_rooms(grid(two_rooms()), NO_OBJECTS, [0.0])
    objs = KITCHEN + LOUNGE
    out = split_by_function(seg, np.array([p for _, p in objs]), np.zeros(len(objs), np.int64), [n for n, _ in objs])
    assert [(r.index, r.area) for r in out.rooms] == [(r.index, r.area) for r in seg.rooms]
    assert out.adjacency == seg.adjacency and (out.floors[0].labels == seg.floors[0].labels).all()
