"""Descriptors: the built-in histogram descriptor and ONNX image encoders built here with onnx.helper."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper
from PIL import Image
from scipy import ndimage

from sg_pipeline.descriptors.base import Descriptor
from sg_pipeline.descriptors.builtin import CELLS, HSV_BINS, ORIENTATIONS, SIZE, BuiltinDescriptor
from sg_pipeline.descriptors.onnx_encoder import OnnxImageEncoder
from sg_pipeline.errors import ConfigError, PipelineError

MEAN = np.array([0.48145466, 0.4578275, 0.40821073], np.float32)
STD = np.array([0.26862954, 0.26130258, 0.27577711], np.float32)


def object_crop(kind: str, h: int, w: int, *, gain: float = 1.0, shift: int = 0, seed: int = 0) -> np.ndarray:
    """A synthetic object seen at size (h, w): its pattern scales with the crop, as a real object's would."""
    yy, xx = np.mgrid[0:h, 0:w]
    if kind == "red_rows":
        on = ((yy + shift) * 8 // h) % 2 == 0
        a, b = (200, 30, 30), (110, 15, 15)
    elif kind == "red_columns":
        on = ((xx + shift) * 8 // w) % 2 == 0
        a, b = (200, 30, 30), (110, 15, 15)
    else:  # a blue and white checkerboard
        on = (((yy + shift) * 6 // h) + ((xx + shift) * 6 // w)) % 2 == 0
        a, b = (30, 60, 200), (230, 230, 240)
    rgb = np.where(on[..., None], np.array(a, float), np.array(b, float)) * gain
    rgb += np.random.default_rng(seed).normal(0, 6, rgb.shape)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def test_builtin_descriptor_is_a_unit_vector_of_fixed_dim():
    d = BuiltinDescriptor()
    assert isinstance(d, Descriptor) and d.name == "builtin@1" and d.dim == 256
    for crop in (object_crop("checker", 40, 30), np.zeros((1, 1, 3), np.uint8), np.full((5, 90, 3), 255, np.uint8)):
        v = d.describe(crop)
        assert v.shape == (256,) and v.dtype == np.float32
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-6)
    assert np.array_equal(d.describe(object_crop("checker", 40, 30)), d.describe(object_crop("checker", 40, 30)))
    with pytest.raises(PipelineError, match=r"crop is float64 \(4, 4, 3\); expected a non-empty \(h, w, 3\) uint8"):
        d.describe(np.zeros((4, 4, 3)))


def test_builtin_descriptor_matches_views_of_one_object_over_other_objects():
    d = BuiltinDescriptor()
    kinds = ("red_rows", "red_columns", "checker")
    # Two views: another size and aspect, lighting, sensor noise and a shifted pattern.
    view1 = {k: d.describe(object_crop(k, 60, 50, seed=1)) for k in kinds}
    view2 = {k: d.describe(object_crop(k, 90, 70, gain=0.85, shift=3, seed=2)) for k in kinds}
    for k in kinds:
        same = float(view1[k] @ view2[k])
        for other in kinds:
            if other != k:
                # Red rows vs red columns differ only in texture: the gradient half must tell them apart.
                assert same > float(view1[k] @ view2[other]) + 0.05, (k, other)
                assert same > float(view1[k] @ view1[other]) + 0.05, (k, other)


def test_builtin_histograms_are_the_bits_of_their_plain_formulas():
    # The lookups and the one bincount must add up exactly what the per-pixel arithmetic and the
    # np.add.at calls they replaced did: descriptors feed association, and graphs must not change.
    rng = np.random.default_rng(4)
    every = np.stack(np.meshgrid(*[np.arange(256, dtype=np.uint8)] * 3, indexing="ij"), -1).reshape(4096, 4096, 3)
    idx = [np.minimum(every[..., c].astype(np.int64) * n // 256, n - 1) for c, n in enumerate(HSV_BINS)]
    want = np.bincount(np.ravel_multi_index(idx, HSV_BINS).ravel(), minlength=int(np.prod(HSV_BINS)))
    assert np.array_equal(BuiltinDescriptor._colour(every), want.astype(np.float64))
    for image in [rng.integers(0, 256, (SIZE, SIZE, 3)).astype(np.uint8) for _ in range(20)] + [every[:SIZE, :SIZE]]:
        grey = image.astype(np.float32).mean(axis=2)
        gx, gy = ndimage.sobel(grey, axis=1), ndimage.sobel(grey, axis=0)
        magnitude = np.hypot(gx, gy)
        pos = (np.arctan2(gy, gx) % np.pi) / np.pi * ORIENTATIONS - 0.5
        lo = np.floor(pos).astype(np.int64)
        cell = np.arange(SIZE) * CELLS // SIZE
        cell_index = (cell[:, None] * CELLS + cell[None, :]) * ORIENTATIONS
        hist = np.zeros(CELLS * CELLS * ORIENTATIONS)
        np.add.at(hist, (cell_index + lo % ORIENTATIONS).ravel(), (magnitude * (1 - (pos - lo))).ravel())
        np.add.at(hist, (cell_index + (lo + 1) % ORIENTATIONS).ravel(), (magnitude * (pos - lo)).ravel())
        assert BuiltinDescriptor._gradients(image).tobytes() == hist.tobytes()


def encoder_model(path: Path, *, input_shape=(1, 3, 16, 16), conv: bool = False, scalar: bool = False,
                  two_outputs: bool = False) -> tuple[Path, np.ndarray, np.ndarray]:
    """An encoder: mean colour @ W + b ((1, 8)), or a 1x1 Conv giving (1, 8, H, W) feature maps.

    Returns the path and the weights (channels, 8), bias (8,).
    """
    rng = np.random.default_rng(0)
    channels = input_shape[1]  # 3, or another count for a model that is no RGB encoder
    W, b = rng.normal(size=(channels, 8)).astype(np.float32), rng.normal(size=8).astype(np.float32)
    inits = [numpy_helper.from_array(W, "W"), numpy_helper.from_array(b, "b"),
             numpy_helper.from_array(W.T.reshape(8, channels, 1, 1).copy(), "K")]
    if conv:
        nodes = [helper.make_node("Conv", ["pixels", "K", "b"], ["embedding"])]
        out_shape = [1, 8, *input_shape[2:]]
    elif scalar:
        nodes = [helper.make_node("ReduceMean", ["pixels"], ["embedding"], keepdims=0)]
        out_shape = []
    else:
        nodes = [helper.make_node("ReduceMean", ["pixels"], ["mean"], axes=[2, 3], keepdims=0),
                 helper.make_node("MatMul", ["mean", "W"], ["mw"]),
                 helper.make_node("Add", ["mw", "b"], ["embedding"])]
        out_shape = [1, 8]
    outputs = [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, out_shape)]
    if two_outputs:
        nodes.append(helper.make_node("Identity", ["embedding"], ["copy"]))
        outputs.append(helper.make_tensor_value_info("copy", TensorProto.FLOAT, out_shape))
    graph = helper.make_graph(nodes, "encoder", [helper.make_tensor_value_info("pixels", TensorProto.FLOAT,
                                                                               list(input_shape))], outputs, inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path, W, b


def test_onnx_encoder_resizes_normalises_and_returns_unit_vectors(tmp_path):
    path, W, b = encoder_model(tmp_path / "enc.onnx")
    enc = OnnxImageEncoder(path)
    assert isinstance(enc, Descriptor) and enc.dim == 8 and enc.input_size == (16, 16)
    assert enc.name.startswith("onnx:enc.onnx@") and len(enc.name) == len("onnx:enc.onnx@") + 8
    crop = object_crop("checker", 40, 30)
    v = enc.describe(crop)
    assert v.shape == (8,) and v.dtype == np.float32 and np.linalg.norm(v) == pytest.approx(1.0, abs=1e-6)
    assert np.array_equal(v, enc.describe(crop))
    resized = np.asarray(Image.fromarray(crop).resize((16, 16), Image.BICUBIC)) / 255.0
    expected = ((resized - MEAN) / STD).reshape(-1, 3).mean(axis=0) @ W + b
    np.testing.assert_allclose(v, expected / np.linalg.norm(expected), atol=1e-5)
    assert float(v @ enc.describe(object_crop("red_rows", 40, 30))) < 0.99


def test_onnx_encoder_pools_feature_maps_and_takes_a_size_for_dynamic_inputs(tmp_path):
    path, _, _ = encoder_model(tmp_path / "conv.onnx", input_shape=(1, 3, "h", "w"), conv=True)
    enc = OnnxImageEncoder(path, size=32)
    assert enc.dim == 8 and enc.input_size == (32, 32)
    assert np.linalg.norm(enc.describe(object_crop("checker", 20, 20))) == pytest.approx(1.0, abs=1e-6)
    assert OnnxImageEncoder(path).input_size == (224, 224)


def test_onnx_encoder_layout_errors(tmp_path):
    cases = [
        (dict(input_shape=(1, 1, 16, 16)),
         "bad.onnx: input 'pixels' is tensor(float) [1, 1, 16, 16]; expected one image input (1, 3, H, W) float"),
        (dict(scalar=True), "bad.onnx: 1 output(s) ('embedding' []); expected one output (1, D) or (1, D, ...)"),
        (dict(two_outputs=True), "bad.onnx: 2 output(s) ('embedding' [1, 8], 'copy' [1, 8]); expected one output"),
    ]
    for kwargs, message in cases:
        path, _, _ = encoder_model(tmp_path / "bad.onnx", **kwargs)
        with pytest.raises(ConfigError) as e:
            OnnxImageEncoder(path)
        assert message in str(e.value), str(e.value)
    path, _, _ = encoder_model(tmp_path / "fixed.onnx")
    with pytest.raises(ConfigError, match=r"size = 224 but the model's input is fixed at 16x16"):
        OnnxImageEncoder(path, size=224)
