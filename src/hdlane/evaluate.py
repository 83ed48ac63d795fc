"""Scoring every (experiment run, target) with the benchmarks' own metrics, and the report tables.

``results/metrics.json`` holds, per experiment and target, the per-seed results and their mean and
standard deviation: CULane F1 per category (crossroad: FP only) and total, TuSimple Accuracy / FP /
FN; plus run metadata. ``results/report/tables.md`` prints them shaped like the paper's Table I
(CULane per category) and Table II (TuSimple Acc / FP / FN).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .datasets.culane import CATEGORIES, CATEGORY_TITLES
from .io import read_json, write_text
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


def _mean_sd(values: list[float]) -> dict[str, float]:
    v = np.asarray(values, float)
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if len(v) > 1 else 0.0, "n": int(len(v))}


def collect_metrics(runs: Sequence[dict[str, Any]], evaluation_paths: Sequence[str | Path],
                    train_logs: dict[str, str | Path]) -> dict[str, Any]:
    """experiment -> target -> {seeds: {seed: result}, summary: mean/sd of the headline numbers}."""
    out: dict[str, Any] = {}
    for run, path in zip(runs, evaluation_paths):
        result = read_json(path)
        log = read_json(train_logs[run["id"]])
        entry = out.setdefault(run["experiment"], {}).setdefault(run["target"], {"runs": {}})
        entry["runs"][run["id"]] = {"seed": run["seed"], "trained_on": run["train_domain"], "result": result,
                                    "train_seconds": log["train_seconds"], "train_images": log["images"],
                                    "device": log["device"]}
    for experiment in out.values():
        for entry in experiment.values():
            results = [r["result"] for r in entry["runs"].values()]
            if results[0]["kind"] == "culane":
                summary = {"total_f1": _mean_sd([r["total"]["f1"] for r in results])}
                for c in CATEGORIES:
                    key = "fp" if c == "cross" else "f1"
                    summary[f"{c}_{key}"] = _mean_sd([r["categories"][c][key] for r in results if c in r["categories"]])
            else:
                summary = {k: _mean_sd([r[k] for r in results]) for k in ("accuracy", "fp", "fn")}
            entry["summary"] = summary
    return out


def _fmt(stat: dict[str, float], scale: float = 100.0, digits: int = 1) -> str:
    if stat["n"] > 1:
        return f"{stat['mean'] * scale:.{digits}f} ± {stat['sd'] * scale:.{digits}f}"
    return f"{stat['mean'] * scale:.{digits}f}"


def tables_markdown(experiments: dict[str, Any]) -> str:
    lines = ["# Results", ""]
    culane = [(e, t, d) for e, targets in experiments.items() for t, d in targets.items()
              if "total_f1" in d["summary"]]
    tusimple = [(e, t, d) for e, targets in experiments.items() for t, d in targets.items()
                if "accuracy" in d["summary"]]
    if culane:
        lines += ["## Table I — CULane-layout target: F1 (%) per category, crossroad as FP count", ""]
        head = ["experiment", "target"] + [CATEGORY_TITLES[c] + (" (FP)" if c == "cross" else "") for c in CATEGORIES] + ["Total"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for e, t, d in culane:
            s = d["summary"]
            cells = [_fmt(s[f"{c}_fp"], 1.0, 0) if c == "cross" else _fmt(s[f"{c}_f1"]) for c in CATEGORIES]
            lines.append("| " + " | ".join([e, t] + cells + [_fmt(s["total_f1"])]) + " |")
        lines.append("")
    if tusimple:
        lines += ["## Table II — TuSimple-layout target: Accuracy, FP, FN (%)", ""]
        lines += ["| experiment | target | Accuracy | FP | FN |", "|---|---|---|---|---|"]
        for e, t, d in tusimple:
            s = d["summary"]
            lines.append(f"| {e} | {t} | {_fmt(s['accuracy'])} | {_fmt(s['fp'])} | {_fmt(s['fn'])} |")
        lines.append("")
    lines.append("Mean ± sd over seeds where an experiment has several. Model selection never used a test split.")
    return "\n".join(lines) + "\n"


def write_report(runs: Sequence[dict[str, Any]], evaluation_paths: Sequence[str | Path], train_logs: dict[str, str],
                 out_tables: str | Path) -> dict[str, Any]:
    experiments = collect_metrics(runs, evaluation_paths, train_logs)
    write_text(out_tables, tables_markdown(experiments))
    return experiments
