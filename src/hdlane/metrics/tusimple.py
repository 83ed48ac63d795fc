"""The TuSimple metric with the official rules (``evaluate/lane.py`` of tusimple-benchmark).

Per frame: a frame scores (accuracy 0, FP 0, FN 1) if run_time > 200 ms (the latency rule; it can
be left out, see :func:`evaluate_tusimple`) or it has more than GT + 2 predicted lanes. Otherwise
each GT lane gets a threshold of 20 px / cos(angle), the angle from a least-squares fit x = k y + b to its points with x >= 0 (k = 0 with fewer than 2). A
predicted lane's accuracy against a GT lane is the share of h_samples where |pred - gt| < threshold,
after replacing every negative x (absent) by -100 on both sides. Each GT lane takes its best
accuracy over all predicted lanes (not one-to-one); it is matched if that is >= 0.85. FP =
predicted - matched; with more than 4 GT lanes one FN is forgiven and the lowest accuracy dropped.
accuracy = sum / max(min(4, #GT), 1), FP / #pred (0 without predictions), FN / max(min(4, #GT), 1).
Totals are means over the distinct GT raw_files.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core.errors import InputError
from ..core.io import read_text

PIXEL_THRESHOLD = 20.0
POINT_THRESHOLD = 0.85
MAX_RUN_TIME_MS = 200.0


class SubmissionError(InputError):
    """A prediction file the official script rejects as a whole (with its official message)."""


def lane_angle(xs: np.ndarray, ys: np.ndarray) -> float:
    keep = xs >= 0
    xs, ys = xs[keep], ys[keep]
    if len(xs) <= 1:
        return 0.0
    y_mean = ys.mean()
    denom = ((ys - y_mean) ** 2).sum()
    if denom == 0:
        return 0.0
    k = ((ys - y_mean) * (xs - xs.mean())).sum() / denom
    return float(np.arctan(k))


def line_accuracy(pred: np.ndarray, gt: np.ndarray, threshold: float) -> float:
    pred = np.where(pred >= 0, pred, -100.0)
    gt = np.where(gt >= 0, gt, -100.0)
    return float(np.sum(np.abs(pred - gt) < threshold) / len(gt))


def bench(pred: Sequence[Sequence[float]], gt: Sequence[Sequence[float]], h_samples: Sequence[float],
          run_time: float, max_run_time_ms: float | None = MAX_RUN_TIME_MS) -> tuple[float, float, float]:
    """(accuracy, fp rate, fn rate) of one frame; ``max_run_time_ms=None`` leaves out the latency rule."""
    if any(len(p) != len(h_samples) for p in pred):
        raise ValueError("Format of lanes error.")
    too_slow = max_run_time_ms is not None and run_time > max_run_time_ms
    if too_slow or len(gt) + 2 < len(pred):
        return 0.0, 0.0, 1.0
    ys = np.asarray(h_samples, dtype=np.float64)
    preds = [np.asarray(p, dtype=np.float64) for p in pred]
    line_accs, fn, matched = [], 0.0, 0.0
    for x_gt in gt:
        x_gt = np.asarray(x_gt, dtype=np.float64)
        threshold = PIXEL_THRESHOLD / np.cos(lane_angle(x_gt, ys))
        best = max((line_accuracy(p, x_gt, threshold) for p in preds), default=0.0)
        if best < POINT_THRESHOLD:
            fn += 1
        else:
            matched += 1
        line_accs.append(best)
    fp = len(pred) - matched
    if len(gt) > 4 and fn > 0:
        fn -= 1
    s = sum(line_accs)
    if len(gt) > 4:
        s -= min(line_accs)
    denom = max(min(4.0, len(gt)), 1.0)
    return s / denom, (fp / len(pred) if len(pred) > 0 else 0.0), fn / denom


def _json_lines(path: Path, failure: str) -> list[dict]:
    out = []
    for number, line in enumerate(read_text(path, "JSON-lines file").splitlines(), start=1):
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise SubmissionError(path, f"{failure} (line {number}: {exc.msg})") from None
    return out


def evaluate_tusimple(pred_file: str | Path, gt_file: str | Path, derived_f1: bool = True,
                      per_frame: bool = False, max_run_time_ms: float | None = MAX_RUN_TIME_MS) -> dict:
    """Official Accuracy / FP / FN of a prediction file against a label file.

    ``over_run_time`` counts the frames whose run_time exceeds the official 200 ms; they score
    (0, 0, 1) as officially unless ``max_run_time_ms`` is None (the latency rule left out: the
    workflow does this, because a CPU job's run time on shared cores measures the machine's load,
    and two runs of one model then differed by 20 accuracy points) or another limit.

    Whole-file rejections use the official messages, with the file and line that caused them.
    ``per_frame`` adds ``per_frame``: ``[raw_file, accuracy, fp, fn]`` of every predicted frame (the
    official totals are their sums over the GT frames). ``derived_f1`` adds the F1 some later papers compute from the rates (tp = 1 - FP,
    precision = tp / (tp + FP), recall = tp / (tp + FN)); it is not part of the official output.
    """
    pred_file, gt_file = Path(pred_file), Path(gt_file)
    preds = _json_lines(pred_file, "Fail to load json file of the prediction.")
    gts_list = _json_lines(gt_file, "Fail to load json file of the ground truth.")
    if len(gts_list) != len(preds):
        raise SubmissionError(pred_file, f"We do not get the predictions of all the test tasks "
                                         f"({len(preds)} predictions, {len(gts_list)} GT frames)")
    gts = {}
    for number, g in enumerate(gts_list, start=1):
        if not isinstance(g, dict) or not {"raw_file", "lanes", "h_samples"} <= set(g):
            raise InputError(gt_file, f"line {number}: needs raw_file, lanes and h_samples")
        gts[g["raw_file"]] = g
    accuracy = fp = fn = 0.0
    frames, over_run_time = [], 0
    for number, p in enumerate(preds, start=1):
        if not isinstance(p, dict) or not {"raw_file", "lanes", "run_time"} <= set(p):
            raise SubmissionError(pred_file, f"raw_file or lanes or run_time not in some predictions. (line {number})")
        if p["raw_file"] not in gts:
            raise SubmissionError(pred_file, "Some raw_file from your predictions do not exist in the test tasks. "
                                             f"(line {number}: {p['raw_file']!r})")
        g = gts[p["raw_file"]]
        try:
            a, f_p, f_n = bench(p["lanes"], g["lanes"], g["h_samples"], p["run_time"], max_run_time_ms)
            over_run_time += p["run_time"] > MAX_RUN_TIME_MS
        except Exception:  # the official script maps every scoring failure to this message
            raise SubmissionError(pred_file, f"Format of lanes error. (line {number})") from None
        frames.append([p["raw_file"], a, f_p, f_n])
        accuracy += a
        fp += f_p
        fn += f_n
    n = len(gts)
    out = {"accuracy": accuracy / n, "fp": fp / n, "fn": fn / n, "frames": n, "over_run_time": over_run_time,
           "run_time_rule": "official (200 ms)" if max_run_time_ms == MAX_RUN_TIME_MS else
           "not applied" if max_run_time_ms is None else f"{max_run_time_ms:g} ms"}
    if per_frame:
        out["per_frame"] = frames
    if derived_f1:
        tp = 1.0 - out["fp"]
        precision = tp / (tp + out["fp"]) if tp + out["fp"] else 0.0
        recall = tp / (tp + out["fn"]) if tp + out["fn"] else 0.0
        out["derived_f1_not_official"] = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return out


def official_output(result: dict) -> str:
    """The official script's JSON list of {name, value, order}."""
    return json.dumps([{"name": "Accuracy", "value": result["accuracy"], "order": "desc"},
                       {"name": "FP", "value": result["fp"], "order": "asc"},
                       {"name": "FN", "value": result["fn"], "order": "asc"}])
