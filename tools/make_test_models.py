#!/usr/bin/env python3
"""Makes the tiny deterministic ONNX test models in tests/fixtures/ and their reference outputs
(computed here with numpy, independently of ONNX Runtime). Needs `pip install onnx numpy`.

- predictor.onnx (contract a): image float32 [N,3,8,8] -> Flatten -> Gemm(192x5) -> Sigmoid
  -> compat [N,5], one column per action (drink, eat, sit, sleep, swim).
- backbone.onnx (contract b): image [N,3,8,8] -> Flatten -> Gemm(192x16) -> Relu -> features [N,16].
- predictor_named.onnx: predictor.onnx with metadata dragonpath.actions=rest,graze,perch,nap,wade.
"""
import json
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures")
rng = np.random.default_rng(0)


def model(name, w, b, act, out_name, actions=None):
    d = w.shape[1]
    nodes = [
        helper.make_node("Flatten", ["image"], ["flat"], axis=1),
        helper.make_node("Gemm", ["flat", "W", "b"], ["lin"]),
        helper.make_node(act, ["lin"], [out_name]),
    ]
    graph = helper.make_graph(
        nodes,
        name,
        [helper.make_tensor_value_info("image", TensorProto.FLOAT, ["N", 3, 8, 8])],
        [helper.make_tensor_value_info(out_name, TensorProto.FLOAT, ["N", d])],
        [numpy_helper.from_array(w, "W"), numpy_helper.from_array(b, "b")],
    )
    m = helper.make_model(graph, ir_version=9, opset_imports=[helper.make_opsetid("", 13)])
    if actions:
        helper.set_model_props(m, {"dragonpath.actions": actions})
    onnx.checker.check_model(m)
    onnx.save(m, os.path.join(OUT, name + ".onnx"))


w_a = (rng.standard_normal((192, 5)) * 0.1).astype(np.float32)
b_a = (rng.standard_normal(5) * 0.1).astype(np.float32)
w_b = (rng.standard_normal((192, 16)) * 0.1).astype(np.float32)
b_b = (rng.standard_normal(16) * 0.1).astype(np.float32)
model("predictor", w_a, b_a, "Sigmoid", "compat")
model("backbone", w_b, b_b, "Relu", "features")
# The same predictor naming its five columns in the metadata the loader reads.
model("predictor_named", w_a, b_a, "Sigmoid", "compat", "rest,graze,perch,nap,wade")

x = rng.standard_normal((4, 3, 8, 8)).astype(np.float32)
flat = x.reshape(4, -1).astype(np.float64)
compat = 1.0 / (1.0 + np.exp(-(flat @ w_a + b_a)))
features = np.maximum(flat @ w_b + b_b, 0.0)
with open(os.path.join(OUT, "reference.json"), "w") as f:
    json.dump({"input_shape": [4, 3, 8, 8], "input": x.ravel().tolist(),
               "compat": compat.ravel().tolist(), "features": features.ravel().tolist()}, f)
print("wrote", OUT)
