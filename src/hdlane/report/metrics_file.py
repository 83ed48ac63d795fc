"""``results/metrics.json``: what a run produced and how every experiment scored, in one file."""

from __future__ import annotations

import platform
from pathlib import Path
from typing import Any, Sequence

import numpy
import pyarrow

from .. import __version__
from ..core.io import read_json, write_json
from ..experiments import painting_parts
from ..structure.scene_set import scene_set_share
from .tables import write_report


def run_metadata(config_hash: str, seed: int) -> dict[str, Any]:
    return {"hdlane_version": __version__, "config_hash": config_hash, "seed": seed,
            "python": platform.python_version(), "numpy": numpy.__version__, "pyarrow": pyarrow.__version__}


def write_metrics(out: str | Path, statistics: dict[str, dict[str, Any]], experiments: dict[str, Any],
                  metadata: dict[str, Any], comparisons: list[dict[str, Any]] | None = None,
                  transfer: dict[str, Any] | None = None, painters: dict[str, Any] | None = None) -> None:
    """``results/metrics.json``: run metadata, the data each domain produced, one entry per
    experiment x target, every stated comparison with its paired-bootstrap interval, each
    experiment's painting → photo transfer (:func:`hdlane.report.comparisons.transfer`), and for
    rows that retrain their painter the painters' means and the spread split
    (:func:`hdlane.report.comparisons.painter_spread`)."""
    write_json(out, {"run": metadata, "data": statistics, "experiments": experiments,
                     "comparisons": comparisons or [], "transfer": transfer or {}, "painters": painters or {}})


def write_run_metrics(out_metrics: str | Path, out_tables: str | Path, out_fig4: str | Path, *,
                      domains: Sequence[str], statistics_files: Sequence[str | Path], gap_file: str | Path,
                      selection_files: Sequence[str | Path], session_files: Sequence[str | Path],
                      scene_files: Sequence[str | Path], paintings: Sequence[str],
                      generator_summaries: Sequence[str | Path], surroundings_files: Sequence[str | Path],
                      runs: Sequence[dict[str, Any]], evaluation_files: Sequence[str | Path],
                      train_logs: dict[str, str], selection_ablation: Sequence[str], fig4: dict[str, str],
                      table3: Sequence[str], seed: int, config_hash: str) -> None:
    """The report's end: ``tables.md`` and its Fig. 4 (:func:`hdlane.report.tables.write_report`),
    then ``metrics.json`` with what each source domain produced — its lane statistics, the scene
    selection's objective, its sessions, the share of its masks the scene set holds, and each of
    its generators' last training losses and painted-surroundings quality (a benchmark source has
    no lane statistics of its own: its entry holds its generators only)."""
    statistics = {d: read_json(p) for d, p in zip(domains, statistics_files)}
    statistics["domain_gap"] = read_json(gap_file)
    for d, sel, sessions, scenes in zip(domains, selection_files, session_files, scene_files):
        statistics[d]["selection"] = read_json(sel)["objective"]
        statistics[d]["sessions"] = read_json(sessions)
        statistics[d]["scene_set"] = scene_set_share(scenes)
    surroundings = {}
    for painting, summary_file, quality_file in zip(paintings, generator_summaries, surroundings_files):
        summary = read_json(summary_file)
        surroundings[painting] = read_json(quality_file)
        statistics.setdefault(painting_parts(painting)[0], {}).setdefault("generators", {})[painting] = {
            "iterations": summary["iterations"], "history": summary["history"][-1:],
            "quality": surroundings[painting]}
    experiments, stated, transfer, painters = write_report(runs, list(evaluation_files), train_logs, out_tables,
                                                 selection_ablation, fig4, out_fig4, seed=seed,
                                                 surroundings=surroundings, table3=table3,
                                                 scene_sets={d: statistics[d]["scene_set"] for d in domains})
    write_metrics(out_metrics, statistics, experiments=experiments, comparisons=stated, transfer=transfer,
                  painters=painters, metadata=run_metadata(config_hash, seed))
