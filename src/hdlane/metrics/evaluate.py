"""Scoring one (experiment run, target) with the benchmark's own metric: CULane F1 per category
(crossroad: FP only) and total, or TuSimple Accuracy / FP / FN. The result also keeps every test
frame's own counts (``frames``), so the report can resample frames for paired bootstrap intervals
and the error analysis can rank frames. The report tables built from these results are in
``hdlane.report.comparisons``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .culane import evaluate_culane_lists
from .tusimple import evaluate_tusimple

CULANE_IOU = 0.5


def evaluate_target(kind: str, target_root: str | Path, predictions: str | Path, workers: int = 1) -> dict[str, Any]:
    """Official totals plus per-frame records: CULane ``[entry, category, n_gt, n_pred, tp]`` (tp at
    IoU 0.5), TuSimple ``[raw_file, accuracy, fp, fn]``."""
    target_root, predictions = Path(target_root), Path(predictions)
    if kind == "culane":
        result = evaluate_culane_lists([target_root / "list" / "test_split"], target_root, predictions,
                                       iou=CULANE_IOU, workers=workers, per_frame=True)
        return {"kind": kind, "total": result["total"], "categories": result["categories"],
                "opencv": result["opencv"], "frames": result["per_frame"]}
    # Without TuSimple's 200 ms latency rule: run times measured on cores shared with other jobs
    # depend on the machine's load (the same predictions scored 33 vs 11 % accuracy in two runs);
    # the frames over 200 ms are still counted (over_run_time).
    result = evaluate_tusimple(predictions / "predictions.json", target_root / "test_label.json", per_frame=True,
                               max_run_time_ms=None)
    frames = result.pop("per_frame")
    return {"kind": kind, **result, "n_frames": result["frames"], "frames": frames}
