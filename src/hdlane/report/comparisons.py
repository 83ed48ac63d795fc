"""The numbers behind the report: per experiment and target the per-seed results with their mean
and standard deviation (CULane F1 per category and total, TuSimple accuracy / FP / FN), the stated
comparisons with paired-bootstrap intervals over test frames and seeds, and painting → photo
transfer (each run's F1 on the held-out source photos over ``source_only``'s)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..core.io import read_json
from ..datasets.culane import CATEGORIES


def _mean_sd(values: list[float]) -> dict[str, float]:
    v = np.asarray(values, float)
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if len(v) > 1 else 0.0, "n": int(len(v))}


def collect_metrics(runs: Sequence[dict[str, Any]], evaluation_paths: Sequence[str | Path],
                    train_logs: dict[str, str | Path]) -> dict[str, Any]:
    """experiment -> target -> {runs: {run: result + training record}, summary: mean/sd of the
    headline numbers}. Per-frame records stay in the evaluation files (they feed the bootstrap)."""
    out: dict[str, Any] = {}
    for run, path in zip(runs, evaluation_paths):
        result = {k: v for k, v in read_json(path).items() if k != "frames"}
        log = read_json(train_logs[run["id"]])
        entry = out.setdefault(run.get("label", run["experiment"]), {}).setdefault(run["target"], {"runs": {}})
        entry["runs"][run["id"]] = {
            "experiment": run["experiment"], "detector": run.get("detector"), "seed": run["seed"],
            "painter_seed": run.get("painter_seed"), "painting": run.get("painting"),
            "trained_on": run["train_domain"], "validated_on": run.get("val_domain"),
            "result": result, "train_seconds": log["train_seconds"], "train_images": log["images"],
            "steps": log["steps"], "batch_size": log["batch_size"], "images_seen": log["images_seen"],
            "selected_step": log["selected_step"], "selected_val_f1": log["selected_val"]["f1"],
            "distinct_masks": log.get("distinct_masks"), "distinct_sessions": log.get("distinct_sessions"),
            "augment": log.get("augment", []), "adapt": log.get("adapt"),
            "uses_target_images": bool(run.get("adapt")) or run.get("train") == "target",
            "device": log["device"], "precision": log["precision"], "channels_last": log["channels_last"]}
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


def _frame_table(result: dict[str, Any]) -> tuple[list[str], np.ndarray]:
    """Frame names and per-frame numbers: CULane (n_gt, n_pred, tp), TuSimple (accuracy, fp, fn)."""
    frames = result["frames"]
    if result["kind"] == "culane":
        return [f[0] for f in frames], np.array([[f[2], f[3], f[4]] for f in frames], float).reshape(-1, 3)
    return [f[0] for f in frames], np.array([[f[1], f[2], f[3]] for f in frames], float).reshape(-1, 3)


def headline_of_samples(kind: str, table: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The official headline number recomputed on resampled frames: ``idx`` (B, n) frame indices
    -> (B,) CULane total F1 from the summed counts, or TuSimple accuracy (mean of frame accuracies)."""
    if kind == "culane":
        n_gt, n_pred, tp = (table[:, k][idx].sum(axis=1) for k in range(3))
        precision = np.divide(tp, n_pred, out=np.zeros_like(tp), where=n_pred > 0)
        recall = np.divide(tp, n_gt, out=np.zeros_like(tp), where=n_gt > 0)
        denom = precision + recall
        return np.divide(2 * precision * recall, denom, out=np.zeros_like(denom), where=denom > 0)
    return table[:, 0][idx].mean(axis=1)


def _groups(n: int, groups: Sequence[Any] | None) -> list[np.ndarray]:
    """Run indices per group (a painter's runs), in first-seen order; None: one group of all runs."""
    if groups is None:
        return [np.arange(n)]
    if len(groups) != n:
        raise ValueError("paired_bootstrap needs one group name per run")
    keys = list(dict.fromkeys(groups))
    return [np.array([i for i, g in enumerate(groups) if g == k]) for k in keys]


