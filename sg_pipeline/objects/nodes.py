"""The objects layer's nodes: what a mask and a node are (`View`, `ObjectNode`, `OrientedBox`), the
point clouds under construction and the rules that fuse them (the class vote, overlaps, best views)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

#: Views kept per node for attribute extraction (the largest, most confident masks).
BEST_VIEWS = 3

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
