"""Layer 3, rooms: Hydra's persistent-homology filtration of free space, split where structure narrows it.

Per floor, a 2D map marks the cells whose column (heights `RoomsConfig.band` above the floor)
holds structure: occupied voxels that no object label claims, i.e. walls, door frames and stairs.
Furniture narrows passages inside a room as much as a door narrows the way between rooms, so only
structure may split rooms; the band stops below door lintels, so doors stay open in it. The
clearance field D is each cell's distance to structure (or to space never observed).

The map is cleaned before the filtration, for what residual pose drift does to it: stray voxels of
depth noise are dropped (a column needs `min_structure_voxels` in the band, a patch
`min_structure_area`), and free space thinner than `sliver_width` (the gap between a wall and its
drifted double, rays that slipped through a wall) becomes structure, so a wall seen twice is one
thick wall and no room grows along the gap. The sliver test is a morphological opening of the free
cells, not a closing of the walls' cells: both remove the same thin gaps, but only the pieces of at
least `min_sliver_area` are filled, which leaves the few cells the disk cannot reach in every room
corner free. Thin gaps through a wall are left alone: their saddle in the filtration is low, and
two rooms become one only where they meet at a saddle wider than `max_door_clearance`, so a gap
never joins them; the watershed boundary runs through it as through a door.

The filtration: as a threshold d falls from the most open point down to zero, the connected
components of {D >= d} are born at their peaks and merge at saddles (doors). This is the 0-th
persistent homology of the superlevel sets of D, which Hydra computes over its places graph; the
places are a sparse sample of this same field (the ones here sit on the robot-height Voronoi
ridge, which furniture bends), so the filtration runs on the full-resolution cells and the places
take the room of their cell. Rooms are chosen by one of two rules:

* ``persistence`` (default): every component that lives at least `min_persistence` metres of
  threshold before it merges into an older one; each room thus gets its own scale, so a corridor
  (born at 0.6 m) and a living room (born at 2 m) both survive;
* ``plateau`` (Hydra's): one threshold for the floor, on the longest run of thresholds over which
  the count of components stays constant, and the components alive there.

The chosen components seed a watershed over the falling thresholds: the cells each level adds go
to the room they touch (the nearest labelled cell where several rooms meet), so boundaries fall
on the saddles, in doorways. Places and objects take the room of their cell; rooms whose cells
touch along at least `min_contact` metres are adjacent.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy import ndimage

from sg_pipeline.errors import PipelineError
from sg_pipeline.mesh_layer import OCCUPIED, UNKNOWN, VoxelGrid
from sg_pipeline.rooms.config import RoomsConfig

@dataclass
class Room:
    """One room of the segmentation.

    Attributes
    ----------
    index : int
        Position in `RoomSegmentation.rooms`.
    floor : int
        Index of the floor (into the places' floor heights).
    elevation : float
        That floor's elevation in metres.
    peak : (2,) float64
        World (x, y) in metres of the room's most open cell.
    clearance : float
        Metres from the peak to structure: where the room is born in the filtration.
    persistence : float
        Metres of threshold it lived before merging into an older component (inf: never merged);
        for a part cut off a room by `split_by_function`, from its peak down to the most open cell
        of the cut (the part holding the room's own peak keeps the room's).
    area : float
        Square metres of its cells.
    centroid : (2,) float64
        World (x, y) in metres of its cells' mean (may fall outside an L-shaped room).
    polygon : (k, 2) float64
        Exterior ring of its largest connected part, world (x, y) metres, counter-clockwise, not closed.
    """

    index: int
    floor: int
    elevation: float
    peak: np.ndarray
    clearance: float
    persistence: float
    area: float
    centroid: np.ndarray
    polygon: np.ndarray

    @property
    def position(self) -> np.ndarray:
        """(3,) world metres: the centroid where it lies in the room, else the peak; z the floor."""
        xy = self.centroid if shapely.contains_xy(shapely.Polygon(self.polygon), *self.centroid) else self.peak
        return np.array([xy[0], xy[1], self.elevation])


@dataclass
class FloorRooms:
    """The room map of one floor.

    Attributes
    ----------
    origin : (2,) float64
        World (x, y) in metres of the minimum corner of cell (0, 0).
    resolution : float
        Cell edge in metres.
    clearance : (nx, ny) float64
        Metres from each cell to structure or unobserved space (0 there).
    labels : (nx, ny) int32
        Index into `RoomSegmentation.rooms` per cell, -1 for none.
    levels : (m,) float64
        Thresholds of the filtration, descending.
    counts : (m,) int64
        Components alive at each threshold (what the plateau rule reads).
    threshold : float or None
        The plateau rule's threshold; None under the persistence rule.
    """

    origin: np.ndarray
    resolution: float
    clearance: np.ndarray
    labels: np.ndarray
    levels: np.ndarray
    counts: np.ndarray
    threshold: float | None = None

    def cells_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, 2) world (x, y) -> (k, 2) integer cells and (k,) bool inside the map."""
        c = np.floor((np.asarray(xy, np.float64).reshape(-1, 2) - self.origin) / self.resolution).astype(np.int64)
        return c, ((c >= 0) & (c < self.labels.shape)).all(axis=1)


@dataclass
class RoomSegmentation:
    """Rooms of every floor.

    Attributes
    ----------
    rooms : list of Room
    floors : list of FloorRooms
        One per floor height, in order.
    adjacency : list of (int, int)
        Pairs of room indices (i < j) whose regions touch along at least `min_contact`.
    contact : dict of (int, int) to float
        Metres along which each adjacent pair touches: the width of the doorway between them, or
        of the open boundary where no wall parts them.
    config : RoomsConfig
        The settings it was made with (`split_by_function` reads its own from here).
    """

    rooms: list[Room]
    floors: list[FloorRooms]
    adjacency: list[tuple[int, int]] = field(default_factory=list)
    contact: dict[tuple[int, int], float] = field(default_factory=dict)
    config: RoomsConfig = field(default_factory=RoomsConfig)

    def room_at(self, xy: np.ndarray, floor: np.ndarray | int, max_distance: float = 1.0) -> np.ndarray:
        """(k,) room index of each (k, 2) world point on its floor: the room of its cell, or of the
        nearest cell with a room within `max_distance` metres (points on walls); -1 otherwise."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        floor = np.broadcast_to(np.asarray(floor, np.int64), (len(xy),))
        out = np.full(len(xy), -1, np.int64)
        for f, fr in enumerate(self.floors):
            sel = np.flatnonzero(floor == f)
            if not len(sel) or not (fr.labels >= 0).any():
                continue
            dist, (ix, iy) = ndimage.distance_transform_edt(fr.labels < 0, sampling=fr.resolution,
                                                            return_indices=True)
            cells, inside = fr.cells_of(xy[sel])
            cx, cy = cells[inside].T
            near = dist[cx, cy] <= max_distance
            got = np.full(len(sel), -1, np.int64)
            got[np.flatnonzero(inside)[near]] = fr.labels[ix[cx, cy][near], iy[cx, cy][near]]
            out[sel] = got
        return out


def structure_map(free_space: VoxelGrid, object_voxels: np.ndarray, elevation: float,
                  config: RoomsConfig = RoomsConfig()) -> tuple[np.ndarray, np.ndarray]:
    """(nx, ny) bool structure cells and (nx, ny) bool observed cells of the floor at `elevation`.

    Parameters
    ----------
    free_space : VoxelGrid
    object_voxels : (k, 3) int64
        Lattice indices (``floor(p / voxel_size)``, world frame) of voxels labelled as objects.
    elevation : float
        Floor elevation in metres.
    """
    vs = free_space.voxel_size
    zc = free_space.centers_z()
    band = np.flatnonzero((zc >= elevation + config.band[0]) & (zc <= elevation + config.band[1]))
    if not len(band):
        raise PipelineError(f"floor at {elevation:.3f} m: its room band {config.band} m lies outside the voxel "
                            f"grid's z range [{zc[0] - vs / 2:.3f}, {zc[-1] + vs / 2:.3f}] m")
    m = config.object_margin_voxels
    # Object labels are read over the band and `m` voxels beyond it, so that growing them by `m`
    # also claims band voxels next to a label just outside it.
    z0, z1 = max(0, band[0] - m), min(free_space.states.shape[2], band[-1] + 1 + m)
    cols = free_space.states[:, :, band[0]:band[-1] + 1]
    lo = np.round(free_space.origin / vs).astype(np.int64)
    idx = np.asarray(object_voxels, np.int64).reshape(-1, 3) - lo
    idx = idx[((idx >= 0) & (idx < free_space.states.shape)).all(axis=1) & (idx[:, 2] >= z0) & (idx[:, 2] < z1)]
    claimed = np.zeros((*cols.shape[:2], z1 - z0), bool)
    claimed[idx[:, 0], idx[:, 1], idx[:, 2] - z0] = True
    if m and len(idx):
        claimed = ndimage.binary_dilation(claimed, iterations=m)
    claimed = claimed[:, :, band[0] - z0:band[-1] + 1 - z0]
    occupied = (cols == OCCUPIED) & ~claimed
    structure = occupied.sum(axis=2) >= config.min_structure_voxels
    if config.min_structure_area > 0:
        # Specks of depth noise in free space are small and alone; walls are long and joined.
        lab, n = ndimage.label(structure, structure=np.ones((3, 3)))
        if n:
            sizes = np.bincount(lab.ravel()) * vs * vs
            structure &= sizes[lab] >= config.min_structure_area
    seen = (cols != UNKNOWN).any(axis=2)
    return structure | _slivers(seen & ~structure, vs, config), seen


def _slivers(free: np.ndarray, res: float, config: RoomsConfig) -> np.ndarray:
    """(nx, ny) bool: the free cells in slivers narrower than `sliver_width` (see `RoomsConfig`)."""
    k = int(round(config.sliver_width / 2 / res))
    if k < 1 or not free.any():
        return np.zeros_like(free)
    yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
    disk = xx * xx + yy * yy <= k * k
    # Padded with non-free cells: beyond the map is unobserved, and the opening must not wrap.
    kept = ndimage.binary_opening(np.pad(free, k + 1), disk)[k + 1:-k - 1, k + 1:-k - 1]
    thin = free & ~kept
    lab, n = ndimage.label(thin, structure=np.ones((3, 3)))
    if not n:
        return thin
    sizes = np.bincount(lab.ravel()) * res * res
    sizes[0] = 0.0
    return sizes[lab] >= max(config.min_sliver_area, res * res)


def segment_rooms(free_space: VoxelGrid, object_voxels: np.ndarray, floor_heights: Sequence[float],
                  config: RoomsConfig = RoomsConfig()) -> RoomSegmentation:
    """Rooms of every floor (see the module docstring).

    Parameters
    ----------
    free_space : VoxelGrid
        Occupancy from `SemanticTSDF.free_space`.
    object_voxels : (k, 3) int64
        Lattice indices of the voxels whose label is an object class.
    floor_heights : sequence of float
        Floor elevations in metres (`PlacesGraph.floor_heights`).
    config : RoomsConfig
    """
    rooms: list[Room] = []
    floors: list[FloorRooms] = []
    contact: dict[tuple[int, int], float] = {}
    vs = free_space.voxel_size
    origin = free_space.origin[:2].astype(np.float64)
    for f, h in enumerate(np.asarray(floor_heights, np.float64).reshape(-1)):
        structure, seen = structure_map(free_space, object_voxels, float(h), config)
        region = seen & ~structure
        # Padded: beyond the grid is unobserved space, not open space.
        D = ndimage.distance_transform_edt(np.pad(region, 1), sampling=vs)[1:-1, 1:-1] if region.any() \
            else np.zeros(region.shape)
        fr, found = _floor_rooms(D, origin, vs, config)
        base = len(rooms)
        for k, (peak, birth, pers) in enumerate(found):
            rooms.append(_room(base + k, f, float(h), fr, fr.labels == k, peak, birth, pers))
        contact.update({(a + base, b + base): m for (a, b), m in _adjacent(fr.labels, vs, config.min_contact).items()})
        fr.labels = np.where(fr.labels >= 0, fr.labels + base, -1).astype(np.int32)
        floors.append(fr)
    return RoomSegmentation(rooms, floors, sorted(contact), contact, config)


def _room(index: int, floor: int, elevation: float, fr: FloorRooms, mask: np.ndarray, peak: tuple[int, int],
          birth: float, persistence: float) -> Room:
    """The `Room` of the (nx, ny) bool cells `mask` of floor map `fr`, born at cell `peak`."""
    res = fr.resolution
    centroid = fr.origin + (np.argwhere(mask).mean(axis=0) + 0.5) * res
    return Room(index, floor, elevation, fr.origin + (np.asarray(peak) + 0.5) * res, float(birth), float(persistence),
                float(mask.sum() * res * res), centroid, _polygon(mask, fr.origin, res))


def _levels(top: float, step: float) -> np.ndarray:
    """Thresholds from the highest multiple of `step` at or below `top` down to `step`, descending."""
    n = int(math.floor(top / step + 1e-9))
    return np.round(np.arange(n, 0, -1) * step, 9)


def _floor_rooms(D: np.ndarray, origin: np.ndarray, res: float,
                 config: RoomsConfig) -> tuple[FloorRooms, list[tuple[tuple[int, int], float, float]]]:
    """The filtration, room selection and watershed of one floor's clearance field."""
    levels = _levels(float(D.max()) if D.size else 0.0, config.level_step)
    labelled = [ndimage.label(D >= lv) for lv in levels]
    min_cells = max(1, int(round(config.min_area / (res * res) / 4)))
    # Pass 1: the merge tree. A track is a component followed down the thresholds from its peak.
    peaks: list[tuple[int, int]] = []
    birth: list[float] = []
    death: list[float | None] = []
    counts = []
    for lv, (lab, n) in zip(levels, labelled):
        alive = [t for t in range(len(peaks)) if death[t] is None]
        by_comp: dict[int, list[int]] = {}
        for t in alive:
            by_comp.setdefault(int(lab[peaks[t]]), []).append(t)
        for ts in by_comp.values():
            # The oldest (highest-born) component absorbs the others: they die here.
            ts.sort(key=lambda t: (-birth[t], t))
            for t in ts[1:]:
                death[t] = float(lv)
        if n:
            sizes = np.bincount(lab.ravel(), minlength=n + 1)
            counts.append(int((sizes[1:] >= min_cells).sum()))
            new = sorted(set(range(1, n + 1)) - set(by_comp))
            if new:
                # Peak of each new component: its cell of largest clearance (first in C order on ties).
                pos = ndimage.maximum_position(D, lab, new)
                for c, p in zip(new, pos):
                    peaks.append((int(p[0]), int(p[1])))
                    birth.append(float(D[p]))
                    death.append(None)
        else:
            counts.append(0)
    counts_arr = np.array(counts, np.int64)
    persistence = [math.inf if d is None else b - d for b, d in zip(birth, death)]
    threshold = None
    if config.rule == "persistence":
        # A component that merges at a saddle wider than any door is part of the room it merges
        # into (a corridor bulging past facing doors, a room around a pillar).
        chosen = [t for t in range(len(peaks)) if birth[t] >= config.min_peak and persistence[t] >= config.min_persistence
                  and (death[t] is None or death[t] <= config.max_door_clearance + 1e-9)]
    else:
        threshold = _plateau(levels, counts_arr, config.plateau_range)
        chosen = []
        if threshold is not None:
            i = int(np.flatnonzero(np.isclose(levels, threshold))[0])
            lab, _ = labelled[i]
            sizes = np.bincount(lab.ravel())
            chosen = [t for t in range(len(peaks)) if birth[t] >= threshold - 1e-9
                      and (death[t] is None or death[t] < threshold - 1e-9) and sizes[lab[peaks[t]]] >= min_cells
                      and birth[t] >= config.min_peak]
    # Pass 2: the watershed from the chosen peaks, down every threshold and then to every free cell.
    labels = np.full(D.shape, -1, np.int32)
    chosen.sort(key=lambda t: (-birth[t], t))
    for lab, n in list(labelled) + [ndimage.label(D > 0)]:
        for k, t in enumerate(chosen):
            if lab[peaks[t]] and labels[peaks[t]] < 0:
                labels[peaks[t]] = k
        _grow(labels, lab > 0)
    # Rooms too small after growing join none; renumber the rest in order of birth.
    keep = [k for k in range(len(chosen)) if (labels == k).sum() * res * res >= config.min_area]
    remap = np.full(len(chosen) + 1, -1, np.int32)
    for new_k, k in enumerate(keep):
        remap[k] = new_k
    labels = np.where(labels >= 0, remap[labels], -1).astype(np.int32)
    found = [(peaks[chosen[k]], birth[chosen[k]], persistence[chosen[k]]) for k in keep]
    return FloorRooms(origin, res, D, labels, levels, counts_arr, threshold), found


def _grow(labels: np.ndarray, allowed: np.ndarray) -> None:
    """Grow labelled cells (>= 0) into the `allowed` unlabelled cells they reach through 4-neighbours,
    one ring per step, in place: a geodesic Voronoi split, so a room never grows through a wall."""
    shape = labels.shape
    while True:
        todo = allowed & (labels < 0)
        if not todo.any():
            return
        best = np.full(shape, -1, np.int32)
        for axis, shift in ((0, 1), (0, -1), (1, 1), (1, -1)):
            nb = np.full(shape, -1, np.int32)
            src = [slice(None)] * 2
            dst = [slice(None)] * 2
            src[axis] = slice(0, -1) if shift == 1 else slice(1, None)
            dst[axis] = slice(1, None) if shift == 1 else slice(0, -1)
            nb[tuple(dst)] = labels[tuple(src)]
            # Ties between rooms go to the lower index (the older room): deterministic.
            take = todo & (nb >= 0) & ((best < 0) | (nb < best))
            best[take] = nb[take]
        if not (best >= 0).any():
            return
        labels[best >= 0] = best[best >= 0]


def _plateau(levels: np.ndarray, counts: np.ndarray, search: tuple[float, float]) -> float | None:
    """Lowest threshold of the longest run of equal counts within `search` (ties: the run with more
    components, then the lower one). Runs of one component count only where no threshold splits
    the floor: one component is where every filtration starts and ends, not a segmentation."""
    sel = np.flatnonzero((levels >= search[0] - 1e-9) & (levels <= search[1] + 1e-9))
    floor_count = 2 if (counts[sel] >= 2).any() else 1
    best: tuple[int, int, float] | None = None
    i = 0
    while i < len(sel):
        j = i
        while j + 1 < len(sel) and counts[sel[j + 1]] == counts[sel[i]]:
            j += 1
        if counts[sel[i]] >= floor_count:
            key = (j - i + 1, int(counts[sel[i]]), -float(levels[sel[j]]))
            if best is None or key > best:
                best = key
        i = j + 1
    return None if best is None else -best[2]


def _polygon(mask: np.ndarray, origin: np.ndarray, res: float) -> np.ndarray:
    """Exterior ring of the largest part of a cell mask, grown by half a cell, as (k, 2) world metres."""
    boxes = []
    for x in np.flatnonzero(mask.any(axis=1)):
        row = np.r_[False, mask[x], False]
        starts = np.flatnonzero(row[1:] & ~row[:-1])
        ends = np.flatnonzero(~row[1:] & row[:-1])
        boxes += [shapely.box(x, s, x + 1, e) for s, e in zip(starts, ends)]
    if not boxes:
        return np.zeros((0, 2))
    shape = shapely.union_all(boxes)
    parts = list(shape.geoms) if hasattr(shape, "geoms") else [shape]
    # Out by half a cell: the structure cells around a room hold the wall faces, on average in their
    # middle, so the room's outline is half a cell beyond its last free cells.
    poly = shapely.Polygon(max(parts, key=lambda p: p.area).exterior).buffer(0.5, join_style="mitre")
    poly = shapely.geometry.polygon.orient(poly, 1.0)  # counter-clockwise
    ring = np.asarray(shapely.simplify(poly, 0).exterior.coords)[:-1]
    return np.round(origin + ring * res, 6)


def _adjacent(labels: np.ndarray, res: float, min_contact: float) -> dict[tuple[int, int], float]:
    """Room pairs whose cells are 4-neighbours along at least `min_contact` metres of cell edges
    (cells `res` metres wide), with those metres."""
    pairs: dict[tuple[int, int], int] = {}
    for a, b in ((labels[1:, :], labels[:-1, :]), (labels[:, 1:], labels[:, :-1])):
        touch = (a >= 0) & (b >= 0) & (a != b)
        lo, hi = np.minimum(a[touch], b[touch]), np.maximum(a[touch], b[touch])
        for i, j in zip(lo.tolist(), hi.tolist()):
            pairs[(i, j)] = pairs.get((i, j), 0) + 1
    return {k: round(v * res, 6) for k, v in sorted(pairs.items()) if v * res >= min_contact - 1e-9}
