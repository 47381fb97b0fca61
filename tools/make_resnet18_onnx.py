#!/usr/bin/env python3
"""Writes a ResNet-18 with random (He-initialised) weights as ONNX, for benchmarks: the same
graph and cost as the paper's backbone, without needing PyTorch. Needs `pip install onnx numpy`.

  python3 tools/make_resnet18_onnx.py --out target/resnet18-random.onnx            # contract (a)
  python3 tools/make_resnet18_onnx.py --backbone --out target/resnet18-backbone.onnx  # contract (b)

Contract (a) ends in Gemm(512x5) + Sigmoid with metadata dragonpath.actions; (b) ends at the
512-d average-pooled features. The predictions are meaningless: use
tools/train_predictor.py for a trained model. ~45 MB, so not committed.
"""
import argparse

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ap = argparse.ArgumentParser()
ap.add_argument("--out", required=True)
ap.add_argument("--backbone", action="store_true")
ap.add_argument("--side", type=int, default=224)
args = ap.parse_args()

rng = np.random.default_rng(0)
nodes, inits = [], []
count = [0]


def name(p):
    count[0] += 1
    return f"{p}{count[0]}"


def conv(x, cin, cout, k, stride, relu=True):
    w = (rng.standard_normal((cout, cin, k, k)) * np.sqrt(2.0 / (cin * k * k))).astype(np.float32)
    b = np.zeros(cout, np.float32)
    wn, bn, y = name("w"), name("b"), name("conv")
    inits.extend([numpy_helper.from_array(w, wn), numpy_helper.from_array(b, bn)])
    # BatchNorm folded into the convolution, as an exported inference graph has it.
    nodes.append(helper.make_node("Conv", [x, wn, bn], [y], kernel_shape=[k, k],
                                  strides=[stride, stride], pads=[k // 2] * 4))
    if relu:
        r = name("relu")
        nodes.append(helper.make_node("Relu", [y], [r]))
        return r
    return y


def block(x, cin, cout, stride):
    y = conv(x, cin, cout, 3, stride)
    y = conv(y, cout, cout, 3, 1, relu=False)
    sc = x if (stride == 1 and cin == cout) else conv(x, cin, cout, 1, stride, relu=False)
    s, r = name("add"), name("relu")
    nodes.append(helper.make_node("Add", [y, sc], [s]))
    nodes.append(helper.make_node("Relu", [s], [r]))
    return r


x = conv("image", 3, 64, 7, 2)
p = name("pool")
nodes.append(helper.make_node("MaxPool", [x], [p], kernel_shape=[3, 3], strides=[2, 2], pads=[1] * 4))
x, c = p, 64
for cout, stride in [(64, 1), (128, 2), (256, 2), (512, 2)]:
    x = block(x, c, cout, stride)
    x = block(x, cout, cout, 1)
    c = cout
g = name("gap")
nodes.append(helper.make_node("GlobalAveragePool", [x], [g]))
f = "features" if args.backbone else name("flat")
nodes.append(helper.make_node("Flatten", [g], [f], axis=1))
if args.backbone:
    out, d = "features", 512
else:
    w = (rng.standard_normal((512, 5)) * 0.05).astype(np.float32)
    inits += [numpy_helper.from_array(w, "fc_w"), numpy_helper.from_array(np.zeros(5, np.float32), "fc_b")]
    nodes.append(helper.make_node("Gemm", [f, "fc_w", "fc_b"], ["logits"]))
    nodes.append(helper.make_node("Sigmoid", ["logits"], ["compat"]))
    out, d = "compat", 5
graph = helper.make_graph(
    nodes, "resnet18",
    [helper.make_tensor_value_info("image", TensorProto.FLOAT, ["N", 3, args.side, args.side])],
    [helper.make_tensor_value_info(out, TensorProto.FLOAT, ["N", d])], inits)
m = helper.make_model(graph, ir_version=9, opset_imports=[helper.make_opsetid("", 13)])
if not args.backbone:
    helper.set_model_props(m, {"dragonpath.actions": "drink,eat,sit,sleep,swim"})
onnx.checker.check_model(m)
onnx.save(m, args.out)
print("wrote", args.out)
