"""ERFNet training and inference throughput on this machine's CPU.

    python benchmarks/detector_throughput.py [--threads 2]

Times training steps (forward + backward + SGD/Adam step, batch 8) and inference (batch 8, no
grad) at the default CPU configuration (width 0.5, 384 x 128) and at the paper's (width 1.0,
768 x 256), on random inputs (throughput does not depend on the pixels).
"""

from __future__ import annotations

import argparse
import time

import torch
from torch.nn import functional as F

from hdlane.detector import build_detector


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=6)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    print(f"torch {torch.__version__}, {args.threads} threads, batch 8\n")
    print("| configuration | parameters | train images/s | inference images/s |")
    print("|---|---|---|---|")
    for name, width, h, w in (("CPU default", 0.5, 128, 384), ("paper", 1.0, 256, 768)):
        model = build_detector("erfnet", input_height=h, input_width=w, width=width)
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        x = torch.randn(8, 3, h, w)
        y = torch.randint(0, 5, (8, h, w))
        e = torch.rand(8, 4)
        model.train()
        for i in range(args.steps + 1):
            if i == 1:
                start = time.perf_counter()
            seg, exist = model(x)
            loss = F.cross_entropy(seg, y) + 0.1 * F.binary_cross_entropy(exist, e)
            opt.zero_grad()
            loss.backward()
            opt.step()
        train = 8 * args.steps / (time.perf_counter() - start)
        model.eval()
        with torch.no_grad():
            model(x)
            start = time.perf_counter()
            for _ in range(args.steps):
                model(x)
        infer = 8 * args.steps / (time.perf_counter() - start)
        n = sum(p.numel() for p in model.parameters())
        print(f"| {name}: width {width}, {w} x {h} | {n / 1e6:.2f}M | {train:.1f} | {infer:.1f} |")


if __name__ == "__main__":
    main()
