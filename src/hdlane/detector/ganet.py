"""GANet-small (Wang et al., CVPR 2022): lanes as keypoints, each associated with its lane's start point.

Written from the paper and the facts in ``docs/methods.md`` §4, in plain PyTorch so it trains and
runs on CPU as on GPU (the public code needs mmdet and a CUDA-only deformable convolution).

* **Backbone.** ResNet-18 (basic blocks 2-2-2-2), from scratch unless ``detector.pretrained``
  names torchvision's ImageNet state dict (:mod:`.pretrained`; nothing is downloaded), so from
  scratch expect lower absolute scores than the paper's ImageNet-initialized network.
  ``width`` scales every channel count (1.0 = 64-128-256-512).
* **Neck.** FPN on strides 8 / 16 / 32 to ``neck_channels``, with a self-attention layer (multi-head
  attention + feed-forward, 2-D sine positions) on the coarsest level before the top-down pass.
* **LFA** (lane feature aggregator): a deformable convolution whose ``lfa_points`` sampling points
  per location are learned offsets; their auxiliary loss pulls them onto the neighbouring
  keypoints of the same lane (the rows above and below), so a keypoint's feature sees its lane.
  The sampling is bilinear at the offsets (``grid_sample``), zeros outside the map — no custom op.
* **Heads** at 1/8 resolution, conv3x3 + ReLU + conv1x1 each: the keypoint heatmap (Gaussian targets,
  penalty-reduced focal loss), the offset from each keypoint to its lane's start point (the lowest
  keypoint), and the sub-pixel offset of the keypoint inside its cell. Loss weights as the
  reference: heatmap 1.0, sub-pixel 1.0, start offset 0.5, LFA 0.2.

Coordinates: a feature cell (i, j) sits at x = j, y = i (pixel centres, ``align_corners=True``);
an input pixel column x_in maps to (x_in + 0.5) / stride - 0.5. Keypoints are taken one per
feature row per lane, at the input rows of that row's centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ..labels import SLOTS
from .registry import register

STRIDE = 8  # the heads' resolution: 1/8 of the input
LOSS_WEIGHTS = {"heatmap": 1.0, "sub_offset": 1.0, "start_offset": 0.5, "lfa": 0.2}


# --- network ------------------------------------------------------------------------------------

class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.shortcut = nn.Identity() if stride == 1 and cin == cout else nn.Sequential(
            nn.Conv2d(cin, cout, 1, stride=stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        return F.relu(self.bn2(self.conv2(y)) + self.shortcut(x))


class ResNet18(nn.Module):
    """Features at strides 8, 16 and 32."""

    def __init__(self, width: float = 1.0):
        super().__init__()
        c = [max(8, int(round(v * width))) for v in (64, 128, 256, 512)]
        self.channels = c[1:]
        self.stem = nn.Sequential(nn.Conv2d(3, c[0], 7, stride=2, padding=3, bias=False), nn.BatchNorm2d(c[0]),
                                  nn.ReLU(), nn.MaxPool2d(3, stride=2, padding=1))
        stages, cin = [], c[0]
        for i, cout in enumerate(c):
            stride = 1 if i == 0 else 2
            stages.append(nn.Sequential(BasicBlock(cin, cout, stride), BasicBlock(cout, cout, 1)))
            cin = cout
        self.stages = nn.ModuleList(stages)

    def forward(self, x):
        x = self.stem(x)
        out = []
        for i, stage in enumerate(self.stages):
            x = stage(x)
            if i >= 1:
                out.append(x)
        return out  # strides 8, 16, 32


def sine_positions(channels: int, height: int, width: int, device=None) -> torch.Tensor:
    """(H*W, C) fixed 2-D sine/cosine positions (half the channels for y, half for x), so the
    attention layer works at any input size."""
    quarter = max(1, channels // 4)
    freq = 1.0 / (10000 ** (torch.arange(quarter, device=device, dtype=torch.float32) / quarter))
    ys = torch.arange(height, device=device, dtype=torch.float32)[:, None] * freq
    xs = torch.arange(width, device=device, dtype=torch.float32)[:, None] * freq
    py = torch.cat([ys.sin(), ys.cos()], 1)[:, None, :].expand(height, width, -1)
    px = torch.cat([xs.sin(), xs.cos()], 1)[None, :, :].expand(height, width, -1)
    pos = torch.cat([py, px], 2).reshape(height * width, -1)
    return F.pad(pos, (0, channels - pos.shape[1]))[:, :channels]


class SelfAttention(nn.Module):
    """One transformer encoder layer over the cells of a feature map (post-norm, as the reference's
    encoder), positions added to queries and keys."""

    def __init__(self, channels: int, heads: int = 4):
        super().__init__()
        heads = max(1, math.gcd(heads, channels))
        self.attention = nn.MultiheadAttention(channels, heads, batch_first=True)
        self.norm1 = nn.LayerNorm(channels)
        self.ffn = nn.Sequential(nn.Linear(channels, 2 * channels), nn.ReLU(), nn.Linear(2 * channels, channels))
        self.norm2 = nn.LayerNorm(channels)

    def forward(self, x):
        b, c, h, w = x.shape
        tokens = x.flatten(2).transpose(1, 2)  # B, HW, C
        pos = sine_positions(c, h, w, x.device).to(tokens.dtype)
        q = tokens + pos
        attended, _ = self.attention(q, q, tokens, need_weights=False)
        tokens = self.norm1(tokens + attended)
        tokens = self.norm2(tokens + self.ffn(tokens))
        return tokens.transpose(1, 2).reshape(b, c, h, w)


def deformable_sample(features: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """Features bilinearly sampled at every cell + each of K offsets: (B, C, H, W) and
    (B, 2K, H, W) as (dx, dy) pairs in cells -> (B, K, C, H, W); zeros outside the map."""
    b, c, h, w = features.shape
    k = offsets.shape[1] // 2
    off = offsets.view(b, k, 2, h, w)
    ys, xs = torch.meshgrid(torch.arange(h, device=features.device, dtype=offsets.dtype),
                            torch.arange(w, device=features.device, dtype=offsets.dtype), indexing="ij")
    x = xs + off[:, :, 0]
    y = ys + off[:, :, 1]
    # align_corners=True: index 0 -> -1, index size-1 -> +1 (a 1-wide axis maps everything to 0)
    gx = 2 * x / max(w - 1, 1) - 1
    gy = 2 * y / max(h - 1, 1) - 1
    grid = torch.stack([gx, gy], -1).view(b, k * h, w, 2)
    sampled = F.grid_sample(features, grid.to(features.dtype), mode="bilinear", padding_mode="zeros",
                            align_corners=True)
    return sampled.view(b, c, k, h, w).transpose(1, 2)


class LaneFeatureAggregator(nn.Module):
    """Deformable aggregation: per cell, K learned sampling points, out = x + ReLU(BN(sum_k W_k f(p + o_k)))."""

    def __init__(self, channels: int, points: int = 7):
        super().__init__()
        self.points = points
        self.offset = nn.Conv2d(channels, 2 * points, 3, padding=1)
        nn.init.zeros_(self.offset.weight)
        with torch.no_grad():  # start as a vertical line of points through the cell
            self.offset.bias.zero_()
            self.offset.bias[1::2] = torch.arange(points, dtype=torch.float32) - points // 2
        self.aggregate = nn.Conv2d(points * channels, channels, 1, bias=False)
        self.bn = nn.BatchNorm2d(channels)

    def forward(self, x):
        offsets = self.offset(x)
        sampled = deformable_sample(x, offsets)  # B, K, C, H, W
        out = self.aggregate(sampled.flatten(1, 2))
        return x + F.relu(self.bn(out)), offsets


def _head(channels: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(channels, channels, 3, padding=1), nn.ReLU(), nn.Conv2d(channels, out, 1))


class GANetSmall(nn.Module):
    def __init__(self, input_height: int, input_width: int, width: float = 1.0, neck_channels: int = 64,
                 lfa_points: int = 7, attention_heads: int = 4):
        super().__init__()
        if input_height % 32 or input_width % 32:
            raise ValueError(f"GANet-small needs input sizes divisible by 32, got {input_width}x{input_height}")
        self.input_size = (input_height, input_width)
        self.backbone = ResNet18(width)
        self.lateral = nn.ModuleList(nn.Conv2d(c, neck_channels, 1) for c in self.backbone.channels)
        self.attention = SelfAttention(neck_channels, attention_heads)
        self.smooth = nn.Sequential(nn.Conv2d(neck_channels, neck_channels, 3, padding=1, bias=False),
                                    nn.BatchNorm2d(neck_channels), nn.ReLU())
        self.lfa = LaneFeatureAggregator(neck_channels, lfa_points)
        self.heatmap = _head(neck_channels, 1)
        with torch.no_grad():  # a 0.1 prior on the rare positive cells keeps the focal loss stable
            self.heatmap[-1].bias.fill_(-math.log((1 - 0.1) / 0.1))
        self.start_offset = _head(neck_channels, 2)
        self.sub_offset = _head(neck_channels, 2)

    def forward(self, x) -> dict[str, torch.Tensor]:
        c3, c4, c5 = self.backbone(x)
        p5 = self.attention(self.lateral[2](c5))
        p4 = self.lateral[1](c4) + F.interpolate(p5, size=c4.shape[2:], mode="nearest")
        p3 = self.lateral[0](c3) + F.interpolate(p4, size=c3.shape[2:], mode="nearest")
        features, lfa_offsets = self.lfa(self.smooth(p3))
        return {"heatmap": self.heatmap(features), "start_offset": self.start_offset(features),
                "sub_offset": self.sub_offset(features), "lfa_offset": lfa_offsets}


# --- targets and loss ---------------------------------------------------------------------------

@dataclass
class KeypointTargets:
    """Per image, at 1/8 resolution (H8 x W8): heatmap (H8, W8), mask of keypoint cells, the
    start and sub-pixel offsets there (2, H8, W8), the LFA targets (2K, H8, W8) with their mask
    (K, H8, W8), and the cells whose input band holds ignore pixels (weight 0)."""

    heatmap: np.ndarray
    keypoint: np.ndarray
    start_offset: np.ndarray
    sub_offset: np.ndarray
    lfa_offset: np.ndarray
    lfa_valid: np.ndarray
    ignore: np.ndarray


def lane_keypoints(label: np.ndarray, stride: int = STRIDE) -> dict[int, dict[int, float]]:
    """{slot: {feature row i: x in feature index coordinates}}: a lane's column at each feature row
    is the mean column of its pixels on the two input rows at that row's centre (either row alone
    when the other has none)."""
    h, w = label.shape
    out: dict[int, dict[int, float]] = {}
    for i in range(h // stride):
        rows = label[i * stride + stride // 2 - 1: i * stride + stride // 2 + 1]
        for slot in SLOTS.ids:
            xs = np.nonzero(rows == slot)[1]
            if xs.size:
                out.setdefault(slot, {})[i] = (float(xs.mean()) + 0.5) / stride - 0.5
    return out


def keypoint_targets(label: np.ndarray, lfa_points: int = 7, radius: int = 2, stride: int = STRIDE) -> KeypointTargets:
    """Targets of one slot label map at the network input size (0 background, 1..4 lanes, 255 ignore)."""
    h8, w8 = label.shape[0] // stride, label.shape[1] // stride
    heat = np.zeros((h8, w8), np.float32)
    keypoint = np.zeros((h8, w8), bool)
    start = np.zeros((2, h8, w8), np.float32)
    sub = np.zeros((2, h8, w8), np.float32)
    lfa = np.zeros((2 * lfa_points, h8, w8), np.float32)
    lfa_valid = np.zeros((lfa_points, h8, w8), bool)
    sigma = (2 * radius + 1) / 6.0
    yy, xx = np.mgrid[0:h8, 0:w8]
    for points in lane_keypoints(label, stride).values():
        start_row = max(points)  # the lane's lowest keypoint is its start point
        sx, sy = points[start_row], float(start_row)
        for i, x in points.items():
            j = int(np.clip(round(x), 0, w8 - 1))
            heat = np.maximum(heat, np.exp(-((yy - i) ** 2 + (xx - j) ** 2) / (2 * sigma ** 2)).astype(np.float32))
            keypoint[i, j] = True
            start[:, i, j] = (sx - j, sy - i)
            sub[:, i, j] = (x - j, 0.0)
            for k in range(lfa_points):
                row = i + k - lfa_points // 2
                if row in points:
                    lfa[2 * k:2 * k + 2, i, j] = (points[row] - j, row - i)
                    lfa_valid[k, i, j] = True
    heat[keypoint] = 1.0
    ignore = (label == 255)[: h8 * stride, : w8 * stride].reshape(h8, stride, w8, stride).any(axis=(1, 3))
    return KeypointTargets(heat, keypoint, start, sub, lfa, lfa_valid, ignore & ~keypoint)


def stack_targets(targets: Sequence[KeypointTargets], device=None) -> dict[str, torch.Tensor]:
    return {name: torch.from_numpy(np.stack([getattr(t, name) for t in targets])).to(device)
            for name in KeypointTargets.__dataclass_fields__}


def focal_heatmap_loss(logits: torch.Tensor, target: torch.Tensor, ignore: torch.Tensor,
                       alpha: float = 2.0, beta: float = 4.0) -> torch.Tensor:
    """CornerNet's penalty-reduced focal loss on Gaussian targets, per keypoint."""
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    positive = target >= 1.0
    keep = ~ignore
    pos_loss = -(torch.log(p) * (1 - p) ** alpha)[positive].sum()
    neg_loss = -(torch.log(1 - p) * p ** alpha * (1 - target) ** beta)[~positive & keep].sum()
    return (pos_loss + neg_loss) / positive.sum().clamp(min=1)


