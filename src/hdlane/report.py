"""Report pieces: lane statistics of a mask set (the paper's Fig. 2a), and metrics.json."""

from __future__ import annotations

import platform
from pathlib import Path
from typing import Any

import numpy as np

from .io import atomic_path, read_table, write_json


def lane_statistics(lanes_path: str | Path, frames_path: str | Path) -> dict[str, Any]:
    lanes = read_table(lanes_path, {"frame_id": "frame", "curvature_per_m": "lane curvature"}).to_pandas()
    frames = read_table(frames_path, {"n_lanes": "lanes per frame"}).to_pandas()
    counts = frames["n_lanes"].to_numpy()
    kappa = lanes["curvature_per_m"].to_numpy(dtype=float)
    kappa = kappa[np.isfinite(kappa)]
    hist = {int(k): int((counts == k).sum()) for k in range(int(counts.max(initial=0)) + 1)}
    return {
        "frames": int(len(frames)),
        "lanes": int(len(lanes)),
        "frames_without_lanes": int((counts == 0).sum()),
        "lane_count_histogram": hist,
        "lanes_per_slot": {int(s): int(n) for s, n in lanes["slot"].value_counts().sort_index().items()},
        "abs_curvature_per_m": {
            "median": float(np.median(np.abs(kappa))) if len(kappa) else float("nan"),
            "p95": float(np.percentile(np.abs(kappa), 95)) if len(kappa) else float("nan"),
            "max": float(np.abs(kappa).max()) if len(kappa) else float("nan"),
        },
    }


def plot_lane_statistics(lanes_path: str | Path, frames_path: str | Path, out_png: str | Path, title: str,
                         curvature_bins: int = 30) -> None:
    """Lane-count and curvature histograms of a mask set, side by side (like the paper's Fig. 2a)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lanes = read_table(lanes_path).to_pandas()
    frames = read_table(frames_path).to_pandas()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.2))
    counts = frames["n_lanes"].to_numpy()
    values = np.arange(0, max(int(counts.max(initial=0)), 4) + 1)
    ax1.bar(values, [(counts == v).sum() for v in values], color="#4477aa")
    ax1.set_xlabel("lanes per frame")
    ax1.set_ylabel("frames")
    ax1.set_xticks(values)
    kappa = lanes["curvature_per_m"].to_numpy(dtype=float)
    kappa = kappa[np.isfinite(kappa)]
    ax2.hist(kappa * 1000.0, bins=curvature_bins, color="#cc6677")
    ax2.set_xlabel("lane curvature (1/km, > 0 bends left)")
    ax2.set_ylabel("lanes")
    fig.suptitle(f"{title}: {len(frames)} frames, {len(lanes)} lanes")
    fig.tight_layout()
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def run_metadata(config_hash: str, seed: int) -> dict[str, Any]:
    import numpy
    import pyarrow

    from . import __version__

    return {"hdlane_version": __version__, "config_hash": config_hash, "seed": seed,
            "python": platform.python_version(), "numpy": numpy.__version__, "pyarrow": pyarrow.__version__}


def write_metrics(out: str | Path, statistics: dict[str, dict[str, Any]], experiments: dict[str, Any],
                  metadata: dict[str, Any]) -> None:
    """``results/metrics.json``: run metadata, the data each domain produced, and one entry per
    experiment x target (filled by the evaluation stage once detectors exist)."""
    write_json(out, {"run": metadata, "data": statistics, "experiments": experiments})
