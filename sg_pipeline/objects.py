"""Layer 2, objects: instance masks fused into 3D object nodes (the ConceptGraphs scheme).

Each mask of a frame becomes a small world-frame point cloud (back-projected valid depth,
voxel-downsampled, denoised, reduced to its largest spatial cluster) with a visual descriptor
of its RGB crop. A detection is associated with the existing node that it overlaps most in
space, looks most like and agrees with in label; a detection of another class joins a node it
overlaps both ways, so a detector's class confusions land in the object's node, whose class is
a vote over its detections (weighted by score and mask size). It is fused into that node or
starts a new one. Every `ObjectsConfig.merge_every` frames, and at the end, nodes that turned
out to be duplicates of one object (over-segmentation, an association missed) are merged. At the
end, nodes are dropped that were detected in too few frames, or in too small a share of the
frames that had their place in view (spurious and misclassified masks are seldom repeated), or
with too low a mean score (ConceptGraphs' filters, with the view count of Hydra-style
visibility checks).

Everything is deterministic: the same frames and masks always give the same nodes.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy import ndimage
from scipy.spatial import cKDTree

from sensors.frame import Frame
from sg_pipeline.descriptors.base import Descriptor
from sg_pipeline.errors import ConfigError
from sg_pipeline.segmentation.base import Mask

#: Views kept per node for attribute extraction (the largest, most confident masks).
BEST_VIEWS = 3
#: Threads of an `ObjectMap` by default: two keep a 2-core machine busy (more only contend).
THREADS = 2
#: Where a caller that runs several builds side by side (a suite's worker processes) caps the threads
#: of each: a positive integer (`sensors.render.lighting.THREADS_ENV`, read by the bake as well).
THREADS_ENV = "SIMHARNESS_THREADS"


def default_threads() -> int:
    """`THREADS`, or fewer where the environment's `THREADS_ENV` asks for fewer."""
    cap = os.environ.get(THREADS_ENV, "")
    return max(1, min(THREADS, int(cap))) if cap.isdigit() and int(cap) > 0 else THREADS


@dataclass(frozen=True)
class ObjectsConfig:
    """How masks become object nodes.

    Attributes
    ----------
    voxel_size : float
        Edge of the downsampling voxel grid (m); points of one voxel are averaged.
    depth_max : float
        Depth readings beyond this (m) are ignored (too noisy on real sensors).
    min_mask_pixels : int
        Masks with fewer pixels are dropped.
    min_points : int
        Masks with fewer valid depth points (counted before downsampling) are dropped.
    max_mask_points : int
        At most this many pixels of one mask are back-projected (an even stride over the mask),
        which bounds the per-frame cost of masks that cover much of the image.
    outlier_nb : int
        Neighbours of the statistical outlier filter.
    outlier_std : float
        A point whose mean distance to its `outlier_nb` neighbours exceeds the mask's mean by
        this many standard deviations is removed.
    cluster_radius : float
        Points closer than this (m, along the neighbour graph) are one cluster; only the
        largest cluster of a mask is kept, which drops depth that bled across an object's edge
        onto the background.
    match_radius : float
        A point of a detection overlaps a node if a node point lies within this distance (m).
    min_mean_score : float
        Nodes whose detections scored less than this on average are dropped at the end
        (spurious masks come with low confidence).
    mask_erosion_px : int
        Pixels eroded off each mask before back-projection (detector and model masks bleed
        over object edges onto the background; ground-truth masks need 0).
    overlap_threshold : float
        A node is a candidate for a detection only if at least this fraction of the detection's
        points overlap it.
    descriptor_weight : float
        Weight of the descriptor cosine similarity in the association score.
    semantic_bonus : float
        Added to the association score when the detection's label is the node's top label.
    match_threshold : float
        A detection joins the best candidate only if its score ``overlap + descriptor_weight *
        cos + semantic_bonus * same_label`` reaches this; with the defaults a detection with a
        different label than the node needs a large overlap, so a cup touching a table does not
        join the table.
    merge_every : int
        `ObjectMap.merge` runs after every this many frames (and in `ObjectMap.finalize`).
    merge_overlap : float
        Two nodes merge when at least this fraction of the points of one of them overlaps the
        other...
    merge_similarity : float
        ...their descriptors have at least this cosine similarity...
    merge_label_similarity : float
        ...and their class distributions at least this cosine similarity.
    min_observations : int
        Nodes seen in fewer frames are removed by `ObjectMap.finalize`.
    min_detection_rate : float
        Nodes detected in fewer than this share of the frames that had their place in view (from
        the frame that first saw them on) are removed by `ObjectMap.finalize`: a spurious or
        misclassified mask is seldom repeated where a real object is detected again whenever it is
        in view. 0 turns this off.
    view_min_pixels : int
        A node's place counts as in view of a frame when its centre projects into the image in
        front of the depth there (not occluded) and its box covers at least this many pixels:
        detectors miss objects that look small.
    max_points_per_node : int
        A node's cloud is re-downsampled on a coarser grid when it grows beyond this.
    """

    voxel_size: float = 0.025
    depth_max: float = 5.0
    min_mask_pixels: int = 30
    mask_erosion_px: int = 0
    min_mean_score: float = 0.0
    min_points: int = 20
    max_mask_points: int = 20000
    outlier_nb: int = 16
    outlier_std: float = 2.0
    cluster_radius: float = 0.1
    match_radius: float = 0.05
    overlap_threshold: float = 0.2
    descriptor_weight: float = 0.5
    semantic_bonus: float = 0.5
    match_threshold: float = 1.0
    merge_every: int = 20
    merge_overlap: float = 0.4
    merge_similarity: float = 0.7
    merge_label_similarity: float = 0.5
    min_observations: int = 2
    min_detection_rate: float = 0.0
    view_min_pixels: int = 600
    max_points_per_node: int = 5000

    def __post_init__(self) -> None:
        for name in ("voxel_size", "depth_max", "match_radius", "cluster_radius", "outlier_std"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"objects {name} = {getattr(self, name)!r}: must be > 0")
        for name in ("min_mask_pixels", "min_points", "max_mask_points", "outlier_nb", "merge_every",
                     "min_observations", "max_points_per_node", "view_min_pixels"):
            if getattr(self, name) < 1:
                raise ConfigError(f"objects {name} = {getattr(self, name)!r}: must be >= 1")
        for name in ("overlap_threshold", "merge_overlap", "min_detection_rate"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"objects {name} = {getattr(self, name)!r}: must be in [0, 1]")


