"""A build with a non-oracle segmenter opens no ground-truth file; the `gt` oracle opens them.

Every file open of the build is traced through Python's audit hook (`tests/audit.py`), so the check
does not depend on which reader a layer happens to use.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from audit import imports, traced_opens
from onnx_models import constant_model

from sg_pipeline.build import BuildConfig, build
from sg_pipeline.graph import Layer, SceneGraph

ROOT = Path(__file__).resolve().parents[2]
#: The oracle segmenter's module, and the one module that may import it.
ORACLE_MODULE = "sg_pipeline.segmentation.gt"
REGISTRY = "sg_pipeline/segmentation/registry.py"
#: The ground truth a dataset folder holds beside the sensor data: pipelines must not open it.
GROUND_TRUTH_FOLDERS = ("semantic", "instance")
GROUND_TRUTH_FILES = ("categories.json", "scene.json", "scene.glb")

def ground_truth_opened(opened: list[str], dataset: Path) -> list[str]:
    """The ground-truth files among `opened`: label images and the label map of `dataset`, and any scene file."""
    root = os.path.realpath(dataset)
    out = []
    for path in opened:
        real = os.path.realpath(path)
        rel = os.path.relpath(real, root)
        inside = not rel.startswith(os.pardir + os.sep)
        if (inside and rel.split(os.sep)[0] in GROUND_TRUTH_FOLDERS) or os.path.basename(real) in GROUND_TRUTH_FILES:
            out.append(rel if inside else real)
    return sorted(set(out))


@pytest.fixture(scope="module")
def dataset(dataset_folder) -> Path:
    """A tiny flat rendered with the simulated detector: its folder holds every kind of ground truth."""
    from scenes.spec import preset

    out = dataset_folder(preset("tiny", seed=1), (64, 48), renderer="tiny", fps=0.5, seed=1, noise="yolov8-like")
    for name in (*GROUND_TRUTH_FOLDERS, *GROUND_TRUTH_FILES, "detections/classes.json"):
        assert (out / name).exists(), name
    return out


def constant_yolo(path: Path) -> Path:
    """A YOLOv8-seg-layout model with classes person, chair, table that sees one chair in every frame:
    a (1, 3, 64, 64) input, one candidate box over the middle, a mask prototype of ones."""
    det = np.array([[32, 32, 24, 24, 0.0, 0.9, 0.1, 1.0]], np.float32).T[None]  # (1, 4 + 3 + 1, 1)
    protos = np.full((1, 1, 16, 16), 10.0, np.float32)
    return constant_model(path, [det, protos], input_shape=(1, 3, 64, 64),
                          metadata={"names": "{0: 'person', 1: 'chair', 2: 'table'}"})


#: Every other frame: the layers still see the whole flat, in half the time.
STRIDE = 2


def traced_build(dataset: Path, out: Path, segmenter: str, llm) -> tuple[SceneGraph, list[str]]:
    """The graph of a build with `segmenter` and `llm` (both phases), and the files it opened."""
    with traced_opens() as opened:
        build(dataset, out, BuildConfig(segmenter=segmenter, frame_stride=STRIDE), llm)
    return SceneGraph.read(out / "graph.json"), list(opened)


def test_a_detector_build_opens_no_ground_truth(dataset, prior_llm, tmp_path):
    from sensors.dataset import DatasetReader

    graph, opened = traced_build(dataset, tmp_path / "g", "detector", prior_llm)
    assert ground_truth_opened(opened, dataset) == []
    # The trace saw the build's reads: the frames and the detections with their class file.
    assert {str(dataset / p) for p in ("rgb/000002.png", "depth/000002.png", "detections/000002.json",
                                       "detections/classes.json")} <= set(opened)
    classes = sorted(set(DatasetReader(dataset).detector_classes().values()))
    assert graph.g.graph["labels"] == ["none"] + classes and len(graph.nodes(Layer.OBJECTS)) > 0
    assert {n["label"] for n in graph.nodes(Layer.OBJECTS)} <= set(classes)


def test_an_onnx_build_opens_no_ground_truth_and_keeps_the_models_vocabulary(dataset, prior_llm, tmp_path):
    model = constant_yolo(tmp_path / "yolo.onnx")
    graph, opened = traced_build(dataset, tmp_path / "g", f"onnx:{model}", prior_llm)
    assert ground_truth_opened(opened, dataset) == []
    assert str(dataset / "rgb/000002.png") in opened
    # The mesh's label ids are the model's classes (index + 1), none of categories.json's 70.
    assert graph.g.graph["labels"] == ["none", "chair", "person", "table"]
    assert {n["label"] for n in graph.nodes(Layer.OBJECTS)} == {"chair"}


def test_the_trace_catches_the_gt_oracle(dataset, prior_llm, tmp_path):
    graph, opened = traced_build(dataset, tmp_path / "g", "gt", prior_llm)
    seen = ground_truth_opened(opened, dataset)
    used = range(0, len(list((dataset / "rgb").iterdir())), STRIDE)
    assert "categories.json" in seen and "instance/000002.png" in seen and "semantic/000002.png" in seen
    assert len(seen) == 1 + 2 * len(used)  # the label map, and the two label images of each frame used
    assert len(graph.nodes(Layer.OBJECTS)) > 0


def oracle_imports(path: str, source: str) -> list[str]:
    """``path:line`` of every import of the oracle segmenter's module in `source`."""
    return [f"{path}:{line}" for line, module, names in imports(source)
            if ORACLE_MODULE in (module, *(f"{module}.{name}" for name in names))]


def test_only_the_registry_imports_the_oracle_segmenter():
    found = []
    for folder in ("scenes", "sensors", "sg_pipeline", "prompts", "simharness", "tests", "benchmarks", "scripts"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel != REGISTRY:
                found += oracle_imports(rel, path.read_text())
    assert found == []
    assert len(oracle_imports(REGISTRY, (ROOT / REGISTRY).read_text())) == 1


def test_the_import_check_catches_a_direct_import():
    assert oracle_imports("x.py", "import numpy\nfrom sg_pipeline.segmentation.gt import GroundTruthSegmenter") == [
        "x.py:2"]
    assert oracle_imports("y.py", "from sg_pipeline.segmentation import gt") == ["y.py:1"]
    assert oracle_imports("z.py", "import sg_pipeline.segmentation.gt as g") == ["z.py:1"]
