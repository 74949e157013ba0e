"""The descriptor contract: an RGB crop in, a unit-length feature vector out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Descriptor(Protocol):
    """A visual descriptor (CLIP-like): similar-looking crops get vectors with a high dot product."""

    name: str
    dim: int

    def describe(self, crop: np.ndarray) -> np.ndarray:
        """(dim,) float32 unit vector of an (h, w, 3) uint8 RGB crop."""
        ...
