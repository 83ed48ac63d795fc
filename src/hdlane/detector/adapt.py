"""Unsupervised domain-adaptation losses on unlabelled target images, for the reference rows of the
paper's Table I that see target images (never target labels). Both act on the per-pixel class
probabilities p (background + lane slots) of a slot model's output, averaged over the target pixels:

* **Maximum Squares** (Chen, Xue & Cai, ICCV 2019): ``-1/2 * mean_pixels sum_c p_c^2``; unlike
  entropy its gradient does not explode for well-classified pixels, so easy classes (here the
  background) do not take over.
* **Entropy minimisation** (ADVENT's MinEnt, Vu et al., CVPR 2019): ``mean_pixels (-sum_c p_c log
  p_c) / log C``.

Each is added to the source loss with its weight (``detector.adapt_weight``; null = the papers'
values below).
"""

from __future__ import annotations

import math

DEFAULT_WEIGHTS = {"max_squares": 0.1, "entropy": 0.001}  # Chen et al. 2019 and Vu et al. 2019 (MinEnt)


def max_squares_loss(logits):
    """-1/2 x the mean over pixels of the summed squared class probabilities (N, C, H, W logits)."""
    p = logits.float().softmax(dim=1)
    return -0.5 * (p * p).sum(dim=1).mean()


def entropy_loss(logits):
    """Mean over pixels of the per-pixel entropy of the class probabilities, divided by log C (in [0, 1])."""
    log_p = logits.float().log_softmax(dim=1)
    return -(log_p.exp() * log_p).sum(dim=1).mean() / math.log(logits.shape[1])


LOSSES = {"max_squares": max_squares_loss, "entropy": entropy_loss}


def adaptation_weight(cfg: dict) -> float:
    return float(cfg["adapt_weight"]) if cfg.get("adapt_weight") is not None else DEFAULT_WEIGHTS[cfg["adapt"]]
