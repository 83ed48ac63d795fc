"""``results/report/tables.md``: the results shaped like the paper's Table I (CULane per category)
and Table II (TuSimple Acc / FP / FN), the HD-map selection ablation, Table III (a benchmark's train
split as the source, as the paper ran it), the K_image ablation (Fig. 4, also plotted), the
painted sets' quality and a paragraph, generated from the numbers, on which of the paper's claims
hold on this benchmark."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..core.io import write_text
from ..datasets.culane import CATEGORIES, CATEGORY_TITLES
from .comparisons import collect_metrics, comparisons, headline, painter_spread, transfer
from .figures import pyplot, save_figure


def transfer_markdown(rows: dict[str, Any], scene_sets: dict[str, dict[str, Any]] | None = None) -> str:
    if not rows:
        return ""
    ref = next(iter(rows.values()))["reference"]
    shares = [f"{d}: K_scene = {s['K_scene']} of the {s['pool']} masks outside the held-out frames "
              f"({100 * s['share']:.0f} %)" for d, s in (scene_sets or {}).items() if s.get("share")]
    lines = ["## Painting → photo transfer (held-out source photos)", "",
             f"F1 (IoU 0.5) of each run's selected step on the held-out source frames — outside every training set "
             f"(detectors', generator's, scene pools) — and its ratio to `{ref}`'s: does a training set teach what "
             "the source photos teach, with no domain shift? Target: ≥ 0.9 for the painted rows."
             + (f" Scene sets: {'; '.join(shares)}." if shares else ""), "",
             f"| experiment | images | distinct masks | sessions | val F1 | × {ref} |", "|---|---|---|---|---|---|"]
    for label, r in rows.items():
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.2f}"
        masks, sessions = (("-" if r[k] is None else r[k]) for k in ("distinct_masks", "distinct_sessions"))
        lines.append(f"| {_marked(label, r)} | {r['train_images']} | {masks} | {sessions} | "
                     f"{_fmt(r['val_f1'], 1.0, 3)} | {ratio} |")
    return "\n".join(lines + ["", TARGET_IMAGES_NOTE, ""]) + "\n"


def painters_markdown(spread: dict[str, Any]) -> str:
    """Rows that retrain their painter (painter_seeds): each painter's mean over its detector seeds,
    and the row's sd split into the detector seed's and the painter's."""
    if not spread:
        return ""
    keys = [("transfer", "transfer", 2, 1.0), ("culane_total_f1", "CULane-like F1", 1, 100.0),
            ("tusimple_accuracy", "TuSimple-like Acc", 1, 100.0)]

    def cell(value, digits, scale):
        return "–" if value is None else f"{scale * value:.{digits}f}"

    lines = ["## Painters: what a retrained painter moves a row", "",
             "Rows whose experiment retrains its painter (painter_seeds): each painter's mean over its detector "
             "seeds, then the row's spread split into the detector seed's (sd within a painter, pooled) and the "
             "painter's beyond it (sd of the painters' means less the detector noise they carry). A lever "
             "measured as one painted row against another, one painter each, moves by both.", "",
             "| experiment | painter | runs | " + " | ".join(k[1] for k in keys) + " |", "|---|---|---|---|---|---|"]
    for label, row in spread.items():
        for painter in row["painters"]:
            seed = "-" if painter["painter_seed"] is None else painter["painter_seed"]
            lines.append(f"| {label} | {painter['painting']} (seed {seed}) | {painter['runs']} | "
                         + " | ".join(cell(painter.get(k), d, sc) for k, _, d, sc in keys) + " |")
        for name, what in (("detector_seed_sd", "sd: detector seed"), ("painter_sd", "sd: painter, beyond it")):
            lines.append(f"| {label} | {what} | | "
                         + " | ".join(cell((row["split"].get(k) or {}).get(name), d, sc) for k, _, d, sc in keys)
                         + " |")
    return "\n".join(lines) + "\n"


TARGET_IMAGES_NOTE = ("‡ a reference row that saw the target's unlabelled train images (domain adaptation); never "
                      "a target label.")


