"""The segmentation backends by name (`SEGMENTERS`), and `make_segmenter`: one by its spec
("gt", "detector", "onnx:PATH").

An entry that takes a parameter is registered by its prefix (``onnx:``). The ground-truth
segmenter is an oracle: it is made only when named, and `is_oracle` lets a run say it used one.
This is the only module that imports the oracle's.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from sensors.dataset import DatasetReader
from sensors.stream import DatasetStream
from sg_pipeline.errors import ConfigError, unknown_name_error
from sg_pipeline.segmentation.base import Segmenter
from sg_pipeline.segmentation.detections import DetectionSegmenter
from sg_pipeline.segmentation.gt import GroundTruthSegmenter
from sg_pipeline.segmentation.onnx_yolo import OnnxYoloSegmenter


@dataclass(frozen=True)
class SegmenterEntry:
    """One backend of the registry.

    Attributes
    ----------
    spec : str
        How it is named: the name, or ``prefix:ARG`` for an entry taking a parameter.
    make : callable
        (parameter after the prefix, or "" for a plain name; the dataset or None; class names or
        None) -> the `Segmenter`.
    oracle : bool
        It reads ground truth (a stand-in for a pipeline part, the upper bound of the real ones).
    needs_dataset : bool
        It reads the dataset folder beside the frames (masks or detections stored there).
    help : str
        One line for --help.
    """

    spec: str
    make: Callable[[str, DatasetReader | None, Sequence[str] | None], Segmenter]
    oracle: bool
    needs_dataset: bool
    help: str


def _onnx(path: str, reader: DatasetReader | None, class_names: Sequence[str] | None) -> Segmenter:
    if not path:
        raise ConfigError("segmenter 'onnx:' has no model path; expected onnx:PATH, e.g. onnx:yolov8n-seg.onnx")
    return OnnxYoloSegmenter(path, class_names)


#: Every segmentation backend by name; "onnx:" is a prefix (onnx:PATH).
SEGMENTERS: dict[str, SegmenterEntry] = {
    "gt": SegmenterEntry("gt", lambda arg, reader, names: GroundTruthSegmenter.from_dataset(reader), oracle=True,
                         needs_dataset=True, help="oracle: the dataset's ground-truth instance masks (upper bound)"),
    "detector": SegmenterEntry("detector", lambda arg, reader, names: DetectionSegmenter.from_dataset(reader),
                               oracle=False, needs_dataset=True,
                               help="the dataset's simulated detections (detections/, render with a detector noise)"),
    "onnx:": SegmenterEntry("onnx:PATH", _onnx, oracle=False, needs_dataset=False,
                            help="a YOLOv8-seg-layout ONNX model file (class names from its metadata or --classes)"),
}


def segmenter_specs() -> list[str]:
    """How each backend is named: ["gt", "detector", "onnx:PATH"]."""
    return [e.spec for e in SEGMENTERS.values()]


def segmenter_entry(spec: str | None) -> tuple[SegmenterEntry, str]:
    """(the entry of `spec`, its parameter: what follows a prefix, else ""); `ConfigError` with
    "did you mean" for an unknown spec."""
    if spec is None:
        choices = "; ".join(f"{e.spec} ({e.help})" for e in SEGMENTERS.values())
        raise ConfigError(f"no segmenter named (--segmenter): choose one of {choices}")
    if not isinstance(spec, str):
        raise ConfigError(f"segmenter {spec!r}: must be a name, one of {', '.join(segmenter_specs())}")
    if spec in SEGMENTERS and not spec.endswith(":"):
        return SEGMENTERS[spec], ""
    prefix = spec.split(":", 1)[0] + ":"
    if ":" in spec and prefix in SEGMENTERS:
        return SEGMENTERS[prefix], spec[len(prefix):]
    raise unknown_name_error("segmenter", spec, segmenter_specs())


def is_oracle(spec: str) -> bool:
    """Whether the segmenter `spec` reads ground truth."""
    return segmenter_entry(spec)[0].oracle


def make_segmenter(spec: str | None, dataset: DatasetReader | str | os.PathLike | None, *,
                   class_names: Sequence[str] | None = None) -> Segmenter:
    """The segmenter named by `spec`.

    Parameters
    ----------
    spec : str
        "gt" (the dataset's instance images: an oracle), "detector" (its simulated detections/) or
        "onnx:PATH" (a YOLOv8-seg-layout model file).
    dataset : DatasetReader, DatasetStream, path or None
        The dataset; "gt" and "detector" read it (None only with "onnx:PATH").
    class_names : sequence of str, optional
        Class names of an ONNX model (default: its metadata); not allowed with "gt" or "detector",
        whose names come from the dataset (categories.json, detections/classes.json).

    Raises
    ------
    ConfigError
        An unknown spec (with the nearest known one), a missing path or dataset folder, or whatever
        the backend rejects.
    """
    entry, arg = segmenter_entry(spec)
    if entry.needs_dataset:
        if class_names is not None:
            source = "categories.json" if entry.oracle else "detections/classes.json"
            raise ConfigError(f"segmenter {spec!r} takes its class names from the dataset's {source}; "
                              f"class_names is only for onnx:PATH")
        if dataset is None:
            raise ConfigError(f"segmenter {spec!r} reads the dataset folder; got no dataset")
        if not isinstance(dataset, (DatasetReader, DatasetStream)):
            if not os.path.isdir(dataset):
                raise ConfigError(f"no dataset folder at {dataset}")
            dataset = DatasetReader(dataset)
    return entry.make(arg, dataset if isinstance(dataset, (DatasetReader, DatasetStream)) else None, class_names)