def paired_bootstrap(results_a: Sequence[dict[str, Any]], results_b: Sequence[dict[str, Any]], n_boot: int = 2000,
                     seed: int = 0, level: float = 0.95, groups_a: Sequence[Any] | None = None,
                     groups_b: Sequence[Any] | None = None) -> dict[str, Any]:
    """Difference a - b of the headline number (CULane total F1 or TuSimple accuracy), each side the
    mean over its runs, with a paired bootstrap interval: the same resampled test frames for every
    run of both sides, the official totals recomputed on each resample.

    ``groups_a`` / ``groups_b`` name each run's painter where a side's runs come from several
    (``painter_seeds``): a side is then the mean of its painters' means, and each resample draws its
    painters, then each drawn painter's detector seeds (a two-stage bootstrap), so the interval
    covers the painter's draw, not only the detector's. Runs of one painter are not independent
    draws of the method; resampling them as if they were would narrow the interval."""
    if not results_a or not results_b:
        raise ValueError("paired_bootstrap needs at least one run on each side")
    parts_a, parts_b = _groups(len(results_a), groups_a), _groups(len(results_b), groups_b)
    kind = results_a[0]["kind"]
    names, _ = _frame_table(results_a[0])
    order = {n: i for i, n in enumerate(names)}
    tables = []
    for r in list(results_a) + list(results_b):
        if r["kind"] != kind:
            raise ValueError("paired_bootstrap compares results of one benchmark kind")
        n, t = _frame_table(r)
        if sorted(n) != sorted(names):
            raise ValueError("paired_bootstrap needs the same test frames on both sides")
        perm = np.argsort([order[x] for x in n])
        tables.append(t[perm])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(names), size=(n_boot, len(names)))
    full = np.arange(len(names))[None, :]
    ta, tb = tables[:len(results_a)], tables[len(results_a):]

    def resample_runs(per_run: np.ndarray, n_draw: int) -> np.ndarray:
        """(B,) mean of n_draw runs drawn with replacement from per_run (runs, B) on each resample."""
        if len(per_run) == 1:
            return per_run[0]
        pick = rng.integers(0, len(per_run), size=(n_draw, n_boot))
        return np.take_along_axis(per_run, pick, axis=0).mean(axis=0)

    def side(ts: list[np.ndarray], parts: list[np.ndarray]) -> np.ndarray:
        """(B,) the side's headline on each resample: frames resampled, and where the side has
        several seeds its runs resampled too, so the interval also covers training noise; with
        several painters, painters first, then seeds within each drawn painter."""
        per_run = np.stack([headline_of_samples(kind, t, idx) for t in ts])  # (runs, B)
        if len(parts) == 1:
            return resample_runs(per_run, len(ts))
        per_painter = np.stack([resample_runs(per_run[g], len(g)) for g in parts])  # (painters, B)
        return resample_runs(per_painter, len(parts))

    boot = side(ta, parts_a) - side(tb, parts_b)

    def mean(ts: list[np.ndarray], parts: list[np.ndarray]) -> float:
        heads = np.array([headline_of_samples(kind, t, full)[0] for t in ts])
        return float(np.mean([heads[g].mean() for g in parts]))

    diff = mean(ta, parts_a) - mean(tb, parts_b)
    low, high = np.quantile(boot, [(1 - level) / 2, 1 - (1 - level) / 2])
    return {"diff": diff, "low": float(low), "high": float(high), "level": level, "n_boot": n_boot,
            "frames": len(names), "runs": [len(results_a), len(results_b)],
            "painters": [len(parts_a), len(parts_b)],
            "runs_resampled": len(ta) > 1 or len(tb) > 1, "excludes_zero": bool(low > 0 or high < 0)}


