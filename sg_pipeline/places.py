"""Layer 1, places: a sparse graph of obstacle-free points from the generalized Voronoi diagram.

Per floor, the voxels of a band of heights above the floor (where the robot's body is) collapse
into a 2D map: a cell is free when no voxel of its column in the band is occupied and enough of
them are observed free, and an obstacle otherwise (occupied or unknown: the robot may only plan
through space it has seen). The
Euclidean distance field of that map gives each free cell its clearance; the generalized Voronoi
diagram (GVD) is the ridge of cells whose nearest obstacles lie on two different sides. The GVD,
pruned to cells with at least `PlacesConfig.min_clearance` and thinned to one cell, becomes a
graph: nodes at junctions, at ends and about every `node_spacing` metres along the ridge; each edge
carries the smallest clearance along its stretch of ridge. Where the ridge breaks (a narrow door)
while the free space around it is connected, the parts are joined along a shortest path through
cells with enough clearance, so each floor's graph is connected where its free space is.

Everything is in the world frame, z up, metres; a place's z is its floor's elevation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.mesh_layer import FREE, OCCUPIED, VoxelGrid

#: Nearest obstacle cells of two neighbouring cells further apart than this many cells (and than
#: the cells' distance to them: the sites are over 60 degrees apart as seen from the cell) lie on
#: different obstacles or sides, so the two cells straddle the GVD. Along one straight wall the
#: nearest cells of neighbours are about one cell apart; the angle test drops the ridge spurs that
#: a jagged obstacle outline would grow.
_SITE_SEPARATION_CELLS = 2.0
#: Holes in the ridge mask up to this many cells are filled before thinning.
_PINHOLE_CELLS = 4
#: Metres from a camera position to the region of cells with clearance that it reaches.
_CAMERA_REACH_M = 0.5
#: Camera heights further apart than this (metres) belong to different floors.
_FLOOR_GAP_M = 1.0


@dataclass(frozen=True)
class PlacesConfig:
    """How places are built.

    Attributes
    ----------
    resolution : float or None
        Cell edge of the 2D free map in metres: None uses the voxel size; otherwise an integer
        multiple of it (blocks of voxels: free when all are free).
    min_clearance : float
        Metres a place (and every cell of an edge) keeps from obstacles: the robot's radius.
    node_spacing : float
        Metres between consecutive nodes along the ridge.
    band : (float, float)
        Heights above the floor in metres that must be free for the robot: from above the floor
        surface (whose voxels are occupied) to the robot's height.
    min_free_fraction : float
        Fraction of a column's band voxels that must be observed free for a free cell (any occupied
        voxel makes it an obstacle); 1 demands the whole column, below 1 tolerates voxels no ray
        crossed (the rays of a frame are sampled, so some voxels between them stay unknown).
    fill_cells : int
        Gaps of unknown cells up to about twice this many cells wide inside free space are closed
        (a morphological closing that never frees a column holding an occupied voxel); 0: none.
    reachable_only : bool
        Keep only places in regions the cameras moved through (``VoxelGrid.camera_poses``; every
        region when there are none): pockets seen over furniture, like the inside of a bathtub,
        are free in the band but out of the robot's reach.
    """

    resolution: float | None = None
    min_clearance: float = 0.25
    node_spacing: float = 1.0
    band: tuple[float, float] = (0.1, 1.4)
    min_free_fraction: float = 0.5
    fill_cells: int = 2
    reachable_only: bool = True

    def __post_init__(self) -> None:
        if self.resolution is not None and not (math.isfinite(self.resolution) and 0 < self.resolution <= 1.0):
            raise ConfigError(f"PlacesConfig.resolution = {self.resolution!r}: must be None or a number of metres "
                              f"in (0, 1]")
        if not (math.isfinite(self.min_clearance) and self.min_clearance >= 0):
            raise ConfigError(f"PlacesConfig.min_clearance = {self.min_clearance!r}: must be >= 0 metres")
        if not (math.isfinite(self.node_spacing) and self.node_spacing > 0):
            raise ConfigError(f"PlacesConfig.node_spacing = {self.node_spacing!r}: must be > 0 metres")
        if not 0 < self.min_free_fraction <= 1:
            raise ConfigError(f"PlacesConfig.min_free_fraction = {self.min_free_fraction!r}: must be in (0, 1]")
        if not isinstance(self.fill_cells, int) or self.fill_cells < 0:
            raise ConfigError(f"PlacesConfig.fill_cells = {self.fill_cells!r}: must be an integer >= 0")
        lo, hi = self.band
        if not 0 <= lo < hi:
            raise ConfigError(f"PlacesConfig.band = {self.band!r}: need 0 <= low < high metres above the floor")


@dataclass
class PlacesGraph:
    """Places of all floors.

    Attributes
    ----------
    positions : (n, 3) float64
        World positions in metres; z is the floor's elevation.
    clearance : (n,) float64
        Metres from the place to the nearest obstacle cell of its floor's free map (distance between
        cell centres, so at most half a cell more than the distance to the obstacle's surface).
    floor : (n,) int64
        Index into `floor_heights`.
    edges : (k, 2) int64
        Node index pairs, i < j.
    edge_clearance : (k,) float64
        Smallest clearance in metres along the cells the edge stands for.
    floor_heights : (f,) float64
        Floor elevations in metres.
    """

    positions: np.ndarray
    clearance: np.ndarray
    floor: np.ndarray
    edges: np.ndarray
    edge_clearance: np.ndarray
    floor_heights: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_networkx(self) -> nx.Graph:
        """Undirected graph: node i has ``position`` (3-tuple), ``clearance``, ``floor``; an edge has
        ``clearance`` and ``length`` (metres between its nodes)."""
        g = nx.Graph()
        for i, (p, c, f) in enumerate(zip(self.positions, self.clearance, self.floor)):
            g.add_node(i, position=tuple(float(x) for x in p), clearance=float(c), floor=int(f))
        for (i, j), c in zip(self.edges, self.edge_clearance):
            g.add_edge(int(i), int(j), clearance=float(c),
                       length=float(np.linalg.norm(self.positions[i] - self.positions[j])))
        return g


@dataclass
class FloorMap:
    """The 2D free map of one floor.

    Attributes
    ----------
    origin : (2,) float64
        World (x, y) in metres of the minimum corner of cell (0, 0).
    resolution : float
        Cell edge in metres.
    free : (nx, ny) bool
        Cells whose band column is observed free.
    distance : (nx, ny) float64
        Metres from each cell centre to the nearest non-free cell centre (0 on non-free cells).
    """

    origin: np.ndarray
    resolution: float
    free: np.ndarray
    distance: np.ndarray

    def cell_centres(self, cells: np.ndarray) -> np.ndarray:
        """(k, 2) world (x, y) in metres of (k, 2) integer cells."""
        return self.origin + (np.asarray(cells) + 0.5) * self.resolution


def estimate_floors(poses: np.ndarray, camera_height: float | None = None,
                    free_space: VoxelGrid | None = None) -> np.ndarray:
    """Floor elevations from camera poses.

    Camera heights are clustered into floors by 1D gap clustering (a gap over `_FLOOR_GAP_M`
    starts a new floor). A floor is the cluster's median camera z minus `camera_height` when that
    is given; otherwise the occupied surface below the cameras in `free_space`: per camera, the
    top of the highest occupied voxel below it in its column, the median over the cluster. A
    cluster none of whose cameras stands over such a voxel (a floor visited too briefly) takes the
    camera height above the floor that the other clusters show; `PipelineError` when none does.

    Parameters
    ----------
    poses : (N, 4, 4) float64
        `T_world_camera`, world z up.
    camera_height : float, optional
        Metres of the camera above the floor.
    free_space : VoxelGrid, optional
        Needed when `camera_height` is None.

    Returns
    -------
    (f,) float64
        Floor elevations in metres, ascending.
    """
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or not len(poses):
        raise PipelineError(f"poses are {poses.shape}; expected (N, 4, 4) with N >= 1 to estimate floors")
    z = np.sort(poses[:, 2, 3])
    groups = np.split(z, np.flatnonzero(np.diff(z) > _FLOOR_GAP_M) + 1)
    if camera_height is not None:
        return np.array([float(np.median(g)) - camera_height for g in groups])
    if free_space is None:
        raise PipelineError("estimate_floors needs camera_height or free_space (to find the floor below the cameras)")
    vs, states = free_space.voxel_size, free_space.states
    cam = poses[:, :3, 3]
    cell = np.floor((cam - free_space.origin) / vs).astype(np.int64)
    inside = ((cell >= 0) & (cell < states.shape)).all(axis=1)
    tops = np.full(len(cam), np.nan)
    for i in np.flatnonzero(inside):
        below = np.flatnonzero(states[cell[i, 0], cell[i, 1], :cell[i, 2]] == OCCUPIED)
        if len(below):
            tops[i] = free_space.origin[2] + (below[-1] + 0.5) * vs
    out, heights = [], []
    for g in groups:
        sel = (cam[:, 2] >= g[0]) & (cam[:, 2] <= g[-1]) & np.isfinite(tops)
        out.append(float(np.median(tops[sel])) if sel.any() else None)
        if sel.any():
            heights.append(float(np.median(cam[sel, 2] - tops[sel])))
    if not heights:
        g = groups[0]
        raise PipelineError(f"no occupied voxel below the cameras at z {g[0]:.2f}..{g[-1]:.2f} m: "
                            f"pass floor_heights or camera_height")
    # A floor seen too briefly to show a surface under its cameras (a short visit) takes the camera
    # height the other floors show.
    height = float(np.median(heights))
    return np.array([f if f is not None else float(np.median(g)) - height for f, g in zip(out, groups)])


def floor_map(free_space: VoxelGrid, floor_height: float, config: PlacesConfig = PlacesConfig()) -> FloorMap:
    """The 2D free map and distance field of the floor at `floor_height` metres (`FloorMap`)."""
    free, _, origin, res = band_cells(free_space, floor_height, config)
    # Padded: beyond the grid is unobserved, an obstacle like any unknown cell.
    distance = ndimage.distance_transform_edt(np.pad(free, 1), sampling=res)[1:-1, 1:-1] if free.any() \
        else np.zeros(free.shape)
    return FloorMap(origin, res, free, distance)


def band_cells(free_space: VoxelGrid, floor_height: float,
               config: PlacesConfig = PlacesConfig()) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The robot's band of the floor at `floor_height` metres, collapsed to 2D cells.

    Returns
    -------
    free : (nx, ny) bool
        Cells whose band column is observed free (`PlacesConfig.min_free_fraction`, gaps closed by
        `fill_cells`); x is axis 0.
    occupied : (nx, ny) bool
        Cells whose band column holds an occupied voxel (never free); the rest are unknown.
    origin : (2,) float64
        World (x, y) in metres of the minimum corner of cell (0, 0).
    resolution : float
        Cell edge in metres (`PlacesConfig.resolution`, or the voxel size).
    """
    vs = free_space.voxel_size
    zc = free_space.centers_z()
    band = (zc >= floor_height + config.band[0]) & (zc <= floor_height + config.band[1])
    if not band.any():
        raise PipelineError(f"floor at {floor_height:.3f} m: its band {config.band} m lies outside the voxel grid's "
                            f"z range [{zc[0] - vs / 2:.3f}, {zc[-1] + vs / 2:.3f}] m")
    cols = free_space.states[:, :, band]
    blocked = (cols == OCCUPIED).any(axis=2)
    free = ~blocked & ((cols == FREE).mean(axis=2) >= config.min_free_fraction)
    if config.fill_cells:
        free = ndimage.binary_closing(free, np.ones((3, 3), bool), iterations=config.fill_cells,
                                      border_value=1) & ~blocked
    res, origin = vs, free_space.origin[:2].astype(np.float64)
    if config.resolution is not None:
        check_resolution(config.resolution, vs)
        k = int(round(config.resolution / vs))
        nx_, ny_ = free.shape[0] // k, free.shape[1] // k
        free = free[:nx_ * k, :ny_ * k].reshape(nx_, k, ny_, k).all(axis=(1, 3))
        blocked = blocked[:nx_ * k, :ny_ * k].reshape(nx_, k, ny_, k).any(axis=(1, 3))
        res = vs * k
    return free, blocked, origin, res


