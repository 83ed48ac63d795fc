"""Inference and post-processing to lane points, written in each benchmark's own format.

The network sees the image below its cut (``cut_top``: the rows above the horizon are removed, as
CULane's reference cut of 240 of 590 rows) resized to its input; output rows and columns map back
linearly to the native resolution below the cut.

**Slot models** (erfnet). Per lane slot whose existence probability exceeds ``existence_threshold``: its probability map
(the slot's softmax output, or see :func:`lane_maps` for the ``argmax`` variant) (x 255) is
box-blurred (``blur`` x ``blur``, the reference 9 x 9), and at each output row the arg-max column is
kept when its value exceeds ``point_threshold`` x 255; a lane needs at least 2 points. CULane rows
are y = 589 - 20 m (m = 0..17) below the cut; TuSimple rows are the label file's h_samples, with -2
where a lane has no point.

**Keypoint models** (ganet_small): heatmap peaks grouped by the start point their offsets point at
(:func:`.ganet.decode_keypoints`), each lane interpolated at the same rows within its span. Both
kinds go through :meth:`LanePredictor.lanes_of_inputs`, so validation, ``predict`` and ``hdlane
detect`` decode every model the same way, and the prediction writers never see which one it was.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from ..core.io import atomic_dir, read_image
from ..datasets import culane as culane_ds
from ..datasets.tusimple import TuSimpleFrame, read_labels, write_predictions
from ..labels import CULANE_OUTPUT_ROW_STEP, CULANE_OUTPUT_ROWS, culane_output_rows
from . import KEYPOINT_DETECTORS, KEYPOINT_POSTPROCESS_KEYS, SLOT_POSTPROCESS_KEYS
from .continuity import smooth_chain
from .data import crop_rows, prepare_image
from .inputs import to_input

CULANE_ROWS = CULANE_OUTPUT_ROWS


def sample_rows(height: int, cut_top: float, step: int = CULANE_OUTPUT_ROW_STEP) -> list[int]:
    """CULane's row rule for any image height: every ``step`` rows from the bottom up to the cut."""
    return culane_output_rows(height, crop_rows(height, cut_top), step)


def lane_maps(prob: np.ndarray, mode: str) -> np.ndarray:
    """Per-slot lane probability maps (4, H, W). ``slot``: each slot's own softmax probability (the
    reference). ``argmax``: the lane probability 1 - p(background), given to the slot that is most
    likely at that pixel — for a network that finds lanes but spreads their probability over slots
    (each slot's own probability then stays under every threshold). It cannot invent slots the
    network does not separate: with one dominant slot it returns one lane."""
    if mode == "slot":
        return prob[1:]
    lane = 1.0 - prob[0]
    best = prob[1:].argmax(axis=0)
    return np.stack([np.where(best == k, lane, 0.0) for k in range(prob.shape[0] - 1)])


def probabilities_to_lanes(prob: np.ndarray, exist: np.ndarray, rows: Sequence[float], native_w: int, native_h: int,
                           existence_threshold: float = 0.5, point_threshold: float = 0.3, blur: int = 9,
                           lane_probability: str = "slot", point_search: str = "row",
                           track_window: float = 0.06, cut_top: float = 0.0, reversal_slope: float | None = None
                           ) -> list[tuple[int, list[tuple[float, float]]]]:
    """(slot, [(x, y) in native pixels]) for every detected lane; ``prob`` is (5, H, W) softmax of
    the image below row ``cut_top`` x ``native_h``.

    ``point_search='row'`` takes each row's arg-max (the reference). ``'track'`` follows the lane
    from the bottom row up, searching each row only within ``track_window`` x map width of the
    previous point, so a map that mixes up slots far from the car cannot make the lane jump.
    ``reversal_slope`` (not None) keeps of each lane's points the most probable subsequence that
    does not reverse direction between two steps steeper than it (|dx / dy|;
    :func:`.continuity.smooth_chain`), so a lane cannot zig-zag between two ridges of its map.
    """
    _, h, w = prob.shape
    cut = crop_rows(native_h, cut_top)
    span = native_h - cut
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
        found: dict[int, tuple[float, float]] = {}  # row index -> (native x, blurred probability)
        previous = None
        for k in order:
            y = rows[k]
            if y < cut:
                continue
            r = int(np.clip(round((y + 0.5 - cut) * h / span - 0.5), 0, h - 1))
            lo, hi = (0, w) if point_search == "row" or previous is None else \
                (max(previous - window, 0), min(previous + window + 1, w))
            x = lo + int(np.argmax(p[r, lo:hi]))
            if p[r, x] > point_threshold * 255.0:
                found[int(k)] = ((x + 0.5) * native_w / w - 0.5, float(p[r, x]))
                previous = x
        kept = [k for k in range(len(rows)) if k in found]
        if reversal_slope is not None and len(kept) >= 3:
            # a step within 1.5 map columns has no direction: one column is the decoder's resolution
            chain = smooth_chain([found[k][0] for k in kept], [rows[k] for k in kept],
                                 [found[k][1] for k in kept], reversal_slope, flat_dx=1.5 * native_w / w)
            kept = [kept[i] for i in chain]
        points = [(found[k][0], float(rows[k])) for k in kept]
        if len(points) >= 2:
            lanes.append((slot, points))
    return lanes


