"""Segmentation backends: ground truth, stored detections, a YOLOv8-seg-layout ONNX model, the registry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from onnx_models import constant_model

from sensors.camera import Intrinsics
from sensors.dataset import Categories, DatasetReader, DatasetWriter
from sensors.detector import Detection
from sensors.errors import DatasetError
from sensors.frame import Frame, LabelImages
from sg_pipeline.errors import ConfigError
from sg_pipeline.segmentation.base import Segmenter
from sg_pipeline.segmentation.detections import DetectionSegmenter
from sg_pipeline.segmentation.onnx_yolo import Letterbox, OnnxYoloSegmenter, letterbox, nms
from sg_pipeline.segmentation.registry import SEGMENTERS, is_oracle, make_segmenter, segmenter_entry

CAM = Intrinsics(32, 24, fx=30.0, fy=30.0, cx=15.5, cy=11.5, name="test")
CATEGORIES = [{"id": 1, "name": "wall", "kind": "structure"}, {"id": 5, "name": "chair", "kind": "object"},
              {"id": 6, "name": "table", "kind": "object"}]
LABELS = {1: "wall", 5: "chair", 6: "table"}
#: The detector's class file of `write_dataset`: its own ids and names, not categories.json's.
DETECTOR_CLASSES = {5: "chair", 6: "table"}


def make_frame(index: int = 0, *, labels: bool = True, shape: tuple[int, int] = (24, 32)) -> Frame:
    h, w = shape
    instance = np.zeros(shape, np.uint16)
    semantic = np.zeros(shape, np.uint16)
    instance[:, :4], semantic[:, :4] = 9, 1  # a wall: structure, never a mask
    instance[2:10, 6:14], semantic[2:10, 6:14] = 3, 5
    semantic[2, 6:8] = 6  # a few mislabelled pixels: the majority (chair) wins
    instance[12:20, 16:30], semantic[12:20, 16:30] = 7, 6
    rgb = np.random.default_rng(index).integers(0, 256, (h, w, 3), dtype=np.uint8)
    return Frame(index, 0.1 * index, rgb, np.full(shape, 2.0, np.float32), semantic if labels else None,
                 instance if labels else None, np.eye(4), CAM.K)


def write_dataset(root: Path, *, labels: bool = True, detections: list[list[Detection]] | None = None) -> Path:
    writer = DatasetWriter(root, CAM)
    frames = [make_frame(i, labels=labels) for i in range(2)]
    if detections is not None:
        writer.write_detector_classes(DETECTOR_CLASSES)
    for f in frames:
        writer.write(f)
        if detections is not None:
            writer.write_detections(f.index, detections[f.index])
    writer.close(np.array([f.T_world_camera for f in frames]), np.array([f.timestamp for f in frames]))
    (root / "categories.json").write_text(json.dumps({"categories": CATEGORIES}))
    return root


# --- ground truth -------------------------------------------------------------------------------------------


def gt_segmenter(root: Path) -> Segmenter:
    """The oracle, as every caller gets it: through the registry, by its name."""
    return make_segmenter("gt", root)


def test_gt_masks_are_the_instances_labelled_by_majority_without_structure(tmp_path):
    root = write_dataset(tmp_path / "ds")
    reader = DatasetReader(root)
    seg = make_segmenter("gt", reader)
    assert isinstance(seg, Segmenter) and seg.class_names == ["chair", "table"]
    frame = reader.frame(0)
    assert frame.instance is None  # the truth is not in the frame: the oracle reads it itself
    masks = seg.segment(frame)
    assert [(m.label, m.score) for m in masks] == [("chair", 1.0), ("table", 1.0)]
    for m, iid in zip(masks, (3, 7)):
        assert m.mask.dtype == bool and np.array_equal(m.mask, make_frame().instance == iid)
    assert masks[0].box == (6, 2, 14, 10)


def test_gt_reads_the_labels_of_the_frame_it_is_given(tmp_path):
    root = write_dataset(tmp_path / "ds")
    asked = []

    def labels(i: int) -> LabelImages:
        asked.append(i)
        f = make_frame()
        return LabelImages(i, f.semantic, f.instance[:12])

    seg = type(gt_segmenter(root))(Categories(LABELS, frozenset({5, 6})), labels)
    with pytest.raises(ConfigError, match=r"frame 1 is 32x24 but its label images are 32x12"):
        seg.segment(make_frame(1, labels=False))
    assert asked == [1]


def test_gt_needs_instance_images(tmp_path):
    root = write_dataset(tmp_path / "ds", labels=False)
    with pytest.raises(ConfigError, match=r"dataset has no instance/ images: use --segmenter detector or onnx:PATH"):
        gt_segmenter(root)
    cls = type(gt_segmenter(write_dataset(tmp_path / "labelled")))
    with pytest.raises(ConfigError, match="object category id 8 has no name"):
        cls(Categories(LABELS, frozenset({5, 8})), DatasetReader(root).labels)


def test_gt_from_dataset_reads_categories(tmp_path):
    root = write_dataset(tmp_path / "ds")
    reader = DatasetReader(root)
    masks = gt_segmenter(root).segment(reader.frame(1))
    assert [m.label for m in masks] == ["chair", "table"]
    (root / "categories.json").write_text('{"categories": [{"id": 1, "name": "wall"}]}')
    with pytest.raises(DatasetError, match=r"categories.json entry 0 .* kind 'object' or 'structure'"):
        gt_segmenter(root)
    (root / "categories.json").unlink()
    with pytest.raises(DatasetError, match=r"missing .*categories.json"):
        gt_segmenter(root)


# --- stored detections --------------------------------------------------------------------------------------


def box_mask(x0: int, y0: int, x1: int, y1: int, shape: tuple[int, int] = (24, 32)) -> np.ndarray:
    m = np.zeros(shape, bool)
    m[y0:y1, x0:x1] = True
    return m


def test_detections_round_trip(tmp_path):
    dets = [[Detection(box_mask(2, 2, 10, 8), 5, 0.9, (2, 2, 10, 8)), Detection(box_mask(12, 10, 20, 20), 6, 0.6,
                                                                                (12, 10, 20, 20)),
             # Wholly under the stronger first one: nothing of it is visible, so it is no mask.
             Detection(box_mask(3, 3, 5, 5), 6, 0.3, (3, 3, 5, 5))],
            [Detection(box_mask(0, 0, 4, 4), 6, 0.5, (0, 0, 4, 4))]]
    root = write_dataset(tmp_path / "ds", detections=dets)
    reader = DatasetReader(root)
    seg = DetectionSegmenter.from_dataset(reader)
    # Its vocabulary is the detector's class file, never the ground truth's categories.json.
    (root / "categories.json").unlink()
    assert seg.class_names == ["chair", "table"]
    out = seg.segment(reader.frame(0))
    assert [(m.label, m.score) for m in out] == [("chair", 0.9), ("table", 0.6)]
    assert np.array_equal(out[0].mask, dets[0][0].mask) and np.array_equal(out[1].mask, dets[0][1].mask)
    assert [(m.label, m.box) for m in seg.segment(reader.frame(1))] == [("table", (0, 0, 4, 4))]
    with pytest.raises(ConfigError, match=r"category id 6 is not in the label map \(known ids: \[5\]\)"):
        DetectionSegmenter(reader, {5: "chair"}).segment(reader.frame(1))


def test_detections_need_the_detections_folder_and_its_class_file(tmp_path):
    root = write_dataset(tmp_path / "ds")
    with pytest.raises(ConfigError, match=r"render with --noise yolov8-like \(or detector-\*\) to get detections/"):
        DetectionSegmenter.from_dataset(DatasetReader(root))
    root = write_dataset(tmp_path / "old", detections=[[], []])
    (root / "detections" / "classes.json").unlink()
    with pytest.raises(DatasetError, match=r"missing .*detections/classes.json: the detector's class names"):
        DetectionSegmenter.from_dataset(DatasetReader(root))


# --- ONNX YOLOv8-seg ----------------------------------------------------------------------------------------

NAMES_META = "{0: 'person', 1: 'chair', 2: 'table'}"


def yolo_outputs() -> tuple[np.ndarray, np.ndarray]:
    """(1, 4 + 3 + 2, 4) detections and (1, 2, 160, 160) prototypes of a 640x640 input.

    Candidates (input pixels): a chair box, a weaker near-duplicate of it (NMS drops it), a table
    box whose mask is only its part left of input x = 520, and a box below the score threshold.
    """
    rows = [  # cx, cy, w, h, person, chair, table, coeff 0, coeff 1
        [160, 280, 160, 160, 0.0, 0.9, 0.0, 1, 0],
        [164, 284, 160, 160, 0.0, 0.8, 0.1, 1, 0],
        [500, 200, 200, 160, 0.05, 0.0, 0.7, 0, 1],
        [320, 320, 50, 50, 0.1, 0.05, 0.0, 1, 0],
    ]
    det = np.array(rows, np.float32).T[None]
    protos = np.full((1, 2, 160, 160), 10.0, np.float32)
    protos[0, 1, :, 130:] = -10.0  # prototype columns 130+ are input x >= 520
    return det, protos


@pytest.fixture
def yolo_path(tmp_path) -> Path:
    return constant_model(tmp_path / "seg.onnx", list(yolo_outputs()), metadata={"names": NAMES_META})


def test_letterbox_keeps_aspect_and_pads_grey():
    rgb = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    image, lb = letterbox(rgb, (640, 640))
    assert image.shape == (640, 640, 3) and lb == Letterbox(2.0, 2.0, 0, 80)
    assert (image[:80] == 114).all() and (image[560:] == 114).all()
    assert abs(float(image[80:560].mean()) - float(rgb.mean())) < 1.0


def test_nms_drops_the_weaker_overlapping_box():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 20, 30, 30]], float)
    assert nms(boxes, 0.5).tolist() == [0, 2]
    assert nms(boxes, 0.9).tolist() == [0, 1, 2]


def test_onnx_yolo_boxes_labels_scores_and_masks(yolo_path):
    seg = OnnxYoloSegmenter(yolo_path)
    assert isinstance(seg, Segmenter) and seg.name == "onnx:seg.onnx"
    assert seg.class_names == ["person", "chair", "table"] and seg.input_size == (640, 640)
    frame = make_frame(shape=(240, 320))  # letterboxed at scale 2 with 80 px of padding above and below
    out = seg.segment(frame)
    assert [m.label for m in out] == ["chair", "table"]
    assert [m.score for m in out] == pytest.approx([0.9, 0.7], abs=1e-6)
    assert out[0].mask.shape == (240, 320)
    assert np.array_equal(out[0].mask, box_mask(40, 60, 120, 140, (240, 320)))
    # The table's box is x 200..300, but its mask stops at frame x 260 (input x 520).
    assert np.array_equal(out[1].mask, box_mask(200, 20, 260, 100, (240, 320)))
    assert [m.label for m in OnnxYoloSegmenter(yolo_path, max_det=1).segment(frame)] == ["chair"]
    assert [m.label for m in OnnxYoloSegmenter(yolo_path, conf=0.75).segment(frame)] == ["chair"]
    renamed = OnnxYoloSegmenter(yolo_path, ["a", "b", "c"]).segment(frame)
    assert [m.label for m in renamed] == ["b", "c"]


def test_onnx_yolo_warns_once_when_its_outputs_are_not_finite(tmp_path, caplog):
    det, protos = yolo_outputs()
    det[0, :, :2] = np.nan  # the chair and its duplicate: NaN boxes, scores and coefficients
    seg = OnnxYoloSegmenter(constant_model(tmp_path / "nan.onnx", [det, protos], metadata={"names": NAMES_META}))
    frame = make_frame(shape=(240, 320))
    with caplog.at_level("WARNING", logger="sg_pipeline.segmentation.onnx_yolo"):
        assert [m.label for m in seg.segment(frame)] == ["table"]  # the finite detection still counts
        seg.segment(frame)
    warned = [r.getMessage() for r in caplog.records]
    assert len(warned) == 1 and "nan.onnx: frame 0: 2 of 4 detections have NaN or infinite" in warned[0]
    det[:] = np.nan
    all_nan = OnnxYoloSegmenter(constant_model(tmp_path / "all.onnx", [det, protos], metadata={"names": NAMES_META}))
    caplog.clear()
    with caplog.at_level("WARNING", logger="sg_pipeline.segmentation.onnx_yolo"):
        assert all_nan.segment(frame) == []
    assert "4 of 4 detections" in caplog.records[0].getMessage()


def test_onnx_yolo_dynamic_input_uses_640(tmp_path):
    path = constant_model(tmp_path / "dyn.onnx", list(yolo_outputs()), input_shape=("batch", 3, "height", "width"),
                          output_shapes=[("batch", "rows", "anchors"), ("batch", 2, 160, 160)],
                          metadata={"names": NAMES_META})
    seg = OnnxYoloSegmenter(path)
    assert seg.input_size == (640, 640)
    assert [m.label for m in seg.segment(make_frame(shape=(240, 320)))] == ["chair", "table"]
    with pytest.raises(ConfigError, match="2 class names but the model scores nc = 3"):
        OnnxYoloSegmenter(path, ["a", "b"]).segment(make_frame(shape=(240, 320)))


def test_onnx_yolo_layout_errors_name_the_file_and_the_layout(tmp_path):
    det, protos = yolo_outputs()
    cases = [
        (dict(outputs=[det, protos], input_shape=(1, 3, 640)),
         "bad.onnx: input 'images' is tensor(float) [1, 3, 640]; expected one image input (1, 3, H, W) float"),
        (dict(outputs=[det]),
         "bad.onnx: 1 outputs ('output0' [1, 9, 4]); expected 2 as in YOLOv8-seg: detections (1, 4 + nc + nm, N) "
         "and mask prototypes (1, nm, mh, mw)"),
        (dict(outputs=[det, det]),
         "bad.onnx: output 1 has shape [1, 9, 4]; expected mask prototypes (1, nm, mh, mw) as in YOLOv8-seg"),
        (dict(outputs=[protos, protos]),
         "bad.onnx: output 0 has shape [1, 2, 160, 160]; expected detections (1, 4 + nc + nm, N) as in YOLOv8-seg"),
        (dict(outputs=[det[:, :6], protos]),
         "bad.onnx: output 0 has 6 rows and output 1 nm = 2 prototypes, which leaves 0 class scores"),
        (dict(outputs=[det, protos]),
         "bad.onnx: no class names: the model has no 'names' metadata"),
        (dict(outputs=[det, protos], metadata={"names": "{0: 'a', 1: 'b'}"}),
         "bad.onnx: 2 class names but the model scores nc = 3 classes (output 0 rows = 4 + nc + nm)"),
        (dict(outputs=[det, protos], metadata={"names": "__import__('os')"}),
         "bad.onnx: metadata 'names' = \"__import__('os')\" is not a Python literal"),
    ]
    for kwargs, message in cases:
        path = constant_model(tmp_path / "bad.onnx", **kwargs)
        with pytest.raises(ConfigError) as e:
            OnnxYoloSegmenter(path)
        assert message in str(e.value), str(e.value)
    with pytest.raises(ConfigError, match="no such ONNX model file"):
        OnnxYoloSegmenter(tmp_path / "missing.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"not a model")
    with pytest.raises(ConfigError, match="junk.onnx: onnxruntime cannot load it"):
        OnnxYoloSegmenter(tmp_path / "junk.onnx")
    with pytest.raises(ConfigError, match=r"iou = 1.5: must be a number in \[0, 1\]"):
        OnnxYoloSegmenter(tmp_path / "bad.onnx", iou=1.5)


# --- registry -----------------------------------------------------------------------------------------------


def test_make_segmenter(tmp_path, yolo_path):
    dets = [[Detection(box_mask(2, 2, 10, 8), 5, 0.9, (2, 2, 10, 8))], []]
    root = write_dataset(tmp_path / "ds", detections=dets)
    assert make_segmenter("gt", root).name == "gt"
    assert isinstance(make_segmenter("detector", root), DetectionSegmenter)
    onnx_seg = make_segmenter(f"onnx:{yolo_path}", None, class_names=["a", "b", "c"])
    assert isinstance(onnx_seg, OnnxYoloSegmenter) and onnx_seg.class_names == ["a", "b", "c"]
    for spec, message in [("gtt", "unknown segmenter 'gtt'. Did you mean 'gt'? Known: gt, detector, onnx:PATH"),
                          ("detecter", "Did you mean 'detector'?"),
                          ("onnx", "Did you mean 'onnx:PATH'?"),
                          ("gt:x", "unknown segmenter 'gt:x'"),
                          ("onnx:", "segmenter 'onnx:' has no model path")]:
        with pytest.raises(ConfigError) as e:
            make_segmenter(spec, root)
        assert message in str(e.value)
    with pytest.raises(ConfigError, match=r"categories.json; class_names is only for onnx:PATH"):
        make_segmenter("gt", root, class_names=["a"])
    with pytest.raises(ConfigError, match=r"detections/classes.json; class_names is only for onnx:PATH"):
        make_segmenter("detector", root, class_names=["a"])
    with pytest.raises(ConfigError, match="no dataset folder"):
        make_segmenter("gt", tmp_path / "nowhere")


def test_the_registry_names_its_oracle():
    assert [e.spec for e in SEGMENTERS.values()] == ["gt", "detector", "onnx:PATH"]
    assert [name for name, e in SEGMENTERS.items() if e.oracle] == ["gt"]
    assert is_oracle("gt") and not is_oracle("detector") and not is_oracle("onnx:model.onnx")
    assert segmenter_entry("onnx:a:b.onnx") == (SEGMENTERS["onnx:"], "a:b.onnx")