def check_resolution(resolution: float | None, voxel_size: float) -> None:
    """`ConfigError` unless `resolution` (`PlacesConfig.resolution`) is None or an integer multiple of
    the voxel size (m) of the free space the places are built on."""
    if resolution is None:
        return
    k = resolution / voxel_size
    if abs(k - round(k)) > 1e-6 or round(k) < 1:
        raise ConfigError(f"PlacesConfig.resolution = {resolution!r}: must be an integer multiple of the voxel size "
                          f"{voxel_size!r}")


def build_places(free_space: VoxelGrid, floor_heights: Sequence[float] | None = None,
                 config: PlacesConfig = PlacesConfig()) -> PlacesGraph:
    """Places of every floor of `free_space`.

    Parameters
    ----------
    free_space : VoxelGrid
        Occupancy from `SemanticTSDF.free_space`.
    floor_heights : sequence of float, optional
        Floor elevations in metres; estimated from ``free_space.camera_poses`` (`estimate_floors`)
        when None.
    config : PlacesConfig

    Returns
    -------
    PlacesGraph
    """
    if floor_heights is None:
        if not len(free_space.camera_poses):
            raise PipelineError("build_places: no floor_heights and the free space holds no camera poses "
                                "to estimate them from")
        floor_heights = estimate_floors(free_space.camera_poses, free_space=free_space)
    heights = np.asarray(floor_heights, dtype=np.float64).reshape(-1)
    if not np.isfinite(heights).all():
        raise PipelineError(f"floor_heights = {heights.tolist()}: must be finite metres")
    pos, clear, floor, edges, eclear = [], [], [], [], []
    for f, h in enumerate(heights):
        fm = floor_map(free_space, float(h), config)
        cams = free_space.camera_poses[:, :3, 3] if config.reachable_only else np.zeros((0, 3))
        # A camera belongs to the highest floor below it.
        on_floor = np.searchsorted(np.sort(heights), cams[:, 2], side="right") - 1 == np.sum(heights < h)
        cells, ce, ec = _floor_graph(fm, config, cams[on_floor, :2])
        base = sum(len(p) for p in pos)
        xy = fm.cell_centres(cells)
        pos.append(np.column_stack([xy, np.full(len(xy), h)]))
        clear.append(fm.distance[tuple(cells.T)] if len(cells) else np.zeros(0))
        floor.append(np.full(len(cells), f, np.int64))
        edges.append(ce + base)
        eclear.append(ec)
    return PlacesGraph(np.vstack(pos).reshape(-1, 3), np.concatenate(clear), np.concatenate(floor),
                       np.vstack(edges).reshape(-1, 2).astype(np.int64), np.concatenate(eclear), heights)


