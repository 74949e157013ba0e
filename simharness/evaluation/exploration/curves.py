"""An exploration scored over time: the curves of curves.json.

Each curve is one number per sample point, against three axes: ``actions`` (motion steps: frames
after the first), ``metres`` (driven on floors; a floor change adds none) and ``seconds``
(simulated: the frames' timestamps). The amounts count what has been reached at any point so far,
so they never decrease:

- ``coverage``: share of the true free space (`truth.ExploreTruth`) the robot's map has held as
  free at some sample;
- ``objects_seen``: share of the apartment's objects with at least `seen_pixels` pixels of their
  instance in some frame (counted by the harness in the label images, which no policy sees);
- ``objects_mapped``: share of the objects the scorer matched to a node of some graph snapshot
  (`simharness.evaluation.scoring.match_objects`: same class, centres within its match radius);
- ``rooms_discovered``: share of the rooms whose true free space the map has covered by at least
  `room_discovered`;
- ``rooms_segmented``: share of the rooms that some snapshot segmented: a predicted room holds at
  least half of the true room's cells, and the true room at least half of the predicted one's
  (`simharness.evaluation.scoring.room_overlap`).

``precision`` (share of the map's free cells that are truly free) is the map's at that sample, a
ratio that may go either way. Values are rounded to 6 decimals, so the same exploration gives the
same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sg_pipeline.free_map import FloorGrid
from sg_pipeline.graph import SceneGraph
from simharness.evaluation.exploration.truth import ExploreTruth, MapMeasure
from simharness.evaluation.scoring import ScoreConfig, match_objects, room_overlap

CURVES = ("coverage", "precision", "objects_seen", "objects_mapped", "rooms_discovered", "rooms_segmented")
#: The curves that never decrease.
AMOUNTS = tuple(c for c in CURVES if c != "precision")
AXES = ("actions", "metres", "seconds")
SCHEMA = "simharness.curves/1"
_DIGITS = 6


@dataclass(frozen=True)
class CurvesConfig:
    """How an exploration is measured.

    Attributes
    ----------
    seen_pixels : int
        Pixels of an object's instance in one frame for it to count as seen.
    room_discovered : float
        Share of a room's true free space the map must have covered for the room to count as discovered.
    """

    seen_pixels: int = 50
    room_discovered: float = 0.5


class CurveRecorder:
    """The curves of one exploration as it goes (see the module docstring)."""

    def __init__(self, truth: ExploreTruth, config: CurvesConfig = CurvesConfig()) -> None:
        self.truth, self.config = truth, config
        self._ever = [np.zeros(len(f.cells), bool) for f in truth.floors]
        self._seen = np.zeros(len(truth.objects), bool)
        self._mapped = np.zeros(len(truth.objects), bool)
        self._segmented = np.zeros(len(truth.rooms), bool)
        self._precision: float | None = None
        self.last_map: MapMeasure | None = None
        self.rows: list[dict] = []

    def frame(self, instance: np.ndarray) -> None:
        """Count the objects of one frame's instance image ((H, W) uint16 instance ids)."""
        counts = np.bincount(np.asarray(instance).ravel())
        ids = np.flatnonzero(counts >= self.config.seen_pixels)
        pos = np.searchsorted(self.truth.objects, ids)
        ok = (pos < len(self.truth.objects)) & (ids > 0)
        ok[ok] = self.truth.objects[pos[ok]] == ids[ok]
        self._seen[pos[ok]] = True

    def map(self, grids: tuple[FloorGrid, ...]) -> None:
        """Measure the robot's map as it is now."""
        m = self.truth.measure(grids)
        for ever, now in zip(self._ever, m.covered):
            ever |= now
        self._precision, self.last_map = m.precision, m

    def snapshot(self, graph: SceneGraph) -> None:
        """Score a graph snapshot: which objects it maps and which rooms it segments."""
        scene = self.truth.scene
        match = match_objects(scene, graph, None, ScoreConfig())
        ids = np.array([match.gt[j].instance_id for _, j in match.pairs], np.int64)
        self._mapped[np.searchsorted(self.truth.objects, ids)] = True
        ov = room_overlap(scene, graph)
        if len(ov.pred):
            with np.errstate(invalid="ignore", divide="ignore"):
                of_gt = ov.overlap / np.maximum(ov.gt_cells, 1)[:, None]
                of_pred = ov.overlap / np.maximum(ov.pred_cells, 1)[None, :]
            index = {r: k for k, r in enumerate(self.truth.rooms)}
            for g, row in zip(ov.gt, ((of_gt >= 0.5) & (of_pred >= 0.5)).any(axis=1)):
                if row:
                    self._segmented[index[g.id]] = True

    def values(self) -> dict[str, float | None]:
        """Every curve's value now."""
        total = max(self.truth.free_cells, 1)
        rooms = self.truth.room_coverage(self._ever)
        return {"coverage": sum(int(e.sum()) for e in self._ever) / total, "precision": self._precision,
                "objects_seen": _share(self._seen), "objects_mapped": _share(self._mapped),
                "rooms_discovered": _share(rooms >= self.config.room_discovered),
                "rooms_segmented": _share(self._segmented)}

    def point(self, actions: int, metres: float, seconds: float) -> None:
        """Add a sample point with every curve's value now."""
        self.rows.append({"actions": actions, "metres": metres, "seconds": seconds, **self.values()})

    def doc(self) -> dict:
        """The curves as curves.json holds them (one exploration's part)."""
        out = {"axes": {a: [_round(r[a]) for r in self.rows] for a in AXES},
               "curves": {c: [_round(r[c]) for r in self.rows] for c in CURVES},
               "final": {c: _round(self.rows[-1][c]) if self.rows else None for c in CURVES}}
        if self.last_map is not None:
            # The final map on its own (the coverage curve counts what any earlier map held too).
            total = max(self.truth.free_cells, 1)
            out["final_map"] = {"coverage": _round(sum(int(c.sum()) for c in self.last_map.covered) / total),
                                "precision": _round(self.last_map.precision)}
        return out


def totals(truth: ExploreTruth) -> dict[str, int]:
    """What the shares are of: true free cells, objects, rooms."""
    return {"free_cells": truth.free_cells, "objects": len(truth.objects), "rooms": len(truth.rooms)}


def _share(flags: np.ndarray) -> float:
    return float(flags.mean()) if len(flags) else 0.0


def _round(v: float | int | None) -> float | int | None:
    if v is None or isinstance(v, int):
        return v
    return round(float(v), _DIGITS)
