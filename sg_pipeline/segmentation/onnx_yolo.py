"""An ONNX instance-segmentation model in the YOLOv8-seg output layout, run through onnxruntime.

The layout (what ``yolo export model=yolov8n-seg.pt format=onnx`` writes)::

    input     images  (1, 3, H, W) float RGB in [0, 1], letterboxed (aspect kept, padded with 114)
    output 0  detections  (1, 4 + nc + nm, N): per candidate box cx, cy, w, h in input pixels,
              nc class scores, nm mask coefficients
    output 1  prototypes  (1, nm, mh, mw): a candidate's mask is sigmoid(coefficients @ prototypes)

Class names come from the caller or from the model's ``names`` metadata (the Ultralytics
convention: ``"{0: 'person', 1: 'bicycle', ...}"``).
"""

from __future__ import annotations

import ast
import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort
from PIL import Image
from scipy.special import expit

from sensors.frame import Frame
from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.segmentation.base import Mask

#: Input size (H, W) used when the model's input height or width is dynamic (YOLOv8's export size).
log = logging.getLogger(__name__)

DEFAULT_INPUT_SIZE = (640, 640)
#: Letterbox padding grey, as Ultralytics pads.
PAD_VALUE = 114
#: Pixels whose mask probability is above this belong to the instance.
MASK_THRESHOLD = 0.5
#: onnxruntime input types accepted as "float", with the numpy dtype to feed.
FLOAT_INPUTS = {"tensor(float)": np.float32, "tensor(float16)": np.float16}

DETECTIONS_LAYOUT = "detections (1, 4 + nc + nm, N)"
PROTOTYPES_LAYOUT = "mask prototypes (1, nm, mh, mw)"
IMAGE_LAYOUT = "one image input (1, 3, H, W) float"


def shape_text(shape: Sequence[int | str | None]) -> str:
    """'[1, 3, height, ?]': an onnxruntime shape, dynamic dimensions by their symbol (or '?')."""
    return "[" + ", ".join("?" if d is None else str(d) for d in shape) + "]"