def ridge(fm: FloorMap, min_clearance: float) -> np.ndarray:
    """(nx, ny) bool GVD cells of `fm` with clearance >= `min_clearance`, before thinning.

    A free cell is on the ridge when a 4-neighbour's nearest obstacle cell lies more than
    `_SITE_SEPARATION_CELLS`, and more than the cell's own distance, from the cell's nearest
    obstacle cell, and the cell is at least as far from obstacles as that neighbour (so only one
    side of the bisector is marked).
    """
    free = fm.free
    if not free.any() or free.all():
        return np.zeros(free.shape, bool)
    _, idx = ndimage.distance_transform_edt(free, return_indices=True)
    d = fm.distance
    out = np.zeros(free.shape, bool)
    for axis in (0, 1):
        for shift in (1, -1):
            nb_idx = np.roll(idx, shift, axis=axis + 1)
            nb_d = np.roll(d, shift, axis=axis)
            nb_free = np.roll(free, shift, axis=axis)
            # np.roll wraps around: the wrapped row or column has no neighbour.
            edge = [slice(None)] * 2
            edge[axis] = 0 if shift == 1 else -1
            nb_free[tuple(edge)] = False
            sep = np.hypot(*(idx - nb_idx).astype(np.float64))
            out |= free & nb_free & (sep > np.maximum(_SITE_SEPARATION_CELLS, d / fm.resolution)) & (d >= nb_d)
    return out & (d >= min_clearance)


