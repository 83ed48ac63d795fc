"""Adversarial CULane frames: hdlane's metric against the official evaluator, count for count.

    python benchmarks/culane_adversarial.py --official PATH/evaluate [--frames 400] [--seeds 1 2]

Writes, per seed, a CULane-layout fixture of hard cases: lanes crossing every canvas edge, running
along the top, left and right edges, zigzags, near-horizontal lanes, lanes within a pixel or two,
2-point lanes, repeated points (the official spline divides by zero), lanes drawn entirely off the
canvas, reversed, shuffled and near-duplicate predictions, blank, 1-point and garbage lines,
numbers with 0-3 decimals, missing prediction files. Then scores it with hdlane and with the
official binary (SCNN's tools/lane_evaluation, built from its sources) at IoU 0.3, 0.5, 0.75, 0.9
and prints both counts; any difference is a bug in hdlane.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from hdlane.metrics.culane import evaluate_culane


def write_fixture(root: Path, frames: int, seed: int) -> Path:
    rng = np.random.default_rng(seed)

    def lane(kind):
        n = int(rng.integers(2, 30))
        if kind == 0:  # road-like from the bottom
            ys = np.arange(590, 590 - 10 * n, -10.0); return np.stack([rng.uniform(-100, 1740) + np.cumsum(rng.normal(0, 8, n)), ys], 1)
        if kind == 1:  # wild, crossing edges
            return np.stack([rng.uniform(-150, 1800) + np.cumsum(rng.normal(0, 40, n)), np.sort(rng.uniform(-40, 640, n))[::-1]], 1)
        if kind == 2:  # along the top edge
            return np.stack([rng.uniform(0, 1640) + np.cumsum(rng.normal(0, 3, n)), rng.uniform(-10, 30) + np.cumsum(rng.uniform(0, 2, n))], 1)
        if kind == 3:  # zigzag
            return np.stack([rng.uniform(100, 1500) + np.cumsum(rng.normal(0, 10, n)), 300 + np.cumsum(rng.normal(0, 10, n))], 1)
        if kind == 4:  # horizontal-ish
            xs = np.sort(rng.uniform(0, 1640, n)); return np.stack([xs, rng.uniform(0, 590) + np.cumsum(rng.normal(0, 1, n))], 1)
        if kind == 5:  # tiny (within a pixel or two)
            c = rng.uniform(0, 1640), rng.uniform(0, 590); m = max(n, 3)
            return np.stack([c[0] + rng.uniform(0, 1.2, m), c[1] + rng.uniform(0, 1.2, m)], 1)
        if kind == 6:  # two points
            return np.stack([rng.uniform(-50, 1700, 2), rng.uniform(-50, 650, 2)], 1)
        if kind == 7:  # along left/right edges
            x = rng.choice([rng.uniform(-20, 20), rng.uniform(1620, 1660)]); ys = np.arange(590, 590 - 12 * n, -12.0)
            return np.stack([x + np.cumsum(rng.normal(0, 1, n)), ys], 1)
        ys = np.arange(600, 600 - 20 * n, -20.0)  # vertical, 20-px rows, partly below
        return np.stack([np.full(n, rng.uniform(0, 1640)), ys], 1)
    def fmt(l):
        return " ".join(f"{v:.{int(rng.integers(0, 4))}f}" for p in l for v in p)
    entries = []
    for i in range(frames):
        e = f"/adv/{i:05d}.jpg"; entries.append(e)
        gt = [lane(int(rng.integers(0, 9))) for _ in range(int(rng.integers(0, 5)))]
        pred = []
        for g in gt:
            r = rng.random()
            if r < 0.4: pred.append(g + [rng.normal(0, 6), rng.normal(0, 2)])
            elif r < 0.5: pred.append(g[::-1])
            elif r < 0.55: pred.append(g[rng.permutation(len(g))])
            elif r < 0.65: pred.append(g + [rng.normal(0, 20), 0]); pred.append(g + [rng.normal(0, 20), 0])
        pred += [lane(int(rng.integers(0, 9))) for _ in range(int(rng.integers(0, 3)))]
        for name, ls in (("gt", gt), ("pred", pred)):
            if name == "pred" and rng.random() < 0.03: continue  # missing file
            text = [fmt(l) for l in ls]
            if rng.random() < 0.05: text.insert(int(rng.integers(0, len(text) + 1)), "")
            if rng.random() < 0.05: text.append("12.5 300")
            if rng.random() < 0.03: text.append("100 200 abc 300")
            p = root / name / "adv" / f"{i:05d}.lines.txt"; p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text("".join(t + " \n" for t in text))
    (root / "list").mkdir(exist_ok=True); (root / "list" / "test.txt").write_text("".join(e + "\n" for e in entries))
    return root


def official_counts(binary: str, root: Path, iou: float) -> tuple[int, int, int]:
    out = root / f"official_{iou}.txt"
    subprocess.run([binary, "-a", f"{root}/gt/", "-d", f"{root}/pred/", "-i", f"{root}/gt/", "-l",
                    str(root / "list" / "test.txt"), "-w", "30", "-t", str(iou), "-c", "1640", "-r", "590",
                    "-f", "1", "-o", str(out)], check=True, capture_output=True)
    m = re.search(r"tp: (\d+) fp: (\d+) fn: (\d+)", out.read_text())
    return int(m.group(1)), int(m.group(2)), int(m.group(3))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--official", required=True, help="path of the official evaluator binary")
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    print("| seed | IoU | official tp / fp / fn | hdlane tp / fp / fn | same |")
    print("|---|---|---|---|---|")
    for seed in args.seeds:
        root = write_fixture(Path(tempfile.mkdtemp(prefix=f"culane_adv{seed}_")), args.frames, seed)
        for iou in (0.3, 0.5, 0.75, 0.9):
            off = official_counts(args.official, root, iou)
            r = evaluate_culane(root / "list" / "test.txt", root / "gt", root / "pred", iou=iou)
            ours = (r["tp"], r["fp"], r["fn"])
            print(f"| {seed} | {iou} | {' / '.join(map(str, off))} | {' / '.join(map(str, ours))} | {off == ours} |")


if __name__ == "__main__":
    main()
