"""`make_segmenter`: a segmentation backend by its command-line spec ("gt", "detector", "onnx:PATH")."""

from __future__ import annotations

import difflib
import os
from collections.abc import Sequence

from sg_pipeline.errors import ConfigError
from sg_pipeline.segmentation.base import Segmenter
from sg_pipeline.segmentation.detections import DetectionSegmenter
from sg_pipeline.segmentation.gt import GroundTruthSegmenter
from sg_pipeline.segmentation.onnx_yolo import OnnxYoloSegmenter

#: The specs `make_segmenter` knows.
SPECS = ("gt", "detector", "onnx:PATH")


def make_segmenter(spec: str, dataset_root: str | os.PathLike | None, *,
                   class_names: Sequence[str] | None = None) -> Segmenter:
    """The segmenter named by `spec`.

    Parameters
    ----------
    spec : str
        "gt" (the dataset's instance images), "detector" (its simulated detections/) or
        "onnx:PATH" (a YOLOv8-seg-layout model file).
    dataset_root : path or None
        The dataset folder; "gt" and "detector" read it (None only with "onnx:PATH").
    class_names : sequence of str, optional
        Class names of an ONNX model (default: its metadata); not allowed with "gt" or "detector",
        whose names come from the dataset's categories.json.

    Raises
    ------
    ConfigError
        An unknown spec (with the nearest known one), a missing path or dataset folder, or whatever
        the backend rejects.
    """
    if spec.startswith("onnx:"):
        path = spec[len("onnx:"):]
        if not path:
            raise ConfigError("segmenter 'onnx:' has no model path; expected onnx:PATH, e.g. onnx:yolov8n-seg.onnx")
        return OnnxYoloSegmenter(path, class_names)
    if spec not in ("gt", "detector"):
        close = difflib.get_close_matches(spec, SPECS, n=1, cutoff=0.4)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"unknown segmenter {spec!r}.{hint} Known: {', '.join(SPECS)}")
    if class_names is not None:
        raise ConfigError(f"segmenter {spec!r} takes its class names from categories.json; class_names is only "
                          f"for onnx:PATH")
    if dataset_root is None:
        raise ConfigError(f"segmenter {spec!r} reads the dataset folder; got no dataset_root")
    if spec == "gt":
        return GroundTruthSegmenter.from_dataset(dataset_root)
    return DetectionSegmenter.from_dataset(dataset_root)