def thin(mask: np.ndarray) -> np.ndarray:
    """Guo-Hall thinning of a (nx, ny) bool mask to 8-connected one-cell-wide curves.

    (Zhang-Suen would erase two-cell-thick diagonal ridges, which the GVD of a room corner is.)
    """
    img = np.pad(mask.astype(bool), 1)
    while True:
        changed = False
        for step in (0, 1):
            # P2..P9: north, then clockwise.
            p2, p3, p4, p5, p6, p7, p8, p9 = (np.roll(np.roll(img, -dx, 0), -dy, 1) for dx, dy in
                                              ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)))
            c = ((~p2 & (p3 | p4)).astype(np.int8) + (~p4 & (p5 | p6)) + (~p6 & (p7 | p8)) + (~p8 & (p9 | p2)))
            n1 = (p9 | p2).astype(np.int8) + (p3 | p4) + (p5 | p6) + (p7 | p8)
            n2 = (p2 | p3).astype(np.int8) + (p4 | p5) + (p6 | p7) + (p8 | p9)
            n = np.minimum(n1, n2)
            m = ((p6 | p7 | ~p9) & p8) if step == 0 else ((p2 | p3 | ~p5) & p4)
            kill = img & (c == 1) & (n >= 2) & (n <= 3) & ~m
            if kill.any():
                img &= ~kill
                changed = True
        if not changed:
            return img[1:-1, 1:-1]


