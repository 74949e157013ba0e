"""What a robot would see of the unknown from a spot on its map: a 2D view model for choosing goals.

From a cell, rays fan out over a full turn at the camera's height band; each ray is sampled from
`near` to `far` metres and stops at the first occupied cell (or the grid's edge). The samples that
fall on unknown cells before that are what the spot would reveal, so a goal chosen by it looks
into the unknown, not at the wall that hides it: from the corridor, a frontier just inside a door's
jamb shows nothing, while a step into the room shows the corner behind the jamb. Rays step one
cell at a time (a wall one cell thick stops them); the samples nearer than `near` count nothing
(the camera, pitched down, does not see the floor there) but an obstacle there still stops a ray.
"""

from __future__ import annotations

import math

import numpy as np

from simharness.agents.maps import OCCUPIED, UNKNOWN, FloorGrid


def unknown_in_view(grid: FloorGrid, rows: np.ndarray, cols: np.ndarray, *, near: float = 0.6, far: float = 4.0,
                    rays: int = 36) -> np.ndarray:
    """(k,) int64: for each cell (`rows`, `cols`, (k,) int), the ray samples (one per cell of
    distance) that land on unknown cells in view (see the module docstring)."""
    res = grid.resolution
    steps = np.arange(0.0, far + 1e-9, res) / res  # in cells, one a cell: a wall one cell thick stops it
    angles = np.arange(rays) * (2 * math.pi / rays)
    dr = np.sin(angles)[:, None] * steps[None, :]  # (rays, steps): rows are y
    dc = np.cos(angles)[:, None] * steps[None, :]
    first = int(np.searchsorted(steps, near / res - 1e-9))  # samples nearer than `near` stop rays, count nothing
    ny, nx = grid.shape
    out = np.zeros(len(rows), np.int64)
    for start in range(0, len(rows), 256):  # a few MB of samples at a time
        r = np.floor(rows[start:start + 256, None, None] + 0.5 + dr[None]).astype(np.int64)
        c = np.floor(cols[start:start + 256, None, None] + 0.5 + dc[None]).astype(np.int64)
        inside = (r >= 0) & (r < ny) & (c >= 0) & (c < nx)
        state = np.full(r.shape, OCCUPIED, np.int8)
        state[inside] = grid.states[r[inside], c[inside]]
        seen = np.cumsum(state == OCCUPIED, axis=2) == 0
        out[start:start + 256] = np.count_nonzero(seen[:, :, first:] & (state[:, :, first:] == UNKNOWN), axis=(1, 2))
    return out