@dataclass(frozen=True)
class View:
    """One mask that saw a node.

    Attributes
    ----------
    frame : int
        `Frame.index` of the observation.
    box : (x0, y0, x1, y1) int
        Pixel bounds of the mask, x1 and y1 exclusive.
    area : int
        Mask pixels.
    score : float
        The segmenter's confidence.
    """

    frame: int
    box: tuple[int, int, int, int]
    area: int
    score: float


@dataclass(frozen=True)
class OrientedBox:
    """A box with a vertical axis, rotated about z.

    Attributes
    ----------
    center : (3,) float64
        World-frame centre (m).
    extents : (3,) float64
        Full side lengths (m) along the box's own x (major horizontal axis), y and z (up).
    yaw : float
        Rotation of the box's x axis from the world x axis about z, radians in [-pi/2, pi/2).
    """

    center: np.ndarray
    extents: np.ndarray
    yaw: float


@dataclass(frozen=True, eq=False)
class ObjectNode:
    """One object of the map, as `ObjectMap.finalize` returns it.

    Attributes
    ----------
    id : str
        ``"O0"``, ``"O1"``, ... in the order the nodes were first seen.
    label : str
        Top label of `class_distribution`.
    class_distribution : dict of str to float
        The class vote: per label, the sum over its detections of score x sqrt(mask pixels)
        (a large, confident mask saw more of the object than a sliver at the image edge),
        normalised to sum to 1, labels sorted.
    points : (n, 3) float32
        Fused world-frame points (m).
    colors : (n, 3) uint8
        RGB of each point.
    centroid : (3,) float64
        Mean of `points` (m, world frame).
    aabb : (2, 3) float64
        World-frame axis-aligned bounds, [[min], [max]] (m).
    obb : OrientedBox
        Box from a PCA of the points in xy, z up.
    descriptor : (dim,) float32
        Unit-length mean of the detections' descriptors.
    frames : tuple of int
        Sorted indices of the frames that saw it.
    observations : int
        Detections fused into it.
    best_views : tuple of View
        Up to three views with the largest mask area x score, best first.
    """

    id: str
    label: str
    class_distribution: dict[str, float]
    points: np.ndarray
    colors: np.ndarray
    centroid: np.ndarray
    aabb: np.ndarray
    obb: OrientedBox
    descriptor: np.ndarray
    frames: tuple[int, ...]
    observations: int
    best_views: tuple[View, ...]


