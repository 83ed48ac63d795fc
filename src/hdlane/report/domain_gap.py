"""The domain gap between the source and each target, measured on the images and lanes before any
detector is trained: colour and texture statistics of the photos, ego-lane widths and curvature."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..core.io import read_image, read_table, write_json
from ..world.camera import Camera
from .figures import pyplot, save_figure
from .sheets import photo_entries


def _image_features(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    img = read_image(path, cv2.IMREAD_COLOR)
    small = cv2.resize(img, (96, 32), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    grey = small.mean(axis=2)
    hsv = cv2.cvtColor((small * 255).astype(np.uint8), cv2.COLOR_BGR2HSV).astype(np.float32) / 255.0
    tiny = cv2.resize(grey, (24, 8), interpolation=cv2.INTER_AREA).ravel()
    stats = np.concatenate([small.reshape(-1, 3).mean(0), small.reshape(-1, 3).std(0), hsv.reshape(-1, 3).mean(0),
                            [np.abs(np.diff(grey, axis=1)).mean(), np.abs(np.diff(grey, axis=0)).mean()]])
    hist = np.histogram(grey, bins=32, range=(0, 1))[0] / grey.size
    return np.concatenate([tiny, stats]), hist, small.reshape(-1, 3).mean(0)


def domain_gap(domains, kinds, plans, source_index, target_roots, cameras, source_lanes, source_frames,
               out_png: str | Path, out_json: str | Path, max_images: int = 120) -> dict[str, Any]:
    """Image and lane statistics of every domain, side by side (the paper's Fig. 2b)."""
    plt = pyplot()

    sources = iter(zip(source_index, source_lanes, source_frames))
    targets = iter(target_roots)
    feats, labels, summary = [], [], {}
    hist_by_domain = {}
    for domain, kind, plan, camera_path in zip(domains, kinds, plans, cameras):
        src, lanes_path, frames_path = next(sources) if kind == "source" else (None, None, None)
        entries = photo_entries(kind, plan, src, next(targets) if kind != "source" else None)
        pick = entries[:: max(1, len(entries) // max_images)][:max_images]
        f, h, c = zip(*[_image_features(p) for _, p, _, _ in pick])
        feats.append(np.array(f))
        labels += [domain] * len(pick)
        hist_by_domain[domain] = np.mean(h, axis=0)
        table = read_table(plan).to_pandas()
        if kind == "source":
            lanes_table = read_table(lanes_path)
            frames = read_table(frames_path).to_pandas()
            lanes = lanes_table.to_pandas()
            n_lanes = frames["n_lanes"].to_numpy()
            curvature = lanes["curvature_per_m"].to_numpy(float)
            width = _ego_width_masks(lanes, int(lanes_table.schema.metadata[b"hdlane:mask_width"]))
        else:
            camera = Camera.load(camera_path)
            test = table[table["category"] != "cross"] if kind == "culane" else table
            n_lanes = np.array([len(json.loads(g)) for g in test["gt"]])
            curvature = test["curvature_per_m"].to_numpy(float)
            width = _ego_width_plan(test, kind, camera.width)
        curvature = curvature[np.isfinite(curvature)]
        summary[domain] = {
            "kind": kind, "images_analysed": len(pick),
            "mean_brightness": float(np.mean([cc.mean() for cc in c])),
            "brightness_std": float(np.std([cc.mean() for cc in c])),
            "mean_bgr": [float(v) for v in np.mean(c, axis=0)],
            "lanes_per_frame": float(n_lanes.mean()) if len(n_lanes) else float("nan"),
            "median_abs_curvature_per_km": float(np.median(np.abs(curvature)) * 1000) if len(curvature) else float("nan"),
            "ego_lane_width_share": float(np.median(width)) if len(width) else float("nan"),
        }
    x = np.concatenate(feats)
    x = (x - x.mean(0)) / (x.std(0) + 1e-6)
    u, s, vt = np.linalg.svd(x - x.mean(0), full_matrices=False)
    pcs = x @ vt[:2].T
    labels = np.array(labels)
    centre = {d: pcs[labels == d].mean(0) for d in domains}
    for d in domains:
        summary[d]["pca_distance_to_source"] = float(np.linalg.norm(centre[d] - centre[domains[kinds.index("source")]]))
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for d in domains:
        axes[0].plot(np.linspace(0, 1, 32), hist_by_domain[d], label=d)
        axes[1].scatter(pcs[labels == d, 0], pcs[labels == d, 1], s=8, label=d, alpha=0.7)
    axes[0].set_xlabel("grey level")
    axes[0].set_ylabel("share of pixels")
    axes[0].set_title("brightness histogram")
    axes[1].set_title("PCA of image features")
    axes[1].set_xlabel("PC 1")
    axes[1].set_ylabel("PC 2")
    names = list(domains)
    metrics = ["lanes_per_frame", "median_abs_curvature_per_km", "ego_lane_width_share"]
    pos = np.arange(len(metrics))
    for k, d in enumerate(names):
        vals = [summary[d][m] for m in metrics]
        norm = [v / max(max(summary[n][m] for n in names), 1e-9) for v, m in zip(vals, metrics)]
        axes[2].bar(pos + k * 0.8 / len(names), norm, width=0.8 / len(names), label=d)
    axes[2].set_xticks(pos + 0.4 - 0.4 / len(names))
    axes[2].set_xticklabels(["lanes/frame", "|curvature|", "ego width / W"])
    axes[2].set_title("lane statistics (relative to the largest)")
    for ax in axes:
        ax.legend(fontsize=8)
    save_figure(fig, out_png, dpi=100)
    write_json(out_json, summary)
    return summary


def _ego_width_masks(lanes, width: int) -> np.ndarray:
    out = []
    for _, group in lanes.groupby("frame_id"):
        by_slot = {int(s): np.asarray(x, float) for s, x in zip(group["slot"], group["lane_x"])}
        if 2 in by_slot and 3 in by_slot:
            both = np.isfinite(by_slot[2]) & np.isfinite(by_slot[3])
            if both.any():
                j = np.nonzero(both)[0][-1]
                out.append((by_slot[3][j] - by_slot[2][j]) / width)
    return np.array(out)


def _ego_width_plan(table, kind: str, width: int) -> np.ndarray:
    out = []
    for gt, slots in zip(table["gt"], table["slots"]):
        gt, slots = json.loads(gt), json.loads(slots)
        if 2 in slots and 3 in slots:
            a, b = gt[slots.index(2)], gt[slots.index(3)]
            if kind == "culane":
                ya = {round(p[1]): p[0] for p in a}
                common = [y for y in (round(p[1]) for p in b) if y in ya]
                if common:
                    y = max(common)
                    xb = {round(p[1]): p[0] for p in b}[y]
                    out.append((xb - ya[y]) / width)
            else:
                both = [(xa, xb) for xa, xb in zip(a, b) if xa >= 0 and xb >= 0]
                if both:
                    out.append((both[-1][1] - both[-1][0]) / width)
    return np.array(out)
