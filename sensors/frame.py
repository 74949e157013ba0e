"""`Frame`: one pixel-aligned RGB-D observation with its pose; `LabelImages`: the truth of one frame.

A frame is what a robot's sensors give. The label images are ground truth, which only the
simulator knows: a renderer's frame carries them on its way to the dataset writer, but a frame
read from a dataset never does (`sensors.dataset.DatasetReader.frame`); whoever needs the truth
(the ground-truth segmenter, scoring, exports) reads it on request (`DatasetReader.labels`).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass
class Frame:
    """One observation.

    Attributes
    ----------
    index : int
        Position in its sequence.
    timestamp : float
        Seconds since the start of the sequence.
    rgb : (H, W, 3) uint8
    depth : (H, W) float32
        Metres along the camera z axis; 0 where invalid.
    semantic : (H, W) uint16 or None
        Category id (0: none) of a rendered frame, for the dataset writer; None in every frame a
        `DatasetReader` gives (and in real robot data).
    instance : (H, W) uint16 or None
        Object instance id (0: no object), as `semantic`: rendered frames only.
    T_world_camera : (4, 4) float64
        Camera pose, OpenCV axes (x right, y down, z forward).
    K : (3, 3) float64
        Camera matrix.
    """

    index: int
    timestamp: float
    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray | None
    instance: np.ndarray | None
    T_world_camera: np.ndarray
    K: np.ndarray


@dataclass(frozen=True)
class LabelImages:
    """The ground-truth label images of one frame of a dataset (semantic/ and instance/).

    Attributes
    ----------
    index : int
        The frame.
    semantic : (H, W) uint16
        Category id (categories.json), 0 = none.
    instance : (H, W) uint16
        Object instance id (scene.json objects[].instance_id), 0 = no object.
    """

    index: int
    semantic: np.ndarray
    instance: np.ndarray


def instances(semantic: np.ndarray, instance: np.ndarray) -> Iterator[tuple[tuple[slice, slice], np.ndarray, int]]:
    """(bounding slices, mask within them, majority category) of each instance id > 0 of a frame's
    label images, by id: the one majority vote that labels an instance (ties: the smallest category
    id), shared by the simulated detector and the ground-truth segmenter so that they cannot drift."""
    # find_objects gives every id's bounding box in one pass, so the vote runs on small crops.
    for label, sl in enumerate(ndimage.find_objects(instance.astype(np.int32)), start=1):
        if sl is None:
            continue
        crop = instance[sl] == label
        values, counts = np.unique(semantic[sl][crop], return_counts=True)
        yield sl, crop, int(values[np.argmax(counts)])
