#!/usr/bin/env python3
"""Fine-tunes ResNet-18 end to end as in the paper (section 4) and exports a full DragonPath
predictor (model contract a): input `image` float32 [N,3,224,224] (ImageNet-normalised RGB) ->
output `compat` [N,|A|] in [0,1], with the action names in the ONNX metadata
`dragonpath.actions`.

Images: one sub-folder per action under --images (`swim/`, or `drink+sit/` for several), the
same layout `dragonpath train-head` reads. Steps, following the paper:
  1. features F = f_theta(I) from the ImageNet ResNet-18 (fc removed);
  2. eq. 1: per-action mean feature mu_a; the new fc layer's weights M = [mu_1 .. mu_|A|]
     (scaled unit prototypes; bias halfway between positive and negative scores);
  3. eq. 2: Z_a(I) = sigmoid(M^T F), the whole network fine-tuned with binary cross-entropy.

  pip install torch torchvision onnx pillow
  python3 tools/train_predictor.py --images DIR --out predictor.onnx [--epochs 10]
  dragonpath bake --preset campus --model predictor.onnx --out c.dpscene

Not run in CI (it needs PyTorch and downloads torchvision's weights).
"""
import argparse
import os

import torch
import torchvision
from PIL import Image

DEFAULT_ACTIONS = ["drink", "eat", "sit", "sleep", "swim"]

ap = argparse.ArgumentParser()
ap.add_argument("--images", required=True)
ap.add_argument("--out", required=True)
ap.add_argument("--epochs", type=int, default=10)
ap.add_argument("--lr", type=float, default=1e-4)
ap.add_argument("--batch", type=int, default=32)
args = ap.parse_args()

groups = []
for sub in sorted(os.listdir(args.images)):
    d = os.path.join(args.images, sub)
    if os.path.isdir(d):
        files = [os.path.join(d, f) for f in sorted(os.listdir(d))
                 if f.lower().endswith((".png", ".jpg", ".jpeg"))]
        groups.append((sub.lower().split("+"), files))
present = {a for labels, _ in groups for a in labels}
actions = [a for a in DEFAULT_ACTIONS if a in present] + sorted(present - set(DEFAULT_ACTIONS))
items = [(f, [1.0 if a in labels else 0.0 for a in actions]) for labels, fs in groups for f in fs]
if not items:
    raise SystemExit(f"{args.images}: no images in sub-folders named by action")

tf = torchvision.transforms
norm = tf.Normalize([0.485, 0.456, 0.406], [0.229, 0.224, 0.225])
train_tf = tf.Compose([tf.RandomResizedCrop(224, scale=(0.6, 1.0)), tf.RandomHorizontalFlip(),
                       tf.ToTensor(), norm])
plain_tf = tf.Compose([tf.Resize((224, 224)), tf.ToTensor(), norm])


class Folder(torch.utils.data.Dataset):
    def __init__(self, t):
        self.t = t

    def __len__(self):
        return len(items)

    def __getitem__(self, i):
        f, y = items[i]
        return self.t(Image.open(f).convert("RGB")), torch.tensor(y)


net = torchvision.models.resnet18(weights=torchvision.models.ResNet18_Weights.IMAGENET1K_V1)
net.fc = torch.nn.Identity()
net.eval()
# Eq. 1: prototypes from the pre-trained features.
with torch.no_grad():
    feats, ys = [], []
    for x, y in torch.utils.data.DataLoader(Folder(plain_tf), batch_size=args.batch):
        feats.append(torch.nn.functional.normalize(net(x), dim=1))
        ys.append(y)
    F, Y = torch.cat(feats), torch.cat(ys)
fc = torch.nn.Linear(512, len(actions))
with torch.no_grad():
    for k in range(len(actions)):
        pos = Y[:, k] > 0.5
        mu = torch.nn.functional.normalize(F[pos].mean(0), dim=0)
        s = F @ mu
        neg = s[~pos].mean() if (~pos).any() else s[pos].mean() - 0.2
        fc.weight[k] = 10.0 * mu
        fc.bias[k] = -10.0 * 0.5 * (s[pos].mean() + neg)


class Predictor(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.backbone, self.fc = net, fc

    def forward(self, x):  # eq. 2
        return torch.sigmoid(self.fc(torch.nn.functional.normalize(self.backbone(x), dim=1)))


model = Predictor()
opt = torch.optim.Adam(model.parameters(), lr=args.lr)
bce = torch.nn.BCELoss()
for epoch in range(args.epochs):
    model.train()
    total = 0.0
    for x, y in torch.utils.data.DataLoader(Folder(train_tf), batch_size=args.batch, shuffle=True):
        opt.zero_grad()
        loss = bce(model(x), y)
        loss.backward()
        opt.step()
        total += loss.item() * len(x)
    print(f"epoch {epoch + 1}: BCE {total / len(items):.4f}")
model.eval()
torch.onnx.export(model, torch.zeros(1, 3, 224, 224), args.out, input_names=["image"],
                  output_names=["compat"], dynamic_axes={"image": {0: "N"}, "compat": {0: "N"}},
                  opset_version=13)
import onnx  # noqa: E402

m = onnx.load(args.out)
m.ir_version = min(m.ir_version, 9)
onnx.helper.set_model_props(m, {"dragonpath.actions": ",".join(actions)})
onnx.save(m, args.out)
print("wrote", args.out, "actions", actions)
