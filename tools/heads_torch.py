#!/usr/bin/env python3
"""PyTorch CPU peer of `lightloc-bench heads`: the LightLoc regression head (released Reg_Head
widths: C = 512 + k, H = 2C, three residual blocks, fc1..fc3), one training step exactly as the
C++ step does it (forward, L1 loss = mean over rows of |dx|+|dy|+|dz|, backward,
clip_grad_norm_(1.0) on the true gradients, AdamW wd 0.01 with OneCycleLR max 5e-3), and the
inference forward. Prints one JSON object with seconds per step and rows/s.

Run it as the bench does (Debian's python3-torch):
  env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE GLIBC_TUNABLES=glibc.malloc.hugetlb=1 \
      /usr/bin/python3 tools/heads_torch.py --rows 65536 --classes 25 --steps 2
"""
import argparse
import json
import statistics
import time

import torch
from torch import nn


class ResidualBlock(nn.Module):
    def __init__(self, c, h):
        super().__init__()
        self.l1, self.l2, self.l3 = nn.Linear(c, c), nn.Linear(c, h), nn.Linear(h, c)

    def forward(self, x):
        return x + torch.relu(self.l3(torch.relu(self.l2(torch.relu(self.l1(x))))))


def regression_head(c, h, blocks):
    layers = [ResidualBlock(c, h) for _ in range(1 + blocks)]
    layers += [nn.Linear(c, c), nn.ReLU(), nn.Linear(c, h), nn.ReLU(), nn.Linear(h, 3)]
    return nn.Sequential(*layers)


def median_seconds(fn, reps):
    fn()  # warm-up: allocator and thread-pool start-up
    samples = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=65536)
    parser.add_argument("--classes", type=int, default=25)
    parser.add_argument("--steps", type=int, default=2, help="timed training steps (after one warm-up)")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    c = 512 + args.classes
    h = 2 * c
    head = regression_head(c, h, 2)
    x = torch.rand(args.rows, c) * 2 - 1
    target = torch.randn(args.rows, 3)
    total_steps = args.steps + 2
    optimizer = torch.optim.AdamW(head.parameters(), lr=5e-3, weight_decay=0.01)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimizer, max_lr=5e-3, total_steps=total_steps,
                                                   cycle_momentum=False)

    def train_step():
        optimizer.zero_grad(set_to_none=False)
        loss = (head(x) - target).abs().sum(dim=1).mean()
        loss.backward()
        nn.utils.clip_grad_norm_(head.parameters(), max_norm=1.0)
        optimizer.step()
        schedule.step()

    def infer():
        with torch.no_grad():
            head(x)

    train = median_seconds(train_step, args.steps)
    inference = median_seconds(infer, args.steps)
    print(json.dumps({
        "torch": torch.__version__, "threads": torch.get_num_threads(), "rows": args.rows,
        "train_seconds": train, "train_rows_per_second": args.rows / train,
        "infer_seconds": inference, "infer_rows_per_second": args.rows / inference,
    }))


if __name__ == "__main__":
    main()
