"""Masks into point clouds: the pixels of a mask with valid depth, back-projected into the world,
voxel-downsampled and denoised (the steps of a detection before it meets the nodes)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from sensors.frame import Frame
from sg_pipeline.objects.config import ObjectsConfig

def voxel_downsample(points: np.ndarray, colors: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """Average the points (and colours) that fall into each cell of a world-aligned voxel grid.

    Parameters
    ----------
    points : (n, 3) float
        Points (m).
    colors : (n, 3) uint8
        Their colours.
    voxel : float
        Cell edge (m). The grid is anchored at the origin, so the result does not depend on
        which points came first.

    Returns
    -------
    (k, 3) float32 points and (k, 3) uint8 colours, one per occupied cell, in cell order.
    """
    if len(points) == 0:
        return points.astype(np.float32).reshape(0, 3), colors.astype(np.uint8).reshape(0, 3)
    # Axis-major cells: reductions and shifts over contiguous rows, not strided columns.
    cells = np.floor(points.T / voxel).astype(np.int64, order="C")
    cells -= cells.min(axis=1, keepdims=True)
    # 21 bits per axis: 2^21 cells of 2.5 cm span 52 km, far beyond any home.
    inverse, k = _cell_groups((cells[0] << 42) | (cells[1] << 21) | cells[2])
    counts = np.bincount(inverse, minlength=k)
    out_p = np.empty((k, 3), np.float64)
    out_c = np.empty((k, 3), np.float64)
    for axis in range(3):
        out_p[:, axis] = np.bincount(inverse, weights=points[:, axis], minlength=k)
        out_c[:, axis] = np.bincount(inverse, weights=colors[:, axis], minlength=k)
    out_p /= counts[:, None]
    out_c /= counts[:, None]
    return out_p.astype(np.float32), np.clip(np.rint(out_c), 0, 255).astype(np.uint8)


def _box(m: np.ndarray) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1) pixel bounds of a boolean image's pixels (x1 and y1 exclusive); None if it has none."""
    rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
    if len(rows) == 0:
        return None
    return int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1


def _cell_groups(key: np.ndarray) -> tuple[np.ndarray, int]:
    """(n,) index of each key among the sorted distinct keys, and their number: `np.unique`'s
    inverse without the sorted copy, flags and counts it also makes (a third of a downsampling)."""
    order = np.argsort(key)
    ordered = key[order]
    step = np.empty(len(key), np.intp)
    step[0] = 0
    np.not_equal(ordered[1:], ordered[:-1], out=step[1:])
    group = np.cumsum(step)
    inverse = np.empty(len(key), np.intp)
    inverse[order] = group
    return inverse, int(group[-1]) + 1


def _pick(image: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """`image[ys, xs]` of an (h, w) or (h, w, c) image, as one `np.take` of flat pixel indices: numpy's
    indexing by two index arrays costs several times more."""
    h, w = image.shape[:2]
    return np.take(image.reshape(h * w, *image.shape[2:]), ys * w + xs, axis=0)


def backproject(frame: Frame, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """World-frame points of pixels.

    Parameters
    ----------
    frame : Frame
        Supplies depth (m), K and T_world_camera (OpenCV axes).
    ys, xs : (n,) int
        Pixel rows and columns, all with valid depth.

    Returns
    -------
    (n, 3) float64 world-frame points (m).
    """
    z = _pick(frame.depth, ys, xs).astype(np.float64)
    K = frame.K
    cam = np.stack([(xs - K[0, 2]) * z / K[0, 0], (ys - K[1, 2]) * z / K[1, 1], z], axis=1)
    T = frame.T_world_camera
    return cam @ T[:3, :3].T + T[:3, 3]


def mask_pixels(m: np.ndarray, valid: np.ndarray,
                config: ObjectsConfig) -> tuple[tuple[int, int, int, int], int, np.ndarray, np.ndarray] | None:
    """The mask's box and pixel count (after erosion), and the rows and columns of its pixels
    with valid depth in row-major order; None where too few pixels or valid depths are left.

    All of it is computed inside the mask's box: a mask is a whole image around a small object,
    and an image-wide `np.nonzero` or erosion costs more than the rest of a detection. Eroding
    the box gives the image's erosion, as everything outside the box is background anyway."""
    c = config
    box = _box(m)
    if box is None:
        return None
    x0, y0, x1, y1 = box
    sub = m[y0:y1, x0:x1]
    if c.mask_erosion_px > 0:
        # Detector masks spill over their object's silhouette onto what lies behind it.
        eroded = ndimage.binary_erosion(sub, iterations=c.mask_erosion_px)
        if np.count_nonzero(eroded) >= c.min_mask_pixels:
            ex0, ey0, ex1, ey1 = _box(eroded)  # type: ignore[misc]  # not empty: it has pixels
            sub, box = eroded[ey0:ey1, ex0:ex1], (x0 + ex0, y0 + ey0, x0 + ex1, y0 + ey1)
    area = int(np.count_nonzero(sub))
    if area < c.min_mask_pixels:
        return None
    x0, y0, x1, y1 = box
    ys, xs = np.nonzero(sub & valid[y0:y1, x0:x1])
    if len(ys) < c.min_points:
        return None
    return box, area, ys + y0, xs + x0


def denoise(points: np.ndarray, config: ObjectsConfig) -> np.ndarray:
    """(n,) bool: points that survive the outlier filter and lie in the largest cluster.

    Point spacing grows with depth and at grazing angles, so both steps are relative to the
    local spacing rather than absolute: a point is an outlier when its mean distance to its
    `outlier_nb` neighbours, divided by that of its neighbours, exceeds the mask's mean
    ratio by `outlier_std` standard deviations (isolated flying pixels), and two points are
    linked when closer than `cluster_radius` or twice their local spacing.
    """
    c = config
    n = len(points)
    k = min(c.outlier_nb, n - 1)
    if k < 2:
        return np.ones(n, bool)
    d, j = cKDTree(points).query(points, k=k + 1)
    d, j = d[:, 1:], j[:, 1:]
    mean = d.mean(axis=1)
    ratio = mean / np.maximum(mean[j].mean(axis=1), 1e-9)
    keep = ratio <= ratio.mean() + c.outlier_std * ratio.std()
    # One neighbour query serves both steps: the kNN edges short enough form the graph
    # whose largest component is kept.
    # max(radius, 2 max(s_i, s_j)) = max(max(radius, 2 s_i), 2 s_j) exactly (doubling and max do not
    # round), with two of the three operations on the n points instead of their n x k edges.
    twice = 2 * d[:, min(3, k - 1)]
    edge = (d <= np.maximum(np.maximum(c.cluster_radius, twice)[:, None], twice[j])) & keep[:, None] & keep[j]
    # Row-major kNN edges are already in CSR order: no COO conversion and index sort per mask.
    # int32 indices and float64 weights, as connected_components wants them: no conversions.
    indptr = np.zeros(n + 1, np.int32)
    np.cumsum(np.count_nonzero(edge, axis=1), out=indptr[1:])
    indices = j[edge].astype(np.int32)
    graph = csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    sizes = np.bincount(comp, weights=keep.astype(np.float64))
    return keep & (comp == int(np.argmax(sizes)))
