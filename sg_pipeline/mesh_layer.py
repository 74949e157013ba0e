"""Layer 1, the mesh: semantic TSDF fusion of RGB-D frames into a labelled mesh, plus free space.

`SemanticTSDF` fuses frames three ways at once, all in the world frame (z up, metres):

* geometry and colour in an Open3D ``VoxelBlockGrid`` TSDF (marching cubes gives the mesh);
* label evidence per voxel in a sparse, sorted table of (voxel, label) keys: each frame that sees a
  voxel adds one vote to it, split over the labels of its pixels in that voxel, so a voxel's
  distribution is the fraction of the frames that saw each label there;
* a dense occupancy grid (`VoxelGrid`): rays carve free voxels, their end points mark occupied
  ones. `sg_pipeline.places` builds the places layer from it.

Label voxels and occupancy voxels share one lattice: voxel ``i`` spans ``[i, i + 1) * voxel_size``
on each axis (world frame).

A frame is checked and projected in the caller's thread, then fused on one worker thread of its
own (Open3D and numpy release the GIL), so the next frame's segmentation and objects run beside
it; one worker fusing in order gives the same results as fusing in the caller.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import open3d as o3d
import open3d.core as o3c

from sensors.camera import Intrinsics
from sensors.dataset import drain
from sensors.frame import Frame
from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.mesh_ply import LabelledMesh, read_ply, write_ply

#: `VoxelGrid.states` values.
UNKNOWN, FREE, OCCUPIED = 0, 1, 2

#: Bits of one voxel coordinate in a packed key (offset to be non-negative), and bits of a label.
_COORD_BITS = 17
_COORD_OFFSET = 1 << (_COORD_BITS - 1)
_LABEL_BITS = 12
#: Most labels a `SemanticTSDF` can hold: 2 ** _LABEL_BITS.
MAX_LABELS = 1 << _LABEL_BITS
#: Voxels per block edge and initial block capacity of the Open3D VoxelBlockGrid.
_BLOCK_RESOLUTION = 8
_BLOCK_COUNT = 20_000
#: TSDF weight (observations) a voxel needs to take part in marching cubes.
_MESH_MIN_WEIGHT = 1.0
#: Metres of margin added around the occupancy grid whenever it grows, so it rarely grows again.
_GROW_MARGIN_M = 2.0
#: Smallest and largest voxel edge in metres a `MeshConfig` takes.
MIN_VOXEL_M, MAX_VOXEL_M = 0.01, 1.0
#: Frames handed to the fusing thread and not yet fused, at most: the caller waits beyond it, so a
#: slow fusion holds the caller back instead of piling frames up in memory.
_QUEUED_FRAMES = 3


@dataclass(frozen=True)
class MeshConfig:
    """How frames are fused.

    Attributes
    ----------
    voxel_size : float
        Edge of a TSDF, label and occupancy voxel in metres.
    sdf_trunc_voxels : float
        TSDF truncation distance in voxels.
    depth_min, depth_max : float
        Depth in metres outside which a pixel is ignored (depth beyond `depth_max` still carves
        free space up to `depth_max`).
    integrate_stride : int
        Integrate every k-th frame passed to `SemanticTSDF.integrate`; the others are skipped.
    label_pixel_stride : int
        Label evidence and occupied voxels come from every k-th pixel in u and v (a 320x240 image at
        k = 2 still puts several pixels in every 5 cm voxel within 5 m).
    free_pixel_stride : int
        Free space is carved along the rays of every k-th pixel in u and v; gaps between rays fill
        in over the frames.
    min_label_weight : float
        Votes (frames) a voxel needs before its label counts; below it a vertex gets label 0.
    occupied_min_ratio : float
        A voxel that was hit is occupied when its hits are at least this fraction of the frames
        that hit or crossed it; a ray grazing a surface crosses voxels that other rays hit, so a
        few crossings must not erase a surface.
    """

    voxel_size: float = 0.05
    sdf_trunc_voxels: float = 4.0
    depth_max: float = 5.0
    depth_min: float = 0.1
    integrate_stride: int = 1
    label_pixel_stride: int = 2
    free_pixel_stride: int = 4
    min_label_weight: float = 1.0
    occupied_min_ratio: float = 0.2

    def __post_init__(self) -> None:
        for name in ("voxel_size", "sdf_trunc_voxels", "depth_max"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"MeshConfig.{name} = {v!r}: must be a positive number")
        if not MIN_VOXEL_M <= self.voxel_size <= MAX_VOXEL_M:
            # The occupancy grid is dense: 5 mm voxels over a 10 m flat are already 4 GB.
            raise ConfigError(f"MeshConfig.voxel_size = {self.voxel_size!r}: must be in [{MIN_VOXEL_M:g}, "
                              f"{MAX_VOXEL_M:g}] m")
        if not 0 <= self.depth_min < self.depth_max:
            raise ConfigError(f"MeshConfig depth range [{self.depth_min!r}, {self.depth_max!r}]: need 0 <= min < max")
        for name in ("integrate_stride", "label_pixel_stride", "free_pixel_stride"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"MeshConfig.{name} = {v!r}: must be an integer >= 1")
        if not (math.isfinite(self.min_label_weight) and self.min_label_weight >= 0):
            raise ConfigError(f"MeshConfig.min_label_weight = {self.min_label_weight!r}: must be >= 0")
        if not 0 < self.occupied_min_ratio <= 1:
            raise ConfigError(f"MeshConfig.occupied_min_ratio = {self.occupied_min_ratio!r}: must be in (0, 1]")

    @property
    def sdf_trunc(self) -> float:
        """TSDF truncation distance in metres."""
        return self.sdf_trunc_voxels * self.voxel_size


@dataclass
class VoxelGrid:
    """A dense occupancy grid, world frame.

    Attributes
    ----------
    origin : (3,) float64
        World position in metres of the minimum corner of voxel (0, 0, 0).
    voxel_size : float
        Voxel edge in metres.
    states : (nx, ny, nz) int8
        `UNKNOWN`, `FREE` or `OCCUPIED` per voxel; axis 2 is world z.
    camera_poses : (N, 4, 4) float64
        `T_world_camera` of the frames integrated into it (OpenCV camera axes); `places` estimates
        the floors from them.
    """

    origin: np.ndarray
    voxel_size: float
    states: np.ndarray
    camera_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))

    def centers_z(self) -> np.ndarray:
        """(nz,) float64 world z in metres of the centres of the voxel layers."""
        return self.origin[2] + (np.arange(self.states.shape[2]) + 0.5) * self.voxel_size


@dataclass
class _Occupancy:
    """Per-voxel counts of the frames that hit (`hits`) and crossed (`misses`) each voxel."""

    lo: np.ndarray  # (3,) int64 lattice index of voxel (0, 0, 0)
    hits: np.ndarray  # (nx, ny, nz) uint16
    misses: np.ndarray  # (nx, ny, nz) uint16

    def ensure(self, lo: np.ndarray, hi: np.ndarray, margin: int) -> None:
        """Grow the grid (copying) so it holds lattice indices lo..hi inclusive."""
        cur_hi = self.lo + np.array(self.hits.shape) - 1
        if self.hits.size and (lo >= self.lo).all() and (hi <= cur_hi).all():
            return
        new_lo = np.minimum(self.lo, lo - margin) if self.hits.size else lo - margin
        new_hi = np.maximum(cur_hi, hi + margin) if self.hits.size else hi + margin
        shape = tuple(int(s) for s in new_hi - new_lo + 1)
        hits, misses = np.zeros(shape, np.uint16), np.zeros(shape, np.uint16)
        if self.hits.size:
            o = self.lo - new_lo
            sl = tuple(slice(int(a), int(a) + s) for a, s in zip(o, self.hits.shape))
            hits[sl], misses[sl] = self.hits, self.misses
        self.lo, self.hits, self.misses = new_lo, hits, misses

    def count(self, grid: np.ndarray, flat: np.ndarray, frames: int) -> None:
        """Add one to `grid` at flat indices `flat` (duplicates count once: one frame, one vote).

        A count is at most the `frames` fused (this one included), so below the uint16 limit it
        cannot overflow and needs no clamp."""
        view = grid.reshape(-1)
        if frames < np.iinfo(np.uint16).max:
            view[flat] += 1
        else:
            view[flat] = np.minimum(view[flat], np.iinfo(np.uint16).max - 1) + 1


def has_surface(depth: np.ndarray, config: MeshConfig) -> bool:
    """Whether a (H, W) depth image (metres, 0 invalid) has a pixel within [depth_min, depth_max] of
    `config`: what a frame needs to add a surface (a sensor dropout gives none: all zeros, or all
    beyond range)."""
    d = np.asarray(depth)
    return bool(((d >= config.depth_min) & (d <= config.depth_max) & (d > 0)).any())


class SemanticTSDF:
    """Fuses RGB-D frames with per-pixel labels into a TSDF, label votes and an occupancy grid.

    Parameters
    ----------
    config : MeshConfig
    intrinsics : Intrinsics
        The camera; every frame's images must have its size.
    num_labels : int
        Labels are 0..num_labels-1; 0 means none (no evidence), at most `MAX_LABELS`.
    background : bool
        Fuse frames on a worker thread (see the module docstring); False fuses each frame before
        `integrate` returns. The results are the same.
    """

    def __init__(self, config: MeshConfig, intrinsics: Intrinsics, num_labels: int, *,
                 background: bool = True) -> None:
        if not isinstance(num_labels, (int, np.integer)) or not 1 <= num_labels <= MAX_LABELS:
            raise ConfigError(f"num_labels = {num_labels!r}: must be an integer in [1, {MAX_LABELS}]")
        self.config = config
        self.intrinsics = intrinsics
        self.num_labels = int(num_labels)
        # The tensor VoxelBlockGrid: the legacy ScalableTSDFVolume of Open3D 0.20's wheels extracts
        # no surface (a single frame gives 0 to 8 vertices). Its hash map grows past block_count.
        self._grid = o3d.t.geometry.VoxelBlockGrid(
            attr_names=("tsdf", "weight", "color"), attr_dtypes=(o3c.float32, o3c.float32, o3c.float32),
            attr_channels=((1), (1), (3)), voxel_size=config.voxel_size, block_resolution=_BLOCK_RESOLUTION,
            block_count=_BLOCK_COUNT, device=o3c.Device("CPU:0"))
        self._K = o3c.Tensor(intrinsics.K, o3c.float64)
        h, w = intrinsics.height, intrinsics.width
        v, u = np.mgrid[0:h, 0:w].astype(np.float64)
        # Camera-frame ray directions with z = 1: a pixel's point is depth * ray.
        self._rays = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
                               np.ones_like(u)], axis=-1)
        # Sorted (voxel << label bits | label) keys and their votes: the sparse label table.
        self._label_keys = np.zeros(0, np.int64)
        self._label_votes = np.zeros(0, np.float64)
        self._occ = _Occupancy(np.zeros(3, np.int64), np.zeros((0, 0, 0), np.uint16), np.zeros((0, 0, 0), np.uint16))
        self._poses: list[np.ndarray] = []
        self._calls = 0
        self._background = background
        self._worker: ThreadPoolExecutor | None = None
        self._queued: deque[Future] = deque()
        # A second waiter (the build's mesh thread beside free_space) blocks until every frame is fused.
        self._waiting = threading.Lock()

    @property
    def camera_poses(self) -> np.ndarray:
        """(N, 4, 4) float64 `T_world_camera` of the frames fused so far (skipped ones excluded)."""
        return np.array(self._poses).reshape(-1, 4, 4)

    @property
    def frames_integrated(self) -> int:
        """How many frames were fused (skipped ones excluded)."""
        return len(self._poses)

    def integrate(self, frame: Frame, labels: np.ndarray | None = None) -> bool:
        """Fuse one frame; returns False where `integrate_stride` skips it or it has no surface
        (`has_surface`: Open3D refuses a frame that touches no voxel).

        Parameters
        ----------
        frame : Frame
            rgb (H, W, 3) uint8, depth (H, W) float32 metres (0 invalid), T_world_camera (4, 4).
        labels : (H, W) int array or None
            Label index per pixel, 0..num_labels-1 (0: none); None adds no label evidence (for
            ground-truth labels pass ``frame.semantic`` when the label indices are category ids).
        """
        self._calls += 1
        if (self._calls - 1) % self.config.integrate_stride:
            return False
        cfg = self.config
        shape = (self.intrinsics.height, self.intrinsics.width)
        if frame.depth.shape != shape or frame.rgb.shape != (*shape, 3) or frame.rgb.dtype != np.uint8:
            raise PipelineError(f"frame {frame.index}: depth {frame.depth.shape} / rgb {frame.rgb.shape} "
                                f"{frame.rgb.dtype}; expected {shape} float depth and {(*shape, 3)} uint8 rgb "
                                f"(the intrinsics' {shape[1]}x{shape[0]})")
        if labels is not None:
            labels = np.asarray(labels)
            if labels.shape != shape or labels.dtype.kind not in "iu":
                raise PipelineError(f"frame {frame.index}: labels are {labels.dtype} {labels.shape}; "
                                    f"expected integers {shape}")
            if labels.size and (int(labels.min()) < 0 or int(labels.max()) >= self.num_labels):
                raise PipelineError(f"frame {frame.index}: labels span [{labels.min()}, {labels.max()}]; "
                                    f"must be in [0, {self.num_labels - 1}] (num_labels = {self.num_labels})")
        T = np.asarray(frame.T_world_camera, dtype=np.float64)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise PipelineError(f"frame {frame.index}: T_world_camera is not a finite (4, 4) matrix")
        depth = np.asarray(frame.depth, dtype=np.float32)
        valid = np.isfinite(depth) & (depth >= cfg.depth_min) & (depth > 0)
        surface = valid & (depth <= cfg.depth_max)
        if not surface.any():
            return False
        # Everything the fusing thread reads is copied here, so the caller may reuse the frame's arrays.
        d_img = o3d.t.geometry.Image(o3c.Tensor(np.where(surface, depth, np.float32(0))))
        rgb = frame.rgb.astype(np.float32)
        rgb /= 255.0  # in place: the same float32 division, one temporary less per frame
        c_img = o3d.t.geometry.Image(o3c.Tensor(rgb))
        extrinsic = o3c.Tensor(np.linalg.inv(T), o3c.float64)
        R, t = T[:3, :3], T[:3, 3]
        s = cfg.label_pixel_stride
        d_s, surf_s = depth[::s, ::s], surface[::s, ::s]
        pts = (self._rays[::s, ::s][surf_s] * d_s[surf_s][:, None]) @ R.T + t
        vox = np.floor(pts / cfg.voxel_size).astype(np.int64)
        rays_w, ray_len = self._free_rays(depth, valid, R)
        far = t + rays_w * ray_len[:, None]
        _check_range(np.vstack([vox, np.floor(far / cfg.voxel_size).astype(np.int64),
                                np.floor(t / cfg.voxel_size).astype(np.int64)[None]]), frame.index, cfg.voxel_size)
        lab = labels[::s, ::s][surf_s].astype(np.int64) if labels is not None and len(vox) else None
        self._poses.append(T.copy())
        self._submit(d_img, c_img, extrinsic, vox, lab, t.copy(), rays_w, ray_len)
        return True

    def _submit(self, *fuse_args) -> None:
        """Fuse a frame (`_fuse`) on the worker thread, or here without one; raise a failed frame's error."""
        if not self._background:
            self._fuse(*fuse_args)
            return
        try:
            while self._queued and (self._queued[0].done() or len(self._queued) >= _QUEUED_FRAMES):
                self._queued.popleft().result()
        except BaseException:
            # A frame failed, so the fused state is incomplete: drop the frames behind it, end the thread.
            self._worker.shutdown(cancel_futures=True)
            self._worker = None
            self._queued.clear()
            raise
        if self._worker is None:
            self._worker = ThreadPoolExecutor(1, thread_name_prefix="tsdf")
        self._queued.append(self._worker.submit(self._fuse, *fuse_args))

    def _fuse(self, d_img, c_img, extrinsic, vox: np.ndarray, lab: np.ndarray | None, t: np.ndarray,
              rays_w: np.ndarray, ray_len: np.ndarray) -> None:
        cfg = self.config
        blocks = self._grid.compute_unique_block_coordinates(d_img, self._K, extrinsic, 1.0, cfg.depth_max,
                                                             cfg.sdf_trunc_voxels)
        self._grid.integrate(blocks, d_img, c_img, self._K, extrinsic, 1.0, cfg.depth_max, cfg.sdf_trunc_voxels)
        if lab is not None:
            self._add_label_votes(vox, lab)
        self._update_occupancy(vox, t, rays_w, ray_len)

    def wait(self) -> None:
        """Wait until every frame handed to `integrate` is fused, and end the fusing thread.

        Raises the first error a frame's fusion raised. `mesh`, `free_space` and `voxel_labels`
        wait first.
        """
        with self._waiting:
            worker, self._worker = self._worker, None
            drain(self._queued, worker)

    def _free_rays(self, depth: np.ndarray, valid: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World directions (k, 3) (unit z in the camera) and lengths (k,) in metres to carve free."""
        cfg = self.config
        s = cfg.free_pixel_stride
        d, ok = depth[::s, ::s], valid[::s, ::s]
        # Stop a voxel short of the surface so the ray does not free the voxel it hits.
        length = np.minimum(d[ok], cfg.depth_max) - cfg.voxel_size
        keep = length > cfg.depth_min
        return self._rays[::s, ::s][ok][keep] @ R.T, length[keep].astype(np.float64)

    def _add_label_votes(self, vox: np.ndarray, lab: np.ndarray) -> None:
        """One vote per voxel seen in this frame, split over the labels of its pixels."""
        keep = lab > 0
        if not keep.any():
            return
        keys = (_pack(vox[keep]) << _LABEL_BITS) | lab[keep]
        pair, n = np.unique(keys, return_counts=True)
        voxel = pair >> _LABEL_BITS
        starts = np.flatnonzero(np.r_[True, voxel[1:] != voxel[:-1]])
        totals = np.add.reduceat(n, starts)
        votes = n / np.repeat(totals, np.diff(np.r_[starts, len(pair)]))
        pos = np.searchsorted(self._label_keys, pair)
        found = pos < len(self._label_keys)
        found[found] = self._label_keys[pos[found]] == pair[found]
        self._label_votes[pos[found]] += votes[found]
        # np.insert keeps the table sorted: `pair` is sorted, so new keys go in order.
        self._label_keys = np.insert(self._label_keys, pos[~found], pair[~found])
        self._label_votes = np.insert(self._label_votes, pos[~found], votes[~found])

    def _update_occupancy(self, vox: np.ndarray, origin: np.ndarray, rays: np.ndarray, length: np.ndarray) -> None:
        cfg = self.config
        vs = cfg.voxel_size
        # One sample per voxel length along each ray, from depth_min to the ray's end.
        n = np.maximum(np.floor((length - cfg.depth_min) / vs).astype(np.int64) + 1, 0)
        cam = np.floor(origin / vs).astype(np.int64)
        ends = np.floor((origin + rays * length[:, None]) / vs).astype(np.int64)
        both = np.vstack([vox, ends, cam[None]])
        self._occ.ensure(both.min(axis=0), both.max(axis=0), int(math.ceil(_GROW_MARGIN_M / vs)))
        occ = self._occ
        # Sample k of a ray lies at t = depth_min / vs + k voxels: one float32 value per k, looked up.
        k = np.arange(int(n.sum()), dtype=np.int32) - np.repeat((np.cumsum(n) - n).astype(np.int32), n)
        t = (cfg.depth_min / vs + np.arange(int(n.max(initial=0)), dtype=np.int32)).astype(np.float32)[k]
        # Grid-local voxel coordinates, axis by axis in float32 (in place: one buffer for all axes):
        # the hot loop of `integrate`.
        local = (origin / vs - occ.lo).astype(np.float32)
        dirs = rays.astype(np.float32)  # t is in voxels, so unscaled directions give voxel offsets
        nx, ny, nz = occ.hits.shape
        index = np.int32 if nx * ny * nz < 2 ** 31 else np.int64  # halves the memory traffic of the loop
        flat, coord = np.zeros(len(t), index), np.empty(len(t), np.float32)
        for axis, size in enumerate((nx, ny, nz)):
            flat *= size
            np.multiply(np.repeat(dirs[:, axis], n), t, out=coord)
            coord += local[axis]
            flat += coord.astype(index)
        frames = len(self._poses)
        occ.count(occ.misses, flat, frames)
        if len(vox):
            lv = vox - occ.lo
            occ.count(occ.hits, (lv[:, 0] * ny + lv[:, 1]) * nz + lv[:, 2], frames)

    def free_space(self, z_range: tuple[float, float] | None = None) -> VoxelGrid:
        """The occupancy grid of the frames integrated so far (`VoxelGrid`); with `z_range` (world z,
        metres) only its layers in that range, give or take one (a floor's band costs a slab)."""
        self.wait()
        occ, vs = self._occ, self.config.voxel_size
        hits_grid, miss_grid, k0 = _slab(occ, vs, z_range)
        # FREE is 1 and UNKNOWN 0, so the crossed voxels' mask is the state array itself; the ratio test runs on
        # the few hit voxels only (fresh whole-grid temporaries cost more). Counts compare in float32, as ever.
        states = (miss_grid > 0).view(np.int8)
        hit = np.flatnonzero(hits_grid)
        hits, misses = hits_grid.reshape(-1)[hit].astype(np.float32), miss_grid.reshape(-1)[hit].astype(np.float32)
        states.reshape(-1)[hit[hits >= self.config.occupied_min_ratio * (hits + misses)]] = OCCUPIED
        return VoxelGrid((occ.lo + np.array([0, 0, k0])) * vs, vs, states, self.camera_poses)

    def voxel_labels(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The label table, one row per voxel with votes.

        Returns
        -------
        index : (k, 3) int64
            Lattice index of the voxel (its centre is ``(index + 0.5) * voxel_size``, world frame).
        label : (k,) int32
            The most voted label.
        confidence : (k,) float32
            Its share of the voxel's votes.
        weight : (k,) float64
            The voxel's votes: the frames that saw a label in it.
        """
        self.wait()
        if not len(self._label_keys):
            return np.zeros((0, 3), np.int64), np.zeros(0, np.int32), np.zeros(0, np.float32), np.zeros(0)
        voxel = self._label_keys >> _LABEL_BITS
        label = self._label_keys & (MAX_LABELS - 1)
        starts = np.flatnonzero(np.r_[True, voxel[1:] != voxel[:-1]])
        total = np.add.reduceat(self._label_votes, starts)
        group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(voxel)]))
        # Per voxel, the row with the most votes: order by (voxel, votes) and take each group's last.
        order = np.lexsort((self._label_votes, group))
        last = order[np.r_[starts[1:], len(voxel)] - 1]
        return (_unpack(voxel[starts]), label[last].astype(np.int32),
                (self._label_votes[last] / total).astype(np.float32), total)

    def mesh(self) -> LabelledMesh:
        """Marching cubes of the TSDF, each vertex labelled from its nearest labelled voxel."""
        self.wait()
        if not self._poses:
            vertices, faces, colors = np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.uint8)
        else:
            m = self._grid.extract_triangle_mesh(weight_threshold=_MESH_MIN_WEIGHT)
            vertices = m.vertex.positions.numpy().astype(np.float64)
            faces = m.triangle.indices.numpy().astype(np.int64).reshape(-1, 3)
            colors = np.clip(np.rint(m.vertex.colors.numpy() * 255), 0, 255).astype(np.uint8).reshape(-1, 3)
        vertices, faces, colors = _canonical(vertices, faces, colors)
        labels, conf = self._vertex_labels(vertices)
        return LabelledMesh(vertices, faces, colors, labels, conf)

    def _vertex_labels(self, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(vertices)
        labels, conf = np.zeros(n, np.int32), np.zeros(n, np.float32)
        index, lab, cf, weight = self.voxel_labels()
        ok = weight >= self.config.min_label_weight
        keys, lab, cf = _pack(index[ok]), lab[ok], cf[ok]
        if not len(keys) or not n:
            return labels, conf
        g = vertices / self.config.voxel_size - 0.5  # in units where voxel centres are integers
        base = np.floor(g).astype(np.int64)
        best = np.full(n, np.inf)
        pick = np.full(n, -1)
        # A key is linear in the lattice index while every coordinate stays in the packed range, so the
        # key of a neighbour is the vertex's key plus the offset's: one pack per vertex, not per offset.
        linear = base.min() - 1 >= -_COORD_OFFSET and base.max() + 2 < _COORD_OFFSET
        # The 8 voxels around a vertex first, then a ring further out for vertices still without one.
        for offsets, todo in ((range(0, 2), np.arange(n)), (range(-1, 3), None)):
            if todo is None:
                todo = np.flatnonzero(pick < 0)
            b, gt = base[todo], g[todo]
            kb = _pack(b)
            for o in np.array(np.meshgrid(offsets, offsets, offsets, indexing="ij")).reshape(3, -1).T:
                k = kb + ((int(o[0]) << (2 * _COORD_BITS)) + (int(o[1]) << _COORD_BITS) + int(o[2])) if linear \
                    else _pack(b + o)
                pos = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
                hit = np.flatnonzero(keys[pos] == k)
                d = (((b[hit] + o) - gt[hit]) ** 2).sum(axis=1)
                better = d < best[todo[hit]]
                best[todo[hit[better]]] = d[better]
                pick[todo[hit[better]]] = pos[hit[better]]
        has = pick >= 0
        labels[has], conf[has] = lab[pick[has]], cf[pick[has]]
        return labels, conf


def _slab(occ: _Occupancy, vs: float, z_range: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray, int]:
    """(hits, misses, k0): the counts of the voxel layers of `occ` whose centres lie in `z_range`
    (metres) give or take one layer, the first of them k0; every layer (the arrays themselves) without a range."""
    k0, k1 = 0, occ.hits.shape[2]
    if z_range is None or not occ.hits.size:
        return occ.hits, occ.misses, 0
    zc = (occ.lo[2] + np.arange(k1) + 0.5) * vs
    inside = np.flatnonzero((zc >= z_range[0] - vs) & (zc <= z_range[1] + vs))
    k0, k1 = (int(inside[0]), int(inside[-1]) + 1) if len(inside) else (0, 0)
    return np.ascontiguousarray(occ.hits[:, :, k0:k1]), np.ascontiguousarray(occ.misses[:, :, k0:k1]), k0


def _check_range(vox: np.ndarray, index: int, voxel_size: float) -> None:
    """`PipelineError` where frame `index`'s (k, 3) voxel indices leave the lattice a key can pack."""
    if len(vox) and (vox.min() < -_COORD_OFFSET or vox.max() >= _COORD_OFFSET):
        bad = vox[np.abs(vox).max(axis=1).argmax()] * voxel_size
        raise PipelineError(f"frame {index}: point {bad.tolist()} m is beyond the +-{_COORD_OFFSET} voxels "
                            f"({_COORD_OFFSET * voxel_size:g} m) a SemanticTSDF can index")


def _pack(idx: np.ndarray) -> np.ndarray:
    """(k,) int64 keys of (k, 3) lattice indices, ordered by x, then y, then z."""
    u = idx.astype(np.int64) + _COORD_OFFSET
    return (u[:, 0] << (2 * _COORD_BITS)) | (u[:, 1] << _COORD_BITS) | u[:, 2]


def _unpack(keys: np.ndarray) -> np.ndarray:
    mask = (1 << _COORD_BITS) - 1
    return np.stack([(keys >> (2 * _COORD_BITS)) & mask, (keys >> _COORD_BITS) & mask, keys & mask],
                    axis=1) - _COORD_OFFSET


def _canonical(vertices: np.ndarray, faces: np.ndarray, colors: np.ndarray):
    """The mesh with vertices sorted by position and faces by their vertices: Open3D's parallel
    marching cubes emits them in a different order each run, and the same frames must give the
    same bytes (and the same surface samples when scored)."""
    if not len(vertices):
        return vertices, faces, colors
    order = np.lexsort((vertices[:, 2], vertices[:, 1], vertices[:, 0]))
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    faces = inverse[faces]
    # Start each face at its smallest index (a rotation keeps its orientation), then sort them.
    first = np.argmin(faces, axis=1)
    faces = np.take_along_axis(faces, (first[:, None] + np.arange(3)) % 3, axis=1)
    faces = faces[np.lexsort((faces[:, 2], faces[:, 1], faces[:, 0]))]
    return vertices[order], faces, colors[order]


__all__ = [
    "FREE", "MAX_LABELS", "OCCUPIED", "UNKNOWN", "LabelledMesh", "MeshConfig", "SemanticTSDF", "VoxelGrid",
    "has_surface", "read_ply", "write_ply"]
