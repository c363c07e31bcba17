#!/usr/bin/env python3
"""Imports the LightLoc authors' released PyTorch checkpoints (Backbone.pth, <n>_cls.pth,
<n>_reg.pth, or one state dict merged with the prefixes encoder./cls_heads./reg_heads. as test.py
merges them) into one LightLoc-VK model file, the one LightLocModel::load reads
(docs/checkpoint.md, "Importing released PyTorch checkpoints").

Every width is inferred from the tensor shapes, fp16 heads are widened to fp32 (exactly),
BatchNorm's num_batches_tracked is dropped, and BatchNorm is kept or (--fold-bn) folded into the
Linear before it. Bad input exits with status 2 and a message naming the file and the key.

  /usr/bin/python3 tools/convert_checkpoint.py --backbone log/Backbone.pth \
      --cls log/Oxford/49_cls.pth --reg log/Oxford/24_reg.pth \
      --mean QEOxford_pose_stats.txt --centres QEOxford_cls_pose_stats.txt --out oxford.llt

Needs Debian's python3-torch and python3-numpy only.
"""
import argparse
import math
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import tensor_file  # noqa: E402  (next to this script)

# The encoder's layers in forward order (reference 1.2): name, 3x3x3 kernel (else 1x1), and the
# conv_planes index of the input (-1: the input channels) and of the output width.
ENCODER_LAYERS = [
    ("conv1", True, -1, 0), ("conv2", True, 0, 1), ("conv3", True, 1, 2), ("conv4", True, 2, 3),
    ("res1_conv1", True, 3, 4), ("res1_conv2", False, 4, 5), ("res1_conv3", True, 5, 6),
    ("res2_conv1", True, 6, 7), ("res2_conv2", False, 7, 8), ("res2_conv3", True, 8, 8),
    ("res2_skip", False, 3, 8),
]
KERNEL_VOLUME = 27
BN_EPS = 1e-5  # torch.nn.BatchNorm1d's default, and ops::BatchNorm1d's
# An identity BatchNorm after folding: in fp32, (1 - 1e-5) + 1e-5 rounds to exactly 1.0, so the
# inference scale gamma / sqrt(var + eps) is exactly 1 and the layer passes values through bit-exact.
IDENTITY_RUNNING_VAR = np.float32(1.0 - BN_EPS)
assert np.float32(IDENTITY_RUNNING_VAR + np.float32(BN_EPS)) == np.float32(1.0)
CLASSIFIER_DROPOUT = 0.5  # Cls_Head's Dropout(0.5); inactive at inference
MERGED_PREFIXES = ("encoder.", "cls_heads.", "reg_heads.")


class ConversionError(Exception):
    """Bad input; the message names the file and the key or field."""


def shape_text(shape):
    return "[" + ", ".join(str(d) for d in shape) + "]"


class StateDict:
    """The tensors of one released state dict (or of one prefix of a merged one), read by key
    with shape checks; remembers the keys used so that leftovers can be refused like PyTorch's
    strict load_state_dict."""

    def __init__(self, source, tensors, prefix=""):
        self.source = source
        self.prefix = prefix
        self.tensors = tensors
        self.used = set()
        self.dtypes = set()

    def name(self, key):
        return self.prefix + key

    def has(self, key):
        return key in self.tensors

    def keys_matching(self, pattern):
        return [k for k in self.tensors if re.fullmatch(pattern, k)]

    def take(self, key, shape):
        """The tensor `key` as fp32 numpy; `shape` lists the expected dims, None where any size is
        accepted (inferred). Refuses a missing key, another shape and non-finite values."""
        if key not in self.tensors:
            raise ConversionError(f"{self.source}: missing key '{self.name(key)}'")
        tensor = self.tensors[key]
        got = tuple(tensor.shape)
        if len(got) != len(shape) or any(w is not None and w != g for w, g in zip(shape, got)):
            wanted = ["*" if w is None else w for w in shape]
            raise ConversionError(f"{self.source}: key '{self.name(key)}' has shape {shape_text(got)}, "
                                  f"expected {shape_text(wanted)}")
        if not tensor.is_floating_point():
            raise ConversionError(f"{self.source}: key '{self.name(key)}' holds {tensor.dtype}, not floats")
        self.used.add(key)
        self.dtypes.add(str(tensor.dtype).replace("torch.", ""))
        # fp16 -> fp32 is exact: every half value is a float value.
        values = tensor.detach().float().numpy()
        if not np.all(np.isfinite(values)):
            raise ConversionError(f"{self.source}: key '{self.name(key)}' holds NaN or infinite values")
        return np.ascontiguousarray(values, dtype=np.float32)

    def refuse_unused(self):
        """Raises for a key nobody took, except BatchNorm's num_batches_tracked (a training counter)."""
        for key in self.tensors:
            if key not in self.used and not key.endswith(".num_batches_tracked"):
                raise ConversionError(f"{self.source}: unexpected key '{self.name(key)}' "
                                      "(not part of the released LightLoc network)")


