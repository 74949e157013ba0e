"""Procedural textures and the atlas that lets one draw call show every material.

A `Texture` record (pattern, mean colour, scale, contrast, and a name that seeds it) becomes a
square tile of texels covering `PERIOD` x `PERIOD` metres of surface, periodic across its edges,
made with numpy alone (no image files, no downloads). A texel holds the surface's relative
albedo per channel (1 = the mean colour, a plank's dark gap 0.6, a brighter board 1.1), stored
as ``round(NEUTRAL * ratio)``; the renderer multiplies it by the vertex colour (the lit mean
colour of the baked scene) and by `COLOR_FACTOR` = 255 / `NEUTRAL`, so a texel of `NEUTRAL`
leaves the vertex colour exactly as it is. Every tile averages to `NEUTRAL`, so a renderer that
draws no texture shows each surface's mean colour, and the coarse mipmap levels of the atlas
(where neighbouring tiles blend) stay near neutral.

Texture coordinates come from world positions by planar projection along each face's dominant
normal axis (floors and ceilings: x, y; walls: the horizontal axis and z). The baked scene is
cut along a grid whose cell divides `PERIOD` (`sensors.render.lighting.LightingModel`), so every
triangle lies within one period of its texture and maps into its tile without wrapping; each
tile is padded by `GUTTER` texels of its own periodic continuation, so filtering across a
triangle's edge reads the pattern's next repeat, not the neighbouring tile. Faces without a
texture are drawn apart, without one (`sensors.render.pyrender_backend`).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sensors.errors import SensorsError, unknown_name_error

#: Metres of surface one tile covers along each axis (a multiple of the lighting cell).
PERIOD = 2.0
#: Texels along a tile's side (3.9 mm each).
TILE_PX = 512
#: Texels of periodic padding around each tile in the atlas.
GUTTER = 16
#: The texel value of relative albedo 1.
NEUTRAL = 128
#: The colour factor the renderer multiplies sampled texels by: texel `NEUTRAL` -> 1.0.
COLOR_FACTOR = 255.0 / NEUTRAL

#: Relative albedo of the joints between boards, and of grout, against the surface's mean colour.
_GAP = 0.62
#: Grout colours (sRGB): light grout between dark tiles, grey grout between light ones.
_LIGHT_GROUT, _GREY_GROUT = (206, 204, 198), (150, 150, 146)


@dataclass(frozen=True)
class Texture:
    """A procedural surface pattern, drawn by the backends that draw textures (EGL, OSMesa).

    The texels are made by `texels` from these fields alone, so a texture needs no image file and
    the same record gives the same texels in every process. The pattern modulates the mesh's
    vertex colours around their mean (it averages to 1), so a backend that draws no texture
    (TinyRenderer) shows the surface's mean colour.

    Attributes
    ----------
    name : str
        Seeds the pattern's randomness (a material name, e.g. ``"oak_parquet"``).
    pattern : str
        A name of `PATTERNS`: ``"planks"``, ``"tiles"``, ``"noise"`` or ``"plain"`` (no pattern).
    rgb : (int, int, int)
        The surface's mean sRGB colour, 0-255 (the vertex colour it was made for); fixed colours
        of the pattern, such as grout, are drawn relative to it.
    scale : float
        One repeat of the pattern, metres (a plank's length, a tile's side, a blotch of noise).
    contrast : float
        Strength of the pattern around the mean, in [0, 1].
    """

    name: str
    pattern: str
    rgb: tuple[int, int, int]
    scale: float = 0.5
    contrast: float = 0.0

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise SensorsError(f"texture {self.name!r}: {unknown_name_error('pattern', self.pattern, PATTERNS)}")
        if not (0.01 <= self.scale <= 100.0 and 0.0 <= self.contrast <= 1.0):
            raise SensorsError(f"texture {self.name!r}: scale {self.scale!r} m and contrast {self.contrast!r}: "
                               "need scale in [0.01, 100] and contrast in [0, 1]")
        if len(self.rgb) != 3 or not all(0 <= c <= 255 for c in self.rgb):
            raise SensorsError(f"texture {self.name!r}: rgb {self.rgb!r}, expected three values in 0-255")


#: A pattern: (texture, rng, u, v, texel) -> (n, n, 3) float64 relative albedo. `u`, `v` are the
#: (n, n) surface coordinates of the texel centres in metres (u along the image's columns, v up
#: along its rows, both in [0, PERIOD)); `texel` is the side of one texel in metres.
Pattern = Callable[[Texture, np.random.Generator, np.ndarray, np.ndarray, float], np.ndarray]


def _plain(texture, rng, u, v, texel) -> np.ndarray:
    return np.ones((*u.shape, 3))


def _repeats(scale: float) -> int:
    """How many repeats of `scale` metres fit one period (at least one): patterns must be periodic."""
    return max(1, int(round(PERIOD / scale)))


def _periodic_noise(rng: np.random.Generator, n: int, size_u: float, size_v: float) -> np.ndarray:
    """(n, n) float64 noise, periodic over the tile, zero mean and unit deviation, whose blobs are
    about `size_u` x `size_v` metres (Gaussian-filtered white noise, filtered in Fourier space)."""
    white = rng.standard_normal((n, n))
    f = np.fft.fftfreq(n, d=PERIOD / n)  # cycles per metre
    fv, fu = np.meshgrid(f, f, indexing="ij")
    gain = np.exp(-2.0 * (np.pi * fu * size_u) ** 2 - 2.0 * (np.pi * fv * size_v) ** 2)
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * gain))
    field -= field.mean()
    std = field.std()
    return field / std if std > 0 else field


def _noise(texture, rng, u, v, texel) -> np.ndarray:
    # Carpet, concrete, fabric: blotches of the texture's scale over a fine grain of fibres or sand.
    n = u.shape[0]
    blotch = _periodic_noise(rng, n, texture.scale / 3, texture.scale / 3)
    grain = _periodic_noise(rng, n, texel * 0.7, texel * 0.7)
    tint = 1.0 + 0.06 * _periodic_noise(rng, n, texture.scale / 2, texture.scale / 2)
    lum = 1.0 + texture.contrast * (0.25 * blotch + 0.45 * grain)
    return lum[..., None] * np.stack([tint, np.ones_like(tint), 2.0 - tint], axis=-1) ** texture.contrast


def _planks(texture, rng, u, v, texel) -> np.ndarray:
    # Boards a sixth of their length wide, rows staggered at random, each board its own shade and
    # its own stretch of grain, dark joints between them.
    n = u.shape[0]
    rows = _repeats(texture.scale / 6)
    width, length = PERIOD / rows, PERIOD / _repeats(texture.scale)
    per_row = int(round(PERIOD / length))
    row = np.minimum((v / width).astype(np.int64), rows - 1)
    offset = rng.uniform(0.0, length, rows)
    along = np.mod(u - offset[row], PERIOD)
    board = row * per_row + np.minimum((along / length).astype(np.int64), per_row - 1)
    shade = 1.0 + texture.contrast * 0.22 * rng.standard_normal(rows * per_row)
    warmth = 1.0 + texture.contrast * 0.08 * rng.standard_normal(rows * per_row)
    grain = _periodic_noise(rng, n, length / 3, texel * 1.2)
    shift = rng.integers(0, n, rows * per_row)
    cols = np.arange(n)[None, :]
    grain = grain[(np.arange(n)[:, None] + shift[board]) % n, np.broadcast_to(cols, (n, n))]
    lum = np.clip(shade[board], 0.5, None) * (1.0 + texture.contrast * 0.4 * grain)
    across = np.mod(v, width)
    end = np.mod(along, length)
    joint = np.minimum(np.minimum(across, width - across), np.minimum(end, length - end))
    lum *= 1.0 - (1.0 - _GAP) * np.exp(-(joint / (0.6 * texel)) ** 2)
    w = warmth[board]
    return lum[..., None] * np.stack([w, np.ones_like(w), 2.0 - w], axis=-1)


def _tiles(texture, rng, u, v, texel) -> np.ndarray:
    # Square tiles of the texture's scale, each a shade of its own with a faint mottle, set in
    # grout lines 6 mm wide (at least a texel and a half, so they show at any resolution).
    n = u.shape[0]
    k = _repeats(texture.scale)
    side = PERIOD / k
    tile = np.minimum((u / side).astype(np.int64), k - 1) * k + np.minimum((v / side).astype(np.int64), k - 1)
    shade = 1.0 + texture.contrast * 0.15 * rng.standard_normal(k * k)
    mottle = 1.0 + texture.contrast * 0.08 * _periodic_noise(rng, n, side / 12, side / 12)
    ratio = (shade[tile] * mottle)[..., None] * np.ones(3)
    du, dv = np.mod(u, side), np.mod(v, side)
    edge = np.minimum(np.minimum(du, side - du), np.minimum(dv, side - dv))
    half = max(0.003, 0.75 * texel)
    grout = np.clip((half + 0.5 * texel - edge) / texel, 0.0, 1.0)[..., None]
    rgb = np.maximum(np.asarray(texture.rgb, np.float64), 1.0)
    luma = rgb @ [0.299, 0.587, 0.114]
    grout_rgb = np.asarray(_LIGHT_GROUT if luma < 120 else _GREY_GROUT, np.float64)
    return ratio * (1.0 - grout) + (grout_rgb / rgb) * grout


#: Pattern generators by name (the values of `Texture.pattern`).
PATTERNS: dict[str, Pattern] = {"plain": _plain, "planks": _planks, "tiles": _tiles, "noise": _noise}


def _seed(texture: Texture) -> list[int]:
    """A seed from the texture's name and pattern, the same in every process (unlike `hash`)."""
    return [zlib.crc32(texture.name.encode()), zlib.crc32(texture.pattern.encode())]


