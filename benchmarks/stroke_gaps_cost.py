"""What breaking the painted strokes costs a detector's training step (issue 40): the time to
build one step's batch (``hdlane.detector.train.StepBatches``: pick, erase, rotate, normalize) of
a finished run's training set, plain, with ``map_gaps`` (the HD map's gaps erased) and with
``stroke_gaps`` (random stretches), on one thread — the work a loader worker, or the training
process itself with ``loader_workers: 0``, does beside each step.

    python benchmarks/stroke_gaps_cost.py RUN_DIR [--run ours-source-s0] [--steps 200]

Prints one table (ms per batch and the share of the run's own mean step time, read from its
``train.json``: training seconds over steps) and what a set held in memory pays instead: its map's
gaps erased once, before the first step (hdlane.detector.train).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdlane.config import load_config  # noqa: E402
from hdlane.core.schema import block_with_defaults  # noqa: E402
from hdlane.detector.augment import erase_paint  # noqa: E402
from hdlane.detector.data import PaintMaps, load_cached  # noqa: E402
from hdlane.detector.train import StepBatches  # noqa: E402
from hdlane.experiments import experiment_runs, run_training_config  # noqa: E402
from hdlane.world.horizon import read_crop  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--run", default="ours-source-s0")
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    config = load_config(ROOT / "config" / "config.yaml")
    run = next(r for r in experiment_runs(config) if r["id"] == args.run)
    cfg = run_training_config(config, run)
    size = (cfg["input_width"], cfg["input_height"])
    results = args.run_dir.resolve() / "results"
    manifest = results / "detector" / args.run / "train.parquet"
    cut = read_crop(results / "world" / run["train_domain"] / "crop.json")
    data = load_cached(manifest, size, with_labels=True, cut_top=cut)
    spec = block_with_defaults(cfg.get("stroke_gaps"), "detector", "stroke_gaps")
    log = json.loads((results / "detector" / args.run / "train.json").read_text())
    step_ms = 1000 * log["train_seconds"] / log["steps"]
    variants = {"plain": StepBatches(data, cfg["batch_size"], 0, cfg),
                "map_gaps": StepBatches(data, cfg["batch_size"], 0, cfg, paint=PaintMaps(manifest, size, cut)),
                "stroke_gaps": StepBatches(data, cfg["batch_size"], 0, cfg, stroke_gaps_spec=spec)}
    print(f"{args.run}: {len(data['exists'])} images at {size[0]} x {size[1]}, batch {cfg['batch_size']}, "
          f"{args.steps} steps; the run's mean training step {step_ms:.0f} ms ({log['precision']})")
    print("| batch | ms per batch (median of 3 passes) | share of a training step |")
    print("|---|---|---|")
    for name, batches in variants.items():
        passes = []
        for _ in range(3):
            start = time.perf_counter()
            for step in range(args.steps):
                batches[step]
            passes.append(1000 * (time.perf_counter() - start) / args.steps)
        ms = float(np.median(passes))
        print(f"| {name} | {ms:.2f} | {ms / step_ms:.1%} |")
    paint = PaintMaps(manifest, size, cut)
    start = time.perf_counter()
    np.stack([erase_paint(data["images"][i], data["labels"][i], paint[i]) for i in range(len(paint))])
    once = time.perf_counter() - start
    print(f"held in memory, map_gaps erased once for the {len(paint)} images: {once:.2f} s "
          f"({once / (log['train_seconds']):.1%} of the run's training time)")


if __name__ == "__main__":
    main()
