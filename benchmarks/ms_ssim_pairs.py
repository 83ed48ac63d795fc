"""All-pairs MS-SSIM of one scene's candidates: hdlane's OpenCV path (CPU) and torch path (the
``--device``, CUDA when available) vs pytorch_msssim on that device.

    python benchmarks/ms_ssim_pairs.py [--n 100] [--height 256] [--width 768] [--threads 2]
                                       [--reference-pairs 0] [--device auto]

The peer is ``pytorch_msssim.ms_ssim`` in its fastest use here: one pair per call (calls that batch
image a against all later images are about 2x slower on CPU), over all N(N-1)/2 pairs, in the same
run, on ``--device``. Without CUDA the torch path runs on the CPU (slower than the OpenCV path there:
it is timed to show it, not to be used). ``--reference-pairs M`` times only the first M pairs and extrapolates (stated in the output);
0 = all pairs. Run it on a quiet machine: both sides use the same threads.
Images are smooth random fields with road-like structure so values are in a realistic range.
"""

from __future__ import annotations

import argparse
import time

import torch
from pytorch_msssim import ms_ssim

from hdlane import pairwise_ms_ssim
from hdlane.selection.ms_ssim import pairwise_ms_ssim_torch


def images(n: int, h: int, w: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(0)
    x = torch.rand(n, 3, h // 8, w // 8, generator=g)
    x = torch.nn.functional.interpolate(x, size=(h, w), mode="bilinear", align_corners=False)
    return (0.8 * x + 0.2 * torch.rand(n, 3, h, w, generator=g)).clamp(0, 1)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--width", type=int, default=768)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--reference-pairs", type=int, default=0)
    parser.add_argument("--device", default="auto")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    device = ("cuda" if torch.cuda.is_available() else "cpu") if args.device == "auto" else args.device

    def sync():
        if device.startswith("cuda"):
            torch.cuda.synchronize()

    x = images(args.n, args.height, args.width)
    n_pairs = args.n * (args.n - 1) // 2

    start = time.perf_counter()
    ours = pairwise_ms_ssim(x)
    t_ours = time.perf_counter() - start
    pairwise_ms_ssim_torch(x[:4], device=device)  # warm-up (CUDA context, kernels)
    sync()
    start = time.perf_counter()
    ours_torch = pairwise_ms_ssim_torch(x, device=device)
    sync()
    t_torch = time.perf_counter() - start
    x_dev = x.to(device)

    done, diff = 0, 0.0
    start = time.perf_counter()
    with torch.no_grad():
        for a in range(args.n - 1):
            for b in range(a + 1, args.n):
                value = float(ms_ssim(x_dev[a:a + 1], x_dev[b:b + 1], data_range=1, size_average=False))
                diff = max(diff, abs(float(ours[a, b]) - value), abs(float(ours_torch[a, b]) - value))
                done += 1
                if args.reference_pairs and done >= args.reference_pairs:
                    break
            if args.reference_pairs and done >= args.reference_pairs:
                break
    sync()
    t_ref = (time.perf_counter() - start) * n_pairs / done
    extrapolated = "" if done == n_pairs else f" (timed {done} pairs, extrapolated)"
    print(f"{args.n} images of {args.width} x {args.height}, {n_pairs} pairs, {args.threads} threads, "
          f"torch {torch.__version__}, device {torch.cuda.get_device_name(0) if device.startswith('cuda') else 'cpu'}\n")
    print("| method | seconds for all pairs | ms per pair |")
    print("|---|---|---|")
    print(f"| pytorch_msssim on {device}, one pair per call{extrapolated} | {t_ref:.1f} | {1000 * t_ref / n_pairs:.1f} |")
    print(f"| hdlane.pairwise_ms_ssim (OpenCV, CPU) | {t_ours:.1f} | {1000 * t_ours / n_pairs:.2f} |")
    print(f"| hdlane.pairwise_ms_ssim_torch on {device} | {t_torch:.2f} | {1000 * t_torch / n_pairs:.3f} |")
    print(f"\nspeed-up over pytorch_msssim: OpenCV path {t_ref / t_ours:.1f}x, torch path {t_ref / t_torch:.1f}x; "
          f"max |difference| over the compared pairs {diff:.2e}")


if __name__ == "__main__":
    main()
