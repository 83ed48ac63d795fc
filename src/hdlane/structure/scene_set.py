"""The diverse scene set: Algorithm 1 on the scene distance picks K_scene masks (the
``selected_scenes`` manifest), the structure report draws and scores the choice, and the share of
the source's masks the set holds is reported with every run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from ..core.errors import InputError
from ..core.io import read_image, read_table, write_json, write_png, write_table, write_text
from ..labels import label_colours
from ..report.figures import pyplot, save_figure
from ..selection.core_set import SubsetRows, objective, select_diverse
from ..splits import held_out
from .distance import SceneDistance, open_distances

MANIFEST_COLUMNS = "rank, frame_id, frame_index, marginal_gain, objective, method, parameters (JSON)"


def select_scenes(block_paths: Sequence[str | Path] | None, k: int, method: str, seed: int, out_parquet: str | Path,
                  out_csv: str | Path, parameters: dict[str, Any], eigenlanes_path: str | Path | None = None,
                  frames_path: str | Path | None = None, kappa: float | str = "auto", workers: int = 1,
                  all_frames_path: str | Path | None = None, holdout: dict[str, Any] | None = None
                  ) -> dict[str, Any]:
    """The selected-scene manifest: ``rank, frame_id, frame_index, marginal_gain, objective, method,
    parameters``; objective is the sum of pairwise distances of the first ``rank`` picks.
    Distances come from the stored blocks, or (no blocks) on demand from the eigenlanes.

    With ``holdout`` the held-out source frames (:func:`hdlane.splits.held_out` over every frame of
    ``all_frames_path``, as the detector's validation split is drawn) are not in the pool: no
    training set may hold a frame its runs are validated on. ``frame_index`` stays the position in
    the whole table."""
    matrix = open_distances(block_paths, eigenlanes_path, frames_path, kappa, seed)
    if isinstance(matrix, SceneDistance):
        matrix.workers = workers
    pool = np.arange(matrix.n)
    if holdout is not None:
        if all_frames_path is None:
            raise ValueError("a holdout needs the table of every frame it is drawn over")
        every = read_table(all_frames_path, {"frame_id": "frame id"}).column("frame_id").to_pylist()
        held = held_out(every, holdout)
        pool = np.array([i for i, f in enumerate(matrix.frame_ids) if f not in held], dtype=np.int64)
    if k > len(pool):
        raise InputError("structure.K_scene", f"{k} is larger than the number of masks with lanes outside the "
                                              f"held-out frames ({len(pool)} of {matrix.n})")
    picked, gains = select_diverse(SubsetRows(matrix, pool) if holdout is not None else matrix, k, method=method,
                                   seed=seed, return_gains=True)
    chosen = pool[np.asarray(picked, dtype=np.int64)]
    params = json.dumps({**parameters, "K_scene": k, "method": method, "seed": seed, "kappa": matrix.kappa,
                         "holdout": holdout, "pool": int(len(pool))}, sort_keys=True)
    df = pd.DataFrame({"rank": np.arange(1, len(chosen) + 1, dtype=np.int32),
                       "frame_id": [matrix.frame_ids[c] for c in chosen],
                       "frame_index": np.asarray(chosen, np.int32),
                       "marginal_gain": gains, "objective": np.cumsum(gains),
                       "method": method, "parameters": params})
    write_table(out_parquet, pa.Table.from_pandas(df, preserve_index=False))
    write_text(out_csv, df.to_csv(index=False, float_format="%.6f"))
    return {"selected": len(chosen), "pool": int(len(pool)), "objective": float(df["objective"].iloc[-1])}


ON_DEMAND_REPORT_BUDGET = 2e8  # row entries the report may recompute per curve point without a table


def structure_report(block_paths: Sequence[str | Path] | None, manifest_path: str | Path, lanes_path: str | Path,
                     frames_path: str | Path, out_objective: str | Path, out_histograms: str | Path,
                     out_grid: str | Path, out_json: str | Path, random_repeats: int = 10,
                     eigenlanes_path: str | Path | None = None, kappa: float | str = "auto", seed: int = 0
                     ) -> dict[str, Any]:
    """Objective of each method vs K, selected-vs-all lane statistics, and a grid of selected masks."""
    plt = pyplot()

    matrix = open_distances(block_paths, eigenlanes_path, frames_path, kappa, seed)
    manifest = read_table(manifest_path).to_pandas()
    k_sel = len(manifest)
    ks = sorted({int(v) for v in np.unique(np.geomspace(2, min(max(2 * k_sel, 4), matrix.n), 8).round())})
    methods = ["greedy", "greedy_swap", "literal", "kcenter"]
    skipped = {}
    if isinstance(matrix, SceneDistance) and matrix.n * max(ks) > ON_DEMAND_REPORT_BUDGET:
        # Without a table every row is recomputed: keep the curves whose cost stays near the selection's.
        for method in ("greedy_swap", "literal", "kcenter"):
            skipped[method] = "too costly without a stored table (structure.distances = on_demand)"
        methods = ["greedy"]
        random_repeats = min(random_repeats, 3)
    curves: dict[str, Any] = {}
    for method in methods:
        curves[method] = [objective(matrix, select_diverse(matrix, k, method=method)) for k in ks]
    rand = np.array([[objective(matrix, select_diverse(matrix, k, method="random", seed=s)) for k in ks]
                     for s in range(random_repeats)])
    curves["random_mean"], curves["random_sd"] = rand.mean(0).tolist(), rand.std(0).tolist()
    fig, ax = plt.subplots(figsize=(6, 4))
    for method in methods:
        ax.plot(ks, curves[method], marker="o", label=method)
    ax.errorbar(ks, curves["random_mean"], yerr=curves["random_sd"], marker="s", label="random (mean ± sd)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("K (selected masks)")
    ax.set_ylabel("sum of pairwise scene distances")
    ax.set_title("Selection objective by method")
    ax.legend(fontsize=8)
    save_figure(fig, out_objective, dpi=100)

    lanes = read_table(lanes_path).to_pandas()
    frames = read_table(frames_path).to_pandas()
    selected = set(manifest["frame_id"])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.2))
    counts_all = frames["n_lanes"].to_numpy()
    counts_sel = frames[frames["frame_id"].isin(selected)]["n_lanes"].to_numpy()
    values = np.arange(0, 5)
    a1.bar(values - 0.2, [(counts_all == v).mean() for v in values], 0.4, label="all masks")
    a1.bar(values + 0.2, [(counts_sel == v).mean() for v in values], 0.4, label=f"selected (K={k_sel})")
    a1.set_xlabel("lanes per frame")
    a1.set_ylabel("share of frames")
    a1.legend(fontsize=8)
    k_all = lanes["curvature_per_m"].to_numpy(float) * 1000
    k_sel_v = lanes[lanes["frame_id"].isin(selected)]["curvature_per_m"].to_numpy(float) * 1000
    bins = np.linspace(np.nanmin(k_all), np.nanmax(k_all), 25) if np.isfinite(k_all).any() else 10
    a2.hist(k_all[np.isfinite(k_all)], bins=bins, density=True, alpha=0.6, label="all masks")
    a2.hist(k_sel_v[np.isfinite(k_sel_v)], bins=bins, density=True, alpha=0.6, label="selected")
    a2.set_xlabel("lane curvature (1/km)")
    if np.isfinite(k_all).any():
        a2.legend(fontsize=8)
    else:  # a benchmark source: image labels carry no metric geometry
        a2.text(0.5, 0.5, "no lane curvature: these masks come from\nimage labels, not a map", ha="center",
                va="center", transform=a2.transAxes)
    save_figure(fig, out_histograms, dpi=100)

    base = Path(frames_path).parent
    paths = frames.set_index("frame_id")["mask"]
    colours = label_colours()
    tiles = []
    for fid in manifest["frame_id"][:24]:
        m = read_image(base / paths[fid])
        tile = cv2.resize(colours[m], (192, 64), interpolation=cv2.INTER_NEAREST)
        tiles.append(cv2.copyMakeBorder(tile, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=(90, 90, 90)))
    while len(tiles) % 6:
        tiles.append(np.zeros_like(tiles[0]))
    write_png(out_grid, np.vstack([np.hstack(tiles[i:i + 6]) for i in range(0, len(tiles), 6)]))
    summary = {"K": ks, "objective": curves, "skipped_methods": skipped, "lane_count_share_all": [float((counts_all == v).mean()) for v in values],
               "lane_count_share_selected": [float((counts_sel == v).mean()) for v in values],
               "abs_curvature_per_km_median_all": float(np.nanmedian(np.abs(k_all))),
               "abs_curvature_per_km_median_selected": float(np.nanmedian(np.abs(k_sel_v)))}
    write_json(out_json, summary)
    return summary


def scene_set_share(manifest_path: str | Path) -> dict[str, Any]:
    """How large the diverse scene set is against the pool it was drawn from (the masks with lanes
    outside the held-out frames): ``K_scene``, ``pool`` and their ratio, read from the manifest."""
    manifest = read_table(manifest_path, {"parameters": "selection parameters"}).to_pandas()
    params = json.loads(manifest["parameters"].iloc[0])
    pool = params.get("pool")
    return {"K_scene": int(len(manifest)), "pool": pool, "share": len(manifest) / pool if pool else None}
