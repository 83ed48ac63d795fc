"""Training throughput and peak memory of the painter and both detectors at a config's sizes
(default ``config/gpu.yaml``: 768 x 256 OASIS, ERFNet and GANet at width 1.0 on 768 x 192), and
whether each fits the memory a GPU has.

    python benchmarks/gpu_training.py [--config config/gpu.yaml] [--iterations 200] [--warmup 10]
        [--device auto] [--memory-gb 80] [--only generator|erfnet|ganet_small]

Each model trains ``--iterations`` steps of its own recipe on random batches of the config's batch
size (the painter: :func:`hdlane.generator.steps.gan_step`; the detectors: forward, the loss,
backward and Adam, as ``train_detector`` takes them) in the precision its config section names
(``auto`` resolved on the device: bf16, or fp16 through a gradient scaler). Prints images/s
after ``--warmup`` steps and the peak memory (CUDA: ``max_memory_allocated``; CPU: the process's
peak RSS, an upper bound), and says whether it stays within ``--memory-gb``. On a CPU at the GPU config's size a step takes minutes:
pass ``--config config/smoke.yaml --iterations 3`` to check the script itself.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import torch  # noqa: E402
import yaml  # noqa: E402
from torch.nn import functional as F  # noqa: E402

from hdlane.config import validate_config  # noqa: E402
from hdlane.core.registry import adam, autocast, grad_scaler, pick_device, resolve_precision, scaled_step  # noqa: E402
from hdlane.detector import build_detector, detector_kwargs, training_config  # noqa: E402
from hdlane.generator import build_generator, generator_kwargs  # noqa: E402
from hdlane.generator.steps import gan_step  # noqa: E402
from hdlane.labels import SLOTS  # noqa: E402


def lane_labels(batch: int, h: int, w: int) -> torch.Tensor:
    """Four straight lanes converging to a vanishing point: label maps of the model's size."""
    labels = torch.zeros(batch, h, w, dtype=torch.long)
    rows = torch.arange(h // 3, h)
    for slot, x0 in zip(range(1, SLOTS.count + 1), (0.1, 0.37, 0.63, 0.9)):
        xs = (0.5 + (x0 - 0.5) * (rows - h / 3) / (2 * h / 3)) * (w - 1)
        for r, x in zip(rows.tolist(), xs.round().long().tolist()):
            labels[:, r, max(0, x - 2):x + 2] = slot
    return labels


def peak_memory_gb(device) -> float:
    if device.type == "cuda":
        return torch.cuda.max_memory_allocated(device) / 2 ** 30
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20  # kB on Linux


def timed(step, iterations: int, warmup: int, device) -> float:
    """Seconds per step after ``warmup`` steps."""
    for i in range(warmup):
        step(i)
    if device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    for i in range(warmup, warmup + iterations):
        step(i)
    if device.type == "cuda":
        torch.cuda.synchronize()
    return (time.perf_counter() - t0) / iterations


def generator_run(cfg: dict, device, precision: str, iterations: int, warmup: int):
    g, d = build_generator(cfg["name"], **generator_kwargs(cfg))
    ema = build_generator(cfg["name"], **generator_kwargs(cfg))[0]
    g, d, ema = g.to(device), d.to(device), ema.to(device)
    betas = (cfg["adam_beta1"], 0.999)
    opt_g = adam(g.parameters(), device, lr=cfg["lr_g"], betas=betas)
    opt_d = adam(d.parameters(), device, lr=cfg["lr_d_factor"] * cfg["lr_g"], betas=betas)
    scaler = grad_scaler(device, precision)
    b = cfg["batch_size"]
    labels = lane_labels(b, cfg["height"], cfg["width"]).to(device)
    real = (torch.rand(b, 3, cfg["height"], cfg["width"], device=device) * 2 - 1)
    z = torch.randn(b, *g.noise_shape(), device=device)

    def step(i):
        gan_step(g, d, ema, opt_g, opt_d, real, labels, z, torch.Generator().manual_seed(i), i,
                 cfg["lambda_labelmix"], cfg["ema_decay"], cfg["lambda_feat"], precision, scaler=scaler)

    return b, timed(step, iterations, warmup, device)


def detector_run(cfg: dict, device, precision: str, iterations: int, warmup: int):
    net = build_detector(cfg["name"], num_lanes=SLOTS.count, **detector_kwargs(cfg)).to(device).train()
    if cfg["channels_last"]:
        net = net.to(memory_format=torch.channels_last)
    opt = adam(net.parameters(), device, lr=cfg["lr"])
    scaler = grad_scaler(device, precision)
    b, h, w = cfg["batch_size"], cfg["input_height"], cfg["input_width"]
    x = torch.randn(b, 3, h, w, device=device)
    if cfg["channels_last"]:
        x = x.contiguous(memory_format=torch.channels_last)
    y = lane_labels(b, h, w).to(device)
    keypoints = cfg["name"] == "ganet_small"
    if keypoints:
        from hdlane.detector.ganet import ganet_loss, keypoint_targets, stack_targets

        targets = stack_targets([keypoint_targets(lab.numpy(), cfg["ganet"]["lfa_points"],
                                                  cfg["ganet"]["heatmap_radius"]) for lab in y.cpu()], device)

    def step(i):
        opt.zero_grad(set_to_none=True)
        with autocast(device, precision):
            out = net(x)
        if keypoints:
            loss, _ = ganet_loss(out, targets)
        else:
            seg, exist = out
            loss = F.cross_entropy(seg.float(), y) + 0.1 * exist.float().mean()
        scaled_step(loss, opt, scaler)
        scaler.update()

    return b, timed(step, iterations, warmup, device)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=ROOT / "config/gpu.yaml")
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--memory-gb", type=float, default=80.0)
    parser.add_argument("--only", action="append", choices=("generator", "erfnet", "ganet_small"))
    args = parser.parse_args()
    config = validate_config(yaml.safe_load(args.config.read_text()) or {})
    device = pick_device(args.device)
    if device.type == "cuda":
        torch.backends.cudnn.benchmark = True
    rows = []
    for which in args.only or ("generator", "erfnet", "ganet_small"):
        if device.type == "cuda":
            torch.cuda.empty_cache()
            torch.cuda.reset_peak_memory_stats(device)
        if which == "generator":
            cfg = config["generator"]
            precision = resolve_precision(cfg["precision"], device)
            batch, seconds = generator_run(cfg, device, precision, args.iterations, args.warmup)
            size = f"{cfg['width']} x {cfg['height']}"
            name = cfg["name"]
        else:
            cfg = training_config(config["detector"], which)
            precision = resolve_precision(cfg["precision"], device)
            batch, seconds = detector_run(cfg, device, precision, args.iterations, args.warmup)
            size = f"{cfg['input_width']} x {cfg['input_height']}"
            name = which
        peak = peak_memory_gb(device)
        rows.append((name, size, batch, precision, batch / seconds, peak, peak <= args.memory_gb))
    where = torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU"
    print(f"{args.config.name} on {where}, torch {torch.__version__}, {args.iterations} steps after {args.warmup}\n")
    print(f"| model | size | batch | precision | images/s | peak memory GB | fits {args.memory_gb:g} GB |")
    print("|---|---|---|---|---|---|---|")
    for name, size, batch, precision, rate, peak, fits in rows:
        print(f"| {name} | {size} | {batch} | {precision} | {rate:.1f} | {peak:.2f} | {'yes' if fits else 'NO'} |")


if __name__ == "__main__":
    main()