def load_session(path: str | os.PathLike, providers: Sequence[str]) -> ort.InferenceSession:
    """An onnxruntime session of the model file `path`; `ConfigError` naming it if it cannot be loaded."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such ONNX model file")
    try:
        return ort.InferenceSession(str(path), providers=list(providers))
    except Exception as e:  # onnxruntime raises its own exception types for bad files and providers
        raise ConfigError(f"{path}: onnxruntime cannot load it ({type(e).__name__}: {e})") from None


def image_input(session: ort.InferenceSession, path: str | os.PathLike,
                default_size: tuple[int, int]) -> tuple[str, tuple[int, int], type]:
    """(name, (H, W), numpy dtype) of the model's single (1, 3, H, W) float image input.

    A dynamic H or W takes its value from `default_size` (H, W). `ConfigError` naming `path`, what
    was found and the expected layout otherwise.
    """
    inputs = session.get_inputs()
    if len(inputs) != 1:
        found = ", ".join(f"{i.name!r} {shape_text(i.shape)}" for i in inputs)
        raise ConfigError(f"{path}: {len(inputs)} inputs ({found}); expected {IMAGE_LAYOUT}")
    inp = inputs[0]
    shape = inp.shape
    # A dynamic batch (a symbol or None) is fine: we always feed one image.
    ok = (len(shape) == 4 and not (isinstance(shape[0], int) and shape[0] != 1) and shape[1] == 3
          and inp.type in FLOAT_INPUTS)
    if not ok:
        raise ConfigError(f"{path}: input {inp.name!r} is {inp.type} {shape_text(shape)}; expected {IMAGE_LAYOUT}")
    size = tuple(d if isinstance(d, int) and d > 0 else default for d, default in zip(shape[2:], default_size))
    return inp.name, size, FLOAT_INPUTS[inp.type]


@dataclass(frozen=True)
class Letterbox:
    """Where a frame lies in the model input: input pixel = frame pixel * scale + offset.

    Attributes
    ----------
    scale_x, scale_y : float
        Input pixels per frame pixel (equal up to rounding of the resized size).
    left, top : int
        Padding before the resized frame, input pixels.
    """

    scale_x: float
    scale_y: float
    left: int
    top: int


def letterbox(rgb: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, Letterbox]:
    """Resize `rgb` into `size` keeping its aspect, centred and padded with `PAD_VALUE` (as Ultralytics does).

    Parameters
    ----------
    rgb : (h, w, 3) uint8
    size : (H, W)
        The model input size.

    Returns
    -------
    ((H, W, 3) uint8, Letterbox)
    """
    h, w = rgb.shape[:2]
    H, W = size
    r = min(H / h, W / w)
    new_w, new_h = round(w * r), round(h * r)
    # The -0.1 puts an odd padding pixel at the bottom/right, matching Ultralytics' LetterBox.
    left, top = round((W - new_w) / 2 - 0.1), round((H - new_h) / 2 - 0.1)
    out = np.full((H, W, 3), PAD_VALUE, np.uint8)
    resized = rgb if (new_w, new_h) == (w, h) else np.asarray(Image.fromarray(rgb).resize((new_w, new_h),
                                                                                          Image.BILINEAR))
    out[top:top + new_h, left:left + new_w] = resized
    return out, Letterbox(new_w / w, new_h / h, left, top)


def nms(boxes: np.ndarray, iou: float) -> np.ndarray:
    """Indices of the boxes greedy non-maximum suppression keeps.

    Parameters
    ----------
    boxes : (N, 4) float
        (x0, y0, x1, y1), sorted by score, highest first.
    iou : float
        A box overlapping a kept one by more than this intersection-over-union is dropped.

    Returns
    -------
    (K,) int64
        Kept indices, in score order.
    """
    areas = np.clip(boxes[:, 2] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 1], 0, None)
    alive = np.ones(len(boxes), bool)
    keep = []
    for i in range(len(boxes)):
        if not alive[i]:
            continue
        keep.append(i)
        rest = np.flatnonzero(alive[i + 1:]) + i + 1
        iw = np.clip(np.minimum(boxes[i, 2], boxes[rest, 2]) - np.maximum(boxes[i, 0], boxes[rest, 0]), 0, None)
        ih = np.clip(np.minimum(boxes[i, 3], boxes[rest, 3]) - np.maximum(boxes[i, 1], boxes[rest, 1]), 0, None)
        inter = iw * ih
        union = areas[i] + areas[rest] - inter
        alive[rest[inter > iou * np.maximum(union, 1e-12)]] = False
    return np.array(keep, np.int64)


def _resample_matrix(n_out: int, n_src: int, step: float, start: float) -> np.ndarray:
    """(n_out, n_src) float32 bilinear weights: output pixel i samples source coordinate (i + 0.5) * step + start.

    Coordinates are continuous (pixel j covers [j, j + 1)); samples beyond the edge take the edge value.
    """
    s = np.clip((np.arange(n_out) + 0.5) * step + start - 0.5, 0, n_src - 1)
    i0 = np.floor(s).astype(np.int64)
    i1 = np.minimum(i0 + 1, n_src - 1)
    f = (s - i0).astype(np.float32)
    m = np.zeros((n_out, n_src), np.float32)
    rows = np.arange(n_out)
    np.add.at(m, (rows, i0), 1 - f)
    np.add.at(m, (rows, i1), f)
    return m


def parse_names(raw: str, path: str | os.PathLike) -> list[str]:
    """Class names of an Ultralytics ``names`` metadata string: a dict ``{0: 'person', ...}`` or a list."""
    try:
        value = ast.literal_eval(raw)
    except (ValueError, SyntaxError, MemoryError, RecursionError):
        raise ConfigError(f"{path}: metadata 'names' = {raw[:80]!r} is not a Python literal; expected "
                          f"a dict like \"{{0: 'person', 1: 'bicycle'}}\" or a list of names") from None
    if isinstance(value, dict) and sorted(value) == list(range(len(value))):
        return [str(value[i]) for i in range(len(value))]
    if isinstance(value, (list, tuple)):
        return [str(v) for v in value]
    raise ConfigError(f"{path}: metadata 'names' = {raw[:80]!r}; expected a dict with keys 0..n-1 like "
                      f"\"{{0: 'person', 1: 'bicycle'}}\" or a list of names")


class OnnxYoloSegmenter:
    """A YOLOv8-seg-layout ONNX model as a `Segmenter`.

    Parameters
    ----------
    path : path
        The .onnx file.
    class_names : sequence of str, optional
        Name of each class score row; default: the model's ``names`` metadata.
    conf : float
        Minimum class score of a kept box.
    iou : float
        Class-agnostic NMS threshold: a box overlapping a stronger one by more is dropped, whatever
        its class, since two labels on one object would make two scene-graph objects of it.
    max_det : int
        At most this many masks per frame (the strongest).
    providers : sequence of str
        onnxruntime execution providers, in order of preference.

    Raises
    ------
    ConfigError
        The file cannot be loaded, its inputs or outputs are not the YOLOv8-seg layout, there are
        no class names, or their count differs from the model's class count.
    """

    def __init__(self, path: str | os.PathLike, class_names: Sequence[str] | None = None, *, conf: float = 0.25,
                 iou: float = 0.5, max_det: int = 100,
                 providers: Sequence[str] = ("CPUExecutionProvider",)) -> None:
        for what, v in (("conf", conf), ("iou", iou)):
            if not (isinstance(v, (int, float)) and 0 <= v <= 1):
                raise ConfigError(f"{what} = {v!r}: must be a number in [0, 1]")
        if not (isinstance(max_det, int) and max_det >= 1):
            raise ConfigError(f"max_det = {max_det!r}: must be an integer >= 1")
        self.path = Path(path)
        self.name = f"onnx:{self.path.name}"
        self.conf, self.iou, self.max_det = float(conf), float(iou), max_det
        self._warned_nonfinite = False
        self.session = load_session(self.path, providers)
        self.input_name, self.input_size, self.input_dtype = image_input(self.session, self.path, DEFAULT_INPUT_SIZE)
        outputs = self.session.get_outputs()
        if len(outputs) != 2:
            found = ", ".join(f"{o.name!r} {shape_text(o.shape)}" for o in outputs)
            raise ConfigError(f"{self.path}: {len(outputs)} outputs ({found}); expected 2 as in YOLOv8-seg: "
                              f"{DETECTIONS_LAYOUT} and {PROTOTYPES_LAYOUT}")
        nc = self._layout(outputs[0].shape, outputs[1].shape)
        if class_names is not None:
            self.class_names = [str(n) for n in class_names]
        else:
            raw = self.session.get_modelmeta().custom_metadata_map.get("names")
            if raw is None:
                raise ConfigError(f"{self.path}: no class names: the model has no 'names' metadata (Ultralytics "
                                  f"exports write \"{{0: 'person', 1: 'bicycle', ...}}\"); pass class_names")
            self.class_names = parse_names(raw, self.path)
        if nc is not None:
            self._check_class_count(nc)

    def _layout(self, det_shape: Sequence, proto_shape: Sequence) -> int | None:
        """nc of output shapes (static, possibly dynamic, or actual), None while it is dynamic; checks the layout."""
        def fixed(d: object) -> bool:
            return isinstance(d, int)

        if len(det_shape) != 3 or (fixed(det_shape[0]) and det_shape[0] != 1):
            raise ConfigError(f"{self.path}: output 0 has shape {shape_text(det_shape)}; expected "
                              f"{DETECTIONS_LAYOUT} as in YOLOv8-seg")
        if len(proto_shape) != 4 or (fixed(proto_shape[0]) and proto_shape[0] != 1):
            raise ConfigError(f"{self.path}: output 1 has shape {shape_text(proto_shape)}; expected "
                              f"{PROTOTYPES_LAYOUT} as in YOLOv8-seg")
        rows, nm = det_shape[1], proto_shape[1]
        if not (fixed(rows) and fixed(nm)):
            return None
        if rows - 4 - nm < 1:
            raise ConfigError(f"{self.path}: output 0 has {rows} rows and output 1 nm = {nm} prototypes, which "
                              f"leaves {rows - 4 - nm} class scores; expected {DETECTIONS_LAYOUT} with nc >= 1")
        return rows - 4 - nm

    def _check_class_count(self, nc: int) -> None:
        if len(self.class_names) != nc:
            raise ConfigError(f"{self.path}: {len(self.class_names)} class names but the model scores nc = {nc} "
                              f"classes (output 0 rows = 4 + nc + nm); give exactly {nc} names")

    def segment(self, frame: Frame) -> list[Mask]:
        """Instance masks of `frame.rgb`.

        Parameters
        ----------
        frame : Frame
            Only `rgb` ((H, W, 3) uint8) is used.

        Returns
        -------
        list of Mask
            (H, W) bool masks at the frame's size, strongest first: each the pixels of its box
            (un-letterboxed) whose mask probability exceeds `MASK_THRESHOLD`; label the top class,
            score its class score. Boxes whose mask is empty are dropped.
        """
        rgb = np.asarray(frame.rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise PipelineError(f"frame {frame.index}: rgb is {rgb.dtype} {rgb.shape}; expected (H, W, 3) uint8")
        image, lb = letterbox(rgb, self.input_size)
        x = (image.transpose(2, 0, 1)[None] / 255.0).astype(self.input_dtype)
        det, protos = self.session.run(None, {self.input_name: x})
        nc = self._layout(det.shape, protos.shape)
        self._check_class_count(nc)
        pred = det[0].T.astype(np.float32)  # (N, 4 + nc + nm)
        scores_all = pred[:, 4:4 + nc]
        finite = np.isfinite(pred[:, :4 + nc]).all(axis=1)
        if not finite.all() and not self._warned_nonfinite:
            # NaN scores compare false with the threshold, so a broken model would give no objects
            # and look like an empty scene; say it once per model.
            self._warned_nonfinite = True
            log.warning("%s: frame %d: %d of %d detections have NaN or infinite boxes or scores (a broken or "
                        "wrongly exported model?); they are dropped", self.path, frame.index,
                        int((~finite).sum()), len(pred))
        scores_all = np.where(finite[:, None], scores_all, -np.inf)
        cls = scores_all.argmax(axis=1)
        scores = scores_all[np.arange(len(pred)), cls]
        cand = np.flatnonzero(scores > self.conf)
        cand = cand[np.argsort(-scores[cand], kind="stable")]
        cx, cy, bw, bh = pred[cand, :4].T
        boxes = np.stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], axis=1)
        kept = nms(boxes, self.iou)[:self.max_det]
        if len(kept) == 0:
            return []
        return self._masks(rgb.shape[:2], lb, boxes[kept], pred[cand[kept], 4 + nc:], protos[0].astype(np.float32),
                           [self.class_names[c] for c in cls[cand[kept]]], scores[cand[kept]])

    def _masks(self, frame_hw: tuple[int, int], lb: Letterbox, boxes: np.ndarray, coeffs: np.ndarray,
               protos: np.ndarray, labels: list[str], scores: np.ndarray) -> list[Mask]:
        """Masks at frame size of the kept boxes ((K, 4) input pixels) and their (K, nm) coefficients."""
        h, w = frame_hw
        nm, mh, mw = protos.shape
        H, W = self.input_size
        probs = expit(coeffs @ protos.reshape(nm, -1)).reshape(-1, mh, mw)
        # Frame pixel -> input pixel (letterbox) -> prototype pixel, one separable bilinear map per axis,
        # so masks are sampled once, straight at frame resolution, without the padding.
        ry = _resample_matrix(h, mh, lb.scale_y * mh / H, lb.top * mh / H)
        rx = _resample_matrix(w, mw, lb.scale_x * mw / W, lb.left * mw / W)
        # Frame pixel centres in input pixels, to crop each mask to its box.
        xs = (np.arange(w) + 0.5) * lb.scale_x + lb.left
        ys = (np.arange(h) + 0.5) * lb.scale_y + lb.top
        out = []
        for prob, (x0, y0, x1, y1), label, score in zip(probs, boxes, labels, scores):
            mask = (ry @ prob @ rx.T) > MASK_THRESHOLD
            mask &= ((ys >= y0) & (ys < y1))[:, None] & ((xs >= x0) & (xs < x1))[None, :]
            if mask.any():
                out.append(Mask(mask, label, float(score)))
        return out