def _marked(label: str, entry: dict[str, Any]) -> str:
    """A row label, with ‡ when the row saw target images without being the target-trained bound."""
    adapted = entry.get("adapt") if "adapt" in entry else any(r.get("adapt") for r in entry.get("runs", {}).values())
    return f"{label} ‡" if adapted or (entry.get("uses_target_images") and "target_only" not in label) else label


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
            lines.append("| " + " | ".join([_marked(e, d), t] + cells + [_fmt(s["total_f1"])]) + " |")
        lines.append("")
    if tusimple:
        lines += ["## Table II — TuSimple-layout target: Accuracy, FP, FN (%)", ""]
        lines += ["| experiment | target | Accuracy | FP | FN |", "|---|---|---|---|---|"]
        for e, t, d in tusimple:
            s = d["summary"]
            lines.append(f"| {_marked(e, d)} | {t} | {_fmt(s['accuracy'])} | {_fmt(s['fp'])} | {_fmt(s['fn'])} |")
        lines.append("")
    lines.append("Mean ± sd over an experiment's runs where it has several: its detector seeds, and its painters "
                 "where it retrains them (painter_seeds). Model selection never used a test split. "
                 + TARGET_IMAGES_NOTE)
    return "\n".join(lines) + "\n"


def _trained_on(targets: dict[str, Any]) -> str:
    return ", ".join(sorted({r["trained_on"] for entry in targets.values() for r in entry["runs"].values()}))


def _headline_rows(experiments: dict[str, Any], rows: Sequence[str]) -> list[str]:
    """One Markdown row per experiment: trained on, CULane Total / Normal / Curve F1, TuSimple Acc / FP / FN
    ('–' where it was not scored on such a target)."""
    lines = ["| experiment | trained on | CULane Total F1 | Normal | Curve | TuSimple Acc | FP | FN |",
             "|---|---|---|---|---|---|---|---|"]
    for e in rows:
        cells = ["–"] * 6
        for entry in experiments[e].values():
            sm = entry["summary"]
            if "total_f1" in sm:
                cells[0:3] = [_fmt(sm["total_f1"]), _fmt(sm["normal_f1"]), _fmt(sm["curve_f1"])]
            elif "accuracy" in sm:
                cells[3:6] = [_fmt(sm["accuracy"]), _fmt(sm["fp"]), _fmt(sm["fn"])]
        runs = {rid: r for entry in experiments[e].values() for rid, r in entry["runs"].items()}
        lines.append("| " + " | ".join([_marked(e, {"runs": runs}), _trained_on(experiments[e])] + cells) + " |")
    return lines


def table3_markdown(experiments: dict[str, Any], table3: Sequence[str]) -> str:
    """Table III as the paper ran it: a benchmark's train split is the source (config/table3.yaml)."""
    lines = ["## Table III — a benchmark's images as the source (source only, pix2pixHD, OASIS, OASIS + selection)",
             ""]
    rows = [e for e in table3 if e in experiments]
    if not rows:
        return "\n".join(lines + ["Not run by this config: `--configfile config/config.yaml config/table3.yaml` "
                                  "adds it (the TuSimple-like train split as the source, scored on the CULane-like "
                                  "target).", ""])
    lines += ["Every row trains the same detector budget on the same benchmark source (its train split; validated "
              "on its own held-out frames) and is scored on the other targets only, never on the benchmark it "
              "learned from.", ""]
    return "\n".join(lines + _headline_rows(experiments, rows) + [""])


def ablation_markdown(experiments: dict[str, Any], selection_ablation: Sequence[str], fig4: dict[str, str],
                      table3: Sequence[str] = ()) -> str:
    lines = []
    rows = [e for e in selection_ablation if e in experiments]
    if rows:
        lines += ["## Selection ablation — HD-map source (what the detector is trained on)", ""]
        lines += _headline_rows(experiments, rows) + [""]
    lines.append(table3_markdown(experiments, table3))
    points = [(label.replace("_", " "), e) for label, e in fig4.items() if e in experiments]
    if len(points) < 2:
        lines += ["## Fig. 4 — images kept per scene", "",
                  "Not run by this config (it needs at least two of `report.fig4`'s experiments); "
                  "`--configfile config/paper.yaml` adds them.", ""]
    else:
        lines += ["## Fig. 4 — images kept per scene (random 10 of the candidates vs diverse 2 / 5 / 10)", "",
                  "| selection | experiment | CULane Total F1 | TuSimple Acc |", "|---|---|---|---|"]
        for label, e in points:
            cu, ts = headline(experiments, e, "culane"), headline(experiments, e, "tusimple")
            lines.append(f"| {label} | {e} | {_fmt(cu) if cu else '–'} | {_fmt(ts) if ts else '–'} |")
        lines += ["", "Plot: `fig4_selection_size.png`.", ""]
    return "\n".join(lines)


def fig4_plot(experiments: dict[str, Any], fig4: dict[str, str], out: str | Path) -> None:
    plt = pyplot()

    labels = [label for label, e in fig4.items() if e in experiments]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    if len(labels) < 2:  # the default config leaves the ablation to config/paper.yaml
        fig.text(0.5, 0.5, "Fig. 4 was not run by this config: --configfile config/paper.yaml adds its experiments",
                 ha="center", va="center")
        for ax in axes:
            ax.set_axis_off()
        save_figure(fig, out, dpi=110, tight=False)
        return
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
    save_figure(fig, out, dpi=110)