def load_state_dict(path):
    """Reads a torch.save'd state dict on the CPU (weights only: no code from the file runs)."""
    import torch

    if not os.path.isfile(path):
        raise ConversionError(f"{path}: no such file")
    try:
        loaded = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for a foreign file
        raise ConversionError(f"{path}: not a PyTorch checkpoint ({type(e).__name__}: {str(e).splitlines()[0]})")
    if not isinstance(loaded, dict):
        raise ConversionError(f"{path}: not a state dict (the file holds a {type(loaded).__name__})")
    for key, value in loaded.items():
        if not isinstance(key, str) or not isinstance(value, torch.Tensor):
            raise ConversionError(f"{path}: key '{key}' does not map to a tensor; not a state dict")
    return loaded


def split_merged(path):
    """The three parts of a merged state dict (keys prefixed encoder./cls_heads./reg_heads.)."""
    merged = load_state_dict(path)
    parts = {prefix: {} for prefix in MERGED_PREFIXES}
    for key, value in merged.items():
        prefix = next((p for p in MERGED_PREFIXES if key.startswith(p)), None)
        if prefix is None:
            raise ConversionError(f"{path}: unexpected key '{key}' (a merged checkpoint has only the prefixes "
                                  f"{', '.join(MERGED_PREFIXES)})")
        parts[prefix][key[len(prefix):]] = value
    return [StateDict(path, parts[p], p) for p in MERGED_PREFIXES]


def convert_encoder(sd):
    """Encoder widths and our tensors: kernels [27, Cin, Cout] become (27 Cin) x Cout, 1x1
    kernels stay [Cin, Cout], biases stay [1, Cout]."""
    first = sd.take("conv1.net.0.kernel", (KERNEL_VOLUME, None, None))
    planes = [None] * 9
    in_channels = first.shape[1]
    # Output widths first (layers conv1..res2_conv2 each introduce one), then every shape checked.
    for name, _, _, out_index in ENCODER_LAYERS[:9]:
        bias = sd.take(f"{name}.net.0.bias", (1, None))
        planes[out_index] = bias.shape[1]
    if planes[6] != planes[3]:
        raise ConversionError(f"{sd.source}: key '{sd.name('res1_conv3.net.0.bias')}' has width {planes[6]}, but "
                              f"the res1 skip addition needs conv4's width {planes[3]}")
    tensors = []
    for name, cube, in_index, out_index in ENCODER_LAYERS:
        cin = in_channels if in_index < 0 else planes[in_index]
        cout = planes[out_index]
        kernel = sd.take(f"{name}.net.0.kernel", (KERNEL_VOLUME, cin, cout) if cube else (cin, cout))
        bias = sd.take(f"{name}.net.0.bias", (1, cout))
        tensors.append((f"{name}.net.0.kernel", kernel.reshape(-1, cout)))
        tensors.append((f"{name}.net.0.bias", bias))
    sd.refuse_unused()
    return {"conv_planes": [int(p) for p in planes], "in_channels": int(in_channels)}, tensors


def fold_batchnorm(weight, bias, gamma, beta, mean, var):
    """Linear then eval BatchNorm as one Linear, computed in float64 and rounded once:
    W' = diag(s) W, b' = s (b - mean) + beta with s = gamma / sqrt(var + eps)."""
    s = gamma.astype(np.float64) / np.sqrt(var.astype(np.float64) + BN_EPS)
    folded_w = (s[:, None] * weight.astype(np.float64)).astype(np.float32)
    folded_b = (s * (bias.astype(np.float64) - mean) + beta).astype(np.float32)
    return folded_w, folded_b