def _bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3,) lower and upper corners of (n, 3) points, of their dtype. Over an axis-major copy: numpy
    reduces the columns of an (n, 3) array three values at a time, some thirty times slower."""
    by_axis = np.ascontiguousarray(points.T)
    return by_axis.min(axis=1), by_axis.max(axis=1)


class _Cloud:
    """The neighbour queries of a point cloud (`points`), built when first asked for and kept until
    the points change (the subclass clears `_tree` and `_bounds` then)."""

    points: np.ndarray
    _tree: cKDTree | None
    _bounds: tuple[np.ndarray, np.ndarray] | None

    @property
    def tree(self) -> cKDTree:
        """KD-tree of the points."""
        if self._tree is None:
            self._tree = cKDTree(self.points)
        return self._tree

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) lower and upper corners of the points (m): every frame asks every node for them, and
        most nodes do not change in a frame."""
        if self._bounds is None:
            self._bounds = _bounds(self.points)
        return self._bounds


@dataclass
class _Detection(_Cloud):
    """One processed mask: its cloud (world frame), descriptor and view."""

    points: np.ndarray  # (m, 3) float32
    colors: np.ndarray  # (m, 3) uint8
    descriptor: np.ndarray  # (dim,) float64, unit length
    label: str
    view: View
    _tree: cKDTree | None = field(default=None, repr=False)
    _bounds: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)


@dataclass
class _Node(_Cloud):
    """A node under construction."""

    points: np.ndarray
    colors: np.ndarray
    descriptor_sum: np.ndarray
    evidence: dict[str, float]  # the class vote (see `ObjectNode.class_distribution`)
    frames: set[int]
    observations: int
    views: list[View]
    score_sum: float = 0.0  # the detections' scores
    in_view: int = 1  # frames that had its place in view, from the one that first saw it
    _tree: cKDTree | None = field(default=None, repr=False)
    _bounds: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def descriptor(self) -> np.ndarray:
        n = np.linalg.norm(self.descriptor_sum)
        return self.descriptor_sum / n if n > 0 else self.descriptor_sum

    @property
    def label(self) -> str:
        # Ties go to the alphabetically first label, so the result never depends on dict order.
        return min(self.evidence, key=lambda k: (-self.evidence[k], k))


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


