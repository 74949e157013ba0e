"""The segmentation contract: a frame in, instance masks with class names and scores out."""

from __future__ import annotations

from collections.abc import Sequence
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
    """A segmentation backend.

    Attributes
    ----------
    name : str
        The spec it was made from (``"detector"``, ``"onnx:yolov8n-seg.onnx"``).
    class_names : sequence of str
        Every label its masks may carry, from its own source (a model's metadata, a detector's
        class file): the pipeline's vocabulary.
    """

    name: str
    class_names: Sequence[str]

    def segment(self, frame: Frame) -> list[Mask]:
        """Masks of the object instances in `frame` (structure such as walls is not an instance)."""
        ...