def convert_classifier(sd, in_features, fold_bn):
    """Classifier widths and tensors (parameters, then the BatchNorm running statistics, the
    order ClassifierHead saves them in)."""
    params, buffers = [], []
    width = in_features
    widths = []
    for linear, norm in (("conv1_l1", "norm1_l1"), ("conv2_l1", "norm2_l1")):
        weight = sd.take(f"{linear}.weight", (None, width))
        out = weight.shape[0]
        bias = sd.take(f"{linear}.bias", (out,))
        gamma, beta, mean, var = (sd.take(f"{norm}.{p}", (out,)) for p in
                                  ("weight", "bias", "running_mean", "running_var"))
        if np.any(var < 0):
            raise ConversionError(f"{sd.source}: key '{sd.name(norm + '.running_var')}' holds a negative variance")
        if fold_bn:
            weight, bias = fold_batchnorm(weight, bias, gamma, beta, mean, var)
            gamma, beta = np.ones(out, np.float32), np.zeros(out, np.float32)
            mean, var = np.zeros(out, np.float32), np.full(out, IDENTITY_RUNNING_VAR, np.float32)
        params += [(f"{linear}.weight", weight), (f"{linear}.bias", bias), (f"{norm}.weight", gamma),
                   (f"{norm}.bias", beta)]
        buffers += [(f"{norm}.running_mean", mean), (f"{norm}.running_var", var)]
        widths.append(out)
        width = out
    weight = sd.take("conv3_l1.weight", (None, width))
    classes = weight.shape[0]
    params += [("conv3_l1.weight", weight), ("conv3_l1.bias", sd.take("conv3_l1.bias", (classes,)))]
    sd.refuse_unused()
    config = {"in_features": int(in_features), "hidden1": int(widths[0]), "hidden2": int(widths[1]),
              "classes": int(classes), "dropout": CLASSIFIER_DROPOUT}
    return config, params + buffers


def regressor_blocks(sd):
    """Number of residual blocks after res3, from the keys <b>c0.weight (b = 0, 1, ...)."""
    found = sorted(int(k[: -len("c0.weight")]) for k in sd.keys_matching(r"\d+c0\.weight"))
    if found != list(range(len(found))):
        raise ConversionError(f"{sd.source}: head blocks {found} are not numbered 0..n-1 "
                              f"(keys '{sd.name('<b>c0.weight')}')")
    return len(found)


def convert_regressor(sd, channels):
    """Regressor widths (C checked against classes + encoder width, H from res3_conv2) and tensors."""
    sd.take("res3_conv1.weight", (channels, channels))
    hidden = sd.take("res3_conv2.weight", (None, channels)).shape[0]
    blocks = regressor_blocks(sd)
    layers = []
    for prefix in ["res3_conv"] + [f"{b}c" for b in range(blocks)]:
        first = 1 if prefix == "res3_conv" else 0
        names = [f"{prefix}{first + i}" for i in range(3)]
        layers += list(zip(names, [(channels, channels), (hidden, channels), (channels, hidden)]))
    layers += [("fc1", (channels, channels)), ("fc2", (hidden, channels)), ("fc3", (3, hidden))]
    tensors = []
    for name, shape in layers:
        tensors.append((f"{name}.weight", sd.take(f"{name}.weight", shape)))
        tensors.append((f"{name}.bias", sd.take(f"{name}.bias", (shape[0],))))
    sd.refuse_unused()
    return {"channels": int(channels), "hidden": int(hidden), "head_blocks": int(blocks)}, tensors


def read_mean(values):
    """The training mean: three numbers, or a released <scene>_pose_stats.txt (3 numbers, one per
    line as np.savetxt writes them; SGLoc's files hold a mean row then a std row: the first row)."""
    if len(values) == 3:
        try:
            mean = np.array([float(v) for v in values])
        except ValueError:
            raise ConversionError(f"--mean: {' '.join(values)} are not three numbers")
        source = "--mean"
    elif len(values) == 1:
        source = values[0]
        table = load_table(source, "--mean")
        mean = table.reshape(-1) if table.size == 3 else table[0] if table.ndim == 2 and table.shape[1] == 3 else None
        if mean is None:
            raise ConversionError(f"{source}: a pose stats file holds 3 numbers (or rows of 3), not "
                                  f"{table.size} numbers in shape {shape_text(table.shape)}")
    else:
        raise ConversionError(f"--mean takes 3 numbers or one file, not {len(values)} values")
    if not np.all(np.isfinite(mean)):
        raise ConversionError(f"{source}: the training mean must be finite")
    return [float(v) for v in mean]


def load_table(path, option):
    if not os.path.isfile(path):
        raise ConversionError(f"{path}: no such file ({option})")
    try:
        return np.atleast_1d(np.loadtxt(path, dtype=np.float64))
    except ValueError as e:
        raise ConversionError(f"{path}: not a table of numbers ({e})")


def read_centres(path, classes):
    """K-means centres (<scene>_cls_pose_stats.txt, k rows of x y z); zeros with a warning when absent."""
    if path is None:
        print(f"convert_checkpoint: warning: no --centres file, the {classes} class centres are written as zeros",
              file=sys.stderr)
        return [[0.0, 0.0, 0.0] for _ in range(classes)]
    table = load_table(path, "--centres")
    if table.size != 3 * classes or (table.ndim == 2 and table.shape[1] != 3):
        raise ConversionError(f"{path}: expected {classes} centres of 3 numbers (k = {classes} from "
                              f"'conv3_l1.weight'), found shape {shape_text(table.shape)}")
    if not np.all(np.isfinite(table)):
        raise ConversionError(f"{path}: the centres must be finite")
    return table.reshape(classes, 3).tolist()