class ObjectMap:
    """Object nodes built incrementally from frames and their masks.

    Parameters
    ----------
    config : ObjectsConfig
        Thresholds and sizes.
    descriptor : Descriptor
        Visual descriptor of mask crops (called from several threads at once when `threads` > 1).
    threads : int or None
        Threads that turn a frame's masks into point clouds side by side; the nodes do not depend
        on it. None: `default_threads`.
    """

    def __init__(self, config: ObjectsConfig, descriptor: Descriptor, threads: int | None = None) -> None:
        self.config = config
        self.descriptor = descriptor
        self.threads = default_threads() if threads is None else threads
        if isinstance(self.threads, bool) or not isinstance(self.threads, int) or self.threads < 1:
            raise ConfigError(f"objects threads = {threads!r}: must be an integer >= 1")
        self._pool: ThreadPoolExecutor | None = None
        self._nodes: list[_Node] = []
        self._frames_seen = 0

    def __len__(self) -> int:
        return len(self._nodes)

    # -- per frame ---------------------------------------------------------------------------

    def update(self, frame: Frame, masks: list[Mask]) -> list[int]:
        """Fuse the masks of one frame into the map.

        Every detection is associated with the nodes as they were before this frame, and each
        node takes at most one mask of a frame, so masks of one frame never chain or collapse.

        Returns
        -------
        list of int
            For each mask, the index of the node it joined or started (valid until the next
            `merge`), or -1 if it was dropped (too small, too little depth).
        """
        c = self.config
        valid = (frame.depth > 0) & (frame.depth <= c.depth_max)
        shown = self._in_view(frame, valid)
        found = self._detections(frame, masks, valid)
        # The masks of one frame are distinct instances: each node takes at most one of them,
        # the best-scoring pairs first.
        scored = sorted((-score, k, i) for k, (_, candidates) in enumerate(found) for i, score in candidates)
        owner: dict[int, int] = {}
        taken: set[int] = set()
        for _, k, i in scored:
            if k not in owner and i not in taken:
                owner[k] = i
                taken.add(i)
        for i in np.flatnonzero(shown).tolist() + sorted(taken - set(np.flatnonzero(shown).tolist())):
            self._nodes[i].in_view += 1
        out = []
        for k, (det, _) in enumerate(found):
            if det is None:
                out.append(-1)
                continue
            best = owner.get(k, -1)
            if best < 0:
                self._nodes.append(_Node(det.points, det.colors, det.descriptor.copy(), {det.label: _vote(det.view)},
                                         {det.view.frame}, 1, [det.view], det.view.score))
                out.append(len(self._nodes) - 1)
            else:
                self._fuse(self._nodes[best], det)
                out.append(best)
        self._frames_seen += 1
        if self._frames_seen % c.merge_every == 0:
            remap = self.merge()
            out = [remap[i] if i >= 0 else -1 for i in out]
        return out

    def _in_view(self, frame: Frame, valid: np.ndarray) -> np.ndarray:
        """(N,) bool: the nodes whose place `frame` shows (see `ObjectsConfig.view_min_pixels`)."""
        if not self._nodes or self.config.min_detection_rate == 0:
            return np.zeros(len(self._nodes), bool)
        b = np.array([n.bounds() for n in self._nodes], np.float64)  # (N, 2, 3)
        # The eight corners of each box, in camera coordinates: p_cam = R^T (p_world - t).
        pick = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)])
        corners = np.take_along_axis(b[:, None, :, :], pick[None, :, None, :], axis=2)[:, :, 0, :]
        T, K = frame.T_world_camera, frame.K
        cam = (np.concatenate([b.mean(axis=1)[:, None], corners], axis=1) - T[:3, 3]) @ T[:3, :3]
        z = cam[..., 2]
        ahead = (z > 0.05).all(axis=1) & (z[:, 0] <= self.config.depth_max)
        zs = np.where(z > 0.05, z, 1.0)
        u, v = K[0, 0] * cam[..., 0] / zs + K[0, 2], K[1, 1] * cam[..., 1] / zs + K[1, 2]
        h, w = valid.shape
        box_w = np.clip(u[:, 1:].max(axis=1), 0, w) - np.clip(u[:, 1:].min(axis=1), 0, w)
        box_h = np.clip(v[:, 1:].max(axis=1), 0, h) - np.clip(v[:, 1:].min(axis=1), 0, h)
        ui, vi = np.floor(u[:, 0]).astype(np.int64), np.floor(v[:, 0]).astype(np.int64)
        inside = ahead & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
        ui, vi = np.where(inside, ui, 0), np.where(inside, vi, 0)
        # Unoccluded: the surface seen at the centre's pixel is no nearer than the box's front.
        radius = np.linalg.norm(b[:, 1] - b[:, 0], axis=1) / 2
        front = valid[vi, ui] & (frame.depth[vi, ui] >= z[:, 0] - radius - self.config.match_radius)
        return inside & front & (box_w * box_h >= self.config.view_min_pixels)

    def _detections(self, frame: Frame, masks: list[Mask],
                    valid: np.ndarray) -> list[tuple[_Detection | None, list[tuple[int, float]]]]:
        """Per mask, in mask order, its `_detection` and that detection's `_candidates`, on `threads`
        threads: the masks of a frame are independent (no node changes before all are done), and
        their neighbour queries and image work release the GIL. Two threads may build one node's
        tree at once; they build the same tree."""
        lo, hi = self._padded_bounds()

        def one(mask: Mask) -> tuple[_Detection | None, list[tuple[int, float]]]:
            det = self._detection(frame, mask, valid)
            return det, [] if det is None else self._candidates(det, lo, hi)

        if self.threads < 2 or len(masks) < 2:
            return [one(m) for m in masks]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="objects")
        return list(self._pool.map(one, masks))

    def _padded_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) lower and upper box corners of the nodes, padded by `match_radius` (m)."""
        r = self.config.match_radius
        if not self._nodes:
            return np.empty((0, 3)), np.empty((0, 3))
        b = np.array([n.bounds() for n in self._nodes])
        return b[:, 0] - r, b[:, 1] + r

    def _detection(self, frame: Frame, mask: Mask, valid: np.ndarray) -> _Detection | None:
        c = self.config
        pixels = self._pixels(mask.mask, valid)
        if pixels is None:
            return None
        box, area, ys, xs = pixels
        if len(ys) > c.max_mask_points:
            take = np.linspace(0, len(ys) - 1, c.max_mask_points).astype(np.int64)
            ys, xs = ys[take], xs[take]
        points, colors = voxel_downsample(backproject(frame, ys, xs), _pick(frame.rgb, ys, xs), c.voxel_size)
        keep = self._denoise(points)
        crop = frame.rgb[box[1]:box[3], box[0]:box[2]]
        desc = np.asarray(self.descriptor.describe(crop), dtype=np.float64)
        norm = np.linalg.norm(desc)
        if not np.isfinite(norm) or norm == 0:
            return None
        return _Detection(points[keep], colors[keep], desc / norm, mask.label,
                          View(frame.index, box, area, float(mask.score)))

    def _pixels(self, m: np.ndarray, valid: np.ndarray) -> tuple[tuple[int, int, int, int], int, np.ndarray, np.ndarray] | None:
        """The mask's box and pixel count (after erosion), and the rows and columns of its pixels
        with valid depth in row-major order; None where too few pixels or valid depths are left.

        All of it is computed inside the mask's box: a mask is a whole image around a small object,
        and an image-wide `np.nonzero` or erosion costs more than the rest of a detection. Eroding
        the box gives the image's erosion, as everything outside the box is background anyway."""
        c = self.config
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

    def _denoise(self, points: np.ndarray) -> np.ndarray:
        """(n,) bool: points that survive the outlier filter and lie in the largest cluster.

        Point spacing grows with depth and at grazing angles, so both steps are relative to the
        local spacing rather than absolute: a point is an outlier when its mean distance to its
        `outlier_nb` neighbours, divided by that of its neighbours, exceeds the mask's mean
        ratio by `outlier_std` standard deviations (isolated flying pixels), and two points are
        linked when closer than `cluster_radius` or twice their local spacing.
        """
        c = self.config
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

    def _candidates(self, det: _Detection, lo: np.ndarray, hi: np.ndarray) -> list[tuple[int, float]]:
        """(node index, association score) of the nodes `det` may join."""
        c = self.config
        dlo, dhi = det.bounds()
        # Only nodes whose (padded) boxes touch the detection's box can overlap it.
        near = np.flatnonzero(np.all((lo <= dhi) & (hi >= dlo), axis=1))
        out = []
        for i in near:
            node = self._nodes[i]
            overlap = _overlap(det.points, node, c.match_radius, c.overlap_threshold)
            if overlap < c.overlap_threshold:
                continue
            same = det.label == node.label
            # A detection of another class joins only if it covers much of the node too: a
            # toothbrush lying on a sink overlaps the sink, but is a small part of it.
            if not same and _overlap(node.points, det, c.match_radius, c.overlap_threshold) < c.overlap_threshold:
                continue
            score = overlap + c.descriptor_weight * float(node.descriptor @ det.descriptor) + c.semantic_bonus * same
            if score >= c.match_threshold:
                out.append((int(i), score))
        return out

    def _fuse(self, node: _Node, det: _Detection) -> None:
        self._set_points(node, np.concatenate([node.points, det.points]), np.concatenate([node.colors, det.colors]))
        node.descriptor_sum = node.descriptor_sum + det.descriptor
        node.evidence[det.label] = node.evidence.get(det.label, 0.0) + _vote(det.view)
        node.score_sum += det.view.score
        node.frames.add(det.view.frame)
        node.observations += 1
        node.views = _best_views(node.views + [det.view])

    def _set_points(self, node: _Node, points: np.ndarray, colors: np.ndarray) -> None:
        voxel = self.config.voxel_size
        p, col = voxel_downsample(points, colors, voxel)
        cap = self.config.max_points_per_node
        while len(p) > cap:
            # Surfaces: point count falls with the square of the voxel edge.
            voxel *= max(1.05, float(np.sqrt(len(p) / cap)))
            p, col = voxel_downsample(points, colors, voxel)
        node.points, node.colors, node._tree, node._bounds = p, col, None, None

    # -- merging and the result ---------------------------------------------------------------

    def merge(self) -> list[int]:
        """Merge pairs of nodes that are one object; return the new index of every old node.

        A pair merges when one node's points mostly overlap the other (`merge_overlap`), their
        descriptors agree (`merge_similarity`) and so do their class distributions
        (`merge_label_similarity`). The pair with the largest overlap merges first (the later
        node into the earlier), and rounds repeat until no pair qualifies.
        """
        alias = list(range(len(self._nodes)))
        while True:
            pairs = self._merge_candidates()
            if not pairs:
                break
            touched: set[int] = set()
            for _, i, j in pairs:
                if i in touched or j in touched:
                    continue
                touched |= {i, j}
                a, b = self._nodes[i], self._nodes[j]
                self._set_points(a, np.concatenate([a.points, b.points]), np.concatenate([a.colors, b.colors]))
                a.descriptor_sum = a.descriptor_sum + b.descriptor_sum
                for label, s in b.evidence.items():
                    a.evidence[label] = a.evidence.get(label, 0.0) + s
                a.frames |= b.frames
                a.observations += b.observations
                a.score_sum += b.score_sum
                a.in_view = max(a.in_view, b.in_view)
                a.views = _best_views(a.views + b.views)
                self._nodes[j] = None  # type: ignore[call-overload]
                alias = [i if k == j else k for k in alias]
            kept = [k for k, n in enumerate(self._nodes) if n is not None]
            new_index = {k: pos for pos, k in enumerate(kept)}
            alias = [new_index[k] for k in alias]
            self._nodes = [self._nodes[k] for k in kept]
        return alias

    def _merge_candidates(self) -> list[tuple[float, int, int]]:
        """(-overlap, i, j) of the qualifying pairs i < j, best first."""
        c = self.config
        lo, hi = self._padded_bounds()
        touch = np.all((lo[:, None] <= hi[None]) & (hi[:, None] >= lo[None]), axis=2)
        out = []
        for i, j in zip(*np.nonzero(np.triu(touch, 1))):
            a, b = self._nodes[i], self._nodes[j]
            if a.frames & b.frames:
                continue  # seen as two masks in one frame: two objects, however close
            if float(a.descriptor @ b.descriptor) < c.merge_similarity:
                continue
            if _label_similarity(a.evidence, b.evidence) < c.merge_label_similarity:
                continue
            overlap = max(_overlap(a.points, b, c.match_radius, c.merge_overlap),
                          _overlap(b.points, a, c.match_radius, c.merge_overlap))
            if overlap >= c.merge_overlap:
                out.append((-overlap, int(i), int(j)))
        return sorted(out)

    def finalize(self) -> list[ObjectNode]:
        """Merge duplicates, prune nodes seen too rarely (`min_observations`, `min_detection_rate`)
        or with too little confidence (`min_mean_score`), and return the nodes (the map keeps the
        merged, pruned state). Merging comes first: the fragments of one over-segmented object
        pool their frames before they are counted."""
        c = self.config
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        self.merge()
        self._nodes = [n for n in self._nodes if len(n.frames) >= c.min_observations
                       and len(n.frames) >= c.min_detection_rate * n.in_view
                       and n.score_sum / max(n.observations, 1) >= c.min_mean_score]
        return [_finish(f"O{k}", n) for k, n in enumerate(self._nodes)]


