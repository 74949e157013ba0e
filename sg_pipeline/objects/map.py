"""`ObjectMap`: object nodes built incrementally from frames and their masks."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np

from sensors.frame import Frame
from sg_pipeline.descriptors.base import Descriptor
from sg_pipeline.errors import ConfigError
from sg_pipeline.objects.clouds import _pick, backproject, denoise, mask_pixels, voxel_downsample
from sg_pipeline.objects.config import THREADS, ObjectsConfig
from sg_pipeline.objects.nodes import (ObjectNode, View, _best_views, _Detection, _finish, _label_similarity, _Node,
                                       _overlap, _vote)
from sg_pipeline.segmentation.base import Mask


class ObjectMap:
    """Object nodes built incrementally from frames and their masks.

    Parameters
    ----------
    config : ObjectsConfig
        Thresholds and sizes.
    descriptor : Descriptor
        Visual descriptor of mask crops (called from several threads at once when `threads` > 1).
    threads : int
        Threads that turn a frame's masks into point clouds side by side; the nodes do not depend
        on it.
    """

    def __init__(self, config: ObjectsConfig, descriptor: Descriptor, threads: int = THREADS) -> None:
        self.config = config
        self.descriptor = descriptor
        self.threads = threads
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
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
        pixels = mask_pixels(mask.mask, valid, c)
        if pixels is None:
            return None
        box, area, ys, xs = pixels
        if len(ys) > c.max_mask_points:
            take = np.linspace(0, len(ys) - 1, c.max_mask_points).astype(np.int64)
            ys, xs = ys[take], xs[take]
        points, colors = voxel_downsample(backproject(frame, ys, xs), _pick(frame.rgb, ys, xs), c.voxel_size)
        keep = denoise(points, c)
        crop = frame.rgb[box[1]:box[3], box[0]:box[2]]
        desc = np.asarray(self.descriptor.describe(crop), dtype=np.float64)
        norm = np.linalg.norm(desc)
        if not np.isfinite(norm) or norm == 0:
            return None
        return _Detection(points[keep], colors[keep], desc / norm, mask.label,
                          View(frame.index, box, area, float(mask.score)))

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
