"""The ground-truth segmenter, an oracle: one mask per rendered instance, labelled by its category.

It reads the dataset's label images (semantic/, instance/) and their label map (categories.json),
on request and only those: no scene ground truth. It is the upper bound a real segmenter is
compared against, and it is chosen by name only (``--segmenter gt``, through the registry).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sensors.dataset import Categories, DatasetReader
from sensors.frame import Frame, LabelImages, instances
from sg_pipeline.errors import ConfigError
from sg_pipeline.segmentation.base import Mask

NO_INSTANCES_HINT = "use --segmenter detector or onnx:PATH"


class GroundTruthSegmenter:
    """Masks straight from a frame's instance image.

    Parameters
    ----------
    categories : Categories
        The label map of the semantic ids; instances whose majority category is not of kind
        object (structure, 0) are not returned.
    labels : callable
        Frame index -> its `LabelImages` (`DatasetReader.labels`): the truth, read per frame on request.
    """

    name = "gt"

    def __init__(self, categories: Categories, labels: Callable[[int], LabelImages]) -> None:
        unnamed = sorted(categories.objects - set(categories.names))
        if unnamed:
            raise ConfigError(f"object category id {unnamed[0]} has no name in the label map "
                              f"(named ids: {sorted(categories.names)})")
        self.categories = categories
        self.labels = labels
        self.class_names = categories.object_names

    @classmethod
    def from_dataset(cls, reader: DatasetReader) -> GroundTruthSegmenter:
        """The segmenter of a dataset (its categories.json); `ConfigError` if it has no label images."""
        # Checked here as well as per frame so that a run fails before its first frame, not after loading.
        for kind in ("instance", "semantic"):
            if not reader.has(kind):
                raise ConfigError(f"{reader.root}: dataset has no {kind}/ images: {NO_INSTANCES_HINT}")
        return cls(reader.categories(), reader.labels)

    def segment(self, frame: Frame) -> list[Mask]:
        """One mask per object instance id > 0 of frame `frame.index`'s instance image, by id.

        Returns
        -------
        list of Mask
            (H, W) bool masks, each exactly the pixels of its instance id; label from the most
            frequent semantic id under it (ties: the smallest id); score 1.0.
        """
        truth = self.labels(frame.index)
        instance, semantic = np.asarray(truth.instance), np.asarray(truth.semantic)
        if instance.shape != frame.depth.shape or semantic.shape != frame.depth.shape:
            raise ConfigError(f"frame {frame.index} is {frame.depth.shape[1]}x{frame.depth.shape[0]} but its label "
                              f"images are {instance.shape[1]}x{instance.shape[0]}: labels of another dataset?")
        out = []
        for sl, crop, category in instances(semantic, instance):
            if category not in self.categories.objects:
                continue
            mask = np.zeros(instance.shape, bool)
            mask[sl] = crop
            out.append(Mask(mask, self.categories.names[category], 1.0))
        return out
