"""Open plan: a kitchen and a living room with no wall between them, or a hall opening wide onto
them, are one space to the geometry (no saddle narrower than a door joins them, often no saddle
at all: the clearance has one ridge across both), yet two rooms to the people who live there, and
to the ground truth. No threshold of the filtration can split them; what stands in them can, as
the paper's rooms are regions with a function and a person tells a kitchen corner from a sitting
area. `split_by_function` (called with the detected objects once they are known,
`sg_pipeline.hierarchy`) reads each room's objects through `FUNCTIONS`, a small table of the
pipeline's own common sense: only objects that clearly say cooking, lounging or entering, the
functions homes open onto each other (bedrooms and bathrooms are walled, and chairs and tables are
found everywhere). A room with at least `min_function_objects` objects of each of two functions,
lying apart along x or y, is cut by a straight line between them (homes are rectilinear, and so is
the line where a kitchen's floor meets a living room's): at the corner of the outline within the
gap between the two groups where there is one (the end of the wall the two rooms do not share),
else midway across the gap. The cut runs only where the objects are; what of the room lies beyond
them across it (a hall along the pair) is a room of its own if it keeps `min_split_area`, as must
both parts. Geometric alternatives were measured and dropped: a watershed down the clearance
from each function's most open cell lets the part born higher flood the other along the common
ridge, and the Voronoi of the two groups of objects cuts a metre into the room whose objects stand
against its far wall. An LLM could judge the parts instead, but rooms must exist before it labels
them, and the split must work without one; their labels come from the LLM as every room's do.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy import ndimage

from sg_pipeline.rooms.config import RoomsConfig
from sg_pipeline.rooms.segmentation import FloorRooms, Room, RoomSegmentation, _adjacent, _grow, _room

#: What a room is for, from the objects that say so clearly, for the functions that homes open onto
#: each other without a wall (kitchens, living rooms and halls share one open-plan space; bedrooms
#: and bathrooms are walled). The pipeline's own common sense of homes, read from its detections'
#: class names; objects found in rooms of many kinds (chairs, tables, sinks, TVs, pictures) say nothing.
FUNCTIONS: dict[str, str] = {
    "refrigerator": "cooking", "oven": "cooking", "microwave": "cooking", "toaster": "cooking", "counter": "cooking",
    "couch": "lounging", "coffee table": "lounging", "tv stand": "lounging",
    "coat rack": "entering", "shoe rack": "entering", "umbrella stand": "entering",
}



def split_by_function(seg: RoomSegmentation, xy: np.ndarray, floor: np.ndarray, labels: Sequence[str],
                      reach: float = 1.0) -> RoomSegmentation:
    """`seg` with each room whose objects show two open-plan functions apart split between them, and
    a passage beyond them its own room (see the module docstring); rooms renumbered in order, each
    split room's parts in its place.

    Parameters
    ----------
    seg : RoomSegmentation
        Its ``config`` says whether and how to split.
    xy : (k, 2) float64
        World (x, y) in metres of each object's centre.
    floor : (k,) int64
        Index of the floor each object stands on.
    labels : sequence of k str
        Each object's class name (`FUNCTIONS` reads it).
    reach : float
        Metres from a room's cells within which an object still counts for it (objects on walls).
    """
    config = seg.config
    if not config.split_open_plan:
        return seg
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    function = np.array([FUNCTIONS.get(name, "") for name in labels], dtype=object)
    room = seg.room_at(xy, floor, max_distance=reach)
    rooms: list[Room] = []
    floors: list[FloorRooms] = []
    for f, fr in enumerate(seg.floors):
        labels_new = np.full(fr.labels.shape, -1, np.int32)
        for r in [x for x in seg.rooms if x.floor == f]:
            mask = fr.labels == r.index
            sel = np.flatnonzero((room == r.index) & (function != ""))
            parts = _function_parts(fr, mask, r, xy[sel], function[sel], config)
            if parts is None:
                labels_new[mask] = len(rooms)
                rooms.append(replace(r, index=len(rooms)))
                continue
            for part, peak, birth, pers in parts:
                labels_new[part] = len(rooms)
                rooms.append(_room(len(rooms), f, r.elevation, fr, part, peak, birth, pers))
        floors.append(replace(fr, labels=labels_new))
    contact = {p: m for fr in floors for p, m in _adjacent(fr.labels, fr.resolution, config.min_contact).items()}
    return RoomSegmentation(rooms, floors, sorted(contact), contact, config)


def _function_parts(fr: FloorRooms, mask: np.ndarray, room: Room, xy: np.ndarray, function: np.ndarray,
                    config: RoomsConfig) -> list[tuple[np.ndarray, tuple[int, int], float, float]] | None:
    """The parts (cells, peak cell, birth, persistence) of one room split between the two functions
    with the most of its (k, 2) world-metre objects `xy`, or None where it stays whole (fewer than
    two functions with `min_function_objects` each, objects of the two not apart along x or y, or
    a part under `min_split_area`)."""
    counts = Counter(function.tolist())
    strong = sorted((fn for fn, n in counts.items() if n >= config.min_function_objects), key=lambda fn: (-counts[fn], fn))
    if len(strong) < 2:
        return None
    # Objects stand on walls and in corners: each counts at the room cell nearest to its centre.
    _, (ix, iy) = ndimage.distance_transform_edt(~mask, return_indices=True)
    c = np.clip(fr.cells_of(xy)[0], 0, np.array(mask.shape) - 1)
    cells = np.stack([ix[c[:, 0], c[:, 1]], iy[c[:, 0], c[:, 1]]], axis=1)
    parts = _cut(mask, cells[function == strong[0]], cells[function == strong[1]], fr.resolution, config)
    if parts is None:
        return None
    res2 = fr.resolution ** 2
    if any((parts == k).sum() * res2 < config.min_split_area for k in range(int(parts.max()) + 1)):
        return None
    D = fr.clearance
    peaks = [np.unravel_index(np.argmax(np.where(parts == k, D, -1.0)), D.shape) for k in range(int(parts.max()) + 1)]
    return _parts(parts, peaks, D, room, fr)


def _cut(mask: np.ndarray, a: np.ndarray, b: np.ndarray, res: float, config: RoomsConfig) -> np.ndarray | None:
    """(nx, ny) int32 part of every `mask` cell, 0 for the side of the (k, 2) object cells `a`, 1 for
    `b`'s, 2 and on for passages; None where no straight line parts `a` from `b`.

    Rooms are rectilinear, and so is the boundary of an open plan: a straight cut across the axis
    along which the two groups lie apart (the wider gap of the two axes), at the step in the
    room's width within the gap where it has one (the corner where the kitchen's wall ends, at
    least `split_corner_step`), else midway across the gap. The cut runs where the objects are,
    `split_band_margin` beyond them along it; what of the room lies further (a hall or corridor
    opening wide onto the pair) is a passage of its own where a connected piece of it keeps
    `min_split_area`, else it joins the part it touches."""
    best = None
    for axis in (0, 1):
        lo_a, hi_a, lo_b, hi_b = a[:, axis].min(), a[:, axis].max(), b[:, axis].min(), b[:, axis].max()
        gap = (int(hi_a), int(lo_b), 0) if hi_a < lo_b else (int(hi_b), int(lo_a), 1) if hi_b < lo_a else None
        if gap is not None and (best is None or gap[1] - gap[0] > best[1] - best[0]):
            best = (*gap, axis)
    if best is None:
        return None
    lo, hi, first, axis = best
    width = mask.sum(axis=1 - axis).astype(np.int64)
    steps = np.abs(np.diff(width))[lo:hi]  # steps[i]: from line lo + i to lo + i + 1
    cut = lo + 1 + int(np.argmax(steps)) if len(steps) and steps.max() * res >= config.split_corner_step \
        else (lo + hi + 1) // 2
    coord = np.indices(mask.shape)
    both = np.concatenate([a, b])[:, 1 - axis]
    margin = int(round(config.split_band_margin / res))
    band = mask & (coord[1 - axis] >= both.min() - margin) & (coord[1 - axis] <= both.max() + margin)
    parts = np.full(mask.shape, -1, np.int32)
    parts[band & (coord[axis] < cut)] = first
    parts[band & (coord[axis] >= cut)] = 1 - first
    rest, n = ndimage.label(mask & ~band)
    sizes = np.bincount(rest.ravel()) * res * res
    for i in np.flatnonzero(sizes[1:] >= config.min_split_area) + 1:
        parts[rest == i] = parts.max() + 1
    _grow(parts, mask)
    left = mask & (parts < 0)
    if left.any():
        # Cells of the room cut off from every part (a fleck beyond furniture): the nearest part.
        _, (jx, jy) = ndimage.distance_transform_edt(parts < 0, return_indices=True)
        parts[left] = parts[jx[left], jy[left]]
    return parts


def _parts(parts: np.ndarray, peaks: list[tuple[int, int]], D: np.ndarray, room: Room,
           fr: FloorRooms) -> list[tuple[np.ndarray, tuple[int, int], float, float]]:
    """(cells, peak, birth, persistence) of each part: the part holding the room's own peak keeps its
    persistence; each other part lives from its peak down to the most open cell of its cut."""
    saddle = np.zeros(len(peaks))
    for a, b, da, db in ((parts[1:, :], parts[:-1, :], D[1:, :], D[:-1, :]),
                         (parts[:, 1:], parts[:, :-1], D[:, 1:], D[:, :-1])):
        cut = (a >= 0) & (b >= 0) & (a != b)
        level = np.minimum(da[cut], db[cut])
        for side in (a[cut], b[cut]):
            np.maximum.at(saddle, side, level)
    own, _ = fr.cells_of(room.peak)
    main = int(parts[tuple(own[0])])
    out = []
    for k, p in enumerate(peaks):
        pers = room.persistence if k == main else max(0.0, float(D[p] - saddle[k]))
        out.append((parts == k, (int(p[0]), int(p[1])), float(D[p]), pers))
    return out