def node_boxes(objects: ObjectMap) -> list[tuple[str, np.ndarray, np.ndarray, int]]:
    """(label, (3,) lower and (3,) upper corner in metres, world, frames it was seen in) of every node
    of `objects` as it is now: not merged or pruned yet, so duplicates and nodes a finished map would
    drop are in it."""
    return [(n.label, *(np.asarray(b, np.float64) for b in n.bounds()), len(n.frames)) for n in objects._nodes]


def snapshot_nodes(objects: ObjectMap) -> list[ObjectNode]:
    """The nodes `ObjectMap.finalize` would return now, the map left as it is: copies of the nodes are
    merged and pruned, so later frames and the final nodes are the same with or without it."""
    other = ObjectMap.__new__(ObjectMap)
    other.__dict__.update(objects.__dict__)
    other._pool = None
    # Merging grows a node's sets, dicts and lists in place; its arrays it only replaces.
    other._nodes = [replace(n, evidence=dict(n.evidence), frames=set(n.frames), views=list(n.views))
                    for n in objects._nodes]
    return other.finalize()


def _vote(view: View) -> float:
    """A detection's weight in its node's class vote."""
    return view.score * float(np.sqrt(view.area))


def _overlap(points: np.ndarray, cloud: _Cloud, radius: float, needed: float = 0.0) -> float:
    """Fraction of `points` with a point of `cloud` within `radius`, where it is at least `needed`;
    below that, some value below `needed` (callers compare it with `needed` only, then).

    Only the points in the cloud's box grown by `radius` can have a neighbour in it, so only they
    are queried, and where too few of them are in it, the tree is not even built."""
    lo, hi = cloud.bounds()
    # A hair more than `radius`, in float64: no point left out has a neighbour within `radius`,
    # whatever the rounding of the box.
    pad = radius * (1 + 1e-6)
    inside = np.flatnonzero(np.all((points >= lo.astype(np.float64) - pad) & (points <= hi.astype(np.float64) + pad),
                                   axis=1))
    most = len(inside) / len(points)  # the overlap is at most this (as a float too: division is monotone)
    if most < needed:
        return most
    dist, _ = cloud.tree.query(points[inside], k=1, distance_upper_bound=radius)
    return np.count_nonzero(np.isfinite(dist)) / len(points)


