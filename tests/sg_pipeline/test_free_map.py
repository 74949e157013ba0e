"""The free-space map saved beside graph.json: its states against a synthetic grid, the file."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from test_places import VS, two_rooms

from sg_pipeline.errors import PipelineError
from sg_pipeline.free_map import SCHEMA, FloorGrid, floor_grids, read_free_map, write_free_map
from sg_pipeline.mesh_layer import FREE, OCCUPIED, UNKNOWN
from sg_pipeline.places import PlacesConfig, floor_map


def test_states_are_the_band_collapsed():
    grid = two_rooms(door=True)
    (floor,) = floor_grids(grid, [0.0])
    assert floor.index == 0 and floor.elevation == 0.0 and floor.resolution == VS and floor.band == (0.1, 1.4)
    assert floor.states.shape == (80, 160)  # (ny, nx): rows are y
    # Free where the places layer finds free space, occupied at the shell and the wall, unknown outside.
    np.testing.assert_array_equal(floor.states == FREE, floor_map(grid, 0.0).free.T)
    at = floor.state_at(np.array([[2.0, 2.0], [4.0, 1.0], [4.0, 2.0], [0.45, 2.0], [0.1, 0.1], [20.0, 1.0]]))
    assert at.tolist() == [FREE, OCCUPIED, FREE, OCCUPIED, UNKNOWN, UNKNOWN]  # room, wall, door, shell, outside x2
    rows, cols = floor.cells(np.array([[2.0, 1.0]]))
    np.testing.assert_allclose(floor.centres(rows, cols), [[2.025, 1.025]])
    # A coarser map: occupied where any voxel column is, free where all are.
    (coarse,) = floor_grids(grid, [0.0], PlacesConfig(resolution=0.1))
    assert coarse.states.shape == (40, 80) and coarse.state_at(np.array([[4.0, 1.0]])).tolist() == [OCCUPIED]


def test_the_file_round_trips_byte_for_byte(tmp_path):
    floors = floor_grids(two_rooms(door=False), [0.0, 0.5], PlacesConfig(band=(0.1, 1.2)))
    write_free_map(tmp_path / "a.npz", floors)
    write_free_map(tmp_path / "b.npz", floors)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    back = read_free_map(tmp_path / "a.npz")
    assert [f.index for f in back] == [0, 1] and back[1].elevation == 0.5 and back[0].band == (0.1, 1.2)
    for a, b in zip(floors, back):
        assert np.array_equal(a.states, b.states) and a.states.dtype == b.states.dtype == np.int8
        assert np.array_equal(a.origin, b.origin) and a.resolution == b.resolution
    with np.load(tmp_path / "a.npz") as z:  # plain numpy reads it
        assert str(z["schema"]) == SCHEMA and int(z["floors"]) == 2 and z["floor1_states"].shape == (80, 160)


def test_bad_files_are_named(tmp_path):
    with pytest.raises(PipelineError, match="no free-space map at"):
        read_free_map(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(PipelineError, match="junk.npz is not a free-space map"):
        read_free_map(tmp_path / "junk.npz")
    floors = floor_grids(two_rooms(door=True), [0.0])
    write_free_map(tmp_path / "f.npz", floors)
    with zipfile.ZipFile(tmp_path / "f.npz") as z:
        entries = {n: z.read(n) for n in z.namelist() if n != "floor0_origin.npy"}
    with zipfile.ZipFile(tmp_path / "g.npz", "w") as z:
        for n, data in entries.items():
            z.writestr(n, data)
    with pytest.raises(PipelineError, match="g.npz: floor 0 lacks floor0_origin"):
        read_free_map(tmp_path / "g.npz")
    with pytest.raises(PipelineError, match=r"states are int64 \(2, 2\)"):
        FloorGrid(0, 0.0, np.zeros(2), 0.05, np.zeros((2, 2), np.int64))
    with pytest.raises(PipelineError, match="resolution -1"):
        FloorGrid(0, 0.0, np.zeros(2), -1, np.zeros((2, 2), np.int8))
