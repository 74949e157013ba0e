"""`OnnxImageEncoder`: any ONNX image encoder (a CLIP vision tower a user exported) as a `Descriptor`.

The layout::

    input     (1, 3, H, W) float: RGB, (pixel / 255 - mean) / std
    output    (1, D) embedding, or (1, D, ...) feature maps that are mean-pooled over the trailing axes
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from sg_pipeline.descriptors.builtin import check_crop
from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.segmentation.onnx_yolo import image_input, load_session, shape_text

#: CLIP's input size (H, W), used when the model's input height or width is dynamic and no size is given.
CLIP_SIZE = (224, 224)
OUTPUT_LAYOUT = "one output (1, D) or (1, D, ...) to pool"


class OnnxImageEncoder:
    """An ONNX image encoder; `describe` resizes, normalises, runs and L2-normalises.

    Parameters
    ----------
    path : path
        The .onnx file.
    mean, std : sequence of 3 float
        Per-channel normalisation of [0, 1] RGB (defaults: CLIP's).
    size : int or (int, int), optional
        Input size (H, W) (an int: square). Default: the model's fixed input size, else `CLIP_SIZE`.
        Must match a fixed input size.
    providers : sequence of str
        onnxruntime execution providers, in order of preference.

    Attributes
    ----------
    name : str
        "onnx:FILE@HASH", the first 8 hex digits of the file's SHA-256, so that cached descriptors
        of different models (or versions of one file) never mix.
    dim : int
        D, found by running the model once on a blank image.
    """

    def __init__(self, path: str | os.PathLike, *, mean: Sequence[float] = (0.48145466, 0.4578275, 0.40821073),
                 std: Sequence[float] = (0.26862954, 0.26130258, 0.27577711),
                 size: int | tuple[int, int] | None = None,
                 providers: Sequence[str] = ("CPUExecutionProvider",)) -> None:
        self.path = Path(path)
        self.mean = np.asarray(mean, np.float32).reshape(3, 1, 1)
        self.std = np.asarray(std, np.float32).reshape(3, 1, 1)
        if self.mean.size != 3 or self.std.size != 3 or not (self.std > 0).all():
            raise ConfigError(f"mean = {tuple(mean)!r}, std = {tuple(std)!r}: need 3 numbers each, std > 0")
        self.session = load_session(self.path, providers)
        wanted = (size, size) if isinstance(size, int) else size
        self.input_name, model_size, self.input_dtype = image_input(self.session, self.path, wanted or CLIP_SIZE)
        if wanted is not None and tuple(wanted) != model_size:
            raise ConfigError(f"{self.path}: size = {size!r} but the model's input is fixed at "
                              f"{model_size[0]}x{model_size[1]} (H x W); leave size out")
        self.input_size = model_size
        outputs = self.session.get_outputs()
        if len(outputs) != 1 or len(outputs[0].shape) < 2:
            found = ", ".join(f"{o.name!r} {shape_text(o.shape)}" for o in outputs)
            raise ConfigError(f"{self.path}: {len(outputs)} output(s) ({found}); expected {OUTPUT_LAYOUT}")
        self.name = f"onnx:{self.path.name}@{hashlib.sha256(self.path.read_bytes()).hexdigest()[:8]}"
        self.dim = len(self._embed(np.zeros((*self.input_size, 3), np.uint8)))

    def _embed(self, image: np.ndarray) -> np.ndarray:
        """(D,) float64 raw embedding of an input-size (H, W, 3) uint8 image."""
        x = (image.transpose(2, 0, 1).astype(np.float32) / 255.0 - self.mean) / self.std
        (y,) = self.session.run(None, {self.input_name: x[None].astype(self.input_dtype)})
        if y.ndim < 2 or y.shape[0] != 1:
            raise ConfigError(f"{self.path}: the output has shape {list(y.shape)}; expected {OUTPUT_LAYOUT}")
        return y[0].reshape(y.shape[1], -1).mean(axis=1).astype(np.float64)

    def describe(self, crop: np.ndarray) -> np.ndarray:
        """(dim,) float32 unit vector of an (h, w, 3) uint8 RGB crop (resized bicubic to the input size)."""
        h, w = self.input_size
        image = np.asarray(Image.fromarray(check_crop(crop)).resize((w, h), Image.BICUBIC))
        v = self._embed(image)
        norm = np.linalg.norm(v)
        if not (np.isfinite(norm) and norm > 0):
            raise PipelineError(f"{self.path}: the embedding has norm {norm}; cannot make it a unit vector")
        return (v / norm).astype(np.float32)
