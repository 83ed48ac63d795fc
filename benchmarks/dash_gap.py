"""Are the missing dashes what the lanes-only paintings lack? (issue 40; ``hdlane.report.dash_gap``)

    python benchmarks/dash_gap.py RUN_DIR [--run ours-source-s0] [--reference source_only-source-s0]
        [--photos photos_of_scenes-source-s0] [--variants plain map_gaps random_gaps] [--seed N]
        [--threads 2] [--out benchmarks/out/dash_gap]

RUN_DIR holds a finished default run's ``results/``. For each variant of the painted run's
training set — ``plain`` (as it is), ``map_gaps`` (paint erased where the HD map has none: the
gaps of dashed markings), ``random_gaps`` (the same share of each lane erased in random stretches)
— one detector is trained with the run's own training config, seed and validation split (the
held-out source photos), through the library the pipeline runs, and scored on both rendered
targets. ``plain`` retrains the run's own detector beside the others, so every row is of this
machine and this code; ``--seed`` trains every row (and draws the random gaps) with another seed
than the run's, a replicate. Painting -> photo transfer is the selected step's F1 on the held-out source
photos over the reference run's (``source_only``, read from its ``train.json``). Paint coverage per
slot is ``hdlane.report.painting_gap``'s measure against the photos of the same masks. Prints one
table; writes ``OUT/dash_gap.json`` and each variant's files under ``OUT/<variant>/``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdlane.config import load_config  # noqa: E402
from hdlane.detector import postprocess_config  # noqa: E402
from hdlane.detector.infer import predict_target  # noqa: E402
from hdlane.detector.train import train_detector  # noqa: E402
from hdlane.experiments import experiment_runs, run_training_config  # noqa: E402
from hdlane.metrics.evaluate import evaluate_target  # noqa: E402
from hdlane.report.dash_gap import gap_set  # noqa: E402
from hdlane.report.painting_gap import painting_gap  # noqa: E402
from hdlane.world.horizon import read_crop  # noqa: E402

TARGETS = {"culane": "culane", "tusimple": "tusimple"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--run", default="ours-source-s0")
    parser.add_argument("--reference", default="source_only-source-s0")
    parser.add_argument("--photos", default="photos_of_scenes-source-s0")
    parser.add_argument("--variants", nargs="+", default=["plain", "map_gaps", "random_gaps"])
    parser.add_argument("--seed", type=int, default=None, help="detector and random-gap seed (default: the run's)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks/out/dash_gap")
    args = parser.parse_args()
    results = args.run_dir.resolve() / "results"
    config = load_config(ROOT / "config" / "config.yaml")
    run = next((r for r in experiment_runs(config) if r["id"] == args.run), None)
    if run is None:
        parser.error(f"{args.run} is not a run of config/config.yaml")
    cfg, post = run_training_config(config, run), postprocess_config(config["detector"], run["detector"])
    seed = run["seed"] if args.seed is None else args.seed
    source = run["train_domain"]
    cut = read_crop(results / "world" / source / "crop.json")
    reference = json.loads((results / "detector" / args.reference / "train.json").read_text())["selected_val"]["f1"]
    run_dir = results / "detector" / args.run
    args.out.mkdir(parents=True, exist_ok=True)
    rows = {}
    for variant in args.variants:
        out = args.out / variant
        out.mkdir(parents=True, exist_ok=True)
        if variant == "plain":
            manifest = run_dir / "train.parquet"
        else:
            gap_set(run_dir / "train.parquet", variant, out / "set", seed=seed)
            manifest = out / "set" / "train.parquet"
        start = time.perf_counter()
        summary = train_detector(manifest, cfg, seed, out / "model.pt", out / "checkpoints",
                                 run_dir / "val.parquet", post, cut, out_log=out / "train.json",
                                 threads=args.threads)
        seconds = time.perf_counter() - start
        scores = {}
        for target, kind in TARGETS.items():
            root = results / "targets" / target
            predict_target(kind, out / "model.pt", root, out / "predictions" / target, post,
                           read_crop(results / "world" / target / "crop.json"), threads=args.threads, device="cpu")
            result = evaluate_target(kind, root, out / "predictions" / target)
            scores[target] = result["total"]["f1"] if kind == "culane" else result["accuracy"]
        gap = painting_gap(manifest, results / "detector" / args.photos / "train.parquet", cut, out / "gap.json")
        rows[variant] = {"transfer": summary["selected_val"]["f1"] / reference,
                         "held_out_f1": summary["selected_val"]["f1"], "culane_f1": scores["culane"],
                         "tusimple_accuracy": scores["tusimple"], "train_seconds": seconds,
                         "coverage": gap["sets"]["painted"]["paint_coverage_per_slot"],
                         "photo_coverage": gap["sets"]["photos"]["paint_coverage_per_slot"]}
        print(variant, json.dumps(rows[variant]), flush=True)
    (args.out / "dash_gap.json").write_text(json.dumps({"run": args.run, "seed": seed, "reference_f1": reference,
                                                        "rows": rows},
                                                       indent=1))
    print(f"\n{args.run}, seed {seed}, {cfg['steps']} steps of {cfg['batch_size']}; transfer over {args.reference}'s "
          f"held-out F1 {reference:.3f}\n")
    print("| set | transfer | held-out F1 | CULane-like F1 | TuSimple-like Acc | paint coverage, slot 1/2/3/4 | train s |")
    print("|---|---|---|---|---|---|---|")
    for variant, r in rows.items():
        cov = r["coverage"]
        cov_text = "/".join(f"{cov[str(s)]:.2f}" if cov and cov.get(str(s)) is not None else "-" for s in (1, 2, 3, 4)) \
            if isinstance(cov, dict) else "-"
        print(f"| {variant} | {r['transfer']:.2f} | {r['held_out_f1']:.3f} | {100 * r['culane_f1']:.1f} | "
              f"{100 * r['tusimple_accuracy']:.1f} | {cov_text} | {r['train_seconds']:.0f} |")


if __name__ == "__main__":
    main()
