"""Surroundings-generator training and synthesis throughput on this machine's CPU.

    python benchmarks/generator_speed.py [--threads 2] [--steps 4] [--only default] [--model pix2pixhd]

Times full training iterations — the trainer's own batch drawing (random pairs, flips with mirrored
slots) and update step, in fp32 (NCHW and channels-last) and under bf16 autocast
(``generator.precision``) — and EMA-generator synthesis (batch 8, no grad), on random labels
(throughput does not depend on the pixels). OASIS (G step, D step on real + fake, LabelMix, EMA
update; batch 4; channels 8, no spectral norm) at 192 x 64 (4 blocks), at the detector's input
resolution 384 x 128 (5 blocks, so the same 8 x 24 latent grid; D one level deeper) and at the
paper's 768 x 256 (channels 64, 6 blocks, z 64, SPADE hidden 128, D 128/128/256/256/512/512).
pix2pixHD (its LSGAN + feature-matching step, two PatchGANs, 3 downsamplings) at 192 x 64 batch 4
with the photo and diversity terms (every label painted twice per G step) and without them, at 384 x
128 batch 4 with the terms, as the default config trains it (384 x 128, batch 1, resize upsampling,
the terms), and at the reference global generator's widths (ngf 64, 4 downsamplings, 9 residual
blocks, D 64/128/256/512) at the paper's 768 x 256. A configuration's own batch size
(``batch_size``) wins over ``--batch``. Without native bf16 (the first line says), oneDNN emulates
it.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np
import torch

from hdlane.core.schema import with_section_defaults
from hdlane.core.registry import adam, cpu_has_native_bf16
from hdlane.generator import build_generator
from hdlane.generator.inputs import one_hot
from hdlane.generator.losses import PairedTerms
from hdlane.generator.steps import gan_step
from hdlane.generator.train import training_batch
from hdlane.labels import SLOTS

# the default config's terms (the step's cost does not depend on their weights)
TERMS = {"lambda_reconstruction": 10.0, "lambda_diversity": 8.0}
P2P = dict(channels=8, n_blocks=4, n_downsample=3, z_dim=16, d_channels=[16, 32, 32, 64], n_discriminators=2)

CONFIGS = (
    ("oasis", "192 x 64", dict(width=192, height=64, channels=8, n_blocks=4, z_dim=16, spade_hidden=16,
                               d_channels=[16, 32, 32, 64], spectral_norm=[])),
    ("oasis", "384 x 128", dict(width=384, height=128, channels=8, n_blocks=5, z_dim=16, spade_hidden=16,
                                d_channels=[16, 32, 32, 64, 64], spectral_norm=[])),
    ("oasis", "paper", dict(width=768, height=256, channels=64, n_blocks=6, z_dim=64, spade_hidden=128,
                            d_channels=[128, 128, 256, 256, 512, 512])),
    ("pix2pixhd", "192 x 64", dict(width=192, height=64, **P2P, **TERMS)),
    ("pix2pixhd", "192 x 64", dict(width=192, height=64, **P2P)),
    ("pix2pixhd", "384 x 128", dict(width=384, height=128, **P2P, **TERMS)),
    ("pix2pixhd", "default", dict(width=384, height=128, batch_size=1, upsample="resize", **P2P, **TERMS)),
    ("pix2pixhd", "reference", dict(width=768, height=256, channels=64, n_blocks=9, n_downsample=4, z_dim=16,
                                    d_channels=[64, 128, 256, 512], n_discriminators=2)),
)


def train_rate(model: str, kw: dict, precision: str, steps: int, batch: int, nhwc: bool = False) -> float:
    """Training iterations/s of fresh networks (the first iteration, warm-up, is not timed); ``nhwc``
    keeps both networks' weights and the photos channels-last."""
    # The trainer's paired terms (the schema's settings) where the row names them, else none.
    paired = PairedTerms.from_config(with_section_defaults(kw, "generator")) if "lambda_reconstruction" in kw else None
    g, d = build_generator(model, n_classes=SLOTS.n_classes, **network_kwargs(kw))
    layout = torch.channels_last if nhwc else torch.contiguous_format
    g, d = g.to(memory_format=layout), d.to(memory_format=layout)
    ema = copy.deepcopy(g).eval()
    # The trainer's optimizer (hdlane.core.registry.adam: fused where the device has it).
    opt_g = adam(g.parameters(), torch.device("cpu"), lr=1e-4, betas=(0.0, 0.999))
    opt_d = adam(d.parameters(), torch.device("cpu"), lr=4e-4, betas=(0.0, 0.999))
    h, w = kw["height"], kw["width"]
    rng = np.random.default_rng(0)
    pairs = 2 * batch  # a small pool the batches are drawn from, as in training
    images = rng.integers(0, 256, (pairs, h, w, 3), dtype=np.uint8)
    labels = rng.integers(0, SLOTS.n_classes, (pairs, h, w), dtype=np.uint8)
    for i in range(steps + 1):
        if i == 1:
            start = time.perf_counter()
        real, lab, z, gen = training_batch(images, labels, i, 0, batch, g.noise_shape(), "cpu")
        real = real.contiguous(memory_format=layout)
        gan_step(g, d, ema, opt_g, opt_d, real, lab, z, gen, i, lambda_labelmix=5.0, ema_decay=0.999,
                 precision=precision, paired=paired)
    return steps / (time.perf_counter() - start)


