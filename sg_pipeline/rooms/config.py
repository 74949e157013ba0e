"""The rooms layer's settings (`RoomsConfig`) and its two rules of choosing rooms (`RULES`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sg_pipeline.errors import ConfigError

RULES = ("persistence", "plateau")


@dataclass(frozen=True)
class RoomsConfig:
    """How places are grouped into rooms.

    Attributes
    ----------
    band : (float, float)
        Heights above the floor in metres where occupied voxels count as structure: from above the
        floor surface to well below door lintels (doors are about 2.1 m high; the floor estimate and
        the voxels of the lintel's underside each blur by a few centimetres).
    object_margin_voxels : int
        Voxels by which object-labelled voxels are grown before they are taken out of structure
        (the surface voxels of an object carry its label, the ones just behind them may not).
    min_structure_voxels : int
        Occupied, unclaimed voxels a column needs in the band to be structure: walls fill it, while
        depth noise leaves stray voxels in free space.
    min_structure_area : float
        Square metres below which a connected patch of structure cells is taken for noise and dropped.
    sliver_width : float
        Metres: observed free space narrower than this between structure (or unobserved space) is
        taken for the gap between a wall and its drifted double, or for rays that slipped through
        a wall, and becomes structure (the free cells an opening with a disk of this diameter
        removes). Doors are far wider. 0 turns this off.
    min_sliver_area : float
        Square metres a connected sliver needs to be filled: the opening also trims a few cells off
        every corner of a room, which must stay free.
    rule : str
        ``persistence`` (each room at its own scale) or ``plateau`` (Hydra: one threshold per floor).
    level_step : float
        Metres between consecutive thresholds of the filtration.
    min_persistence : float
        ``persistence`` rule: metres of threshold a component must live before merging to be a room.
        Drift and depth noise move a wall by a voxel or two, a saddle or a peak with it: a strip of
        a landing beside the stairwell lived 0.10 m under realistic noise (seed 1), while a corridor
        behind its door lives 0.3 m and more.
    max_door_clearance : float
        ``persistence`` rule: half the width of the widest door, in metres. Components that merge at
        a wider saddle are one room (doors of 0.7 to 1.0 m give saddles of 0.35 to 0.5 m).
    min_peak : float
        A room's most open point is at least this far from structure, in metres.
    plateau_range : (float, float)
        ``plateau`` rule: the thresholds in metres searched for the longest plateau.
    min_area : float
        Square metres a room needs, after growing; smaller regions join no room.
    min_contact : float
        Rooms whose regions share at least this many metres of boundary are adjacent.
    split_open_plan : bool
        Split a room whose objects show two open-plan functions apart (`split_by_function`).
    min_function_objects : int
        Objects of one function (`FUNCTIONS`) a room needs before that function may claim a part of it.
    min_split_area : float
        Square metres each part of a split room needs; a smaller part stays with the room.
    split_corner_step : float
        Metres by which a room's width must change between two lines of cells for the cut of a
        split to fall there (a corner of the open plan's outline) rather than midway.
    split_band_margin : float
        Metres beyond the split room's objects, along the cut, that the cut runs; the room's cells
        further away are passages (`split_by_function`).
    """

    band: tuple[float, float] = (0.1, 1.9)
    object_margin_voxels: int = 1
    min_structure_voxels: int = 4
    min_structure_area: float = 0.02
    sliver_width: float = 0.2
    min_sliver_area: float = 0.02
    rule: str = "persistence"
    level_step: float = 0.05
    min_persistence: float = 0.15
    max_door_clearance: float = 0.55
    min_peak: float = 0.3
    plateau_range: tuple[float, float] = (0.1, 1.0)
    min_area: float = 0.5
    min_contact: float = 0.3
    split_open_plan: bool = True
    min_function_objects: int = 2
    min_split_area: float = 4.0
    split_corner_step: float = 0.5
    split_band_margin: float = 1.5

    def __post_init__(self) -> None:
        lo, hi = self.band
        if not 0 <= lo < hi:
            raise ConfigError(f"RoomsConfig.band = {self.band!r}: need 0 <= low < high metres above the floor")
        if self.rule not in RULES:
            raise ConfigError(f"RoomsConfig.rule = {self.rule!r}: must be one of {', '.join(RULES)}")
        m = self.object_margin_voxels
        if not isinstance(m, (int, np.integer)) or isinstance(m, bool) or m < 0:
            raise ConfigError(f"RoomsConfig.object_margin_voxels = {self.object_margin_voxels!r}: "
                              f"must be an integer >= 0")
        # A filtration of a threshold per nanometre, or an opening as wide as a city, never ends.
        if not (math.isfinite(self.level_step) and 0.005 <= self.level_step <= 1.0):
            raise ConfigError(f"RoomsConfig.level_step = {self.level_step!r}: must be in [0.005, 1] metres")
        n = self.min_function_objects
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
            raise ConfigError(f"RoomsConfig.min_function_objects = {n!r}: must be an integer >= 1")
        for name in ("min_persistence", "max_door_clearance", "min_peak", "min_area", "min_contact", "sliver_width",
                     "min_sliver_area", "min_split_area", "split_corner_step", "split_band_margin"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"RoomsConfig.{name} = {v!r}: must be >= 0")
        if self.sliver_width > 2.0:
            raise ConfigError(f"RoomsConfig.sliver_width = {self.sliver_width!r}: must be at most 2 metres")
        a, b = self.plateau_range
        if not 0 < a < b:
            raise ConfigError(f"RoomsConfig.plateau_range = {self.plateau_range!r}: need 0 < low < high metres")