def _verdict(c: dict[str, Any]) -> str:
    if not c["excludes_zero"]:
        return "not shown (the interval includes zero)"
    return "holds" if c["diff"] > 0 else "does not hold (the opposite holds)"


def _false_lane_note(experiments: dict[str, Any], c: dict[str, Any]) -> str:
    """TuSimple accuracy counts matched points of the ground-truth lanes only: a detector that draws
    more (or wilder) lanes can raise it while it makes more false lanes. A TuSimple claim says when
    its accuracy gain came with a higher FP rate, so it is not read as a better detector."""
    if c["kind"] != "tusimple" or c["diff"] <= 0:
        return ""
    try:
        fp_a, fp_b = (experiments[side][c["target"]]["summary"]["fp"]["mean"] for side in (c["a"], c["b"]))
    except KeyError:
        return ""
    if fp_a <= fp_b:
        return ""
    return (f" Its FP rate rose too ({100 * fp_b:.1f} → {100 * fp_a:.1f} %): accuracy counts matched ground-truth "
            "points only, so this gain came with more false lanes.")


def claims_paragraph(experiments: dict[str, Any], stated: Sequence[dict[str, Any]], fig4: dict[str, str] | None = None) -> str:
    """Which of the paper's claims hold here, stated from the numbers only: a claim holds only when
    the 95 % paired-bootstrap interval of its difference excludes zero."""
    lines = ["## Which of the paper's claims hold on this benchmark", ""]
    fig4 = fig4 or {}
    metric = {"culane": "CULane-like total F1", "tusimple": "TuSimple-like accuracy"}
    checks = []
    painted = {label for label, targets in experiments.items()
               if any(r.get("painting") for entry in targets.values() for r in entry["runs"].values())}

    def painted_sides(c: dict[str, Any]) -> list[tuple[str, int]]:
        """(row, painters) of each side of a claim that is a painted row."""
        return [(side, n) for side, n in zip((c["a"], c["b"]), c.get("painters", [1, 1])) if side in painted]

    for c in stated:
        by_painter = "".join(f"; {n} painters of {side}" for side, n in painted_sides(c) if n > 1)
        checks.append(f"- {metric[c['kind']]} ({c['target']}): {c['claim']} ({c['a']} − {c['b']}): "
                      f"**{_verdict(c)}**: {100 * c['diff']:+.1f} points, 95 % CI [{100 * c['low']:+.1f}, "
                      f"{100 * c['high']:+.1f}] ({c['frames']} frames, {c['runs'][0]} + {c['runs'][1]} runs"
                      f"{by_painter})." + _false_lane_note(experiments, c))
    for kind in ("culane", "tusimple"):
        d2, d5, d10 = (headline(experiments, fig4.get(k) or "", kind) for k in ("diverse_2", "diverse_5", "diverse_10"))
        if d2 and d5 and d10:
            means = {"2": d2["mean"], "5": d5["mean"], "10": d10["mean"]}
            top = max(means.values())
            best = [k for k, v in means.items() if v == top]
            verdict = "holds" if best == ["5"] else "does not hold" if "5" not in best else "not shown (a tie)"
            checks.append(f"- {metric[kind]}: K_image = 5 is best among 2 / 5 / 10: **{verdict}** by the means "
                          f"(best here: {' = '.join(best)}; no interval: this compares three runs at once).")
        up, ours = headline(experiments, "target_only", kind), headline(experiments, "ours", kind)
        if up and ours:
            checks.append(f"- {metric[kind]}: the target-trained upper bound is {100 * (up['mean'] - ours['mean']):+.1f} "
                          "points from ours.")
    if not checks:
        return ""
    lines += checks
    single = any(c["runs"] == [1, 1] for c in stated)
    one_painter = any(n == 1 for c in stated for _, n in painted_sides(c))
    lines += ["", "Each difference is the mean over its runs' seeds; its interval comes from a paired bootstrap over "
              "the test frames (2,000 resamples of the frames, the official totals recomputed on each, the same "
              "frames for every run of both sides; where a side has several seeds its runs are resampled too, "
              "and where it has several painters, its painters first, then each drawn painter's seeds)."
              + (" With one run per side an interval covers the test frames only, not the seed-to-seed spread of "
                 "training: a difference that holds with one seed may not hold with another "
                 "(`config/paper.yaml` runs three)." if single else "")
              + (" A painted row with one painter has an interval that leaves out the painter's draw: a "
                 "retrained painter can move a painted row as much as another detector seed "
                 "(docs/experiments.md, \"Painter retrains\"; an experiment's painter_seeds retrains it)."
                 if one_painter else "")
              + " The embedded world is a stylised renderer and the generators are CPU-sized, so these numbers "
              "test the framework, not the paper's absolute figures.", ""]
    return "\n".join(lines)


