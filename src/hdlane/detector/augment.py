"""Single-source augmentation of the detector's training images, beyond the paper's rotation:
the baselines a domain-generalization reader asks for (the ``source_augmented`` row).

* :func:`photometric` — per image, each with probability ``p``: brightness, contrast, gamma, hue,
  Gaussian blur and sensor noise (uint8 BGR at the network's input size; labels untouched).
* :func:`randconv` — RandConv (Xu, Liu, Wang, Kwon & Niethammer, ICLR 2021): with probability ``p``
  the whole batch goes through one convolution with random weights (kernel size drawn from
  ``kernel_sizes``, weights ~ N(0, 1 / (C_in k^2)) as in the paper), which changes local texture
  and colour but not shapes; with ``mix`` the result is blended with the original by a share
  drawn from U(0, 1) (their RC-mix). A new convolution every step.
* :func:`stroke_gaps` — beyond both: breaks the painted strokes of lanes. A lanes-only painter
  paints every lane as one continuous stroke (its label is a continuous line), so a detector that
  learned from its paintings has never seen a lane go on through the gaps of a dashed marking,
  which is most lanes on the photos (docs/experiments.md, "Are the missing dashes..."). Per image
  and lane slot, with probability ``p``, random stretches of the lane's rows (runs of ``run_rows``
  label rows, kept with a share drawn from ``keep``) lose their paint to the road beside them; the
  label stays continuous, as CULane annotates lanes through their gaps.
* ``map_gaps`` (applied by :class:`hdlane.detector.train.StepBatches` with :func:`erase_paint`) —
  the same erasing where the HD map says the paint is not: the label pixels outside the mask's
  attribute map (:class:`hdlane.detector.data.PaintMaps`), the gaps of its dashed markings. No
  draw: every step sees an image's map gaps.

All draw from generators seeded by (run seed, step), so a resumed run augments as an
uninterrupted one.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from ..labels import IGNORE, SLOTS

# The painter's strokes are wider than the label's line and carry a dark rim beside the paint
# (seen at 384 x 128): an erased stretch is widened this many px each side, and the road colour
# is taken this many px further out, so neither paint nor rim is left or copied into the gap.
WIDEN_PX = 3
ROAD_MARGIN_PX = 3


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


def erase_paint(image: np.ndarray, label: np.ndarray, keep: np.ndarray, widen: int = WIDEN_PX,
                margin: int = ROAD_MARGIN_PX, widen_rows: bool = True) -> np.ndarray:
    """``image`` with the paint of its lanes (label slots) removed wherever ``keep`` is False:
    those label pixels, widened by ``widen`` px but never into a kept one, take the road's colour
    beside the strokes in the same row (linear between the nearest pixels left and right of every
    lane's stroke widened by ``widen + margin``; inpainting from the stretch's own border would pull
    the paint of the dash ends along the lane into the gap). ``widen_rows`` False widens across
    the stroke only, so an erased stretch is exactly its label rows (the square widening keeps
    ``widen`` rows of paint at each end, which swallows a stretch shorter than ``2 widen`` rows).
    Pixels outside the erased stretches are unchanged."""
    lane = (label > 0) & (label != IGNORE)
    gap = lane & ~keep
    if not gap.any():
        return image.copy()
    kernel = np.ones((2 * widen + 1 if widen_rows else 1, 2 * widen + 1), np.uint8)
    beside = np.ones((2 * (widen + margin) + 1,) * 2, np.uint8)
    strokes = cv2.dilate(lane.astype(np.uint8), beside).astype(bool)
    if widen:
        gap = cv2.dilate(gap.astype(np.uint8), kernel).astype(bool) & \
            ~cv2.dilate((lane & keep).astype(np.uint8), kernel).astype(bool)
    out = image.copy()
    columns = np.arange(image.shape[1])
    for y in np.flatnonzero(gap.any(axis=1)):
        road = ~strokes[y]
        if road.sum() < 2:
            continue
        for c in range(image.shape[2]):
            out[y, gap[y], c] = np.round(np.interp(columns[gap[y]], columns[road], image[y, road, c]))
    return out


def kept_stretches(label: np.ndarray, share: dict[int, float], rng: np.random.Generator,
                   run_rows: tuple[int, int]) -> np.ndarray:
    """A keep mask over the label's lane pixels: each slot in ``share`` runs along its label rows in
    stretches of ``run_rows`` rows (both ends included), each kept with probability ``share[slot]``;
    slots not in ``share`` are kept whole."""
    out = (label > 0) & (label != IGNORE)
    for slot, keep_share in share.items():
        on = label == slot
        rows = np.flatnonzero(on.any(axis=1))
        if len(rows) == 0:
            continue
        keep_row = np.zeros(len(rows), bool)
        start = 0
        while start < len(rows):  # runs in order along the lane
            run = int(rng.integers(run_rows[0], run_rows[1] + 1))
            keep_row[start:start + run] = rng.random() < keep_share
            start += run
        out[rows[~keep_row]] &= ~on[rows[~keep_row]]
    return out


def stroke_gaps(image: np.ndarray, label: np.ndarray, rng: np.random.Generator, spec: dict[str, Any]) -> np.ndarray:
    """A copy of a uint8 BGR image whose lanes' paint is broken in random stretches (module
    docstring); ``label`` (the slot map at the image's size) is not changed. The same draws for
    the same ``rng`` state."""
    share = {}
    for slot in SLOTS.ids:
        broken = rng.random() < spec["p"]
        drawn = rng.uniform(spec["keep"][0], spec["keep"][1])
        if broken:
            share[slot] = drawn
    if not share:
        return image
    keep = kept_stretches(label, share, rng, tuple(spec["run_rows"]))
    return erase_paint(image, label, keep, widen_rows=False)