@lru_cache(maxsize=64)
def texels(texture: Texture, n: int = TILE_PX) -> np.ndarray:
    """One tile of `texture`: (n, n, 3) uint8 relative albedo times `NEUTRAL`, periodic, row 0 on top.

    Deterministic: the same record gives the same bytes. Every channel averages to `NEUTRAL`
    (within rounding), so the tile keeps the vertex colour's mean.
    """
    texel = PERIOD / n
    centres = (np.arange(n) + 0.5) * texel
    u, v_up = np.meshgrid(centres, centres, indexing="xy")
    v = PERIOD - v_up  # row 0 is the top of the image: the largest v
    ratio = PATTERNS[texture.pattern](texture, np.random.default_rng(_seed(texture)), u, v, texel)
    # Texels hold at most 255 / NEUTRAL; light grout between dark tiles is as light as that allows.
    ratio = np.clip(ratio, 0.0, 1.9)
    mean = ratio.mean(axis=(0, 1))
    ratio = ratio / np.where(mean > 0, mean, 1.0)
    out = np.clip(np.round(ratio * NEUTRAL), 0, 255).astype(np.uint8)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Atlas:
    """The tiles of several textures, padded, in one image.

    Attributes
    ----------
    image : (H, W, 3) uint8
        Relative albedo times `NEUTRAL`, row 0 on top (`NEUTRAL` between tiles).
    origins : (t, 2) int64
        Per texture, the (column, row) of its tile's first texel (inside the gutter).
    tile_px : int
        Texels along a tile's side.
    """

    image: np.ndarray
    origins: np.ndarray
    tile_px: int