def convert(args):
    """Reads the checkpoints named by `args` and writes the model file; returns a one-line summary."""
    if args.checkpoint:
        encoder_sd, cls_sd, reg_sd = split_merged(args.checkpoint)
    else:
        encoder_sd, cls_sd, reg_sd = (StateDict(p, load_state_dict(p)) for p in (args.backbone, args.cls, args.reg))
    if not (args.voxel_size > 0 and math.isfinite(args.voxel_size)):
        raise ConversionError(f"--voxel-size must be a positive number, not {args.voxel_size}")
    mean = read_mean(args.mean)
    encoder, encoder_tensors = convert_encoder(encoder_sd)
    encoder_out = encoder["conv_planes"][8]
    classifier, cls_tensors = convert_classifier(cls_sd, encoder_out, args.fold_bn)
    regressor, reg_tensors = convert_regressor(reg_sd, classifier["classes"] + encoder_out)
    centres = read_centres(args.centres, classifier["classes"])
    config = {"encoder": encoder, "classifier": classifier, "regressor": regressor,
              "voxels": {"voxel_size": float(np.float32(args.voxel_size)), "flip_z": bool(args.flip_z)},
              "pooling": "average", "class_guidance": True}  # the released regressor reads the class feature
    sources = {"checkpoint": args.checkpoint} if args.checkpoint else {
        "backbone": args.backbone, "cls": args.cls, "reg": args.reg}
    metadata = {"kind": "lightloc-model", "version": 1, "config": config, "mean": mean, "centres": centres,
                "imported": {"sources": sources, "fold_bn": bool(args.fold_bn),
                             "dtypes": sorted(encoder_sd.dtypes | cls_sd.dtypes | reg_sd.dtypes)}}
    tensors = ([("encoder." + n, t) for n, t in encoder_tensors] + [("cls_heads." + n, t) for n, t in cls_tensors] +
               [("reg_heads." + n, t) for n, t in reg_tensors])
    try:
        tensor_file.write(args.out, metadata, tensors)
    except OSError as e:
        raise ConversionError(f"{args.out}: cannot write ({e.strerror})")
    return (f"wrote {args.out}: encoder {encoder['in_channels']} -> {encoder['conv_planes']}, k = "
            f"{classifier['classes']}, regressor C = {regressor['channels']} H = {regressor['hidden']} "
            f"blocks = {regressor['head_blocks']}, BatchNorm {'folded' if args.fold_bn else 'kept'}, "
            f"flip_z {'on' if args.flip_z else 'off'}, {len(tensors)} tensors")


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="convert_checkpoint.py",
        description="Convert the LightLoc authors' released PyTorch checkpoints into a LightLoc-VK model file.")
    p.add_argument("--backbone", help="Backbone.pth (the scene-agnostic encoder, 22 tensors)")
    p.add_argument("--cls", help="<n>_cls.pth (the classification head)")
    p.add_argument("--reg", help="<n>_reg.pth (the regression head)")
    p.add_argument("--checkpoint", help="instead of the three files: one state dict with the prefixes "
                   "encoder., cls_heads., reg_heads. (as test.py merges them)")
    p.add_argument("--mean", nargs="+", required=True, metavar="X",
                   help="the training mean the heads were trained with: X Y Z, or a <scene>_pose_stats.txt")
    p.add_argument("--centres", help="<scene>_cls_pose_stats.txt: k rows of K-means centres (zeros if omitted)")
    p.add_argument("--out", required=True, help="the model file to write (atomically)")
    p.add_argument("--fold-bn", action="store_true",
                   help="fold the classifier's BatchNorm into the Linear before it (identity BatchNorm written)")
    p.add_argument("--voxel-size", type=float, default=0.25, help="metres (0.25 Oxford/QEOxford, 0.30 NCLT)")
    p.add_argument("--flip-z", action=argparse.BooleanOptionalAction, default=True,
                   help="negate z before voxelizing (default on: the released Oxford/NCLT models were trained "
                   "on z-flipped points); --no-flip-z for z-up data")
    args = p.parse_args(argv)
    split = [args.backbone, args.cls, args.reg]
    if args.checkpoint and any(split):
        p.error("give either --checkpoint or --backbone/--cls/--reg, not both")
    if not args.checkpoint and not all(split):
        p.error("give --backbone, --cls and --reg (or one merged --checkpoint)")
    return args


def main(argv=None):
    """Command-line entry point: 0 on success, 2 on bad input (message on stderr)."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        print(convert(args))
    except ConversionError as e:
        print(f"convert_checkpoint: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
