"""Inference and post-processing to lane points, written in each benchmark's own format.

Per lane slot whose existence probability exceeds ``existence_threshold``: its probability map
(the slot's softmax output, or see :func:`lane_maps` for the ``argmax`` variant)
(x 255) is box-blurred (``blur`` x ``blur``, the reference 9 x 9), and at each output row the arg-max
column is kept when its value exceeds ``point_threshold`` x 255; a lane needs at least 2 points.
The network sees the whole image resized to its input (no crop), so rows and columns map back
linearly to the benchmark's native resolution. CULane rows are y = 589 - 20 m (m = 0..17);
TuSimple rows are the label file's h_samples, with -2 where a lane has no point.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from ..datasets import culane as culane_ds
from ..datasets.tusimple import TuSimpleFrame, read_labels, write_predictions
from ..io import atomic_dir, read_image
from .data import to_input
from .train import load_detector

CULANE_ROWS = [589 - 20 * m for m in range(18)]


def lane_maps(prob: np.ndarray, mode: str) -> np.ndarray:
    """Per-slot lane probability maps (4, H, W). ``slot``: each slot's own softmax probability (the
    reference). ``argmax``: the lane probability 1 - p(background), given to the slot that is most
    likely at that pixel — a small network that finds lanes but is unsure of their slot spreads
    the probability over slots and would otherwise fall under every threshold."""
    if mode == "slot":
        return prob[1:]
    lane = 1.0 - prob[0]
    best = prob[1:].argmax(axis=0)
    return np.stack([np.where(best == k, lane, 0.0) for k in range(prob.shape[0] - 1)])


def probabilities_to_lanes(prob: np.ndarray, exist: np.ndarray, rows: Sequence[float], native_w: int, native_h: int,
                           existence_threshold: float = 0.5, point_threshold: float = 0.3, blur: int = 9,
                           lane_probability: str = "slot", point_search: str = "row",
                           track_window: float = 0.06) -> list[tuple[int, list[tuple[float, float]]]]:
    """(slot, [(x, y) in native pixels]) for every detected lane; ``prob`` is (5, H, W) softmax.

    ``point_search='row'`` takes each row's arg-max (the reference). ``'track'`` follows the lane
    from the bottom row up, searching each row only within ``track_window`` x map width of the
    previous point, so a map that mixes up slots far from the car cannot make the lane jump.
    """
    _, h, w = prob.shape
    maps = lane_maps(prob, lane_probability)
    window = max(2, int(round(track_window * w)))
    lanes = []
    order = np.argsort(-np.asarray(rows, float), kind="stable")  # bottom rows first
    for slot in range(1, prob.shape[0]):
        if exist[slot - 1] <= existence_threshold:
            continue
        p = maps[slot - 1].astype(np.float32) * 255.0
        if blur > 1:
            p = cv2.blur(p, (blur, blur))
        found: dict[int, float] = {}
        previous = None
        for k in order:
            y = rows[k]
            r = int(np.clip(round((y + 0.5) * h / native_h - 0.5), 0, h - 1))
            lo, hi = (0, w) if point_search == "row" or previous is None else \
                (max(previous - window, 0), min(previous + window + 1, w))
            x = lo + int(np.argmax(p[r, lo:hi]))
            if p[r, x] > point_threshold * 255.0:
                found[int(k)] = (x + 0.5) * native_w / w - 0.5
                previous = x
        points = [(found[k], float(rows[k])) for k in range(len(rows)) if k in found]
        if len(points) >= 2:
            lanes.append((slot, points))
    return lanes


def _forward(model, images: list[np.ndarray], size: tuple[int, int], device):
    import torch

    batch = np.stack([to_input(cv2.resize(im, size, interpolation=cv2.INTER_AREA)) for im in images])
    with torch.no_grad():
        seg, exist = model(torch.from_numpy(batch).to(device))
        prob = torch.softmax(seg, dim=1)
    return prob.cpu().numpy(), exist.cpu().numpy()


def predict_culane(model_path: str | Path, root: str | Path, list_file: str | Path, out_dir: str | Path,
                   post: dict[str, Any], batch: int = 8, threads: int = 1) -> int:
    import torch

    torch.set_num_threads(max(1, threads))
    model, cfg = load_detector(model_path)
    size = (cfg["input_width"], cfg["input_height"])
    entries = culane_ds.read_list(list_file)
    root = Path(root)
    with atomic_dir(out_dir) as tmp:
        for start in range(0, len(entries), batch):
            chunk = entries[start:start + batch]
            images = [read_image(str(root) + e if e.startswith("/") else root / e, cv2.IMREAD_COLOR) for e in chunk]
            prob, exist = _forward(model, images, size, "cpu")
            for entry, image, p, e in zip(chunk, images, prob, exist):
                lanes = probabilities_to_lanes(p, e, CULANE_ROWS, image.shape[1], image.shape[0], **post)
                path = tmp / culane_ds.lines_name(entry).lstrip("/")
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(culane_ds.format_lines([np.array(pts) for _, pts in lanes]))
            print(f"predict: {min(start + batch, len(entries))}/{len(entries)}", flush=True)
    return len(entries)


def predict_tusimple(model_path: str | Path, root: str | Path, label_file: str | Path, out_json: str | Path,
                     post: dict[str, Any], threads: int = 1) -> int:
    """TuSimple predictions with the measured per-image run time (ms) of network + post-processing."""
    import torch

    torch.set_num_threads(max(1, threads))
    model, cfg = load_detector(model_path)
    size = (cfg["input_width"], cfg["input_height"])
    frames = []
    for gt in read_labels(label_file):
        image = read_image(Path(root) / gt.raw_file, cv2.IMREAD_COLOR)
        start = time.perf_counter()
        prob, exist = _forward(model, [image], size, "cpu")
        lanes = probabilities_to_lanes(prob[0], exist[0], gt.h_samples, image.shape[1], image.shape[0], **post)
        run_ms = (time.perf_counter() - start) * 1000.0
        out_lanes = []
        for _, pts in lanes:
            by_row = {int(y): x for x, y in pts}
            out_lanes.append([float(by_row.get(int(h), -2)) for h in gt.h_samples])
        frames.append(TuSimpleFrame(gt.raw_file, out_lanes, run_time=round(run_ms, 2)))
    write_predictions(out_json, frames)
    return len(frames)
