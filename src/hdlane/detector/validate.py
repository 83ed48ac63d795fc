"""Scoring a model on a validation manifest during training (checkpoint selection).

The score is the CULane F1 (IoU 0.5, 30-px lanes, the official matching) of the predicted lanes
against the validation lanes, each frame on its own ground-truth canvas, with the post-processing
the run will be evaluated with. Only validation manifests are read (see ``data``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.io import read_table
from ..metrics.culane import counts_at, match_frame
from .data import load_cached, read_val_lanes
from .infer import LanePredictor, sample_rows


class ValidationSet:
    def __init__(self, manifest: str | Path, size: tuple[int, int], cut_top: float,
                 cache_dir: str | Path | None = None, max_bytes: float | None = None):
        self.rows = read_table(manifest, {"lanes": "ground-truth lanes", "gt_width": "canvas width",
                                          "gt_height": "canvas height"}).to_pandas()
        self.cut_top = float(cut_top)
        self.inputs = load_cached(manifest, size, with_labels=False, cut_top=cut_top, cache_dir=cache_dir,
                                  max_bytes=max_bytes)["images"]
        self.gt = [read_val_lanes(t) for t in self.rows["lanes"]]

    def __len__(self) -> int:
        return len(self.rows)

    def score(self, predictor: LanePredictor, post: dict[str, Any], batch: int = 16) -> dict[str, float]:
        results = []
        for start in range(0, len(self), batch):
            rows = self.rows.iloc[start:start + batch]
            sizes = [(int(w), int(h)) for w, h in zip(rows["gt_width"], rows["gt_height"])]
            cuts = [self.cut_top] * len(rows)
            found = predictor.lanes_of_inputs(self.inputs[start:start + batch],
                                              [sample_rows(h, self.cut_top) for _, h in sizes], sizes, cuts, post)
            for k, ((w, h), lanes) in enumerate(zip(sizes, found)):
                results.append(match_frame(self.gt[start + k], [np.array(pts) for _, pts in lanes], w, h))
        counts = counts_at(results, 0.5)
        return {"f1": counts.f1, "precision": counts.precision, "recall": counts.recall, "tp": counts.tp,
                "fp": counts.fp, "fn": counts.fn}
