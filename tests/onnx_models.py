"""Small ONNX models the tests build themselves (no weights are downloaded): shared by the
segmentation, no-ground-truth and registry tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper


def constant_model(path: Path, outputs: list[np.ndarray], *, input_shape=(1, 3, 640, 640), output_shapes=None,
                   metadata: dict[str, str] | None = None) -> Path:
    """A model whose outputs are constants; a zero-weighted ReduceMean keeps the image input in the graph."""
    nodes = [helper.make_node("ReduceMean", ["images"], ["mean"], keepdims=0),
             helper.make_node("Mul", ["mean", "zero"], ["nothing"])]
    outs = []
    for k, value in enumerate(outputs):
        nodes += [helper.make_node("Constant", [], [f"c{k}"], value=numpy_helper.from_array(value.astype(np.float32))),
                  helper.make_node("Add", [f"c{k}", "nothing"], [f"output{k}"])]
        shape = output_shapes[k] if output_shapes else value.shape
        outs.append(helper.make_tensor_value_info(f"output{k}", TensorProto.FLOAT, list(shape)))
    graph = helper.make_graph(nodes, "constant", [helper.make_tensor_value_info("images", TensorProto.FLOAT,
                                                                                list(input_shape))],
                              outs, [numpy_helper.from_array(np.array(0, np.float32), "zero")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8)
    if metadata:
        helper.set_model_props(model, metadata)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path