def write_report(runs: Sequence[dict[str, Any]], evaluation_paths: Sequence[str | Path], train_logs: dict[str, str],
                 out_tables: str | Path, selection_ablation: Sequence[str] = (), fig4: dict[str, str] | None = None,
                 out_fig4: str | Path | None = None, seed: int = 0,
                 surroundings: dict[str, dict[str, Any]] | None = None,
                 table3: Sequence[str] = (), scene_sets: dict[str, dict[str, Any]] | None = None
                 ) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, Any], dict[str, Any]]:
    experiments = collect_metrics(runs, evaluation_paths, train_logs)
    stated = comparisons(runs, evaluation_paths, fig4, seed=seed)
    transfer_rows = transfer(experiments)
    spread = painter_spread(experiments, transfer_rows)
    text = tables_markdown(experiments) + "\n" + transfer_markdown(transfer_rows, scene_sets) + "\n" \
        + (painters_markdown(spread) + "\n" if spread else "") + training_markdown(experiments)
    if surroundings:
        text += "\n" + surroundings_markdown(surroundings)
    text += ("\n" + ablation_markdown(experiments, selection_ablation, fig4 or {}, table3) + "\n"
             + claims_paragraph(experiments, stated, fig4))
    write_text(out_tables, text)
    if out_fig4 is not None:
        fig4_plot(experiments, fig4 or {}, out_fig4)
    return experiments, stated, transfer_rows, spread


def _consistency_rows(stats: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (domain, generator) from the surroundings reports: label consistency and diversity."""
    rows = []
    for domain, s in stats.items():
        lc = s.get("label_consistency") or {}
        rows.append({"domain": domain, "generator": s.get("generator", ""),
                     "painted_f1": (lc.get("painted") or {}).get("f1"),
                     "source_f1": (lc.get("source_photos") or {}).get("f1"), "f1_ratio": lc.get("f1_ratio"),
                     "ms_ssim_within_scene": s.get("ms_ssim_within_scene_mean"),
                     "ms_ssim_between_source": s.get("ms_ssim_between_source_photos_mean")})
    return rows


def surroundings_markdown(surroundings: dict[str, dict[str, Any]]) -> str:
    """Label consistency and diversity of the painted surroundings, per source domain and generator
    (``results/report/<domain>_surroundings.json``)."""
    def fmt(v, spec=".3f"):
        return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)

    lines = ["## Painted surroundings (label consistency and diversity)", "",
             "Label consistency: CULane F1 of the source-only detector on painted candidates against their own "
             "labels, and on held-out source photos; target ratio >= 0.8. Diversity: mean MS-SSIM of the "
             "candidates of one scene (target <= 0.5) and of random source photos.", "",
             "| domain | generator | F1 painted | F1 source photos | ratio | MS-SSIM within scene | "
             "MS-SSIM source photos |", "|---|---|---|---|---|---|---|"]
    for r in _consistency_rows(surroundings):
        lines.append(f"| {r['domain']} | {r['generator'] or '-'} | {fmt(r['painted_f1'])} | {fmt(r['source_f1'])} | "
                     f"{fmt(r['f1_ratio'], '.2f')} | {fmt(r['ms_ssim_within_scene'])} | "
                     f"{fmt(r['ms_ssim_between_source'])} |")
    return "\n".join(lines) + "\n"


def training_markdown(experiments: dict[str, Any]) -> str:
    """Budget and selection of every run: the same steps for every compared experiment."""
    lines = ["## Training runs (budget and checkpoint selection)", "",
             "| run | trained on | validated on | images | steps × batch | images seen | selected step (val F1) | "
             "precision | train s |", "|---|---|---|---|---|---|---|---|---|"]
    seen = set()
    for targets in experiments.values():
        for entry in targets.values():
            for rid, r in entry["runs"].items():
                if rid in seen:
                    continue
                seen.add(rid)
                lines.append(f"| {rid} | {r['trained_on']} | {r['validated_on']} | {r['train_images']} | "
                             f"{r['steps']} × {r['batch_size']} | {r['images_seen']} | {r['selected_step']} "
                             f"({r['selected_val_f1']:.3f}) | {r['precision']}{' + NHWC' if r['channels_last'] else ''} | "
                             f"{r['train_seconds']:.0f} |")
    return "\n".join(lines) + "\n"
