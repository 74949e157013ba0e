"""The 8-connected graph of a grid's free cells, for shortest paths over it (tours, agents, episodes).

Reads no scene: a policy may import it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse


def grid_graph(free: np.ndarray, resolution: float) -> sparse.csr_matrix:
    """The free cells of `free` ((ny, nx) bool) joined to their 8 neighbours, one way each.

    Cell (i, j) is node ``i * nx + j``; edge weights are metres (`resolution` across, times
    sqrt(2) diagonally). A diagonal joins two cells only where both cells beside it are free too,
    so a path never cuts the corner of a blocked cell. Use with ``directed=False``.
    """
    f = np.asarray(free, bool)
    ny, nx = f.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    square = f[:-1, :-1] & f[1:, 1:] & f[:-1, 1:] & f[1:, :-1]
    pairs = [(f[:, :-1] & f[:, 1:], idx[:, :-1], idx[:, 1:], resolution),
             (f[:-1, :] & f[1:, :], idx[:-1, :], idx[1:, :], resolution),
             (square, idx[:-1, :-1], idx[1:, 1:], resolution * math.sqrt(2)),
             (square, idx[:-1, 1:], idx[1:, :-1], resolution * math.sqrt(2))]
    a = np.concatenate([s[m] for m, s, _, _ in pairs])
    b = np.concatenate([t[m] for m, _, t, _ in pairs])
    w = np.concatenate([np.full(int(m.sum()), c) for m, _, _, c in pairs])
    return sparse.csr_matrix((w, (a, b)), shape=(ny * nx, ny * nx))
