"""The objects layer's settings (`ObjectsConfig`), its presets per kind of segmenter and its threads."""

from __future__ import annotations

from dataclasses import dataclass

from sg_pipeline.errors import ConfigError

#: Threads of an `ObjectMap` where its caller gives none: two keep a 2-core machine busy (more only contend).
THREADS = 2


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

#: Object-layer settings per kind of segmenter. A detector misses small objects in most views and
#: confuses classes: a node seen once is kept when that was a fair share of the frames that showed
#: its place, and nodes merge whatever their classes say (the vote then picks the class).
OBJECTS_PRESETS: dict[str, ObjectsConfig] = {
    "gt": ObjectsConfig(),
    "detector": ObjectsConfig(mask_erosion_px=2, min_mean_score=0.5, min_observations=1, min_detection_rate=0.35,
                              merge_label_similarity=0.0),
}
