#!/usr/bin/python3
"""PyTorch CPU peer of `lightloc-bench sparse`: the same sparse convolution layers on the same
coordinates, as gather -> matmul -> scatter-add per kernel offset (the MinkowskiEngine CPU
algorithm), timed forward and forward+backward (autograd).

Input: the kernel-map file the benchmark writes (--export, default sparse_conv_layers.bin):
  "LLSPARSE", uint32 version (1), uint32 layers, then per layer:
  char name[24], uint32 n_in, n_out, cin, cout, volume, relu, float64 vulkan_fwd_ms,
  float64 vulkan_bwd_ms, int32 nbr[n_out * volume] (input row of output o at offset k, or -1).

Run it as the project's reference conditions require (see ../shared/reference/lavapipe-perf.md):
  env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE GLIBC_TUNABLES=glibc.malloc.hugetlb=1 \
      OMP_NUM_THREADS=2 OPENBLAS_NUM_THREADS=1 /usr/bin/python3 tools/sparse_conv_torch.py FILE
"""
import argparse
import os
import statistics
import struct
import sys
import time

import numpy as np


def read_layers(path):
    """Parses the benchmark's export; raises ValueError naming the file and the field."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"LLSPARSE":
        raise ValueError(f"{path}: not a lightloc-bench sparse export (magic)")
    version, count = struct.unpack_from("<II", data, 8)
    if version != 1:
        raise ValueError(f"{path}: version {version} is not supported (expected 1)")
    pos, layers = 16, []
    for index in range(count):
        if pos + 24 + 24 + 16 > len(data):
            raise ValueError(f"{path}: layer {index} header runs past the end of the file")
        name = data[pos:pos + 24].split(b"\0")[0].decode()
        n_in, n_out, cin, cout, volume, relu = struct.unpack_from("<6I", data, pos + 24)
        fwd_ms, bwd_ms = struct.unpack_from("<2d", data, pos + 48)
        pos += 64
        size = n_out * volume * 4
        if pos + size > len(data):
            raise ValueError(f"{path}: layer {name} kernel map runs past the end of the file")
        nbr = np.frombuffer(data, dtype="<i4", count=n_out * volume, offset=pos).reshape(n_out, volume)
        pos += size
        if nbr.max(initial=-1) >= n_in:
            raise ValueError(f"{path}: layer {name} kernel map refers to input row {nbr.max()} >= {n_in}")
        layers.append(dict(name=name, n_in=n_in, n_out=n_out, cin=cin, cout=cout, volume=volume, relu=bool(relu),
                           vk_fwd=fwd_ms, vk_bwd=bwd_ms, nbr=nbr))
    return layers


def median_ms(fn, min_seconds, min_reps=3):
    fn()  # warm-up
    samples, start = [], time.perf_counter()
    while len(samples) < min_reps or (time.perf_counter() - start < min_seconds and len(samples) < 50):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", nargs="?", default="sparse_conv_layers.bin")
    parser.add_argument("--seconds", type=float, default=0.5, help="timing budget per layer and direction")
    parser.add_argument("--no-backward", action="store_true", help="time the forward pass only")
    args = parser.parse_args()
    try:
        layers = read_layers(args.file)
    except (OSError, ValueError) as e:
        print(f"sparse_conv_torch.py: {e}", file=sys.stderr)
        return 2
    try:
        import torch
    except ImportError:
        print("sparse_conv_torch.py: PyTorch is not installed for this interpreter "
              "(Debian python3-torch: scripts/install-deps.sh --bench)", file=sys.stderr)
        return 2
    torch.manual_seed(0)
    a, b = torch.randn(2048, 512), torch.randn(512, 512)
    sgemm = 2.0 * 2048 * 512 * 512 / (median_ms(lambda: a @ b, 0.2) * 1e6)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, sgemm {sgemm:.1f} GFLOP/s, "
          f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '(unset)')}, "
          f"GLIBC_TUNABLES={os.environ.get('GLIBC_TUNABLES', '(unset)')}")
    if sgemm < 20.0:
        # Debian's torch calls whatever libblas.so.3 the alternatives point to.
        print("sparse_conv_torch.py: warning: sgemm is slow; libblas.so.3 is probably the reference BLAS "
              "(install libopenblas0-pthread), so these figures flatter the Vulkan side", file=sys.stderr)
    print(f"{'layer':<11} {'channels':>9} {'pairs':>9} {'fwd_ms':>9} {'GFLOP/s':>8} {'fwdbwd_ms':>10} "
          f"{'vk_fwd_ms':>9} {'vk/torch':>8} {'vk_bwd_ms':>9}")
    for layer in layers:
        nbr = torch.from_numpy(layer["nbr"].copy())
        # The rulebook per offset (precomputed, like the device's kernel map): (input rows, output rows).
        rules = []
        for k in range(layer["volume"]):
            out_rows = torch.nonzero(nbr[:, k] >= 0).flatten()
            if out_rows.numel():
                rules.append((k, nbr[out_rows, k].long(), out_rows))
        pairs = sum(r[1].numel() for r in rules)
        # A 1x1 stride-1 layer maps every row to itself: run it as the plain GEMM it is.
        identity = (layer["volume"] == 1 and layer["n_in"] == layer["n_out"] == pairs and len(rules) == 1
                    and bool(torch.equal(rules[0][1], rules[0][2])))
        x = torch.randn(layer["n_in"], layer["cin"])
        w = torch.randn(layer["volume"], layer["cin"], layer["cout"]) / (layer["volume"] * layer["cin"]) ** 0.5
        b = torch.randn(layer["cout"])

        def forward(x, w, b):
            if identity:
                y = torch.addmm(b, x, w[0])
            else:
                y = b.expand(layer["n_out"], layer["cout"]).clone()
                for k, inp, out in rules:
                    y.index_add_(0, out, x.index_select(0, inp) @ w[k])
            return torch.relu(y) if layer["relu"] else y

        with torch.no_grad():
            fwd = median_ms(lambda: forward(x, w, b), args.seconds)
        fwdbwd = float("nan")
        if not args.no_backward:
            xg, wg, bg = (t.clone().requires_grad_() for t in (x, w, b))

            def step():
                forward(xg, wg, bg).sum().backward()

            fwdbwd = median_ms(step, args.seconds)
        flops = 2.0 * pairs * layer["cin"] * layer["cout"]
        ratio = layer["vk_fwd"] / fwd if fwd > 0 else float("nan")
        print(f"{layer['name']:<11} {layer['cin']:>4}->{layer['cout']:<4} {pairs:>9} {fwd:>9.2f} "
              f"{flops / (fwd * 1e6):>8.1f} {fwdbwd:>10.2f} {layer['vk_fwd']:>9.2f} {ratio:>8.2f} "
              f"{layer['vk_bwd']:>9.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
