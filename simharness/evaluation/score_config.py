"""`ScoreConfig`: how a scene graph's nodes are matched to the ground truth and its surfaces compared."""

from __future__ import annotations

from dataclasses import dataclass

from simharness.errors import check_range


@dataclass(frozen=True)
class ScoreConfig:
    """How predictions are matched to ground truth.

    Attributes
    ----------
    match_radius : float
        A node matches a ground-truth object of its class whose centre is within this (m).
    surface_tolerance : float
        Distance under which a mesh point counts as on the true surface, and back (m).
    min_frames : int
        A ground-truth object counts as seen when it is in at least this many frames ...
    min_pixels : int
        ... with at least this many pixels each.
    samples_per_m2 : float
        Density of the points sampled on true and predicted surfaces.
    room_cell : float
        Edge in metres of the grid cells rooms are compared on.
    floor_tolerance : float
        A predicted floor matches a true one whose elevation is within this many metres.
    """

    match_radius: float = 0.3
    surface_tolerance: float = 0.05
    min_frames: int = 2
    min_pixels: int = 50
    samples_per_m2: float = 4000.0
    room_cell: float = 0.05
    floor_tolerance: float = 0.5

    def __post_init__(self) -> None:
        # A room cell of a micrometre would be 1e12 cells a floor.
        check_range("score room_cell", self.room_cell, 0.01, 1.0, unit="m")
        for name, hi, unit in (("match_radius", 10.0, "m"), ("surface_tolerance", 1.0, "m"),
                               ("samples_per_m2", 1e6, "points per m^2"), ("floor_tolerance", 10.0, "m")):
            check_range(f"score {name}", getattr(self, name), 0.0, hi, above=True, unit=unit)
        for name in ("min_frames", "min_pixels"):
            check_range(f"score {name}", getattr(self, name), 1, 10**6, integer=True)