def ganet_loss(outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor],
               weights: dict[str, float] | None = None) -> tuple[torch.Tensor, dict[str, float]]:
    """Weighted sum of the four losses and each term's value."""
    weights = {**LOSS_WEIGHTS, **(weights or {})}
    kp = targets["keypoint"]
    n = kp.sum().clamp(min=1)
    kp2 = kp[:, None].expand(-1, 2, -1, -1)
    terms = {
        "heatmap": focal_heatmap_loss(outputs["heatmap"][:, 0].float(), targets["heatmap"], targets["ignore"]),
        "sub_offset": F.l1_loss(outputs["sub_offset"].float()[kp2], targets["sub_offset"][kp2], reduction="sum") / n,
        "start_offset": F.l1_loss(outputs["start_offset"].float()[kp2], targets["start_offset"][kp2],
                                  reduction="sum") / n,
    }
    valid = targets["lfa_valid"].repeat_interleave(2, dim=1)
    terms["lfa"] = F.l1_loss(outputs["lfa_offset"].float()[valid], targets["lfa_offset"][valid],
                             reduction="sum") / valid.sum().clamp(min=1)
    total = sum(weights[k] * v for k, v in terms.items())
    return total, {k: float(v.detach()) for k, v in terms.items()}


# --- decoding -----------------------------------------------------------------------------------