def _floor_graph(fm: FloorMap, config: PlacesConfig,
                 cameras_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Places of one floor: (n, 2) cells, (k, 2) edges into them, (k,) edge clearance; only in the
    regions the (k, 2) world camera positions `cameras_xy` reach, unless there are none."""
    mask = ridge(fm, config.min_clearance)
    if len(cameras_xy):
        mask &= _reachable(fm, config, cameras_xy)
    # Two-sided marks at ties leave pinholes in the ridge, which thinning would keep as tiny loops.
    holes, n_holes = ndimage.label(ndimage.binary_fill_holes(mask) & ~mask)
    if n_holes:
        sizes = np.bincount(holes.ravel())
        mask |= (sizes <= _PINHOLE_CELLS)[holes] & (holes > 0)
    skel = thin(mask)
    spacing = config.node_spacing
    cells, edges, eclear = _sparsify(skel, fm.distance, fm.resolution, spacing)
    return _connect(fm, config, cells, edges, eclear, max(1, int(round(spacing / fm.resolution))))


def _reachable(fm: FloorMap, config: PlacesConfig, cameras_xy: np.ndarray) -> np.ndarray:
    """(nx, ny) bool cells with clearance >= min_clearance connected to a camera position (or to the
    nearest such cell within `_CAMERA_REACH_M` of it: the robot squeezes past tighter spots)."""
    ok = fm.free & (fm.distance >= config.min_clearance)
    region, _ = ndimage.label(ok, structure=np.ones((3, 3)))
    if not ok.any():
        return ok
    gap, (ix, iy) = ndimage.distance_transform_edt(~ok, sampling=fm.resolution, return_indices=True)
    cells = np.floor((cameras_xy - fm.origin) / fm.resolution).astype(np.int64)
    inside = ((cells >= 0) & (cells < fm.free.shape)).all(axis=1)
    cx, cy = cells[inside].T
    near = gap[cx, cy] <= _CAMERA_REACH_M
    keep = np.unique(region[ix[cx, cy][near], iy[cx, cy][near]])
    return np.isin(region, keep[keep > 0])


def _sparsify(skel: np.ndarray, dist: np.ndarray, res: float,
              spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes at the junctions and ends of a thinned skeleton and about every `spacing` metres along it.

    Nodes are seeded at ends (one neighbour) and junctions (three or more branches around the
    cell), then the skeleton cell furthest (along the skeleton) from every node is added while it is
    over half a spacing away. Each skeleton cell belongs to its nearest node; nodes whose cells touch
    are joined, the edge carrying the smallest clearance on the skeleton path between them.
    """
    cells = np.argwhere(skel)
    if not len(cells):
        return np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64), np.zeros(0)
    lin = np.full(skel.shape, -1, np.int64)
    lin[tuple(cells.T)] = np.arange(len(cells))
    graph = _grid_graph(skel, lin, res)
    padded = np.pad(skel, 1)
    ring = [padded[1 + dx:padded.shape[0] - 1 + dx, 1 + dy:padded.shape[1] - 1 + dy][tuple(cells.T)]
            for dx, dy in ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))]
    branches = sum((~ring[i] & ring[(i + 1) % 8]).astype(int) for i in range(8))
    degree = np.diff(graph.indptr) + np.diff(graph.tocsc().indptr)
    seeds = list(np.flatnonzero((degree <= 1) | (branches >= 3)))
    _, comp = connected_components(graph, directed=False)
    # A closed loop has no end or junction: seed it anywhere.
    seeds += [int(np.flatnonzero(comp == c)[0]) for c in np.unique(comp) if not np.isin(seeds, np.flatnonzero(
        comp == c)).any()]
    reach = np.min(dijkstra(graph, directed=False, indices=seeds), axis=0).reshape(-1)
    while reach.max() > spacing / 2:
        new = int(np.argmax(reach))
        seeds.append(new)
        reach = np.minimum(reach, dijkstra(graph, directed=False, indices=new, limit=spacing))
    geo, pred, owner = dijkstra(graph, directed=False, indices=seeds, min_only=True, return_predecessors=True)
    # Smallest clearance on the path from each cell to its node, filled nearest-first.
    low = dist[tuple(cells.T)].astype(np.float64)
    for c in np.argsort(geo, kind="stable"):
        if pred[c] >= 0:
            low[c] = min(low[c], low[pred[c]])
    node_of = np.full(len(cells), -1)
    node_of[seeds] = np.arange(len(seeds))
    g = graph.tocoo()
    a, b = node_of[owner[g.row]], node_of[owner[g.col]]
    cross = a != b
    best: dict[tuple[int, int], float] = {}
    for i, j, c in zip(a[cross], b[cross], np.minimum(low[g.row], low[g.col])[cross]):
        k = (min(i, j), max(i, j))
        best[k] = max(best.get(k, -1.0), float(c))
    keys = sorted(best)
    return (cells[seeds].astype(np.int64), np.array(keys, np.int64).reshape(-1, 2),
            np.array([best[k] for k in keys], np.float64))


