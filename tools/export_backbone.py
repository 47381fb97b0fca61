#!/usr/bin/env python3
"""Exports torchvision's ImageNet ResNet-18 as a DragonPath backbone (model contract b):
input `image` float32 [N,3,224,224] (ImageNet-normalised RGB) -> output `features` [N,512].
Then fit the prototype head in Rust:

  pip install torch torchvision onnx
  python3 tools/export_backbone.py --out resnet18-backbone.onnx
  dragonpath train-head --backbone resnet18-backbone.onnx --images DIR --out head.json
  dragonpath bake --preset campus --model resnet18-backbone.onnx --head head.json --out c.dpscene

Not run in CI (it downloads torchvision's weights).
"""
import argparse

import torch
import torchvision

ap = argparse.ArgumentParser()
ap.add_argument("--out", required=True)
args = ap.parse_args()

net = torchvision.models.resnet18(weights=torchvision.models.ResNet18_Weights.IMAGENET1K_V1)
net.fc = torch.nn.Identity()  # the 512-d average-pooled features
net.eval()
torch.onnx.export(
    net, torch.zeros(1, 3, 224, 224), args.out, input_names=["image"], output_names=["features"],
    dynamic_axes={"image": {0: "N"}, "features": {0: "N"}}, opset_version=13)
import onnx  # noqa: E402  (after torch: the export writes the file)

m = onnx.load(args.out)
m.ir_version = min(m.ir_version, 9)  # ONNX Runtime 1.31 reads IR <= 13; 9 is safe everywhere
onnx.save(m, args.out)
print("wrote", args.out)