def network_kwargs(kw: dict) -> dict:
    return {k: v for k, v in kw.items() if k not in TERMS and k != "batch_size"}


def synthesis_rate(model: str, kw: dict, steps: int) -> tuple[float, float, float]:
    """(EMA-generator images/s at batch 8 without grad, G and D parameters in millions)."""
    g, d = build_generator(model, n_classes=SLOTS.n_classes, **network_kwargs(kw))
    g.eval()
    z = torch.randn(8, *g.noise_shape())
    labels = np.random.default_rng(0).integers(0, SLOTS.n_classes, (1, kw["height"], kw["width"]), dtype=np.uint8)
    batch = one_hot(torch.from_numpy(labels)).expand(8, -1, -1, -1)
    with torch.no_grad():
        g(batch, z)
        start = time.perf_counter()
        for _ in range(steps):
            g(batch, z)
    synth = 8 * steps / (time.perf_counter() - start)
    return synth, sum(p.numel() for p in g.parameters()) / 1e6, sum(p.numel() for p in d.parameters()) / 1e6


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--only", choices=sorted({name for _, name, _ in CONFIGS}), action="append",
                        help="configurations to time (default: all; the paper-size rows take many minutes on a CPU)")
    parser.add_argument("--model", choices=sorted({model for model, _, _ in CONFIGS}), action="append",
                        help="generators to time (default: both)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    print(f"torch {torch.__version__}, {args.threads} threads, training batch {args.batch} (unless a row names its "
          f"own), synthesis batch 8; "
          f"native bf16 on this CPU: {cpu_has_native_bf16()} (without it oneDNN emulates bf16)\n")
    print("| generator | configuration | G / D parameters | train iterations/s fp32 | fp32 channels-last | "
          "bf16 autocast | synthesis images/s (fp32) |")
    print("|---|---|---|---|---|---|---|")
    for model, name, kw in CONFIGS:
        if (args.only and name not in args.only) or (args.model and model not in args.model):
            continue
        steps = {"192 x 64": args.steps, "384 x 128": max(1, args.steps // 2), "default": args.steps}.get(name, 1)
        batch = kw.get("batch_size", args.batch)
        rates = [train_rate(model, kw, "fp32", steps, batch), train_rate(model, kw, "fp32", steps, batch, nhwc=True),
                 train_rate(model, kw, "bf16", steps, batch)]
        synth, ng, nd = synthesis_rate(model, kw, steps)
        terms = ", photo + diversity terms" if PairedTerms.from_config(kw).active else ""
        up = f", {kw['upsample']} upsampling" if "upsample" in kw else ""
        print(f"| {model} | {name}: {kw['width']} x {kw['height']}, batch {batch}, ch {kw['channels']}, "
              f"{kw['n_blocks']} blocks{up}{terms} | "
              f"{ng:.2f}M / {nd:.2f}M | {rates[0]:.2f} | {rates[1]:.2f} | {rates[2]:.2f} | {synth:.1f} |", flush=True)


if __name__ == "__main__":
    main()