def decode_keypoints(heatmap: np.ndarray, start_offset: np.ndarray, sub_offset: np.ndarray,
                     score_threshold: float = 0.4, start_radius: float = 1.5, assign_radius: float = 2.5,
                     min_points: int = 4) -> list[np.ndarray]:
    """Lanes of one image from its head outputs (heatmap probabilities (H8, W8), offsets (2, H8, W8)):
    each an (n, 2) array of (x, y) in feature index coordinates, bottom point first, ordered left
    to right by their start points.

    Keypoints are heatmap peaks along each row (a 1 x 3 horizontal max filter, as GANet) above
    ``score_threshold``. Those whose start offset is vertically under one cell are start points;
    start points closer than ``start_radius`` cells are one lane's. Every keypoint joins the start
    point its offset points at (the nearest within ``assign_radius``); lanes with fewer than
    ``min_points`` keypoints are dropped. Radii are in cells of the 1/8 map (the reference's 5 px
    there are at full input resolution)."""
    h, w = heatmap.shape
    padded = np.pad(heatmap, ((0, 0), (1, 1)), constant_values=-np.inf)
    peak = (heatmap >= padded[:, :-2]) & (heatmap >= padded[:, 2:]) & (heatmap > score_threshold)
    ii, jj = np.nonzero(peak)
    if ii.size == 0:
        return []
    scores = heatmap[ii, jj]
    px = jj + sub_offset[0, ii, jj]
    py = ii + sub_offset[1, ii, jj]
    tx = jj + start_offset[0, ii, jj]
    ty = ii + start_offset[1, ii, jj]
    is_start = np.abs(start_offset[1, ii, jj]) < 1.0
    centres: list[list[float]] = []  # [x, y, count]
    for k in np.nonzero(is_start)[0][np.argsort(-scores[is_start], kind="stable")]:
        for c in centres:
            if math.hypot(px[k] - c[0] / c[2], py[k] - c[1] / c[2]) < start_radius:
                c[0] += px[k]
                c[1] += py[k]
                c[2] += 1
                break
        else:
            centres.append([px[k], py[k], 1])
    if not centres:
        return []
    cxy = np.array([[c[0] / c[2], c[1] / c[2]] for c in centres])
    d = np.hypot(tx[:, None] - cxy[None, :, 0], ty[:, None] - cxy[None, :, 1])
    owner = d.argmin(1)
    owned = d[np.arange(len(owner)), owner] < assign_radius
    lanes = []
    for c in range(len(cxy)):
        members = np.nonzero(owned & (owner == c))[0]
        if members.size < min_points:
            continue
        # one point per row: the best-scoring keypoint of the lane on that row
        by_row: dict[int, int] = {}
        for m in members[np.argsort(-scores[members], kind="stable")]:
            by_row.setdefault(int(ii[m]), int(m))
        order = sorted(by_row, reverse=True)
        lanes.append((cxy[c, 0], np.array([[px[by_row[r]], py[by_row[r]]] for r in order], np.float64)))
    lanes.sort(key=lambda item: item[0])
    return [pts for _, pts in lanes]


