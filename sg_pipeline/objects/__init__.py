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

The layer in modules: `config` (the settings and their presets), `nodes` (what a node is, and the
rules that fuse detections into nodes), `clouds` (a mask into a world-frame point cloud) and `map`
(`ObjectMap`, which associates, fuses, merges and prunes).
"""

from sg_pipeline.objects.clouds import backproject, voxel_downsample
from sg_pipeline.objects.config import OBJECTS_PRESETS, THREADS, ObjectsConfig
from sg_pipeline.objects.map import ObjectMap, node_boxes, snapshot_nodes
from sg_pipeline.objects.nodes import BEST_VIEWS, ObjectNode, OrientedBox, View, oriented_box

__all__ = ["BEST_VIEWS", "OBJECTS_PRESETS", "THREADS", "ObjectMap", "ObjectNode", "ObjectsConfig", "OrientedBox", "View",
           "backproject", "node_boxes", "oriented_box", "snapshot_nodes", "voxel_downsample"]
