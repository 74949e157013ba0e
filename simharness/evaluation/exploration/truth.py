"""What an exploration is measured against: the true free space, rooms and objects of the apartment.

Ground truth, for the harness only (a policy never sees any of it):

- the true free space of each floor: the cells of a `RESOLUTION` grid inside the rooms whose centre
  lies in no obstacle box that overlaps the robot's height band (`World.occupancy`, not inflated);
  stair flights and stairwell openings are obstacles there;
- which room each of those cells lies in;
- the objects, by instance id, whose pixels the harness counts in the label images of the frames.

`MapMeasure` compares a map (the pipeline's free/occupied/unknown grids) with it: which true free
cells the map holds as free (coverage), and which of the map's free cells are truly free (precision).
A map floor stands for the true floor whose elevation is nearest, within `FLOOR_TOLERANCE`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from scenes.model import Scene
from sg_pipeline.free_map import FloorGrid
from sg_pipeline.mesh_layer import FREE
from simharness.sim.robot import RobotConfig
from simharness.sim.world import World

#: Cell edge of the true free space (m): the pipeline's voxel.
RESOLUTION = 0.05
#: Metres between a map floor's elevation and the true floor it stands for.
FLOOR_TOLERANCE = 0.5


@dataclass(frozen=True, eq=False)
class TrueFloor:
    """The true free space of one floor.

    Attributes
    ----------
    index : int
    elevation : float
        World z of the floor (m).
    origin : (2,) float64
        World (x, y) of the minimum corner of the grid's cell (0, 0), metres.
    free : (ny, nx) bool
        True free cells (row = y, column = x, as `FloorGrid`).
    cells : (n, 2) float64
        World (x, y) centres of the free cells, in raster order.
    room : (n,) int64
        Index into `ExploreTruth.rooms` of the room each free cell lies in.
    """

    index: int
    elevation: float
    origin: np.ndarray
    free: np.ndarray
    cells: np.ndarray
    room: np.ndarray

    def truly_free(self, xy: np.ndarray) -> np.ndarray:
        """(k,) bool: whether the true cell holding each point of `xy` ((k, 2) metres) is free."""
        ij = np.floor((np.asarray(xy, float).reshape(-1, 2) - self.origin) / RESOLUTION).astype(np.int64)
        ny, nx = self.free.shape
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < nx) & (ij[:, 1] >= 0) & (ij[:, 1] < ny)
        out = np.zeros(len(ij), bool)
        out[ok] = self.free[ij[ok, 1], ij[ok, 0]]
        return out


@dataclass(frozen=True, eq=False)
class MapMeasure:
    """A map against the truth.

    Attributes
    ----------
    covered : tuple of (n_k,) bool
        Per true floor, which of its free cells (`TrueFloor.cells`) the map holds as free.
    map_free : int
        Cells the map holds as free, on every floor.
    map_free_true : int
        Of those, the cells that are truly free.
    """

    covered: tuple[np.ndarray, ...]
    map_free: int
    map_free_true: int

    @property
    def precision(self) -> float | None:
        """Share of the map's free cells that are truly free; None for a map with none."""
        return self.map_free_true / self.map_free if self.map_free else None


class ExploreTruth:
    """The ground truth of `scene` an exploration is measured against (see the module docstring)."""

    def __init__(self, scene: Scene, world: World, robot: RobotConfig = RobotConfig()) -> None:
        self.scene = scene
        self.rooms = [r.id for r in scene.rooms]
        self.objects = np.array(sorted(o.instance_id for o in scene.objects), np.int64)
        floors = []
        for f in sorted(scene.floors, key=lambda f: f.index):
            occupied, origin = world.occupancy(f.index, RESOLUTION, 0.0, robot=robot)
            ny, nx = occupied.shape
            jj, ii = np.meshgrid(np.arange(nx), np.arange(ny))
            xy = np.stack([origin[0] + (jj.ravel() + 0.5) * RESOLUTION, origin[1] + (ii.ravel() + 0.5) * RESOLUTION], 1)
            room = np.full(len(xy), -1, np.int64)
            for k, r in enumerate(scene.rooms):
                if r.floor == f.id:
                    inside = (room < 0) & shapely.contains_xy(Polygon(r.polygon), xy[:, 0], xy[:, 1])
                    room[inside] = k
            free = (room >= 0) & ~occupied.ravel()
            floors.append(TrueFloor(f.index, float(f.elevation), np.asarray(origin, float), free.reshape(ny, nx),
                                    xy[free], room[free]))
        self.floors: tuple[TrueFloor, ...] = tuple(floors)
        #: Free cells of each room, all floors: the denominator of a room's coverage.
        self.room_cells = np.bincount(np.concatenate([f.room for f in floors]), minlength=len(self.rooms))

    @property
    def free_cells(self) -> int:
        """True free cells of every floor."""
        return int(sum(len(f.cells) for f in self.floors))

    def measure(self, grids: Sequence[FloorGrid]) -> MapMeasure:
        """`grids` (a map's floors, any order) against the true free space."""
        covered, used = [], set()
        map_free = sum(int(np.count_nonzero(g.states == FREE)) for g in grids)
        map_true = 0
        for f in self.floors:
            g = _nearest(grids, f.elevation)
            if g is None or id(g) in used:
                covered.append(np.zeros(len(f.cells), bool))
                continue
            used.add(id(g))
            covered.append(g.state_at(f.cells) == FREE)
            rows, cols = np.nonzero(g.states == FREE)
            map_true += int(np.count_nonzero(f.truly_free(g.centres(rows, cols))))
        return MapMeasure(tuple(covered), map_free, map_true)

    def room_coverage(self, covered: Sequence[np.ndarray]) -> np.ndarray:
        """(rooms,) float64: each room's share of free cells among `covered` (per floor, as `MapMeasure.covered`)."""
        held = np.zeros(len(self.rooms))
        for f, c in zip(self.floors, covered):
            held += np.bincount(f.room[c], minlength=len(self.rooms))
        return np.divide(held, self.room_cells, out=np.zeros(len(self.rooms)), where=self.room_cells > 0)


def _nearest(grids: Sequence[FloorGrid], elevation: float) -> FloorGrid | None:
    """The grid whose elevation is nearest `elevation`, within `FLOOR_TOLERANCE`; None where none is."""
    best = min(grids, key=lambda g: abs(g.elevation - elevation), default=None)
    return best if best is not None and abs(best.elevation - elevation) <= FLOOR_TOLERANCE else None
