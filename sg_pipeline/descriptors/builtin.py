"""`BuiltinDescriptor`: a colour + gradient histogram descriptor that needs no model weights.

It is what the pipeline uses when no image encoder is configured: far weaker than CLIP, but it
ranks two views of the same object above two different objects when colour or texture differ.
"""

from __future__ import annotations

import numpy as np
from PIL import Image
from scipy import ndimage

from sg_pipeline.errors import PipelineError

#: Side of the square the crop is resized to, pixels.
SIZE = 64
#: Joint HSV histogram bins (hue, saturation, value): coarse, so lighting and viewpoint shifts stay in a bin.
HSV_BINS = (8, 4, 4)
#: Gradient histogram: CELLS x CELLS spatial cells times ORIENTATIONS unsigned orientation bins over [0, pi).
CELLS = 4
ORIENTATIONS = 8


def _hsv_flat() -> tuple[np.ndarray, ...]:
    """Per channel, each byte's bin times the channel's stride in the flattened joint histogram:
    three lookups per pixel instead of a multiply, divide, clamp and `np.ravel_multi_index`."""
    strides = [int(np.prod(HSV_BINS[c + 1:])) for c in range(len(HSV_BINS))]
    return tuple(np.minimum(np.arange(256) * n // 256, n - 1).astype(np.intp) * s for n, s in zip(HSV_BINS, strides))


def _grey() -> np.ndarray:
    """Grey of every R + G + B (0..765): float32 `np.mean` of (R, G, B) as float32, which sums
    exactly and so depends on the sum alone; a lookup is the same bits without the slow mean over
    a 3-long axis."""
    total = np.arange(766)
    rgb = np.stack([np.minimum(total, 255), np.clip(total - 255, 0, 255), np.clip(total - 510, 0, 255)], axis=1)
    return rgb.astype(np.float32).mean(axis=1)


def _cell_index() -> np.ndarray:
    """(SIZE, SIZE): the first gradient-histogram bin of each pixel's cell."""
    cell = np.arange(SIZE) * CELLS // SIZE
    return (cell[:, None] * CELLS + cell[None, :]) * ORIENTATIONS


_HSV_FLAT = _hsv_flat()
_GREY = _grey()
_CELL_INDEX = _cell_index()


def check_crop(crop: np.ndarray) -> np.ndarray:
    """`crop` as an array if it is an (h, w, 3) uint8 image with h, w >= 1; else `PipelineError`."""
    crop = np.asarray(crop)
    if crop.ndim != 3 or crop.shape[2] != 3 or crop.dtype != np.uint8 or 0 in crop.shape:
        raise PipelineError(f"crop is {crop.dtype} {crop.shape}; expected a non-empty (h, w, 3) uint8 RGB image")
    return crop


class BuiltinDescriptor:
    """Joint HSV colour histogram + cell-wise gradient-orientation histogram of the crop.

    Both halves are L1-normalised then square-rooted (the Hellinger kernel, so that a dot product
    compares histograms without a few dominant bins deciding it), concatenated and L2-normalised.
    """

    name = "builtin@1"
    dim = int(np.prod(HSV_BINS)) + CELLS * CELLS * ORIENTATIONS

    def describe(self, crop: np.ndarray) -> np.ndarray:
        """(dim,) float32 unit vector of an (h, w, 3) uint8 RGB crop."""
        image = Image.fromarray(check_crop(crop)).resize((SIZE, SIZE), Image.BILINEAR)
        parts = [self._colour(np.asarray(image.convert("HSV"))), self._gradients(np.asarray(image))]
        v = np.concatenate([np.sqrt(p / p.sum()) if p.sum() > 0 else p for p in parts])
        return (v / np.linalg.norm(v)).astype(np.float32)

    @staticmethod
    def _colour(hsv: np.ndarray) -> np.ndarray:
        """(prod(HSV_BINS),) pixel counts of a (SIZE, SIZE, 3) uint8 HSV image (each channel 0..255)."""
        flat = _HSV_FLAT[0][hsv[..., 0]] + _HSV_FLAT[1][hsv[..., 1]] + _HSV_FLAT[2][hsv[..., 2]]
        return np.bincount(flat.ravel(), minlength=int(np.prod(HSV_BINS))).astype(np.float64)

    @staticmethod
    def _gradients(rgb: np.ndarray) -> np.ndarray:
        """(CELLS * CELLS * ORIENTATIONS,) gradient magnitude per cell and orientation of a (SIZE, SIZE, 3) uint8 image."""
        grey = _GREY[rgb[..., 0].astype(np.intp) + rgb[..., 1] + rgb[..., 2]]
        gx, gy = ndimage.sobel(grey, axis=1), ndimage.sobel(grey, axis=0)
        magnitude = np.hypot(gx, gy)
        # Each pixel's vote is split linearly between its two nearest orientation bins, so a small
        # rotation of an edge moves weight gradually instead of flipping it to another bin.
        pos = (np.arctan2(gy, gx) % np.pi) / np.pi * ORIENTATIONS - 0.5
        lo = np.floor(pos).astype(np.int64)
        frac = pos - lo
        # One bincount of both shares (the lower bins' votes first) adds in the order two
        # np.add.at calls did, so the sums are the same bits, at a fraction of the cost.
        bins = np.concatenate([(_CELL_INDEX + lo % ORIENTATIONS).ravel(), (_CELL_INDEX + (lo + 1) % ORIENTATIONS).ravel()])
        votes = np.concatenate([(magnitude * (1 - frac)).ravel(), (magnitude * frac).ravel()])
        return np.bincount(bins, weights=votes, minlength=CELLS * CELLS * ORIENTATIONS)
