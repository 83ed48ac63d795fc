"""Detector training and inference throughput on this machine (ERFNet and GANet-small): fp32 vs
bf16 autocast, NCHW vs NHWC.

    python benchmarks/detector_throughput.py [--threads 1] [--steps 12] [--batch 2] [--paper]
                                             [--detectors erfnet ganet_small]

Each row times training steps (forward under the precision's autocast, fp32 loss, backward, Adam
step — what ``hdlane.detector.train`` runs) and inference (no grad, softmax, as
``LanePredictor.probabilities``) at the default CPU configuration (width 0.5, 384 x 96 below the
horizon cut, training batch 2 as the default config or ``--batch``, inference batch 8), on random inputs
(throughput does not depend on the pixels). GANet-small's step includes building its keypoint
targets from the label maps and its four losses, as the trainer runs them; its inference ends at
the heatmap sigmoid. ``--paper`` adds the reference sizes: ERFNet width 1.0 at 768 x 192,
GANet-small width 1.0 (ResNet-18) at 800 x 320. bf16 rows are skipped where the CPU has no native
bf16 (``precision: auto`` then trains in fp32).
"""

from __future__ import annotations

import argparse
import time

import torch
from torch.nn import functional as F

from hdlane.detector import build_detector
from hdlane.core.registry import adam, autocast, resolve_precision


def _time(fn, steps: int) -> float:
    fn()  # warm-up: oneDNN picks its kernels on the first call
    fn()
    start = time.perf_counter()
    for _ in range(steps):
        fn()
    return (time.perf_counter() - start) / steps


def _labels(batch: int, h: int, w: int):
    """Slot label maps with four straight lanes converging to the top centre."""
    import cv2
    import numpy as np

    out = np.zeros((batch, h, w), np.uint8)
    for b in range(batch):
        for slot, x0 in enumerate((0.1, 0.35, 0.65, 0.9), start=1):
            cv2.line(out[b], (int(x0 * w), h - 1), (w // 2, h // 8), slot, max(2, w // 128))
    return out


def measure(name: str, width: float, h: int, w: int, precision: str, channels_last: bool, batch: int, steps: int):
    device = torch.device("cpu")
    torch.manual_seed(0)
    kwargs = {"neck_channels": 64, "lfa_points": 7} if name == "ganet_small" else {}
    model = build_detector(name, input_height=h, input_width=w, width=width, **kwargs)
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    opt = adam(model.parameters(), device, lr=1e-3)  # the trainer's (fused where the device has it)
    x = torch.randn(batch, 3, h, w)
    if channels_last:
        x = x.contiguous(memory_format=torch.channels_last)
    labels = _labels(batch, h, w)
    y = torch.from_numpy(labels.astype("int64"))
    e = torch.ones(batch, 4)
    weights = torch.tensor([0.4, 1, 1, 1, 1.0])

    def loss_of(outputs):
        if name == "ganet_small":
            from hdlane.detector.ganet import ganet_loss, keypoint_targets, stack_targets

            return ganet_loss(outputs, stack_targets([keypoint_targets(lab, 7, 2) for lab in labels]))[0]
        seg, exist = outputs
        return F.cross_entropy(seg.float(), y, weight=weights) + 0.1 * F.binary_cross_entropy(exist.float(), e)

    def train_step():
        with autocast(device, precision):
            outputs = model(x)
        loss = loss_of(outputs)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    model.train()
    train = batch / _time(train_step, steps)
    xi = torch.randn(8, 3, h, w)
    if channels_last:
        xi = xi.contiguous(memory_format=torch.channels_last)
    model.eval()

    def infer():
        with torch.no_grad(), autocast(device, precision):
            out = model(xi)
        if name == "ganet_small":
            torch.sigmoid(out["heatmap"].float())
        else:
            torch.softmax(out[0].float(), dim=1)

    inference = 8 / _time(infer, steps)
    return train, inference, sum(p.numel() for p in model.parameters())


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the default config trains with 1)")
    parser.add_argument("--steps", type=int, default=12)
    parser.add_argument("--batch", type=int, default=2, help="training batch (the default config: 2)")
    parser.add_argument("--paper", action="store_true", help="also the reference sizes (see the docstring)")
    parser.add_argument("--detectors", nargs="+", default=["erfnet", "ganet_small"],
                        choices=["erfnet", "ganet_small"])
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    native = resolve_precision("auto", torch.device("cpu")) == "bf16"
    print(f"torch {torch.__version__}, {args.threads} thread(s), native bf16: {native}; training batch {args.batch}, "
          "inference batch 8\n")
    print("| detector | configuration | precision | layout | train images/s | × fp32 NCHW | inference images/s | "
          "× fp32 NCHW |")
    print("|---|---|---|---|---|---|---|---|")
    sizes = {"erfnet": [("CPU default", 0.5, 96, 384)] + ([("paper", 1.0, 192, 768)] if args.paper else []),
             "ganet_small": [("CPU default", 0.5, 96, 384)] + ([("reference", 1.0, 320, 800)] if args.paper else [])}
    for detector in args.detectors:
        for name, width, h, w in sizes[detector]:
            base = None
            for precision in ("fp32", "bf16"):
                if precision == "bf16" and not native:
                    continue
                for channels_last in (False, True):
                    train, inference, n = measure(detector, width, h, w, precision, channels_last, args.batch,
                                                  args.steps)
                    base = base or (train, inference)
                    print(f"| {detector} | {name}: width {width}, {w} × {h}, {n / 1e6:.2f}M params | {precision} | "
                          f"{'NHWC' if channels_last else 'NCHW'} | {train:.1f} | {train / base[0]:.2f} | "
                          f"{inference:.1f} | {inference / base[1]:.2f} |", flush=True)


if __name__ == "__main__":
    main()