def keypoints_to_lanes(heatmap: np.ndarray, start_offset: np.ndarray, sub_offset: np.ndarray,
                       rows: Sequence[float], input_size: tuple[int, int], native_w: int, native_h: int,
                       cut_top: float = 0.0, keypoint_threshold: float = 0.4, start_radius: float = 1.5,
                       assign_radius: float = 2.5, min_points: int = 4
                       ) -> list[tuple[int, list[tuple[float, float]]]]:
    """(lane number, [(x, y) native pixels]) of one image from a keypoint model's head outputs
    (heatmap probabilities (H8, W8) and offsets (2, H8, W8) of the image below the cut)."""
    from .ganet import decode_keypoints, lanes_at_rows

    lanes = decode_keypoints(heatmap, start_offset, sub_offset, score_threshold=keypoint_threshold,
                             start_radius=start_radius, assign_radius=assign_radius, min_points=min_points)
    return lanes_at_rows(lanes, rows, input_size, native_w, native_h, crop_rows(native_h, cut_top))


def decode_lanes(keypoints: bool, outputs: dict[str, np.ndarray], k: int, rows: Sequence[float], native_w: int,
                 native_h: int, cut_top: float, post: dict[str, Any], input_size: tuple[int, int]):
    """Lanes of image ``k`` of a batch's numpy ``outputs``, for either kind of model; ``post`` may
    hold both kinds' options (each kind takes its own, defaults for the rest)."""
    if keypoints:
        return keypoints_to_lanes(outputs["heatmap"][k], outputs["start_offset"][k], outputs["sub_offset"][k], rows,
                                  input_size, native_w, native_h, cut_top=cut_top,
                                  **{key: post[key] for key in KEYPOINT_POSTPROCESS_KEYS if key in post})
    return probabilities_to_lanes(outputs["prob"][k], outputs["exist"][k], rows, native_w, native_h, cut_top=cut_top,
                                  **{key: post[key] for key in SLOT_POSTPROCESS_KEYS if key in post})