# Comparisons the report states, (a, b, claim): a - b > 0 is the claim (the paper's, then the controls').
COMPARISONS = (
    ("ours", "source_only", "painted diverse scenes beat the source photos"),
    ("ours_attributes", "source_only", "painted diverse scenes with the map's attributes beat the source photos"),
    ("ours", "random", "diverse scenes + images beat random scenes + images"),
    ("scenes_only", "random", "diverse scenes alone beat random"),
    ("images_only", "random", "diverse images alone beat random"),
    # beyond the paper: the same scenes and image rule, painted with the map's marking attributes
    ("ours_attributes", "ours", "painting the map's marking attributes beats painting the lanes only (beyond the paper)"),
    # controls that say where a gap to the source photos comes from
    ("photos_of_scenes", "source_only", "control: the diverse masks' own photos beat all source photos (masks vs "
                                        "how many)"),
    ("ours", "photos_of_scenes", "control: painting the diverse masks teaches what photographing them does"),
    ("ours_plus_photos", "source_only", "control: ours' paintings added to the source photos beat the photos alone"),
    ("source_augmented", "source_only", "control: photometric + RandConv augmentation beats the plain source photos"),
    ("ours", "source_augmented", "painted diverse scenes beat the augmented source photos"),
    # reference rows that see the target's unlabelled images (domain adaptation, Table I)
    ("max_squares", "source_only", "reference: Maximum Squares (target images) beats source only"),
    ("entropy", "source_only", "reference: entropy minimisation (target images) beats source only"),
    ("ours", "max_squares", "painted diverse scenes (no target image) beat Maximum Squares (target images)"),
    # Table III: a benchmark's train split as the source (config/table3.yaml)
    ("table3_oasis_selection", "table3_source_only", "Table III: OASIS + our selection beats the benchmark's own photos"),
    ("table3_oasis_selection", "table3_oasis", "Table III: our selection beats OASIS without selection"),
    ("table3_oasis", "table3_source_only", "Table III: OASIS beats the benchmark's own photos"),
    ("table3_pix2pix", "table3_source_only", "Table III: pix2pixHD beats the benchmark's own photos"),
)


def comparisons(runs: Sequence[dict[str, Any]], evaluation_paths: Sequence[str | Path],
                fig4: dict[str, str] | None = None, n_boot: int = 2000, seed: int = 0) -> list[dict[str, Any]]:
    """Every stated difference with its paired-bootstrap interval, per target and detector (both
    sides trained by the same detector; ``a`` / ``b`` are the rows' labels)."""
    by: dict[tuple[str, str], list[dict]] = {}
    painters: dict[tuple[str, str], list[str | None]] = {}
    labels: dict[tuple[str, str | None], str] = {}
    for run, path in zip(runs, evaluation_paths):
        detector = run.get("detector")
        labels[(run["experiment"], detector)] = run.get("label", run["experiment"])
        key = (labels[(run["experiment"], detector)], run["target"])
        by.setdefault(key, []).append(read_json(path))
        painters.setdefault(key, []).append(run.get("painting"))
    detectors = list(dict.fromkeys(d for _, d in labels))
    fig4 = fig4 or {}
    pairs = list(COMPARISONS)
    if fig4.get("random_10"):
        pairs += [(fig4[k], fig4["random_10"], f"diverse {k.split('_')[1]} images per scene beat random 10")
                  for k in ("diverse_2", "diverse_5", "diverse_10") if fig4.get(k)]
    targets = sorted({t for _, t in by})
    out = []
    for detector in detectors:
        for a_exp, b_exp, claim in pairs:
            a, b = labels.get((a_exp, detector)), labels.get((b_exp, detector))
            for t in targets:
                if (a, t) in by and (b, t) in by:
                    stat = paired_bootstrap(by[(a, t)], by[(b, t)], n_boot=n_boot, seed=seed,
                                            groups_a=painters[(a, t)], groups_b=painters[(b, t)])
                    out.append({"a": a, "b": b, "target": t, "kind": by[(a, t)][0]["kind"], "claim": claim,
                                "detector": detector, **stat})
    return out


def transfer(experiments: dict[str, Any], reference: str = "source_only") -> dict[str, Any]:
    """Painting → photo transfer: what each run reads on the held-out source photos (F1 of its
    selected step on the validation frames of its training domain, which no training set holds)
    against ``reference``'s runs validated on the same frames. The in-domain question "do paintings
    teach what photos teach?", free of any domain shift. Per experiment: the mean over its runs,
    the ratio to the reference's mean, and what the training sets held."""
    runs: dict[str, dict[str, dict]] = {}
    for label, targets in experiments.items():
        for entry in targets.values():
            for rid, r in entry["runs"].items():
                runs.setdefault(label, {})[rid] = r
    if reference not in runs:
        return {}
    ref_domain = {r["validated_on"] for r in runs[reference].values()}
    ref = float(np.mean([r["selected_val_f1"] for r in runs[reference].values()]))
    out = {}
    for label, by_id in runs.items():
        same = [r for r in by_id.values() if r["validated_on"] in ref_domain]
        if not same:
            continue
        f1 = [r["selected_val_f1"] for r in same]
        out[label] = {"val_f1": _mean_sd(f1), "reference": reference, "reference_val_f1": ref,
                      "ratio": float(np.mean(f1) / ref) if ref > 0 else None, "validated_on": sorted(ref_domain),
                      "train_images": int(np.mean([r["train_images"] for r in same])),
                      "distinct_masks": same[0].get("distinct_masks"), "distinct_sessions": same[0].get("distinct_sessions"),
                      "uses_target_images": any(r.get("uses_target_images") for r in same)}
    return out


