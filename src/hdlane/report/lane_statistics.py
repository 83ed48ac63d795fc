"""Lane statistics of a mask set (the paper's Fig. 2a): lanes per frame, curvature and slope
histograms, as numbers (``lane_statistics.json``) and a plot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.io import read_table
from .figures import pyplot, save_figure


def lane_statistics(lanes_path: str | Path, frames_path: str | Path) -> dict[str, Any]:
    lanes = read_table(lanes_path, {"frame_id": "frame", "curvature_per_m": "lane curvature"}).to_pandas()
    frames = read_table(frames_path, {"n_lanes": "lanes per frame"}).to_pandas()
    counts = frames["n_lanes"].to_numpy()
    curvature = lanes["curvature_per_m"].to_numpy(dtype=float)
    curvature = curvature[np.isfinite(curvature)]
    hist = {int(k): int((counts == k).sum()) for k in range(int(counts.max(initial=0)) + 1)}
    return {
        "frames": int(len(frames)),
        "lanes": int(len(lanes)),
        "frames_without_lanes": int((counts == 0).sum()),
        "lane_count_histogram": hist,
        "lanes_per_slot": {int(s): int(n) for s, n in lanes["slot"].value_counts().sort_index().items()},
        "abs_curvature_per_m": {
            "median": float(np.median(np.abs(curvature))) if len(curvature) else float("nan"),
            "p95": float(np.percentile(np.abs(curvature), 95)) if len(curvature) else float("nan"),
            "max": float(np.abs(curvature).max()) if len(curvature) else float("nan"),
        },
    }


def plot_lane_statistics(lanes_path: str | Path, frames_path: str | Path, out_png: str | Path, title: str,
                         curvature_bins: int = 30) -> None:
    """Lane-count and curvature histograms of a mask set, side by side (like the paper's Fig. 2a)."""
    plt = pyplot()

    lanes = read_table(lanes_path).to_pandas()
    frames = read_table(frames_path).to_pandas()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.2))
    counts = frames["n_lanes"].to_numpy()
    values = np.arange(0, max(int(counts.max(initial=0)), 4) + 1)
    ax1.bar(values, [(counts == v).sum() for v in values], color="#4477aa")
    ax1.set_xlabel("lanes per frame")
    ax1.set_ylabel("frames")
    ax1.set_xticks(values)
    curvature = lanes["curvature_per_m"].to_numpy(dtype=float)
    curvature = curvature[np.isfinite(curvature)]
    ax2.hist(curvature * 1000.0, bins=curvature_bins, color="#cc6677")
    ax2.set_xlabel("lane curvature (1/km, > 0 bends left)")
    ax2.set_ylabel("lanes")
    fig.suptitle(f"{title}: {len(frames)} frames, {len(lanes)} lanes")
    save_figure(fig, out_png, dpi=110)
