"""Scene-distance table and diverse selection at the paper's scale.

    python benchmarks/structure_speed.py [--scenes 7184] [--k 1000] [--blocks 8]
                                         [--repeats 5] [--large 100000 --large-k 7184 --workers 2]

Builds lane coefficients for N masks of 1-4 lanes from a seeded synthetic distribution (M = 4),
times the eq.-5 table (all N^2 pairs, block by block, as the workflow's jobs do) with its peak
memory, writes the blocks, times the selection of K from the blocks beside the same selection on
the table held in memory (the in-memory greedy is the peer), and compares objectives with the best
of many random subsets and, on N = 20, with the exact optimum. ``--large N`` then selects
``--large-k`` of N scenes with distances computed on demand (no table), as
``structure.distances: on_demand`` does, and prints time and peak memory. Run it with
OMP_NUM_THREADS=1 for the one-core table figure.
"""

from __future__ import annotations

import argparse
import itertools
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

import hdlane.structure.distance as structure
from hdlane.selection.core_set import objective, select_diverse
from hdlane.structure.distance import BlockedMatrix, SceneLanes, auto_kappa, block_ranges, scene_distance_rows


def synthetic_scenes(n: int, seed: int = 0) -> SceneLanes:
    rng = np.random.default_rng(seed)
    coeffs = np.zeros((n, 4, 4), np.float32)
    valid = np.zeros((n, 4), bool)
    for i in range(n):
        m = rng.choice([1, 2, 3, 4], p=[0.05, 0.15, 0.35, 0.45])
        centre = rng.normal(0, [1.0, 0.3, 0.1, 0.05])
        for k in range(m):
            coeffs[i, k] = centre + [k * 0.8 - 1.2, rng.normal(0, 0.4), rng.normal(0, 0.1), rng.normal(0, 0.03)]
            valid[i, k] = True
    return SceneLanes([f"s{i:05d}" for i in range(n)], coeffs, valid)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=int, default=7184)
    parser.add_argument("--k", type=int, default=1000)
    parser.add_argument("--blocks", type=int, default=8)
    parser.add_argument("--random-subsets", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5, help="timed selections per method (median printed)")
    parser.add_argument("--large", type=int, default=0, help="also select from this many scenes on demand")
    parser.add_argument("--large-k", type=int, default=7184)
    parser.add_argument("--workers", type=int, default=2, help="threads of the on-demand streamed pass")
    args = parser.parse_args()
    scenes = synthetic_scenes(args.scenes)
    kappa = auto_kappa(scenes)
    n = args.scenes
    print(f"N = {n} masks ({n * n / 1e6:.1f}M ordered pairs), M = 4, kappa = {kappa:.3f}, {args.blocks} blocks\n")

    start = time.perf_counter()
    for rows in block_ranges(n, args.blocks):
        scene_distance_rows(scenes, rows, kappa)
    table_s = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

    tmp = Path(tempfile.mkdtemp(prefix="structure_bench_"))
    structure.load_scene_lanes = lambda a, b: (scenes, [])  # feed the synthetic scenes to the block writer
    # pyarrow imports pandas at its first array: once per process, and in the workflow's job already
    # paid by reading the eigenlanes table, so it is not part of the table's cost.
    import pyarrow as pa

    pa.array([0])
    start = time.perf_counter()
    paths = [tmp / f"block{b}.parquet" for b in range(args.blocks)]
    for b, path in enumerate(paths):
        structure.write_distance_block("-", "-", kappa, args.blocks, b, path)
    write_s = time.perf_counter() - start
    matrix = BlockedMatrix(paths)
    print("| step | seconds | peak memory |")
    print("|---|---|---|")
    print(f"| distance table, all pairs (compute only) | {table_s:.1f} | {peak / 2**20:.0f} MiB (process max RSS) |")
    print(f"| distance table, compute + write {args.blocks} Parquet blocks | {write_s:.1f} | "
          f"{sum(p.stat().st_size for p in paths) / 2**20:.0f} MiB on disk |")
    lane_pairs = int((scenes.counts[:, None] * scenes.counts[None, :]).sum())
    print(f"| floor: {lane_pairs / 1e6:.0f}M lane pairs x ~14 flop = {14 * lane_pairs / 1e9:.1f} GFLOP "
          f"(~{14 * lane_pairs / 1e9 / 20:.2f} s at 20 GFLOP/s on one core) | | |")
    results = {}
    for method in ("greedy", "greedy_swap", "kcenter"):
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            chosen = select_diverse(BlockedMatrix(paths), args.k, method=method)
            times.append(time.perf_counter() - start)
        results[method] = (float(np.median(times)), objective(matrix, chosen))
        print(f"| select K = {args.k}, {method} (from the blocks on disk, opening included; median of "
              f"{args.repeats}, {min(times):.2f}-{max(times):.2f}) | {results[method][0]:.2f} | |")
    dense = np.stack([matrix.row(i) for i in range(n)])
    for method in ("greedy", "greedy_swap"):
        start = time.perf_counter()
        same = select_diverse(dense, args.k, method=method) == select_diverse(matrix, args.k, method=method)
        t = (time.perf_counter() - start) / 2
        print(f"| peer: select K = {args.k}, {method} on the table in memory (float64 array) | ~{t:.2f} | "
              f"same selection: {same} |")
    del dense
    print(f"\nprocess max RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB\n")
    best_random = max(objective(matrix, select_diverse(matrix, args.k, method="random", seed=s))
                      for s in range(args.random_subsets))
    print("| objective ratio | greedy | greedy + swap | k-center |")
    print("|---|---|---|---|")
    print(f"| vs best of {args.random_subsets} random subsets (N = {n}, K = {args.k}) | "
          f"{results['greedy'][1] / best_random:.3f} | {results['greedy_swap'][1] / best_random:.3f} | "
          f"{results['kcenter'][1] / best_random:.3f} |")
    small = synthetic_scenes(20, seed=1)
    d = scene_distance_rows(small, slice(0, 20), auto_kappa(small)).astype(np.float64)
    d = 0.5 * (d + d.T)
    k_small = 5
    opt = max(d[np.ix_(c, c)].sum() / 2 for c in map(list, itertools.combinations(range(20), k_small)))
    g = select_diverse(d, k_small, method="greedy")
    s = select_diverse(d, k_small, method="greedy_swap")
    kc = select_diverse(d, k_small, method="kcenter")
    obj = lambda c: d[np.ix_(c, c)].sum() / 2
    print(f"| vs exact optimum (N = 20, K = {k_small}) | {obj(g) / opt:.3f} | {obj(s) / opt:.3f} | {obj(kc) / opt:.3f} |")
    if args.large:
        large(args.large, args.large_k, args.workers)


