"""Scoring one (experiment run, target) with the benchmark's own metric: CULane F1 per category
(crossroad: FP only) and total, or TuSimple Accuracy / FP / FN. The result also keeps every test
frame's own counts (``frames``), so the report can resample frames for paired bootstrap intervals
and the error analysis can rank frames. The report tables built from these results are in
``hdlane.results``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2

from .datasets.culane import category_lists, read_list
from .metrics.culane import score_frames, summarize
from .metrics.tusimple import evaluate_tusimple

CULANE_IOU = 0.5


def evaluate_target(kind: str, target_root: str | Path, predictions: str | Path, workers: int = 1) -> dict[str, Any]:
    """Official totals plus per-frame records: CULane ``[entry, category, n_gt, n_pred, tp]`` (tp at
    IoU 0.5), TuSimple ``[raw_file, accuracy, fp, fn]``."""
    target_root, predictions = Path(target_root), Path(predictions)
    if kind == "culane":
        categories, everything, frames = {}, [], []
        for name, path in category_lists(target_root / "list" / "test_split").items():
            entries = read_list(path)
            results, _ = score_frames(entries, target_root, predictions, workers=workers)
            categories[name] = summarize(results, CULANE_IOU, False)
            everything.extend(results)
            frames += [[e, name, r.n_gt, r.n_pred, int((r.matched_iou > CULANE_IOU).sum())]
                       for e, r in zip(entries, results)]
        return {"kind": kind, "total": summarize(everything, CULANE_IOU, False), "categories": categories,
                "opencv": cv2.__version__, "frames": frames}
    result = evaluate_tusimple(predictions / "predictions.json", target_root / "test_label.json", per_frame=True)
    frames = result.pop("per_frame")
    return {"kind": kind, **result, "n_frames": result["frames"], "frames": frames}
