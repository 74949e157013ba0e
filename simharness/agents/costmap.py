"""Paths that keep away from obstacles where the room allows, and squeeze through doors where it does not.

`SoftPlanner` is `simharness.agents.planner.Planner` with a soft margin: the same hard limit (the
robot's centre never closer than its keep-off to an obstacle cell), and a cost on every step that
passes within `soft` metres beyond it, growing linearly to `weight` times the step's length at the
hard limit. Shortcuts by line of sight never pass closer to obstacles than the stretch of path they
replace. What a map shows of an obstacle is its surface; what the robot hits may be larger (the
box of a round plant pot): the soft margin keeps it off such corners in open space, while a doorway
only a little wider than the robot stays passable.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage, sparse

from simharness.agents.maps import FloorGrid
from simharness.agents.planner import Planner, PlannerConfig


class SoftPlanner(Planner):
    """A `Planner` whose paths keep `soft` metres more from obstacles where they can (see the module docstring)."""

    def __init__(self, grid: FloorGrid, radius: float, config: PlannerConfig = PlannerConfig(), *,
                 soft: float = 0.1, weight: float = 4.0) -> None:
        super().__init__(grid, radius, config)
        self.soft, self.weight = float(soft), float(weight)
        self._penalty: np.ndarray | None = None

    def block(self, xy: np.ndarray, radius: float) -> None:
        super().block(xy, radius)
        self._penalty = None

    @property
    def penalty(self) -> np.ndarray:
        """(ny, nx) float64 in [0, 1]: 1 at the hard limit, falling to 0 `soft` metres beyond it."""
        if self._penalty is None:
            res = self.grid.resolution
            obstacles = self._obstacles
            gap = ndimage.distance_transform_edt(~obstacles) * res if obstacles.any() \
                else np.full(obstacles.shape, np.inf)
            limit = self.keep_off + res / 2
            self._penalty = np.clip((limit + self.soft - gap) / self.soft, 0.0, 1.0) if self.soft > 0 \
                else np.zeros(obstacles.shape)
        return self._penalty

    def _free_graph(self) -> sparse.csr_matrix:
        if self._graph is None:
            plain = super()._free_graph().tocoo()
            p = self.penalty.ravel()
            w = plain.data * (1.0 + self.weight * (p[plain.row] + p[plain.col]) / 2)
            self._graph = sparse.csr_matrix((w, (plain.row, plain.col)), shape=plain.shape)
        return self._graph

    def _line_penalty(self, a: np.ndarray, b: np.ndarray) -> float:
        """The largest penalty on the cells a straight drive from `a` to `b` passes."""
        n = max(2, int(math.ceil(np.hypot(*(b - a)) / (self.grid.resolution / 3))) + 1)
        rows, cols = self.grid.cells(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
        ok = self.grid.inside(rows, cols)
        return float(self.penalty[rows[ok], cols[ok]].max(initial=0.0))

    def _shortcut(self, points: np.ndarray) -> list[np.ndarray]:
        # The path's points are neighbouring cells (the start aside): its penalty is theirs.
        rows, cols = self.grid.cells(points)
        ok = self.grid.inside(rows, cols)
        at = np.zeros(len(points))
        at[ok] = self.penalty[rows[ok], cols[ok]]
        out, i = [points[0]], 0
        while i < len(points) - 1:
            j = i + 1
            while j + 1 < len(points) and self.line_free(points[i], points[j + 1]) and \
                    self._line_penalty(points[i], points[j + 1]) <= at[i:j + 2].max() + 1e-9:
                j += 1
            out.append(points[j])
            i = j
        return out
