"""Fabricated stand-ins for the LightLoc authors' released checkpoints, with exactly the released
key names and shapes (reference lightloc-released-code.md sections 1.2, 2.2, 2.4, 7) at any widths,
and the released heads' inference semantics in PyTorch, written here from the reference's
description: Cls_Head = Linear -> BatchNorm1d -> ReLU -> Dropout twice, then Linear to k;
Reg_Head = residual blocks x + relu(L3(relu(L2(relu(L1(x)))))) (res3, then 0c*, 1c*, ...) and
fc1 -> ReLU -> fc2 -> ReLU -> fc3. Heads are saved fp16 (every entry, num_batches_tracked
included) as the authors' training script does.
"""
import os
import sys

import numpy as np
import torch
from torch import nn

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
sys.path.insert(0, os.path.join(REPO, "tools"))
CONVERTER = os.path.join(REPO, "tools", "convert_checkpoint.py")

RELEASED_PLANES = [32, 64, 128, 256, 256, 256, 256, 512, 512]
SMALL_PLANES = [4, 5, 6, 7, 5, 6, 7, 8, 9]
# (name, 3x3x3 kernel, conv_planes index of Cin (-1: input channels), index of Cout), reference 1.2.
ENCODER_LAYERS = [
    ("conv1", True, -1, 0), ("conv2", True, 0, 1), ("conv3", True, 1, 2), ("conv4", True, 2, 3),
    ("res1_conv1", True, 3, 4), ("res1_conv2", False, 4, 5), ("res1_conv3", True, 5, 6),
    ("res2_conv1", True, 6, 7), ("res2_conv2", False, 7, 8), ("res2_conv3", True, 8, 8),
    ("res2_skip", False, 3, 8),
]


def backbone_state_dict(planes, generator, dtype=torch.float32, in_channels=3):
    """The 22 tensors of Backbone.pth: <layer>.net.0.kernel [27, Cin, Cout] (1x1: [Cin, Cout]) and
    <layer>.net.0.bias [1, Cout]."""
    sd = {}
    for name, cube, cin_index, cout_index in ENCODER_LAYERS:
        cin = in_channels if cin_index < 0 else planes[cin_index]
        cout = planes[cout_index]
        shape = (27, cin, cout) if cube else (cin, cout)
        sd[f"{name}.net.0.kernel"] = (torch.rand(shape, generator=generator) * 2 - 1).to(dtype)
        sd[f"{name}.net.0.bias"] = (torch.rand((1, cout), generator=generator) * 2 - 1).to(dtype)
    return sd


class ClsHead(nn.Module):
    """The released classification head (released attribute names, so state_dict keys match)."""

    def __init__(self, in_features, hidden1, hidden2, classes):
        super().__init__()
        self.conv1_l1, self.norm1_l1 = nn.Linear(in_features, hidden1), nn.BatchNorm1d(hidden1)
        self.dp1_l1 = nn.Dropout(0.5)
        self.conv2_l1, self.norm2_l1 = nn.Linear(hidden1, hidden2), nn.BatchNorm1d(hidden2)
        self.dp2_l1 = nn.Dropout(0.5)
        self.conv3_l1 = nn.Linear(hidden2, classes)

    def forward(self, x):
        x = self.dp1_l1(torch.relu(self.norm1_l1(self.conv1_l1(x))))
        x = self.dp2_l1(torch.relu(self.norm2_l1(self.conv2_l1(x))))
        return self.conv3_l1(x)


class RegHead(nn.Module):
    """The released regression head: C -> 3 per voxel, H hidden, `blocks` residual blocks after res3."""

    def __init__(self, channels, hidden, blocks):
        super().__init__()
        self.blocks = [("res3_conv1", "res3_conv2", "res3_conv3")] + [
            (f"{b}c0", f"{b}c1", f"{b}c2") for b in range(blocks)]
        for l1, l2, l3 in self.blocks:
            self.add_module(l1, nn.Linear(channels, channels))
            self.add_module(l2, nn.Linear(channels, hidden))
            self.add_module(l3, nn.Linear(hidden, channels))
        self.fc1, self.fc2, self.fc3 = nn.Linear(channels, channels), nn.Linear(channels, hidden), nn.Linear(hidden, 3)

    def forward(self, x):
        res = x
        for l1, l2, l3 in self.blocks:
            y = torch.relu(getattr(self, l1)(res))
            y = torch.relu(getattr(self, l2)(y))
            res = res + torch.relu(getattr(self, l3)(y))
        return self.fc3(torch.relu(self.fc2(torch.relu(self.fc1(res)))))


def randomize_batchnorm(bn, generator):
    """Non-trivial running statistics and affine parameters (the fresh ones would hide errors)."""
    n = bn.num_features
    with torch.no_grad():
        bn.weight.copy_(torch.rand(n, generator=generator) + 0.5)
        bn.bias.copy_(torch.randn(n, generator=generator) * 0.3)
        bn.running_mean.copy_(torch.randn(n, generator=generator) * 0.5)
        bn.running_var.copy_(torch.rand(n, generator=generator) * 1.5 + 0.25)
        bn.num_batches_tracked.fill_(1234)


def as_saved(module):
    """The state dict as the authors save heads: every entry .half()."""
    return {k: v.detach().half() for k, v in module.state_dict().items()}


def widened(module, saved):
    """`module` in float64 eval mode holding the fp16 weights it was saved with (what the converter
    writes, widened exactly), so the reference sees the very values the C++ side loads."""
    module.load_state_dict({k: v.float() for k, v in saved.items()})
    return module.double().eval()


def classifier(in_features, hidden1, hidden2, classes, generator):
    """A released-shape classifier with randomized BatchNorm: (saved fp16 state dict, eval module)."""
    # nn.Linear initialises from the global generator: seed it from ours so runs repeat.
    torch.manual_seed(int(torch.randint(0, 2**31, (1,), generator=generator)))
    head = ClsHead(in_features, hidden1, hidden2, classes)
    randomize_batchnorm(head.norm1_l1, generator)
    randomize_batchnorm(head.norm2_l1, generator)
    saved = as_saved(head)
    return saved, widened(head, saved)


def regressor(channels, hidden, blocks, generator):
    """A released-shape regressor: (saved fp16 state dict, eval module)."""
    torch.manual_seed(int(torch.randint(0, 2**31, (1,), generator=generator)))  # as in classifier()
    head = RegHead(channels, hidden, blocks)
    saved = as_saved(head)
    return saved, widened(head, saved)


def write_pose_stats(path, mean):
    """A <scene>_pose_stats.txt as the released code writes it (np.savetxt, '%8.7f', one per line)."""
    np.savetxt(path, np.asarray(mean, dtype=np.float64), fmt="%8.7f")


def write_centres(path, centres):
    """A <scene>_cls_pose_stats.txt: k rows of x y z."""
    np.savetxt(path, np.asarray(centres, dtype=np.float64), fmt="%8.7f")
