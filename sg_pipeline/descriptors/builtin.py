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
        parts = [self._colour(np.asarray(image.convert("HSV"))), self._gradients(np.asarray(image, np.float32))]
        v = np.concatenate([np.sqrt(p / p.sum()) if p.sum() > 0 else p for p in parts])
        return (v / np.linalg.norm(v)).astype(np.float32)

    @staticmethod
    def _colour(hsv: np.ndarray) -> np.ndarray:
        """(prod(HSV_BINS),) pixel counts of a (SIZE, SIZE, 3) uint8 HSV image (each channel 0..255)."""
        idx = [np.minimum(hsv[..., c].astype(np.int64) * n // 256, n - 1) for c, n in enumerate(HSV_BINS)]
        flat = np.ravel_multi_index(idx, HSV_BINS)
        return np.bincount(flat.ravel(), minlength=int(np.prod(HSV_BINS))).astype(np.float64)

    @staticmethod
    def _gradients(rgb: np.ndarray) -> np.ndarray:
        """(CELLS * CELLS * ORIENTATIONS,) gradient magnitude per cell and orientation of a (SIZE, SIZE, 3) image."""
        grey = rgb.mean(axis=2)
        gx, gy = ndimage.sobel(grey, axis=1), ndimage.sobel(grey, axis=0)
        magnitude = np.hypot(gx, gy)
        # Each pixel's vote is split linearly between its two nearest orientation bins, so a small
        # rotation of an edge moves weight gradually instead of flipping it to another bin.
        pos = (np.arctan2(gy, gx) % np.pi) / np.pi * ORIENTATIONS - 0.5
        lo = np.floor(pos).astype(np.int64)
        frac = pos - lo
        cell = (np.arange(SIZE) * CELLS // SIZE)
        cell_index = (cell[:, None] * CELLS + cell[None, :]) * ORIENTATIONS
        hist = np.zeros(CELLS * CELLS * ORIENTATIONS)
        np.add.at(hist, (cell_index + lo % ORIENTATIONS).ravel(), (magnitude * (1 - frac)).ravel())
        np.add.at(hist, (cell_index + (lo + 1) % ORIENTATIONS).ravel(), (magnitude * frac).ravel())
        return hist
