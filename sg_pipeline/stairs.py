"""Flights of stairs in the occupancy grid: where the walkable surface leaves the floor's height.

Stairs are structure to the room layer (unlabelled occupied voxels that no object claims), like
walls; unlike a wall, a flight is a surface a person could stand on, at many heights. Per floor,
each column's surface is its highest occupied voxel with observed free space right above it,
between the floor below and `StairsConfig.max_rise` over this floor (no object label in the
column: a table top is not a step). Columns whose surface lies at least `min_step` above or
below the floor are step candidates; a connected patch of them of at least `min_area` whose
surface heights spread over at least `min_spread` (from the 10th to the 90th percentile) is a
flight: the treads of the lower part seen from its floor, or the stairwell seen from the floor
above, where the floor is missing and the treads lie below it. A window sill or a piece of
furniture no label claimed has one height and is no flight; specks of depth noise are small.

The flight belongs to the room whose cells hold most of it (`flight_rooms`): the room the stairs
stand in below, and the landing that opens onto the stairwell above. Any segmenter's map works,
since no class name is needed: the pipeline sees stairs as a robot's map would.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from sg_pipeline.errors import ConfigError
from sg_pipeline.mesh_layer import FREE, OCCUPIED, VoxelGrid
from sg_pipeline.rooms import RoomSegmentation


@dataclass(frozen=True)
class StairsConfig:
    """How flights of stairs are found in the occupancy grid.

    Attributes
    ----------
    min_step : float
        Metres by which a column's surface must lie above or below its floor to be a step candidate
        (a step rises about 0.15 to 0.2 m; a rug or a threshold far less).
    max_rise : float
        Metres over the floor above which a surface is no step the floor's rooms hold (the top of
        a wardrobe no label claimed, the flight's upper part that the next floor sees).
    min_area : float
        Square metres a connected patch of step candidates needs to be a flight.
    min_spread : float
        Metres between the 10th and the 90th percentile of a patch's surface heights: a flight
        rises through many heights, a sill or a stray table has one.
    reach : float
        Metres from a room's cells within which a flight's cells may be taken by that room (the
        lower treads are structure, outside every room's cells).
    """

    min_step: float = 0.12
    max_rise: float = 1.7
    min_area: float = 0.3
    min_spread: float = 0.5
    reach: float = 0.8

    def __post_init__(self) -> None:
        for name in ("min_step", "max_rise", "min_area", "min_spread", "reach"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"StairsConfig.{name} = {getattr(self, name)!r}: must be > 0")


@dataclass(frozen=True)
class Flight:
    """A flight of stairs as one floor's map shows it.

    Attributes
    ----------
    floor : int
        Index of the floor into the floor heights it was found with.
    xy : (k, 2) float64
        World (x, y) in metres of its columns' centres.
    rise : (float, float)
        Metres of its surface over the floor: 10th and 90th percentile (negative below the floor).
    """

    floor: int
    xy: np.ndarray
    rise: tuple[float, float]


def find_stairs(free_space: VoxelGrid, object_voxels: np.ndarray, floor_heights: Sequence[float],
                config: StairsConfig = StairsConfig()) -> list[Flight]:
    """The flights of every floor (see the module docstring).

    Parameters
    ----------
    free_space : VoxelGrid
    object_voxels : (k, 3) int64
        Lattice indices (``floor(p / voxel_size)``, world frame) of voxels labelled as objects.
    floor_heights : sequence of float
        Floor elevations in metres, in the order rooms index them.
    """
    vs = free_space.voxel_size
    zc = free_space.centers_z()
    lo = np.round(free_space.origin / vs).astype(np.int64)
    obj = np.asarray(object_voxels, np.int64).reshape(-1, 3) - lo
    obj = obj[((obj >= 0) & (obj < free_space.states.shape)).all(axis=1)]
    heights = np.asarray(floor_heights, np.float64).reshape(-1)
    ordered = np.sort(heights)
    out: list[Flight] = []
    for f, h in enumerate(heights):
        lower = ordered[ordered < h - 1e-9]
        z_lo = (lower[-1] if len(lower) else h - 2 * config.min_step) + vs
        sel = np.flatnonzero((zc >= z_lo) & (zc <= h + config.max_rise))
        if not len(sel):
            continue
        rise = _surface(free_space.states[:, :, sel[0]:sel[-1] + 1], zc[sel]) - h
        claimed = np.zeros(rise.shape, bool)
        inside = obj[(obj[:, 2] >= sel[0]) & (obj[:, 2] <= sel[-1])]
        claimed[inside[:, 0], inside[:, 1]] = True
        claimed = ndimage.binary_dilation(claimed)  # an object's surface voxels carry its label, the rim may not
        candidate = np.isfinite(rise) & ~claimed & (np.abs(rise) >= config.min_step)
        lab, n = ndimage.label(candidate, structure=np.ones((3, 3)))
        for k in range(1, n + 1):
            cells = np.argwhere(lab == k)
            if len(cells) * vs * vs < config.min_area:
                continue
            r = rise[cells[:, 0], cells[:, 1]]
            p10, p90 = (float(v) for v in np.percentile(r, [10, 90]))
            if p90 - p10 >= config.min_spread:
                xy = free_space.origin[:2] + (cells + 0.5) * vs
                out.append(Flight(f, xy, (round(p10, 6), round(p90, 6))))
    return out


def flight_rooms(seg: RoomSegmentation, flights: Sequence[Flight], reach: float = StairsConfig.reach,
                 among: Collection[int] | None = None) -> set[int]:
    """Indices into ``seg.rooms`` of the rooms that hold a flight: for each flight, the room that
    takes most of its columns (within `reach` metres of the room's cells on the flight's floor),
    of the rooms `among` where given (the free space over a stairwell is no room of its own, so
    the landing beside it takes the flight)."""
    if among is not None:
        keep = np.zeros(len(seg.rooms) + 1, bool)  # index -1, no room, reads the last entry: False
        keep[list(among)] = True
        seg = replace(seg, floors=[replace(fr, labels=np.where(keep[fr.labels], fr.labels, -1).astype(np.int32))
                                   for fr in seg.floors])
    out: set[int] = set()
    for flight in flights:
        rooms = seg.room_at(flight.xy, flight.floor, max_distance=reach)
        rooms = rooms[rooms >= 0]
        if len(rooms):
            out.add(int(np.bincount(rooms).argmax()))
    return out


def _surface(cols: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(nx, ny) float64 world z in metres of each column's highest occupied voxel with a free voxel
    right above it, NaN where none; `cols` (nx, ny, m) voxel states over the layers at (m,) `z`."""
    surf = np.zeros(cols.shape, bool)
    surf[:, :, :-1] = (cols[:, :, :-1] == OCCUPIED) & (cols[:, :, 1:] == FREE)
    found = surf.any(axis=2)
    top = cols.shape[2] - 1 - np.argmax(surf[:, :, ::-1], axis=2)
    return np.where(found, z[top], np.nan)
