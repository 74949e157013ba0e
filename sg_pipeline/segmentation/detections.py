"""Segmentation from the simulated detector's files (detections/NNNNNN.json + .png of a dataset).

The detector (`sensors.detector`) misses, confuses and invents instances like a real model, so
this backend tests a pipeline against realistic errors without running a network.
"""

from __future__ import annotations

from collections.abc import Mapping

from sensors.dataset import DatasetReader
from sensors.frame import Frame
from sg_pipeline.errors import ConfigError
from sg_pipeline.segmentation.base import Mask


class DetectionSegmenter:
    """Masks of the dataset's stored detections for each frame.

    Parameters
    ----------
    reader : DatasetReader
        The dataset; it must hold detections/.
    label_map : mapping of int to str
        The detector's category id -> class name (its detections/classes.json).
    """

    name = "detector"

    def __init__(self, reader: DatasetReader, label_map: Mapping[int, str]) -> None:
        if not reader.has("detections"):
            raise ConfigError(f"{reader.root}: dataset has no detections/: render with --noise yolov8-like "
                              f"(or detector-*) to get detections/")
        self.reader = reader
        self.label_map = dict(label_map)
        self.class_names = sorted(set(self.label_map.values()))

    @classmethod
    def from_dataset(cls, reader: DatasetReader) -> DetectionSegmenter:
        """The segmenter of a dataset, labelled by the detector's own class file (detections/classes.json)."""
        if not reader.has("detections"):
            return cls(reader, {})  # raises, naming the missing folder
        return cls(reader, reader.detector_classes())

    def segment(self, frame: Frame) -> list[Mask]:
        """The detections of frame `frame.index`, in the stored order (highest score first).

        Returns
        -------
        list of Mask
            (H, W) bool masks: the visible part of each detection (where masks overlap, the
            higher-scoring one keeps the pixels); label from the category id; the detector's score.
            A detection hidden entirely by stronger ones has no pixels left and is dropped.
        """
        out = []
        for i, det in enumerate(self.reader.detections(frame.index)):
            if det.mask.shape != frame.rgb.shape[:2]:
                raise ConfigError(f"frame {frame.index} is {frame.rgb.shape[1]}x{frame.rgb.shape[0]} but its "
                                  f"detections are {det.mask.shape[1]}x{det.mask.shape[0]}: a frame of another "
                                  f"dataset?")
            if det.category not in self.label_map:
                raise ConfigError(f"frame {frame.index} detection {i}: category id {det.category} is not in the "
                                  f"label map (known ids: {sorted(self.label_map)})")
            if det.mask.any():
                out.append(Mask(det.mask, self.label_map[det.category], float(det.score)))
        return out
