"""Speed of the CULane metric on synthetic frames (4 GT and 4 predicted lanes each).

    python benchmarks/culane_metric_speed.py [--frames 5000] [--workers 2] [--out DIR] [--official BIN]

Writes a CULane-layout fixture (list file, GT and prediction .lines.txt trees) of random smooth
lanes and perturbed predictions, then times hdlane's metric with 1 process and with ``--workers``
processes. With ``--official BIN`` (the official evaluator, e.g. SCNN's tools/lane_evaluation built with
its own Makefile) it also times that binary on the same fixture with OMP_NUM_THREADS = 1 and
``--workers`` and prints its counts beside hdlane's, which must be identical.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import sys

from hdlane.metrics.culane import evaluate_culane

# The frames are the tests' CULane fixture (tests/culane_fixtures.py): one generator, owned there.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from culane_fixtures import write_random_frames as write_fixture  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=5000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="keep the fixture here")
    parser.add_argument("--official", default=None, help="path of the official evaluator binary (peer)")
    args = parser.parse_args()
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="culane_bench_"))
    write_fixture(root, args.frames)
    print(f"{args.frames} frames, 4 GT + 4 predicted lanes each, fixture in {root}\n")
    print("| evaluator | seconds | frames/s | tp | fp | fn | F1 |")
    print("|---|---|---|---|---|---|---|")
    ours = {}
    for workers in sorted({1, args.workers}):
        start = time.perf_counter()
        r = evaluate_culane(root / "list" / "test.txt", root / "gt", root / "pred", workers=workers)
        s = time.perf_counter() - start
        ours[workers] = (s, (r["tp"], r["fp"], r["fn"]))
        print(f"| hdlane, {workers} process(es) | {s:.1f} | {args.frames / s:,.0f} | {r['tp']} | {r['fp']} | {r['fn']} | "
              f"{r['f1']:.6f} |")
    if args.official:
        for threads in sorted({1, args.workers}):
            s, counts = run_official(args.official, root, threads)
            print(f"| official evaluator, {threads} OpenMP thread(s) | {s:.1f} | {args.frames / s:,.0f} | "
                  f"{counts[0]} | {counts[1]} | {counts[2]} | |")
            print(f"|   hdlane speed-up at {threads} | {s / ours[threads][0]:.1f}x | | counts identical: "
                  f"{counts == ours[threads][1]} | | | |")


def run_official(binary: str, root: Path, threads: int) -> tuple[float, tuple[int, int, int]]:
    import os
    import re
    import subprocess

    out = root / f"official_{threads}.txt"
    (root / "images").mkdir(exist_ok=True)  # read only with -s (visualisation)
    cmd = [binary, "-a", f"{root}/gt/", "-d", f"{root}/pred/", "-i", f"{root}/images/", "-l",
           str(root / "list" / "test.txt"), "-w", "30", "-t", "0.5", "-c", "1640", "-r", "590", "-f", "1", "-o", str(out)]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "OMP_NUM_THREADS": str(threads)})
    s = time.perf_counter() - start
    m = re.search(r"tp: (\d+) fp: (\d+) fn: (\d+)", out.read_text())
    return s, (int(m.group(1)), int(m.group(2)), int(m.group(3)))


if __name__ == "__main__":
    main()
