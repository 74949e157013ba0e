"""Baked lighting: every backend draws the same pre-lit triangle soup, unlit.

Lighting is computed once, when a renderer is built, rather than per frame: llvmpipe draws an
unlit (flat-colour) pass several times faster than pyrender's lit shader, and TinyRenderer has
no point lights at all. `bake` merges all meshes, cuts their triangles along an axis-aligned
grid of 0.5 m cells (so a 10 m wall face gets a lit gradient rather than one colour), and lights
every corner with Lambertian point lights with distance falloff plus a hemispheric ambient term,
rolled off softly towards white, per colour channel (lamps have a tint: `color_temperature`).
Each lamp lights only the corners it can see: a shadow ray from
the lamp to the corner is tested against the scene's larger triangles, so light does not leak
through walls, floors or ceilings (shadow edges are as soft as a cell is wide).

The cut is conforming (a new vertex on an edge is shared by both triangles of that edge), so
the soup has no T-junctions and rasterises without cracks. Because every piece lies within one
cell, and the cell divides the texture period (`sensors.render.textures.PERIOD`), every piece
also lies within one repeat of its mesh's texture: the baked scene keeps each face's texture
and the backends that draw textures map it into a tile of one atlas (one draw call).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from sensors.errors import SensorsError
from sensors.kept import Digest, Kept
from sensors.render.base import Light, RenderMesh, Texture, check_meshes
from sensors.render.textures import PERIOD

#: Vertices closer than this to a cutting plane (metres) count as lying on it, so no sliver is made.
_ON_PLANE = 1e-6
#: A shadow ray must end at least this far beyond an occluder's plane (metres), so that the
#: triangle a corner lies on, or the faces meeting at its edge, never shadow it.
_SHADOW_EPS = 1e-3
#: Triangles smaller than this (square metres) cast no shadow; they are knobs and legs whose
#: shadows would be smaller than a lighting cell, and skipping them keeps the bake fast.
_MIN_OCCLUDER_AREA = 0.01
#: Triangles at least this large (square metres) are tested first (see `_lamp`).
_BIG_OCCLUDER_AREA = 0.25


@dataclass(frozen=True)
class BakedScene:
    """All meshes merged into one lit triangle soup; corner k of face f is row 3 f + k.

    Attributes
    ----------
    positions : (3 m, 3) float32
        Corner positions, world frame, metres; faces wind counter-clockwise seen from outside.
    colors : (3 m, 4) uint8
        Lit RGBA per corner (albedo times irradiance), to be interpolated across each face; for a
        textured mesh the albedo is its vertex colour, the texture's mean.
    face_group : (m,) int32
        Per face, its row in `groups`.
    groups : (g, 2) int64
        The distinct (semantic, instance) pairs of the meshes.
    face_texture : (m,) int32
        Per face, its index into `textures`, or -1 for a mesh without one.
    textures : tuple of Texture
        The distinct textures of the meshes, in the order they first appear.
    """

    positions: np.ndarray
    colors: np.ndarray
    face_group: np.ndarray
    groups: np.ndarray
    face_texture: np.ndarray
    textures: tuple[Texture, ...] = ()

    @property
    def n_faces(self) -> int:
        return len(self.face_group)


@dataclass(frozen=True)
class LightingModel:
    """Parameters of the baked lighting.

    Attributes
    ----------
    cell : float
        Edge of the grid the triangles are cut along, metres (the resolution of the lighting); it
        divides the texture period (2 m), so that no triangle spans two repeats of a texture.
    ambient : float
        Irradiance every corner gets, as a fraction of full brightness (upward faces get up to
        `ambient * (1 + sky)`, downward ones `ambient * (1 - sky)`).
    sky : float
        How much the ambient term favours upward-facing surfaces, in [0, 1].
    gain : float
        Irradiance of a lamp of intensity 1 on a surface facing it at distance 0.
    falloff : float
        Distance (metres) at which a lamp's irradiance drops to half: ``1 / (1 + (d / falloff)**2)``.
    reach : float
        Distance (metres) beyond which a lamp contributes nothing (windowed smoothly to 0).
    white : float
        Soft limit of the total irradiance: ``white * tanh(e / white)`` keeps low values and rolls
        bright ones off, so surfaces next to a lamp keep their colour instead of clipping to white.
    """

    cell: float = 0.5
    ambient: float = 0.32
    sky: float = 0.25
    gain: float = 1.45
    falloff: float = 2.6
    reach: float = 9.0
    white: float = 1.1

    def __post_init__(self) -> None:
        repeats = PERIOD / self.cell if self.cell > 0 else 0.0
        if not (0.05 <= self.cell <= PERIOD and abs(repeats - round(repeats)) < 1e-9):
            raise SensorsError(f"lighting cell {self.cell!r} m: must lie in [0.05, {PERIOD:g}] and divide the texture "
                               f"period of {PERIOD:g} m (e.g. 0.25, 0.5, 1)")
        if not (0 <= self.ambient and 0 <= self.sky <= 1 and 0 <= self.gain and self.falloff > 0
                and self.reach > 0 and self.white > 0):
            raise SensorsError(f"lighting model {self}: need ambient >= 0, sky in [0, 1], gain >= 0, "
                               "falloff, reach, white > 0")


#: Bakes kept for the same inputs (`bake`): a scene drawn again in this process (a gym env's next
#: episode, a run resumed or repeated in one interpreter, a second backend) is lit once. Two, so that
#: two scenes drawn in turn both stay; a 3-floor apartment's bake is some 12 MB.
_kept: Kept[BakedScene] = Kept(2)

#: Threads that light the lamps of a bake where the caller gives none: one per core, up to 4 (the bake
#: of 37 lamps takes seconds).
BAKE_THREADS = min(4, os.cpu_count() or 1)


def bake(meshes: Sequence[RenderMesh], lights: Sequence[Light], model: LightingModel = LightingModel(), *,
         threads: int = BAKE_THREADS, reuse: bool = True) -> BakedScene:
    """Merge, cut and light `meshes` once.

    Parameters
    ----------
    meshes : sequence of RenderMesh
        World-frame meshes with per-vertex albedo.
    lights : sequence of Light
        Point lamps, world frame, with their tints; none leaves the ambient term only.
    model : LightingModel
        Lighting parameters.
    threads : int
        Threads that light the lamps (at least 1); the colours do not depend on it.
    reuse : bool
        Hand out a kept bake of the same meshes, lights and model where there is one; False lights
        the scene again (and keeps the new bake).

    Returns
    -------
    BakedScene
        The lit soup, with each face's (semantic, instance) group and texture. Its arrays are
        read-only: the last few bakes are kept and handed out again for the same meshes, lights
        and model (the result does not depend on `threads`).
    """
    check_meshes(meshes)
    _check_lights(lights)
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise SensorsError(f"bake threads = {threads!r}: must be an integer >= 1")
    key = _inputs_digest(meshes, lights, model)
    baked = _kept.get(key) if reuse else None
    if baked is None:
        baked = _bake(meshes, lights, model, threads)
        for array in (baked.positions, baked.colors, baked.face_group, baked.groups, baked.face_texture):
            array.flags.writeable = False
        _kept.put(key, baked)
    return baked


def _inputs_digest(meshes: Sequence[RenderMesh], lights: Sequence[Light], model: LightingModel) -> bytes:
    """A digest of everything a bake reads: each mesh's arrays (dtype, shape and bytes), labels and
    texture, the lamps and the model (a few milliseconds against the seconds of a bake)."""
    d = Digest()
    for m in meshes:
        d.array(m.vertices).array(m.faces).array(m.colors).text(repr((m.semantic, m.instance, m.texture)))
    for light in lights:  # as float64 bits: a position given as an array has a rounded repr
        d.array(np.asarray([*light.position, light.intensity, *light.color, light.reach or 0.0], np.float64))
    return d.text(repr(model)).digest()


def _bake(meshes: Sequence[RenderMesh], lights: Sequence[Light], model: LightingModel, threads: int) -> BakedScene:
    V, F, C, G, groups, textures = _merge(meshes)
    occluders = _occluders(V, F)
    V, F, C, G = cut_along_grid(V, F, C, G, model.cell)
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
    corner_normal = np.repeat(n, 3, axis=0)
    corner_vertex = F.ravel()
    irradiance = np.repeat((model.ambient * (1.0 + model.sky * corner_normal[:, 2]))[:, None], 3, axis=1)
    # Lamps are lit on a few threads (numpy releases the GIL), a batch at a time so that few
    # per-corner arrays are alive at once, and summed in their order: the same sum as one thread's.
    threads = min(threads, len(lights)) or 1
    with ThreadPoolExecutor(threads, thread_name_prefix="bake") as pool:
        for first in range(0, len(lights), threads):
            batch = lights[first:first + threads]
            lit = pool.map(lambda light: _lamp(light, V, corner_vertex, corner_normal, occluders, model), batch)
            for light, e in zip(batch, lit):
                irradiance += e[:, None] * light.color
    irradiance = model.white * np.tanh(irradiance / model.white)
    albedo = C[corner_vertex]
    rgb = np.clip(albedo[:, :3] * irradiance, 0.0, 255.0)
    colors = np.concatenate([rgb, albedo[:, 3:]], axis=1)
    return BakedScene(np.ascontiguousarray(tri.reshape(-1, 3), np.float32), np.round(colors).astype(np.uint8),
                      G[:, 0].astype(np.int32), groups, G[:, 1].astype(np.int32), textures)


def color_temperature(kelvin: float, white_balance: float = 4500.0) -> tuple[float, float, float]:
    """The tint of a light of colour temperature `kelvin`, seen by a camera balanced for `white_balance`.

    The black-body colour (Tanner Helland's fit of the CIE data, 1000-40000 K) divided by that
    of the white balance, scaled to unit luminance (Rec. 709 weights), so a 2700 K lamp looks
    warm and 6500 K daylight cool without either changing how bright it is.

    Raises
    ------
    SensorsError
        For a temperature outside [1000, 40000] K.
    """
    for k in (kelvin, white_balance):
        if not (np.isfinite(k) and 1000.0 <= k <= 40000.0):
            raise SensorsError(f"colour temperature {k!r} K: must lie in [1000, 40000]")
    tint = _blackbody(kelvin) / _blackbody(white_balance)
    return tuple(float(c) for c in tint / (tint @ [0.2126, 0.7152, 0.0722]))


def _blackbody(kelvin: float) -> np.ndarray:
    """(3,) float64 sRGB of a black body at `kelvin`, 0-255 (Tanner Helland's fit)."""
    t = kelvin / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else 288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    return np.clip([r, g, b], 1.0, 255.0)


def _check_lights(lights: Sequence[Light]) -> None:
    for light in lights:
        values = [*light.position, light.intensity, *light.color]
        if (len(light.position) != 3 or len(light.color) != 3 or not np.all(np.isfinite(values))
                or light.intensity < 0 or min(light.color) < 0 or (light.reach is not None and not light.reach > 0)):
            raise SensorsError(f"light {light}: need a finite (x, y, z) position, intensity >= 0, three colour "
                               "factors >= 0 and a reach > 0 or None")


def cut_along_grid(V: np.ndarray, F: np.ndarray, C: np.ndarray, G: np.ndarray, cell: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cut every triangle along the planes x, y, z = k * `cell`, conformingly.

    Each face is clipped against every grid cell it spans, and each convex piece is fanned into
    triangles. Pieces stay polygons until all three plane families are applied, so every
    new diagonal lies inside one cell (fanning between families would leave diagonals that the
    next family cuts again, tripling the face count).

    Parameters
    ----------
    V : (n, 3) float64
        Vertices, metres.
    F : (m, 3) int64
        Faces; triangles sharing an edge must share its vertex indices for the result to be
        crack-free.
    C : (n, 4) float64
        Per-vertex attributes interpolated onto new vertices (colours).
    G : (m,) or (m, k) int64
        Per-face attributes copied to the pieces (the face's group and texture).
    cell : float
        Grid spacing, metres.

    Returns
    -------
    V, F, C, G
        The cut mesh, same layout; every piece lies within one grid cell and keeps the winding
        of the face it came from.
    """
    P, count = F, np.full(len(F), 3)
    for axis in range(3):
        V, P, count, C, G = _slice(V, P, count, C, G, axis, cell)
    fan = [(np.stack([P[:, 0], P[:, i], P[:, i + 1]], axis=1)[count > i + 1], G[count > i + 1])
           for i in range(1, P.shape[1] - 1)]
    return V, np.concatenate([t for t, _ in fan]), C, np.concatenate([g for _, g in fan])


def _slice(V, P, count, C, G, axis: int, cell: float):
    """Clip convex polygons (rows of `P`, `count` vertices each, padded) against all slabs
    ``k * cell <= V[:, axis] <= (k + 1) * cell`` they span; returns polygons two slots wider.

    A new vertex is keyed by the edge it lies on (its two end vertices) and the plane, so the two
    polygons sharing an edge get the same vertex, computed once from the sorted pair.
    """
    n, width = len(V), P.shape[1]
    x = V[:, axis]
    slot = np.arange(width)
    present = slot < count[:, None]
    xp_all = x[np.where(present, P, 0)]
    k_lo = np.floor((np.where(present, xp_all, np.inf).min(axis=1) + _ON_PLANE) / cell).astype(np.int64)
    k_hi = np.ceil((np.where(present, xp_all, -np.inf).max(axis=1) - _ON_PLANE) / cell).astype(np.int64) - 1
    n_slabs = np.maximum(k_hi - k_lo + 1, 1)
    multi = n_slabs > 1
    kept = np.pad(P[~multi], ((0, 0), (0, 2)), constant_values=-1)
    kept_count = count[~multi]
    if not multi.any():
        return V, kept, kept_count, C, G
    polys = np.nonzero(multi)[0]
    f = np.repeat(polys, n_slabs[polys])
    start = np.repeat(np.cumsum(n_slabs[polys]) - n_slabs[polys], n_slabs[polys])
    k = k_lo[f] + np.arange(len(f)) - start
    s0, s1 = k * cell, (k + 1) * cell
    k_min = int(k.min())
    n_planes = int(k.max()) + 2 - k_min
    Pf, cf = P[f], count[f]
    keys, valid = [], []
    for e in range(width):
        exists = e < cf
        p = Pf[:, e]
        q = np.where(e + 1 < cf, Pf[:, min(e + 1, width - 1)], Pf[:, 0])
        p, q = np.where(exists, p, 0), np.where(exists, q, 0)
        xp, xq = x[p], x[q]
        keys.append(p)
        valid.append(exists & (xp >= s0 - _ON_PLANE) & (xp <= s1 + _ON_PLANE))
        lo, hi = np.minimum(p, q), np.maximum(p, q)
        crossings = []
        for plane, at in ((k, s0), (k + 1, s1)):
            sp = np.where(np.abs(xp - at) < _ON_PLANE, 0, np.sign(xp - at))
            sq = np.where(np.abs(xq - at) < _ON_PLANE, 0, np.sign(xq - at))
            t = np.divide(at - xp, xq - xp, out=np.zeros_like(xp), where=xq != xp)
            crossings.append((n + (lo * n + hi) * n_planes + (plane - k_min), exists & (sp * sq < 0), t))
        first = crossings[0][2] <= crossings[1][2]
        for a, b in ((0, 1), (1, 0)):
            keys.append(np.where(first, crossings[a][0], crossings[b][0]))
            valid.append(np.where(first, crossings[a][1], crossings[b][1]))
    keys, valid = np.stack(keys, axis=1), np.stack(valid, axis=1)
    order = np.argsort(~valid, axis=1, kind="stable")
    cut_count = valid.sum(axis=1)
    cut = np.take_along_axis(np.where(valid, keys, -1), order, axis=1)[:, :width + 2]
    useful = cut_count >= 3
    cut, cut_count = cut[useful], cut_count[useful]
    polys_out = np.concatenate([kept, cut])
    used = polys_out >= 0
    all_keys, inverse = np.unique(polys_out[used], return_inverse=True)
    new_P = np.full(polys_out.shape, -1, np.int64)
    new_P[used] = inverse
    is_new = all_keys >= n
    code = all_keys[is_new] - n
    plane = code % n_planes + k_min
    lo, hi = (code // n_planes) // n, (code // n_planes) % n
    at = plane * cell
    t = ((x[lo] - at) / (x[lo] - x[hi]))[:, None]
    new_V = np.empty((len(all_keys), 3))
    new_C = np.empty((len(all_keys), C.shape[1]))
    new_V[~is_new], new_C[~is_new] = V[all_keys[~is_new]], C[all_keys[~is_new]]
    new_V[is_new] = V[lo] + (V[hi] - V[lo]) * t
    new_V[is_new, axis] = at
    new_C[is_new] = C[lo] + (C[hi] - C[lo]) * t
    return (new_V, new_P, np.concatenate([kept_count, cut_count]), new_C,
            np.concatenate([G[~multi], G[f][useful]]))


def _merge(meshes: Sequence[RenderMesh]):
    """One indexed mesh of all `meshes`, with per-face (group, texture) indices, the group table and
    the textures (-1: none)."""
    pairs = sorted({(m.semantic, m.instance) for m in meshes})
    group_of = {p: i for i, p in enumerate(pairs)}
    textures = tuple(dict.fromkeys(m.texture for m in meshes if m.texture is not None))
    texture_of = {t: i for i, t in enumerate(textures)}
    Vs, Fs, Cs, Gs = [], [], [], []
    offset = 0
    for m in meshes:
        faces = np.asarray(m.faces, np.int64)
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise SensorsError(f"mesh {m.name!r}: faces shape {faces.shape}, expected (m, 3) vertex indices")
        if faces.size and (faces.min() < 0 or faces.max() >= len(m.vertices)):
            raise SensorsError(f"mesh {m.name!r}: face indices span [{faces.min()}, {faces.max()}], valid "
                               f"[0, {len(m.vertices) - 1}]")
        Vs.append(np.asarray(m.vertices, np.float64))
        Fs.append(faces + offset)
        Cs.append(np.asarray(m.colors, np.float64))
        key = (group_of[(m.semantic, m.instance)], texture_of.get(m.texture, -1))
        Gs.append(np.tile(np.array(key, np.int64), (len(faces), 1)))
        offset += len(m.vertices)
    groups = np.array(pairs, np.int64).reshape(-1, 2)
    if not Vs:
        return (np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 4)), np.zeros((0, 2), np.int64), groups,
                textures)
    return np.concatenate(Vs), np.concatenate(Fs), np.concatenate(Cs), np.concatenate(Gs), groups, textures


def _occluders(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The triangles that cast shadows (the larger ones, before cutting), as two (k, 3, 3) float64
    tiers: the big ones (walls, floors, ceilings; they shadow most points) and the rest."""
    tri = V[F]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return tri[area >= _BIG_OCCLUDER_AREA], tri[(area >= _MIN_OCCLUDER_AREA) & (area < _BIG_OCCLUDER_AREA)]


def _lamp(light: Light, V: np.ndarray, corner_vertex: np.ndarray, corner_normal: np.ndarray,
          occluders: tuple[np.ndarray, np.ndarray], model: LightingModel) -> np.ndarray:
    """(3 m,) float64: the irradiance one lamp adds to every corner, shadows included.

    What depends on the position only (distance, window, falloff) is computed once per vertex,
    and only the corners within the lamp's reach get the rest: the same operations on the same
    numbers as corner by corner over every corner, so the same bits, for a fraction of the work.
    """
    L = np.asarray(light.position, np.float64)
    to_light = L - V
    dist = np.linalg.norm(to_light, axis=1)
    window = np.clip(1.0 - (dist / (light.reach or model.reach)) ** 4, 0.0, 1.0) ** 2
    # Beyond the reach the window is exactly 0, and so is the corner's irradiance.
    near = np.flatnonzero((window > 0.0)[corner_vertex])
    vertex = corner_vertex[near]
    d = dist[vertex]
    cos = np.einsum("ij,ij->i", corner_normal[near], to_light[vertex]) / np.maximum(d, 1e-9)
    e = np.zeros(len(corner_vertex))
    e[near] = model.gain * light.intensity * np.clip(cos, 0.0, None) * window[vertex] / (
        1.0 + (d / model.falloff) ** 2)
    lit = e > 1e-4
    receiving = np.zeros(len(V), bool)
    receiving[corner_vertex[lit]] = True
    receivers = np.flatnonzero(receiving)
    shadowed = np.zeros(len(V), bool)
    # Most points lie in other rooms and a wall or floor hides them; only the points the big
    # triangles leave lit are tested against the many small ones.
    for tier in occluders:
        open_ = receivers[~shadowed[receivers]]
        shadowed[open_] = _shadowed(L, V[open_], tier)
    e[lit & shadowed[corner_vertex]] = 0.0
    return e


def _shadowed(L: np.ndarray, P: np.ndarray, occluders: np.ndarray, tile: float = 1.5) -> np.ndarray:
    """(r,) bool: whether the segment from lamp `L` to each point of `P` ((r, 3)) hits an occluder.

    All rays share their origin, so the edge planes through the lamp are per triangle and a test
    is four dot products: the ray passes inside the triangle's three edge planes, and the point
    lies beyond the triangle's plane while the lamp lies before it. Points are grouped in tiles of
    `tile` metres, each tested only against the triangles whose bounding box meets that of the
    tile and the lamp.
    """
    out = np.zeros(len(P), bool)
    if len(P) == 0 or len(occluders) == 0:
        return out
    a = occluders - L  # (k, 3, 3) corners relative to the lamp
    n = np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    h_lamp = -np.einsum("ij,ij->i", n, a[:, 0])  # signed height of the lamp over each plane
    facing = h_lamp > _SHADOW_EPS
    # Only triangles whose front faces the lamp can be entered by a ray from it; closed meshes'
    # back faces are redundant. Edge planes oriented so that inside means all three positive.
    a, n, h_lamp = a[facing], n[facing], h_lamp[facing]
    edges = np.stack([np.cross(a[:, 1], a[:, 0]), np.cross(a[:, 2], a[:, 1]), np.cross(a[:, 0], a[:, 2])], axis=1)
    tri_lo, tri_hi = a.min(axis=1), a.max(axis=1)
    # float32 is ample (offsets of at most tens of metres against a 1 mm margin), and einsum keeps
    # these skinny products off the BLAS thread pool, which stalls badly on a busy 2-core machine.
    edges, n, h_lamp = edges.astype(np.float32), n.astype(np.float32), h_lamp.astype(np.float32)
    D = (P - L).astype(np.float32)
    # Tiles are cubes: a column of tiles through several storeys would test each storey's points
    # against the floors and ceilings of all of them.
    cells = np.floor(P / tile).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    # The points of each tile, in their order: one stable sort of a scalar key per tile (x, y, z).
    order = np.argsort((cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2], kind="stable")
    ends = np.flatnonzero(np.diff(cells[order], axis=0).any(axis=1)) + 1
    for idx in np.split(order, ends):
        d = D[idx]
        box_lo, box_hi = np.minimum(d.min(axis=0), 0.0), np.maximum(d.max(axis=0), 0.0)
        near = np.all((tri_lo <= box_hi) & (tri_hi >= box_lo), axis=1)
        if not near.any():
            continue
        # Plane test first: only triangles some point lies beyond need the edge tests.
        hit = np.einsum("ik,jk->ij", d, n[near]) + h_lamp[near] < -_SHADOW_EPS
        crossed = hit.any(axis=0)
        hit, m = hit[:, crossed], edges[near][crossed]
        for e in range(3):
            hit &= np.einsum("ik,jk->ij", d, m[:, e]) > 0.0
            # A triangle no point still passes can hit none: the next edge tests skip it.
            live = hit.any(axis=0)
            if not live.all():
                hit, m = hit[:, live], m[live]
        out[idx] = hit.any(axis=1)
    return out
