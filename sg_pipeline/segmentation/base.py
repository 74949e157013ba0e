"""The segmentation contract: a frame in, instance masks with class names and scores out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from sensors.frame import Frame


@dataclass(frozen=True)
class Mask:
    """One instance mask.

    Attributes
    ----------
    mask : (H, W) bool
        Pixels of the instance.
    label : str
        Class name (``"chair"``), from the backend's class list.
    score : float
        Confidence in (0, 1].
    """

    mask: np.ndarray
    label: str
    score: float

    @property
    def box(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) pixel bounds, x1 and y1 exclusive."""
        ys, xs = np.nonzero(self.mask)
        return int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


@runtime_checkable
class Segmenter(Protocol):
    """A segmentation backend."""

    name: str

    def segment(self, frame: Frame) -> list[Mask]:
        """Masks of the object instances in `frame` (structure such as walls is not an instance)."""
        ...
