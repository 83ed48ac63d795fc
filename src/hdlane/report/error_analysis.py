"""Error analysis of one (run, target): where the detector's lanes go wrong, as numbers and pictures.

Every test frame's ground truth and predictions (read from the benchmark's own files) are matched
with CULane's rule (30-px lanes, official Kuhn–Munkres, TP at IoU > 0.5 — for TuSimple frames
too, on their 1280 x 720 canvas, so both targets get the same picture). Written:

* JSON: the predicted-vs-ground-truth lane-count matrix over frames, recall per **geometric slot**
  (ground-truth lanes numbered by where they meet the image bottom: the nearest lane left of the
  image centre is slot 2, the next slot 1, right of it 3 then 4, farther ones "outer" — a
  definition that needs no slot labels, so it works on real CULane / TuSimple), false lanes
  (predictions matched to nothing at IoU > 0.5), the IoU histogram of assigned pairs, and the
  frames ranked by frame F1;
* a plot of the count matrix, per-slot recall and the IoU histogram;
* a contact sheet of the worst, median and best frames by frame F1, ground truth in green,
  predictions in magenta.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..core.io import read_image, write_json, write_png
from ..datasets import culane as culane_ds
from ..datasets.tusimple import lane_points, read_labels, read_predictions
from ..metrics.culane import match_frame
from .figures import pyplot, save_figure

SLOT_NAMES = ("1", "2", "3", "4", "outer")
IOU_BINS = np.linspace(0.0, 1.0, 21)
MAX_COUNT = 6


def geometric_slots(lanes: list[np.ndarray], width: int) -> list[str]:
    """Slot name of each lane from its x at its lowest point, relative to the image centre."""
    if not lanes:
        return []
    xs = []
    for lane in lanes:
        lane = np.asarray(lane, float).reshape(-1, 2)
        xs.append(lane[np.argmax(lane[:, 1]), 0] if len(lane) else np.nan)
    centre = (width - 1) / 2.0
    left = sorted((i for i, x in enumerate(xs) if x < centre), key=lambda i: centre - xs[i])
    right = sorted((i for i, x in enumerate(xs) if x >= centre), key=lambda i: xs[i] - centre)
    names = ["outer"] * len(lanes)
    for rank, i in enumerate(left[:2]):
        names[i] = ("2", "1")[rank]
    for rank, i in enumerate(right[:2]):
        names[i] = ("3", "4")[rank]
    return names


def _frames(kind: str, target_root: Path, predictions: Path) -> tuple[list[tuple[str, Path, list, list]], tuple[int, int]]:
    """(name, image, GT lanes, predicted lanes) of every test frame, and the canvas size."""
    out = []
    if kind == "culane":
        for entry in culane_ds.read_list(target_root / "list" / "test.txt"):
            name = culane_ds.lines_name(entry)
            gt = culane_ds.read_lines_file(culane_ds.join_root(target_root, name))
            pred = culane_ds.read_lines_file(culane_ds.join_root(predictions, name))
            out.append((entry, Path(culane_ds.join_root(target_root, entry)), gt, pred))
        return out, (1640, 590)
    preds = {p.raw_file: p for p in read_predictions(predictions / "predictions.json")}

    for g in read_labels(target_root / "test_label.json"):
        gt = [l for l in (lane_points(l, g.h_samples) for l in g.lanes) if len(l) >= 2]
        p = preds.get(g.raw_file)
        pred = [l for l in (lane_points(l, g.h_samples) for l in (p.lanes if p else [])) if len(l) >= 2]
        out.append((g.raw_file, target_root / g.raw_file, gt, pred))
    return out, (1280, 720)


def frame_f1(n_gt: int, n_pred: int, tp: int) -> float:
    """F1 of one frame; a frame with neither GT nor predicted lanes is perfect."""
    if n_gt == 0 and n_pred == 0:
        return 1.0
    return 2.0 * tp / (n_gt + n_pred)


def analyse_errors(kind: str, target_root: str | Path, predictions: str | Path, out_json: str | Path,
                   out_plot: str | Path, out_sheet: str | Path, title: str = "", per_group: int = 4,
                   iou: float = 0.5) -> dict[str, Any]:
    target_root, predictions = Path(target_root), Path(predictions)
    frames, (width, height) = _frames(kind, target_root, predictions)
    counts = np.zeros((MAX_COUNT + 1, MAX_COUNT + 1), int)  # [n_gt, n_pred]
    slot_total = dict.fromkeys(SLOT_NAMES, 0)
    slot_hit = dict.fromkeys(SLOT_NAMES, 0)
    ious, ranked = [], []
    false_lanes = 0
    for name, image, gt, pred in frames:
        matched = match_frame(gt, pred, width, height).matched_iou
        tp_mask = matched > iou
        tp = int(tp_mask.sum())
        for slot, hit in zip(geometric_slots(gt, width), tp_mask):
            slot_total[slot] += 1
            slot_hit[slot] += int(hit)
        ious += [float(v) for v in matched if v >= 0]
        false_lanes += len(pred) - tp
        counts[min(len(gt), MAX_COUNT), min(len(pred), MAX_COUNT)] += 1
        ranked.append({"frame": name, "n_gt": len(gt), "n_pred": len(pred), "tp": tp,
                       "f1": frame_f1(len(gt), len(pred), tp)})
    hist = np.histogram(ious, bins=IOU_BINS)[0]
    order = sorted(range(len(ranked)), key=lambda i: (ranked[i]["f1"], i))
    summary = {
        "kind": kind, "frames": len(frames), "iou_threshold": iou,
        "lane_counts": {"rows_gt_columns_pred": counts.tolist(), "max_count_bin": MAX_COUNT},
        "frames_with_fewer_lanes_than_gt": int(sum(r["n_pred"] < r["n_gt"] for r in ranked)),
        "frames_with_more_lanes_than_gt": int(sum(r["n_pred"] > r["n_gt"] for r in ranked)),
        "recall_per_slot": {s: (slot_hit[s] / slot_total[s] if slot_total[s] else None) for s in SLOT_NAMES},
        "gt_lanes_per_slot": slot_total, "false_lanes": false_lanes,
        "predicted_lanes": int(sum(r["n_pred"] for r in ranked)), "gt_lanes": int(sum(r["n_gt"] for r in ranked)),
        "matched_iou_histogram": {"edges": IOU_BINS.round(2).tolist(), "counts": hist.tolist()},
        "frame_f1_mean": float(np.mean([r["f1"] for r in ranked])) if ranked else None,
        "worst": [ranked[i] for i in order[:per_group]],
        "best": [ranked[i] for i in order[::-1][:per_group]],
    }
    mid = len(order) // 2
    median = order[max(0, mid - per_group // 2):max(0, mid - per_group // 2) + per_group]
    summary["median"] = [ranked[i] for i in median]
    write_json(out_json, summary)
    _plot(summary, out_plot, title)
    groups = [("worst", order[:per_group]), ("median", median), ("best", order[::-1][:per_group])]
    _sheet(frames, ranked, groups, out_sheet, title)
    return summary


def _plot(summary: dict[str, Any], out: str | Path, title: str) -> None:
    plt = pyplot()

    counts = np.array(summary["lane_counts"]["rows_gt_columns_pred"])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    ax = axes[0]
    ax.imshow(counts, cmap="Blues", origin="lower")
    for (i, j), v in np.ndenumerate(counts):
        if v:
            ax.text(j, i, str(v), ha="center", va="center", fontsize=7)
    ax.set_xlabel("predicted lanes per frame")
    ax.set_ylabel("ground-truth lanes per frame")
    ax.set_title("lane counts (frames)")
    ax = axes[1]
    recall = summary["recall_per_slot"]
    names = [s for s in SLOT_NAMES if recall[s] is not None]
    ax.bar(range(len(names)), [100 * recall[s] for s in names], color="#3465a4")
    ax.set_xticks(range(len(names)), [f"{s}\n({summary['gt_lanes_per_slot'][s]})" for s in names])
    ax.set_ylim(0, 100)
    ax.set_title("recall per slot (%) — GT lanes")
    ax = axes[2]
    edges = np.array(summary["matched_iou_histogram"]["edges"])
    ax.bar(edges[:-1], summary["matched_iou_histogram"]["counts"], width=np.diff(edges), align="edge", color="#73d216")
    ax.axvline(summary["iou_threshold"], color="k", ls="--", lw=1)
    ax.set_xlabel("IoU of assigned GT-prediction pairs")
    ax.set_title(f"{summary['false_lanes']} false of {summary['predicted_lanes']} predicted lanes")
    fig.suptitle(title)
    save_figure(fig, out, dpi=100)


def _sheet(frames, ranked, groups, out: str | Path, title: str, tile_width: int = 400) -> None:
    rows = []
    for label, idx in groups:
        tiles = []
        for i in idx:
            name, image_path, gt, pred = frames[i]
            img = read_image(image_path, cv2.IMREAD_COLOR)
            scale = tile_width / img.shape[1]
            img = cv2.resize(img, (tile_width, int(round(img.shape[0] * scale))), interpolation=cv2.INTER_AREA)
            for lanes, colour, thick in ((gt, (60, 220, 60), 5), (pred, (230, 40, 230), 2)):
                for lane in lanes:
                    pts = np.round(np.asarray(lane, float).reshape(-1, 2) * scale).astype(np.int32)
                    if len(pts) >= 2:
                        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, colour, thick, cv2.LINE_AA)
            r = ranked[i]
            text = f"{label}: F1 {r['f1']:.2f} gt {r['n_gt']} pred {r['n_pred']} tp {r['tp']}"
            cv2.rectangle(img, (0, 0), (tile_width, 16), (20, 20, 20), -1)
            cv2.putText(img, text, (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
            tiles.append(img)
        if tiles:
            h = max(t.shape[0] for t in tiles)
            tiles = [cv2.copyMakeBorder(t, 0, h - t.shape[0] + 2, 0, 2, cv2.BORDER_CONSTANT, value=(40, 40, 40))
                     for t in tiles]
            rows.append(np.hstack(tiles))
    if not rows:
        rows = [np.zeros((40, tile_width, 3), np.uint8)]
    w = max(r.shape[1] for r in rows)
    rows = [cv2.copyMakeBorder(r, 0, 0, 0, w - r.shape[1], cv2.BORDER_CONSTANT, value=(40, 40, 40)) for r in rows]
    band = np.full((22, w, 3), 30, np.uint8)
    cv2.putText(band, f"{title} | green: ground truth, magenta: prediction", (6, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (255, 255, 255), 1, cv2.LINE_AA)
    write_png(out, np.vstack([band] + rows))
