"""An agent's map: where it may drive, as a 2D grid per floor (`sg_pipeline.free_map.FloorGrid`).

Two sources give one type, so a policy never knows which it was handed:

- ``built``: the free space the pipeline saved beside graph.json (``free_space.npz``): free,
  occupied and unknown cells of the robot's band of heights, as the robot saw them;
- ``oracle``: the ground-truth occupancy the harness rasterises from the world's obstacles (no
  unknown cells), handed over as an upper bound. It is made by the harness (agents never read
  ground truth) and named as an oracle wherever it is used.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from sg_pipeline.free_map import FloorGrid, read_free_map
from sg_pipeline.mesh_layer import FREE, OCCUPIED, UNKNOWN
from simharness.errors import UsageError

__all__ = ["FREE", "OCCUPIED", "SOURCES", "UNKNOWN", "AgentMap", "FloorGrid"]

#: Where an agent's map comes from (`AgentMap.source`).
SOURCES = ("built", "oracle")


@dataclass(frozen=True, eq=False)
class AgentMap:
    """The floors an agent plans on.

    Attributes
    ----------
    floors : tuple of FloorGrid
        One grid per floor, by ascending elevation (``floors[k].index == k``).
    source : str
        One of `SOURCES`: ``built`` (the pipeline's free space) or ``oracle`` (ground truth).
    gaps : tuple of (ny, nx) float64 arrays, or None
        Per floor, metres from each cell's centre to the nearest obstacle surface, where the map
        knows them exactly (an oracle map, from the world's boxes; capped far from obstacles):
        planners then keep the robot off obstacles by these distances instead of working them out
        from the cells. None for a map that knows only its cells (a built one).
    """

    floors: tuple[FloorGrid, ...]
    source: str
    gaps: tuple[np.ndarray, ...] | None = None

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise UsageError(f"agent map source {self.source!r}: must be one of {', '.join(SOURCES)}")
        if not self.floors:
            raise UsageError("an agent map needs at least one floor")
        if [f.index for f in self.floors] != list(range(len(self.floors))) or \
                any(a.elevation >= b.elevation for a, b in zip(self.floors, self.floors[1:])):
            raise UsageError(f"agent map floors {[(f.index, f.elevation) for f in self.floors]}: must be indexed "
                             "0, 1, ... by ascending elevation")
        object.__setattr__(self, "floors", tuple(self.floors))
        if self.gaps is not None:
            gaps = tuple(np.asarray(g, np.float64) for g in self.gaps)
            if [g.shape for g in gaps] != [f.shape for f in self.floors]:
                raise UsageError(f"agent map gaps of shapes {[g.shape for g in gaps]}: must match its floors' "
                                 f"grids {[f.shape for f in self.floors]}")
            object.__setattr__(self, "gaps", gaps)

    def gap(self, index: int) -> np.ndarray | None:
        """Floor `index`'s exact obstacle distances (`gaps`), or None where the map has none."""
        self.floor(index)
        return None if self.gaps is None else self.gaps[index]

    @classmethod
    def read(cls, path: str | os.PathLike) -> AgentMap:
        """The ``built`` map of a ``free_space.npz`` (`sg_pipeline.free_map`)."""
        return cls(read_free_map(path), "built")

    def floor(self, index: int) -> FloorGrid:
        """Floor `index`; `UsageError` for one the map does not have."""
        if not 0 <= index < len(self.floors):
            raise UsageError(f"floor {index!r}: the map has floors 0..{len(self.floors) - 1}")
        return self.floors[index]

    def floor_at(self, z: float) -> FloorGrid:
        """The floor a point at height `z` (m) stands on: the highest whose elevation is at most
        ``z`` plus a small tolerance (the lowest floor below all of them)."""
        elevations = np.array([f.elevation for f in self.floors])
        k = int(np.searchsorted(elevations, z + _FLOOR_TOLERANCE, side="right")) - 1
        return self.floors[max(k, 0)]


#: Metres a point may lie below its floor's estimated elevation (a built map's floor is found to a voxel).
_FLOOR_TOLERANCE = 0.3