def lanes_at_rows(lanes: Sequence[np.ndarray], rows: Sequence[float], input_size: tuple[int, int],
                  native_w: int, native_h: int, cut: int, stride: int = STRIDE
                  ) -> list[tuple[int, list[tuple[float, float]]]]:
    """Decoded lanes (feature index coordinates) as (order, [(x, y) native pixels]) at the
    benchmark's ``rows``: x interpolated linearly between the lane's keypoints, only within the
    rows the lane spans — each end keypoint stands for its cell's band of rows, so the span reaches
    half a cell past it (extrapolated along the end segment); a lane needs 2 points. ``order``
    numbers the lanes 1.. left to right (a keypoint model has no slots)."""
    in_h, in_w = input_size
    span = native_h - cut
    half_cell = 0.5 * stride * span / in_h
    out = []
    for number, pts in enumerate(lanes, start=1):
        x_in = (pts[:, 0] + 0.5) * stride - 0.5
        y_in = (pts[:, 1] + 0.5) * stride - 0.5
        x_nat = (x_in + 0.5) * native_w / in_w - 0.5
        y_nat = cut + (y_in + 0.5) * span / in_h - 0.5
        order = np.argsort(y_nat, kind="stable")
        ys, xs = y_nat[order], x_nat[order]
        if len(ys) < 2:
            continue

        def x_at(y: float) -> float:
            if y < ys[0]:
                return float(xs[0] + (y - ys[0]) * (xs[1] - xs[0]) / max(ys[1] - ys[0], 1e-9))
            if y > ys[-1]:
                return float(xs[-1] + (y - ys[-1]) * (xs[-1] - xs[-2]) / max(ys[-1] - ys[-2], 1e-9))
            return float(np.interp(y, ys, xs))

        points = [(x_at(y), float(y)) for y in rows if ys[0] - half_cell <= y <= ys[-1] + half_cell]
        if len(points) >= 2:
            out.append((number, points))
    return out


@register("ganet_small")
def build_ganet_small(input_height: int, input_width: int, width: float = 1.0, neck_channels: int = 64,
                      lfa_points: int = 7, **_: Any) -> GANetSmall:
    return GANetSmall(input_height, input_width, width=width, neck_channels=neck_channels, lfa_points=lfa_points)
