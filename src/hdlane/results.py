"""The results of all runs: ``results/metrics.json`` and the Markdown tables of the report.

``results/metrics.json`` holds, per experiment and target, the per-seed results and their mean and
standard deviation: CULane F1 per category (crossroad: FP only) and total, TuSimple Accuracy / FP /
FN; plus run metadata. ``results/report/tables.md`` prints them shaped like the paper's Table I
(CULane per category) and Table II (TuSimple Acc / FP / FN), the selection ablation (Table III),
the K_image ablation (Fig. 4, also plotted) and a paragraph, generated from the numbers, on which
of the paper's claims hold on this benchmark.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .datasets.culane import CATEGORIES, CATEGORY_TITLES
from .io import read_json, write_text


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


def headline(experiments: dict[str, Any], experiment: str, kind: str) -> dict[str, float] | None:
    """The headline number of an experiment on the first target of a kind: CULane total F1 or
    TuSimple accuracy (mean/sd/n), None when it was not run."""
    key = "total_f1" if kind == "culane" else "accuracy"
    for target, entry in experiments.get(experiment, {}).items():
        if key in entry["summary"]:
            return entry["summary"][key]
    return None


def _target_of_kind(experiments: dict[str, Any], kind: str) -> str | None:
    key = "total_f1" if kind == "culane" else "accuracy"
    for targets in experiments.values():
        for target, entry in targets.items():
            if key in entry["summary"]:
                return target
    return None


def ablation_markdown(experiments: dict[str, Any], table3: Sequence[str], fig4: dict[str, str]) -> str:
    lines = []
    rows = [e for e in table3 if e in experiments]
    if rows:
        lines += ["## Table III — selection ablation (what the detector is trained on)", "",
                  "| experiment | CULane Total F1 | Normal | Curve | TuSimple Acc | FP | FN |",
                  "|---|---|---|---|---|---|---|"]
        for e in rows:
            cells = ["–"] * 6
            for entry in experiments[e].values():
                sm = entry["summary"]
                if "total_f1" in sm:
                    cells[0:3] = [_fmt(sm["total_f1"]), _fmt(sm["normal_f1"]), _fmt(sm["curve_f1"])]
                elif "accuracy" in sm:
                    cells[3:6] = [_fmt(sm["accuracy"]), _fmt(sm["fp"]), _fmt(sm["fn"])]
            lines.append("| " + " | ".join([e] + cells) + " |")
        lines.append("")
    points = [(label.replace("_", " "), e) for label, e in fig4.items() if e in experiments]
    if points:
        lines += ["## Fig. 4 — images kept per scene (random 10 of the candidates vs diverse 2 / 5 / 10)", "",
                  "| selection | experiment | CULane Total F1 | TuSimple Acc |", "|---|---|---|---|"]
        for label, e in points:
            cu, ts = headline(experiments, e, "culane"), headline(experiments, e, "tusimple")
            lines.append(f"| {label} | {e} | {_fmt(cu) if cu else '–'} | {_fmt(ts) if ts else '–'} |")
        lines += ["", "Plot: `fig4_selection_size.png`.", ""]
    return "\n".join(lines)


def fig4_plot(experiments: dict[str, Any], fig4: dict[str, str], out: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .io import atomic_path

    labels = [label for label, e in fig4.items() if e in experiments]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, kind, title in zip(axes, ("culane", "tusimple"), ("CULane-like: total F1 (%)", "TuSimple-like: accuracy (%)")):
        means, sds = [], []
        for label in labels:
            h = headline(experiments, fig4[label], kind)
            means.append(100 * h["mean"] if h else np.nan)
            sds.append(100 * h["sd"] if h else 0.0)
        colours = ["#999999" if "random" in label else "#3465a4" for label in labels]
        ax.bar(range(len(labels)), means, yerr=sds, color=colours, capsize=3)
        ax.set_xticks(range(len(labels)), [label.replace("_", " ") for label in labels])
        ax.set_title(title)
        finite = [m for m in means if np.isfinite(m)]
        if finite:
            ax.set_ylim(max(0, min(finite) - 10), max(finite) + 5)
    fig.suptitle("Effect of the number of selected images per scene (Fig. 4)")
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def _claim(a: dict | None, b: dict | None, text: str) -> str | None:
    """'holds' / 'does not hold' / 'within seed noise' for 'a > b', from means and seed sds."""
    if a is None or b is None:
        return None
    diff = 100 * (a["mean"] - b["mean"])
    noise = 100 * float(np.hypot(a["sd"], b["sd"]))
    several = a["n"] > 1 and b["n"] > 1
    if several and abs(diff) <= noise:
        verdict = "within seed noise"
    elif abs(diff) < 0.05:
        verdict = "no difference"
    else:
        verdict = "holds" if diff > 0 else "does not hold"
    detail = f"{diff:+.1f} points" + (f", seed sd {noise:.1f}" if several else ", one seed each")
    return f"- {text}: **{verdict}** ({detail})."


def claims_paragraph(experiments: dict[str, Any], fig4: dict[str, str] | None = None) -> str:
    """Which of the paper's claims hold here, stated from the numbers only."""
    lines = ["## Which of the paper's claims hold on this benchmark", ""]
    fig4 = fig4 or {}
    r10, d2, d5, d10 = (fig4.get(k) or "" for k in ("random_10", "diverse_2", "diverse_5", "diverse_10"))
    cu, ts = _target_of_kind(experiments, "culane"), _target_of_kind(experiments, "tusimple")
    checks = []
    for kind, metric in (("culane", "CULane-like total F1"), ("tusimple", "TuSimple-like accuracy")):
        h = lambda e: headline(experiments, e, kind)  # noqa: E731
        checks += [
            _claim(h("ours"), h("source_only"), f"{metric}: painted diverse scenes beat the source photos"),
            _claim(h("ours"), h("random"), f"{metric}: diverse scenes + images beat random scenes + images"),
            _claim(h("scenes_only"), h("random"), f"{metric}: diverse scenes alone beat random"),
            _claim(h("images_only"), h("random"), f"{metric}: diverse images alone beat random"),
            _claim(h(d10), h(r10), f"{metric}: diverse 10 images per scene beat random 10"),
        ]
        k5, k2, k10 = h(d5), h(d2), h(d10)
        if k5 and k2 and k10:
            best = max((k2["mean"], "2"), (k5["mean"], "5"), (k10["mean"], "10"))[1]
            checks.append(f"- {metric}: K_image = 5 is best among 2 / 5 / 10: "
                          f"**{'holds' if best == '5' else 'does not hold'}** (best here: {best}).")
        up, ours = h("target_only"), h("ours")
        if up and ours:
            checks.append(f"- {metric}: the target-trained upper bound is {100 * (up['mean'] - ours['mean']):+.1f} "
                          "points from ours.")
    checks = [c for c in checks if c]
    if not checks:
        return ""
    lines += checks
    lines += ["", f"Targets: {cu or '–'} (CULane layout), {ts or '–'} (TuSimple layout). Statements are generated from "
              "the means above; a difference smaller than the seeds' spread is reported as noise. The embedded "
              "world is a stylised renderer and the generator a CPU-sized OASIS, so these numbers test the "
              "framework, not the paper's absolute figures.", ""]
    return "\n".join(lines)


def write_report(runs: Sequence[dict[str, Any]], evaluation_paths: Sequence[str | Path], train_logs: dict[str, str],
                 out_tables: str | Path, table3: Sequence[str] = (), fig4: dict[str, str] | None = None,
                 out_fig4: str | Path | None = None) -> dict[str, Any]:
    experiments = collect_metrics(runs, evaluation_paths, train_logs)
    text = tables_markdown(experiments)
    text += "\n" + ablation_markdown(experiments, table3, fig4 or {}) + "\n" + claims_paragraph(experiments, fig4)
    write_text(out_tables, text)
    if out_fig4 is not None:
        fig4_plot(experiments, fig4 or {}, out_fig4)
    return experiments