class LanePredictor:
    """A loaded detector with its input size, device, precision and memory layout, turning batches
    of images into lanes. Inference uses the speed-ups the run trained with."""

    def __init__(self, model, cfg: dict[str, Any], device=None, precision: str | None = None,
                 channels_last: bool | None = None, threads: int | None = None):
        import torch

        from ..core.registry import pick_device, resolve_precision

        if threads:
            torch.set_num_threads(max(1, threads))
        self.device = device if device is not None else pick_device(cfg.get("device", "auto"))
        self.precision = resolve_precision(precision or cfg.get("precision", "fp32"), self.device)
        self.channels_last = cfg.get("channels_last", False) if channels_last is None else channels_last
        self.size = (cfg["input_width"], cfg["input_height"])
        self.keypoints = cfg.get("name") in KEYPOINT_DETECTORS
        self.model = model.to(self.device).eval()
        if self.channels_last:
            self.model = self.model.to(memory_format=torch.channels_last)

    def _forward(self, inputs_uint8: np.ndarray):
        import torch

        from ..core.registry import autocast

        self.model.eval()  # the trainer validates with the model it trains: never batch statistics here
        x = torch.from_numpy(to_input(inputs_uint8)).to(self.device)
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        with torch.no_grad(), autocast(self.device, self.precision):
            return self.model(x)

    def probabilities(self, inputs_uint8: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, H, W, 3) uint8 BGR network inputs (already cut and resized) -> softmax (N, 5, H, W)
        and existence (N, 4), float32 (slot models)."""
        import torch

        if self.keypoints:
            raise TypeError("a keypoint model has no slot probabilities; use outputs()")
        seg, exist = self._forward(inputs_uint8)
        prob = torch.softmax(seg.float(), dim=1)
        return prob.cpu().numpy(), exist.float().cpu().numpy()

    def outputs(self, inputs_uint8: np.ndarray) -> dict[str, np.ndarray]:
        """What the decoder needs, as float32 numpy: ``prob`` + ``exist`` (slot models) or
        ``heatmap`` (probabilities) + ``start_offset`` + ``sub_offset`` (keypoint models)."""
        import torch

        if not self.keypoints:
            prob, exist = self.probabilities(inputs_uint8)
            return {"prob": prob, "exist": exist}
        out = self._forward(inputs_uint8)
        return {"heatmap": torch.sigmoid(out["heatmap"].float())[:, 0].cpu().numpy(),
                "start_offset": out["start_offset"].float().cpu().numpy(),
                "sub_offset": out["sub_offset"].float().cpu().numpy()}

    def lanes_of_inputs(self, inputs_uint8: np.ndarray, rows: Sequence[Sequence[float]],
                        native_sizes: Sequence[tuple[int, int]], cuts: Sequence[float], post: dict[str, Any]):
        """Lanes of network inputs (already cut and resized), each mapped to its native frame."""
        out = self.outputs(inputs_uint8)
        input_size = (self.size[1], self.size[0])
        return [decode_lanes(self.keypoints, out, k, r, w, h, cut, post, input_size)
                for k, (r, (w, h), cut) in enumerate(zip(rows, native_sizes, cuts))]

    def lanes(self, images: Sequence[np.ndarray], rows: Sequence[Sequence[float]], cut_top: float,
              post: dict[str, Any], native_sizes: Sequence[tuple[int, int]] | None = None):
        """Lanes of full native images (cut and resized here)."""
        batch = np.stack([prepare_image(im, self.size, cut_top) for im in images])
        sizes = native_sizes or [(im.shape[1], im.shape[0]) for im in images]
        return self.lanes_of_inputs(batch, rows, sizes, [cut_top] * len(images), post)


def load_predictor(model_path: str | Path, threads: int = 1, device: str | None = None) -> LanePredictor:
    """The detector of ``model_path`` on ``device`` ('auto' = CUDA when available; None = the
    device its training config names)."""
    from ..core.registry import pick_device
    from .checkpoint import load_detector

    model, cfg = load_detector(model_path)
    return LanePredictor(model, cfg, device=pick_device(device) if device is not None else None, threads=threads)


def predict_culane(model_path: str | Path, root: str | Path, list_file: str | Path, out_dir: str | Path,
                   post: dict[str, Any], cut_top: float, batch: int = 8, threads: int = 1,
                   device: str | None = None) -> int:
    predictor = load_predictor(model_path, threads, device)
    entries = culane_ds.read_list(list_file)
    root = Path(root)
    with atomic_dir(out_dir) as tmp:
        for start in range(0, len(entries), batch):
            chunk = entries[start:start + batch]
            images = [read_image(str(root) + e if e.startswith("/") else root / e, cv2.IMREAD_COLOR) for e in chunk]
            found = predictor.lanes(images, [CULANE_ROWS] * len(images), cut_top, post)
            for entry, lanes in zip(chunk, found):
                path = tmp / culane_ds.lines_name(entry).lstrip("/")
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(culane_ds.format_lines([np.array(pts) for _, pts in lanes]))
            print(f"predict: {min(start + batch, len(entries))}/{len(entries)}", flush=True)
    return len(entries)


def predict_tusimple(model_path: str | Path, root: str | Path, label_file: str | Path, out_json: str | Path,
                     post: dict[str, Any], cut_top: float, threads: int = 1, device: str | None = None) -> int:
    """TuSimple predictions with the measured per-image run time (ms) of network + post-processing
    (one image at a time, as the benchmark's run-time rule assumes)."""
    predictor = load_predictor(model_path, threads, device)
    frames = []
    for gt in read_labels(label_file):
        image = read_image(Path(root) / gt.raw_file, cv2.IMREAD_COLOR)
        start = time.perf_counter()
        lanes = predictor.lanes([image], [gt.h_samples], cut_top, post)[0]
        run_ms = (time.perf_counter() - start) * 1000.0
        out_lanes = []
        for _, pts in lanes:
            by_row = {int(y): x for x, y in pts}
            out_lanes.append([float(by_row.get(int(h), -2)) for h in gt.h_samples])
        frames.append(TuSimpleFrame(gt.raw_file, out_lanes, run_time=round(run_ms, 2)))
    write_predictions(out_json, frames)
    return len(frames)


def predict_target(kind: str, model_path: str | Path, root: str | Path, out_dir: str | Path, post: dict[str, Any],
                   cut_top: float, threads: int = 1, device: str = "auto") -> int:
    """Predictions on a target's test split in its own format (a CULane ``.lines.txt`` tree, or
    ``predictions.json`` for TuSimple) under ``out_dir``, cut by the target's own ``cut_top``
    (its ``crop.json``, :mod:`hdlane.world.horizon`), run on ``device`` (the config's
    ``detector.device``: 'auto' = CUDA when available)."""
    cut = float(cut_top)
    root = Path(root)
    if kind == "culane":
        return predict_culane(model_path, root, root / "list" / "test.txt", out_dir, post, cut, threads=threads,
                              device=device)
    with atomic_dir(out_dir) as tmp:
        return predict_tusimple(model_path, root, root / "test_label.json", Path(tmp) / "predictions.json", post, cut,
                                threads=threads, device=device)
