"""Scoring one (experiment run, target) with the benchmark's own metric: CULane F1 per category
(crossroad: FP only) and total, or TuSimple Accuracy / FP / FN. The report tables built from these
results are in ``hdlane.results``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .metrics.culane import evaluate_culane_lists
from .metrics.tusimple import evaluate_tusimple


def evaluate_target(kind: str, target_root: str | Path, predictions: str | Path, workers: int = 1) -> dict[str, Any]:
    target_root, predictions = Path(target_root), Path(predictions)
    if kind == "culane":
        result = evaluate_culane_lists([target_root / "list" / "test_split"], target_root, predictions, workers=workers)
        return {"kind": kind, "total": result["total"], "categories": result["categories"],
                "opencv": result["opencv"]}
    result = evaluate_tusimple(predictions / "predictions.json", target_root / "test_label.json")
    return {"kind": kind, **result}