def large(n: int, k: int, workers: int) -> None:
    """Greedy selection of k of n scenes with rows computed on demand (no table)."""
    from hdlane.structure.distance import SceneDistance

    scenes = synthetic_scenes(n, seed=2)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    source = SceneDistance(scenes, auto_kappa(scenes), workers=workers)
    start = time.perf_counter()
    pair = source.farthest_pair()
    seed_s = time.perf_counter() - start
    start = time.perf_counter()
    chosen = select_diverse(source, k, method="greedy")
    total_s = time.perf_counter() - start
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"\nN = {n} scenes ({n * n / 1e9:.0f}G ordered pairs; the table would be {n * n * 4 / 1e9:.0f} GB), "
          f"greedy K = {k}, distances on demand, {workers} threads\n")
    print("| step | seconds |")
    print("|---|---|")
    print(f"| seed pair: one streamed pass over all pairs | {seed_s:.0f} |")
    print(f"| greedy: {k - 2} picks after the seed pair (one row each) | {total_s:.0f} |")
    print(f"| total | {seed_s + total_s:.0f} |")
    print(f"\nseed pair {pair}, {len(set(chosen))} distinct picks; process max RSS {rss / 1024:.0f} MiB "
          f"(before the selection: {before / 1024:.0f} MiB)")


if __name__ == "__main__":
    main()