def _variance_split(values: dict[str, list[float]]) -> dict[str, float | None]:
    """Per painter the values of its runs (one per detector seed) -> the detector seed's sd within
    a painter (pooled over painters with two runs or more; None with one run each) and the painter's
    sd beyond it: the sd of the painters' means less the detector noise those means still carry
    (variance components of a balanced one-way layout, floored at 0)."""
    means = np.array([np.mean(v) for v in values.values()])
    between = float(means.var(ddof=1))
    several = [v for v in values.values() if len(v) > 1]
    if not several:
        return {"detector_seed_sd": None, "painter_sd": None, "painter_means_sd": float(np.sqrt(between))}
    within = float(np.mean([np.var(v, ddof=1) for v in several]))
    per_painter = float(np.mean([len(v) for v in values.values()]))
    return {"detector_seed_sd": float(np.sqrt(within)),
            "painter_sd": float(np.sqrt(max(between - within / per_painter, 0.0))),
            "painter_means_sd": float(np.sqrt(between))}


def painter_spread(experiments: dict[str, Any], transfer_rows: dict[str, Any]) -> dict[str, Any]:
    """For every row whose runs come from several painters (an experiment's ``painter_seeds``): each
    painter's mean over its detector seeds, and how far the row moves with the painter against
    with the detector seed (:func:`_variance_split`) — for transfer (where ``transfer_rows`` has
    the row), CULane total F1 and TuSimple accuracy on the first target of each kind."""
    out: dict[str, Any] = {}
    for label, targets in experiments.items():
        runs = {rid: r for entry in targets.values() for rid, r in entry["runs"].items()}
        if len({r.get("painting") for r in runs.values()}) < 2:
            continue
        measures: dict[str, dict[str, list[float]]] = {}
        ref = (transfer_rows.get(label) or {}).get("reference_val_f1")
        if ref:
            for r in runs.values():
                measures.setdefault("transfer", {}).setdefault(r["painting"], []).append(r["selected_val_f1"] / ref)
        for key, kind in (("culane_total_f1", "culane"), ("tusimple_accuracy", "tusimple")):
            target = first_target_of(targets, kind)
            for r in (targets[target]["runs"].values() if target else ()):
                value = r["result"]["total"]["f1"] if kind == "culane" else r["result"]["accuracy"]
                measures.setdefault(key, {}).setdefault(r["painting"], []).append(value)
        seeds = {r["painting"]: r.get("painter_seed") for r in runs.values()}
        painters = [{"painting": p, "painter_seed": seeds[p],
                     "runs": max(len(m.get(p, [])) for m in measures.values()),
                     **{k: float(np.mean(m[p])) for k, m in measures.items() if p in m}}
                    for p in sorted(seeds, key=lambda p: (seeds[p] is not None, seeds[p] or 0))]
        out[label] = {"painters": painters, "split": {k: _variance_split(m) for k, m in measures.items()}}
    return out


HEADLINE_KEYS = {"culane": "total_f1", "tusimple": "accuracy"}


def first_target_of(targets: dict[str, Any], kind: str) -> str | None:
    """The first target of a kind (culane / tusimple) an experiment was scored on, None: none."""
    return next((t for t, entry in targets.items() if HEADLINE_KEYS[kind] in entry["summary"]), None)


def headline(experiments: dict[str, Any], experiment: str, kind: str) -> dict[str, float] | None:
    """The headline number of an experiment on the first target of a kind: CULane total F1 or
    TuSimple accuracy (mean/sd/n), None when it was not run."""
    targets = experiments.get(experiment, {})
    target = first_target_of(targets, kind)
    return None if target is None else targets[target]["summary"][HEADLINE_KEYS[kind]]