def _connect(fm: FloorMap, config: PlacesConfig, cells: np.ndarray, edges: np.ndarray,
             eclear: np.ndarray, spacing: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Join graph components lying in one connected region of cells with clearance >= min_clearance,
    along shortest paths through that region (nodes every `spacing` cells along them)."""
    ok = fm.free & (fm.distance >= config.min_clearance)
    if len(cells) < 2:
        return cells, edges, eclear
    region, _ = ndimage.label(ok, structure=np.ones((3, 3)))
    lin = np.full(ok.shape, -1, np.int64)
    lin[ok] = np.arange(int(ok.sum()))
    grid = _grid_graph(ok, lin, fm.resolution)
    cells, edges, eclear = list(map(tuple, cells)), [tuple(e) for e in edges], list(eclear)
    while True:
        n = len(cells)
        adj = coo_matrix((np.ones(len(edges)), np.array(edges).reshape(-1, 2).T), shape=(n, n))
        ncomp, comp = connected_components(adj, directed=False)
        cell_arr = np.array(cells)
        reg = region[tuple(cell_arr.T)]
        # The first region holding two graph components; none left: done.
        todo = [r for r in np.unique(reg) if r > 0 and len(np.unique(comp[reg == r])) > 1]
        if not todo:
            return (cell_arr.astype(np.int64), np.array(edges, np.int64).reshape(-1, 2),
                    np.array(eclear, np.float64))
        r = todo[0]
        comps = np.unique(comp[reg == r])
        src = np.flatnonzero((comp == comps[0]) & (reg == r))
        dst = np.flatnonzero((comp != comps[0]) & (reg == r))
        src_lin, dst_lin = lin[tuple(cell_arr[src].T)], lin[tuple(cell_arr[dst].T)]
        dist, pred, _ = dijkstra(grid, directed=False, indices=src_lin, min_only=True, return_predecessors=True)
        target = dst_lin[np.argmin(dist[dst_lin])]
        path = [target]
        while pred[path[-1]] >= 0:
            path.append(pred[path[-1]])
        coords = np.argwhere(ok)[path[::-1]]
        nodes = [cells.index(tuple(coords[0]))]
        low = fm.distance[tuple(coords[0])]
        for i, c in enumerate(map(tuple, coords[1:]), start=1):
            low = min(low, fm.distance[c])
            if i == len(coords) - 1 or i % spacing == 0:
                if c in cells:
                    j = cells.index(c)
                else:
                    j = len(cells)
                    cells.append(c)
                edges.append((nodes[-1], j))
                eclear.append(float(low))
                nodes.append(j)
                low = fm.distance[c]


def _grid_graph(ok: np.ndarray, lin: np.ndarray, res: float) -> csr_matrix:
    """Sparse 8-connected graph of the `ok` cells (numbered by `lin`), edge weights in metres."""
    rows, cols, w = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a, b = _shifted(ok.shape, dx, dy)
        both = ok[a] & ok[b]
        rows.append(lin[a][both])
        cols.append(lin[b][both])
        w.append(np.full(int(both.sum()), res * math.hypot(dx, dy)))
    n = int(ok.sum())
    return coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def _shifted(shape: tuple[int, int], dx: int, dy: int) -> tuple[tuple[slice, slice], tuple[slice, slice]]:
    """Slices (a, b) with b's cells at offset (dx, dy) from a's, both inside `shape`."""
    def pair(n: int, d: int) -> tuple[slice, slice]:
        return (slice(0, n - d), slice(d, n)) if d >= 0 else (slice(-d, n), slice(0, n + d))
    (ax, bx), (ay, by) = pair(shape[0], dx), pair(shape[1], dy)
    return (ax, ay), (bx, by)