def _label_similarity(a: dict[str, float], b: dict[str, float]) -> float:
    """Cosine similarity of two class-evidence vectors."""
    dot = sum(v * b.get(k, 0.0) for k, v in a.items())
    na = np.sqrt(sum(v * v for v in a.values()))
    nb = np.sqrt(sum(v * v for v in b.values()))
    return float(dot / (na * nb)) if na > 0 and nb > 0 else 0.0


def _best_views(views: list[View]) -> list[View]:
    # Largest area x score first; ties to the earlier frame, so the choice is deterministic.
    return sorted(views, key=lambda v: (-v.area * v.score, v.frame, v.box))[:BEST_VIEWS]


def oriented_box(points: np.ndarray) -> OrientedBox:
    """Box of `points` ((n, 3), m) from the principal axes of their xy spread, z up."""
    p = points.astype(np.float64)
    xy = p[:, :2] - p[:, :2].mean(axis=0)
    if len(p) >= 2:
        _, vecs = np.linalg.eigh(xy.T @ xy)
        major = vecs[:, -1]
    else:
        major = np.array([1.0, 0.0])
    yaw = float(np.arctan2(major[1], major[0]))
    # An axis and its opposite are the same box: fold the yaw into [-pi/2, pi/2).
    yaw = (yaw + np.pi / 2) % np.pi - np.pi / 2
    ca, sa = np.cos(yaw), np.sin(yaw)
    u = p[:, 0] * ca + p[:, 1] * sa
    v = -p[:, 0] * sa + p[:, 1] * ca
    lo = np.array([u.min(), v.min(), p[:, 2].min()])
    hi = np.array([u.max(), v.max(), p[:, 2].max()])
    mid = (lo + hi) / 2
    center = np.array([mid[0] * ca - mid[1] * sa, mid[0] * sa + mid[1] * ca, mid[2]])
    return OrientedBox(center, hi - lo, yaw)


def _finish(node_id: str, n: _Node) -> ObjectNode:
    total = sum(n.evidence.values())
    dist = {k: n.evidence[k] / total for k in sorted(n.evidence)}
    pts = n.points.astype(np.float32)
    return ObjectNode(
        id=node_id, label=n.label, class_distribution=dist, points=pts, colors=n.colors.astype(np.uint8),
        centroid=pts.astype(np.float64).mean(axis=0),
        aabb=np.stack(_bounds(pts)).astype(np.float64), obb=oriented_box(pts),
        descriptor=n.descriptor.astype(np.float32), frames=tuple(sorted(n.frames)), observations=n.observations,
        best_views=tuple(n.views))


#: Object-layer settings per kind of segmenter. A detector misses small objects in most views and
#: confuses classes: a node seen once is kept when that was a fair share of the frames that showed
#: its place, and nodes merge whatever their classes say (the vote then picks the class).
OBJECTS_PRESETS: dict[str, ObjectsConfig] = {
    "gt": ObjectsConfig(),
    "detector": ObjectsConfig(mask_erosion_px=2, min_mean_score=0.5, min_observations=1, min_detection_rate=0.35,
                              merge_label_similarity=0.0),
}