def build_atlas(textures: Sequence[Texture], tile_px: int = TILE_PX) -> Atlas:
    """Lay out the tiles of `textures` (in order) on a square-ish grid."""
    count = max(1, len(textures))
    cols = int(np.ceil(np.sqrt(count)))
    rows = -(-count // cols)
    stride = tile_px + 2 * GUTTER
    image = np.full((rows * stride, cols * stride, 3), NEUTRAL, np.uint8)
    origins = np.zeros((len(textures), 2), np.int64)
    for i, tex in enumerate(textures):
        x0, y0 = (i % cols) * stride, (i // cols) * stride
        origins[i] = (x0 + GUTTER, y0 + GUTTER)
        image[y0:y0 + stride, x0:x0 + stride] = np.pad(texels(tex, tile_px),
                                                       ((GUTTER, GUTTER), (GUTTER, GUTTER), (0, 0)), mode="wrap")
    return Atlas(image, origins, tile_px)


#: The two surface axes of a face whose normal is dominant along x, y or z.
_SURFACE_AXES = np.array([[1, 2], [0, 2], [0, 1]])


def atlas_uv(corners: np.ndarray, face_texture: np.ndarray, atlas: Atlas) -> np.ndarray:
    """Texture coordinates of every corner inside its face's tile.

    Parameters
    ----------
    corners : (m, 3, 3) float
        Triangle corners, world frame, metres; each triangle must lie within one `PERIOD` cell
        of the world grid along its two surface axes (the baked scene's cut guarantees it).
    face_texture : (m,) int
        Per face, its index into the atlas's textures.
    atlas : Atlas
        The atlas the indices refer to.

    Returns
    -------
    (m, 3, 2) float32
        (s, t) in [0, 1], OpenGL's convention: t = 0 at the bottom row of `atlas.image`.
    """
    corners = np.asarray(corners, np.float64)
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    axes = _SURFACE_AXES[np.argmax(np.abs(normal), axis=1)]
    local = np.empty((len(corners), 3, 2))
    for k in range(2):
        along = np.take_along_axis(corners, axes[:, None, k:k + 1], axis=2)[..., 0]  # (m, 3)
        cell = np.floor(along.mean(axis=1, keepdims=True) / PERIOD)
        local[..., k] = np.clip(along / PERIOD - cell, 0.0, 1.0)
    h, w = atlas.image.shape[:2]
    origin = atlas.origins[np.asarray(face_texture, np.int64)][:, None, :].astype(np.float64)
    col = origin[..., 0] + local[..., 0] * atlas.tile_px
    row = origin[..., 1] + (1.0 - local[..., 1]) * atlas.tile_px
    return np.stack([col / w, 1.0 - row / h], axis=-1).astype(np.float32)
