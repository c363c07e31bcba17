#!/usr/bin/env python3
"""Set-up step of the converter round trip (converter_test.cpp runs it): fabricates small
released-shape checkpoints, converts them with tools/convert_checkpoint.py with BatchNorm kept
and folded, and writes reference.llt: the heads' random inputs, PyTorch's outputs on them, and
the released encoder tensors, for the C++ side to compare against what LightLocModel::load reads.

  /usr/bin/python3 tests/tools/converter/make_fixture.py --out DIR
"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import released_checkpoints as rc  # noqa: E402
import convert_checkpoint  # noqa: E402  (rc put tools/ on the path)
import tensor_file  # noqa: E402

CLASSES = 5
HIDDEN1, HIDDEN2 = 11, 6  # the released 512, 256 at small width; hidden1 != in_features on purpose
FRAMES, ROWS = 7, 33
MEAN = [5735479.2240870, 620014.4027078, -108.0131765]  # UTM-sized, like QEOxford's


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="directory for the checkpoints, models and reference")
    out = p.parse_args().out
    os.makedirs(out, exist_ok=True)
    g = torch.Generator().manual_seed(20250607)
    planes = rc.SMALL_PLANES
    backbone = rc.backbone_state_dict(planes, g)
    cls_saved, cls_head = rc.classifier(planes[8], HIDDEN1, HIDDEN2, CLASSES, g)
    channels = CLASSES + planes[8]
    reg_saved, reg_head = rc.regressor(channels, 2 * channels, 2, g)
    paths = {name: os.path.join(out, name) for name in
             ("Backbone.pth", "49_cls.pth", "24_reg.pth", "scene_pose_stats.txt", "scene_cls_pose_stats.txt")}
    torch.save(backbone, paths["Backbone.pth"])
    torch.save(cls_saved, paths["49_cls.pth"])
    torch.save(reg_saved, paths["24_reg.pth"])
    rc.write_pose_stats(paths["scene_pose_stats.txt"], MEAN)
    centres = (torch.rand((CLASSES, 3), generator=g, dtype=torch.float64) * 200 - 100).numpy()
    rc.write_centres(paths["scene_cls_pose_stats.txt"], centres)

    models = {"kept": "model_bn.llt", "folded": "model_folded.llt"}
    for variant, model in models.items():
        argv = ["--backbone", paths["Backbone.pth"], "--cls", paths["49_cls.pth"], "--reg", paths["24_reg.pth"],
                "--mean", paths["scene_pose_stats.txt"], "--centres", paths["scene_cls_pose_stats.txt"],
                "--out", os.path.join(out, model)] + (["--fold-bn"] if variant == "folded" else [])
        if convert_checkpoint.main(argv) != 0:
            return 1

    # Global features are averages of ReLU outputs plus a skip (any sign), descriptors likewise.
    cls_input = torch.rand((FRAMES, planes[8]), generator=g, dtype=torch.float64) * 4 - 2
    reg_input = torch.rand((ROWS, channels), generator=g, dtype=torch.float64) * 4 - 2
    with torch.no_grad():
        logits = cls_head(cls_input)
        xyz = reg_head(reg_input)
    f32 = lambda t: t.detach().numpy().astype(np.float32)  # noqa: E731
    tensors = [("cls.input", f32(cls_input)), ("cls.logits", f32(logits)), ("reg.input", f32(reg_input)),
               ("reg.xyz", f32(xyz))]
    tensors += [("released." + k, v.numpy().astype(np.float32)) for k, v in backbone.items()]
    # The centres as the converter parses them (np.loadtxt of the file), so C++ can compare exactly.
    parsed_centres = np.loadtxt(paths["scene_cls_pose_stats.txt"]).tolist()
    metadata = {"kind": "converter-reference", "models": models, "mean": np.loadtxt(paths["scene_pose_stats.txt"])
                .tolist(), "centres": parsed_centres, "conv_planes": planes, "classes": CLASSES,
                "hidden1": HIDDEN1, "hidden2": HIDDEN2, "channels": channels, "hidden": 2 * channels,
                "head_blocks": 2}
    tensor_file.write(os.path.join(out, "reference.llt"), metadata, tensors)
    print(f"wrote {out}/reference.llt")
    return 0


if __name__ == "__main__":
    sys.exit(main())
