"""Single-source augmentation of the detector's training images, beyond the paper's rotation:
the baselines a domain-generalization reader asks for (the ``source_augmented`` row).

* :func:`photometric` — per image, each with probability ``p``: brightness, contrast, gamma, hue,
  Gaussian blur and sensor noise (uint8 BGR at the network's input size; labels untouched).
* :func:`randconv` — RandConv (Xu, Liu, Wang, Kwon & Niethammer, ICLR 2021): with probability ``p``
  the whole batch goes through one convolution with random weights (kernel size drawn from
  ``kernel_sizes``, weights ~ N(0, 1 / (C_in k^2)) as in the paper), which changes local texture
  and colour but not shapes; with ``mix`` the result is blended with the original by a share
  drawn from U(0, 1) (their RC-mix). A new convolution every step.

Both draw from generators seeded by (run seed, step), so a resumed run augments as an
uninterrupted one.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np


def photometric(image: np.ndarray, rng: np.random.Generator, spec: dict[str, Any]) -> np.ndarray:
    """A photometrically changed copy of a uint8 BGR image (the same draws for the same ``rng`` state)."""
    p = spec["p"]
    x = image.astype(np.float32)
    if rng.random() < p:  # brightness
        x = x + rng.uniform(-spec["brightness"], spec["brightness"]) * 255.0
    if rng.random() < p:  # contrast about the image mean
        mean = x.mean()
        x = (x - mean) * rng.uniform(1 - spec["contrast"], 1 + spec["contrast"]) + mean
    x = np.clip(x, 0, 255)
    if rng.random() < p:  # gamma
        x = 255.0 * (x / 255.0) ** rng.uniform(1 - spec["gamma"], 1 + spec["gamma"])
    out = x.round().astype(np.uint8)
    if rng.random() < p:  # hue (OpenCV's hue is 0..179 for 0..358 degrees)
        hsv = cv2.cvtColor(out, cv2.COLOR_BGR2HSV)
        shift = rng.uniform(-spec["hue_deg"], spec["hue_deg"]) / 2.0
        hsv[..., 0] = ((hsv[..., 0].astype(np.float32) + shift) % 180).astype(np.uint8)
        out = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    if rng.random() < p and spec["blur_sigma"] > 0:
        out = cv2.GaussianBlur(out, (0, 0), rng.uniform(0.3, max(0.3, spec["blur_sigma"])))
    if rng.random() < p and spec["noise"] > 0:
        noisy = out.astype(np.float32) + rng.normal(0.0, rng.uniform(0.0, spec["noise"]), out.shape)
        out = np.clip(noisy, 0, 255).round().astype(np.uint8)
    return out


def randconv(x, generator, spec: dict[str, Any]):
    """RandConv of a network-input batch (N, C, H, W float tensor), or the batch itself when the
    draw (probability ``1 - p``) leaves it. ``generator`` is a seeded ``torch.Generator``."""
    import torch
    from torch.nn import functional as F

    if float(torch.rand((), generator=generator)) >= spec["p"]:
        return x
    sizes = list(spec["kernel_sizes"])
    k = int(sizes[int(torch.randint(len(sizes), (), generator=generator))])
    channels = x.shape[1]
    weight = torch.randn((channels, channels, k, k), generator=generator) / float(np.sqrt(channels * k * k))
    out = F.conv2d(x, weight.to(device=x.device, dtype=x.dtype), padding=k // 2)
    if spec["mix"]:
        alpha = float(torch.rand((), generator=generator))
        out = alpha * x + (1.0 - alpha) * out
    return out
