"""Zig-zag lanes in a finished run's predictions, and what the decoder's continuity rule does to
them and to the scores.

    python benchmarks/lane_continuity.py RUN_DIR [RUN_DIR ...] [--names NAME ...]

Each RUN_DIR is a folder in which the pipeline finished (``results/predictions``,
``results/evaluation``, ``results/targets``); give two to compare a run with a copy of it
re-decoded with another ``detector.reversal_slope`` (only ``predict`` and ``evaluate`` rerun: the same
models). A lane zig-zags when its x reverses direction between two adjacent points with both
steps steeper than 1.5 px per px of height (30 px per 20-px CULane row;
:func:`hdlane.detector.continuity.is_zigzag`). Prints, per run and target, zig-zag lanes / lanes
and the score (CULane-like total F1, TuSimple-like accuracy), and the same count on the targets'
ground truth.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hdlane.datasets import culane as culane_ds
from hdlane.datasets.tusimple import lane_points, read_labels, read_predictions
from hdlane.detector.continuity import zigzag_lanes


def culane_lanes(folder: Path) -> list:
    return [[tuple(p) for p in lane] for path in sorted(folder.rglob("*.lines.txt"))
            for lane in culane_ds.read_lines_file(path)]


def tusimple_lanes(predictions: Path, labels: Path) -> list:
    rows = {f.raw_file: f.h_samples for f in read_labels(labels)}
    return [[tuple(p) for p in lane_points(lane, rows[frame.raw_file])]
            for frame in read_predictions(predictions) for lane in frame.lanes]


def count(lanes: list) -> tuple[int, int]:
    lanes = [lane for lane in lanes if len(lane) >= 2]
    return zigzag_lanes(lanes), len(lanes)


def run_rows(run_dir: Path) -> dict[tuple[str, str], dict]:
    res = run_dir / "results"
    out = {}
    for run in sorted(p.name for p in (res / "predictions").iterdir() if p.is_dir()):
        for target in ("culane", "tusimple"):
            folder = res / "predictions" / run / target
            scores = res / "evaluation" / run / f"{target}.json"
            if not folder.exists() or not scores.exists():
                continue
            if target == "culane":
                zig, n = count(culane_lanes(folder))
                score = json.loads(scores.read_text())["total"]["f1"]
            else:
                zig, n = count(tusimple_lanes(folder / "predictions.json", res / "targets/tusimple/test_label.json"))
                score = json.loads(scores.read_text())["accuracy"]
            out[(run, target)] = {"zigzag": zig, "lanes": n, "score": score}
    return out


def ground_truth(run_dir: Path) -> dict[str, tuple[int, int]]:
    targets = run_dir / "results/targets"
    test = culane_ds.read_list(targets / "culane/list/test.txt")
    culane = [[tuple(p) for p in lane] for entry in test
              for lane in culane_ds.read_lines_file(targets / "culane" / culane_ds.lines_name(entry.lstrip("/")))]
    tusimple = [[tuple(p) for p in lane_points(lane, f.h_samples)]
                for f in read_labels(targets / "tusimple/test_label.json") for lane in f.lanes]
    return {"culane": count(culane), "tusimple": count(tusimple)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", type=Path, nargs="+")
    parser.add_argument("--names", nargs="*", default=None, help="a column label per RUN_DIR")
    args = parser.parse_args()
    names = args.names or [p.name for p in args.run_dirs]
    tables = [run_rows(p.resolve()) for p in args.run_dirs]
    keys = sorted(set().union(*tables))
    head = " | ".join(f"{n}: zig-zag / lanes | {n}: score" for n in names)
    print(f"| run | target | {head} |")
    print("|---|---|" + "---|---|" * len(names))
    for run, target in keys:
        cells = []
        for table in tables:
            r = table.get((run, target))
            cells += (["-", "-"] if r is None else
                      [f"{r['zigzag']} / {r['lanes']} ({100 * r['zigzag'] / max(r['lanes'], 1):.1f} %)",
                       f"{100 * r['score']:.1f}"])
        print(f"| {run} | {target} | " + " | ".join(cells) + " |")
    for target, (zig, n) in ground_truth(args.run_dirs[0].resolve()).items():
        print(f"\nground truth, {target}: {zig} / {n} lanes zig-zag")


if __name__ == "__main__":
    main()
