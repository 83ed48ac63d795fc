"""The generator budget curve and the painter's levers: what more painter training, or a changed
painter, buys the detector, measured through the pipeline itself on a finished default run.

    python benchmarks/generator_budget.py RUN_DIR [--iterations 600 1800 5400] [--diffaugment 1800]
        [--lever NAME KEY=VALUE ...] [--work benchmarks/out/generator_budget] [--cores 2] [--threads N]
        [--configfile CONFIG.yaml ...]

RUN_DIR is a folder in which the default pipeline finished (it holds ``results/`` and
``.snakemake/``). For each point the folder is copied to ``WORK/<point>`` and Snakemake is run
there with the lanes-only painter's settings changed, asking only for what ``ours`` needs:
Snakemake reruns the painter, its candidates, their selection and the ``ours`` detector, and
nothing else (the attribute painter, the photos, the other detectors are reused). A point is
``generator.iterations`` alone (``--iterations``), with ``generator.diffaugment: [color,
translation, cutout]`` (``--diffaugment``), or any ``generator`` keys (``--lever NAME KEY=VALUE ...``,
values read as YAML, repeatable: ``--lever style8 style_dim=8 diversity_scale=8``; with ``--lever``
the budget-curve points run only where ``--iterations`` / ``--diffaugment`` name them). A point whose
settings equal RUN_DIR's is read from RUN_DIR itself. ``--reuse-upstream`` is for a library that
changed since RUN_DIR was made in ways that do not touch what comes before the painter (a new
painter option): the copy's painter outputs are removed and Snakemake reruns by file times only
(``--rerun-triggers mtime``), so the painter and everything after it rerun and the world, masks
and photos are reused instead of remade for the code change.

Prints one row per point: the painter's settings that differ from RUN_DIR's, its training seconds
(the rule's benchmark file: compare only points run alike) and iterations/s, label consistency of
the painted candidates and their within-scene MS-SSIM (the surroundings report), painting → photo
transfer of ``ours`` (its selected-step F1 on the held-out source photos over ``source_only``'s),
and ``ours``' CULane-like total F1 and TuSimple-like accuracy. One training seed per point: the
spread between points is of the order of a retrain's (say so when quoting it).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
RUN = "ours-source-s0"
TARGETS = [f"results/evaluation/{RUN}/culane.json", f"results/evaluation/{RUN}/tusimple.json",
           f"results/detector/{RUN}/train.json", "results/report/source_surroundings.json",
           "results/generator/source/train.json"]
DIFFAUGMENT = ["color", "translation", "cutout"]


def _read(path: Path) -> dict:
    return json.loads(path.read_text())


def point_settings(run_dir: Path) -> dict:
    """The painter settings RUN_DIR was made with (from its generator's train.json)."""
    return dict(_read(run_dir / "results/generator/source/train.json")["config"])


def changed(base: dict, overrides: dict) -> dict:
    """The overrides that differ from the painter RUN_DIR was made with (lists compared as sets)."""
    def same(a, b):
        return sorted(a or []) == sorted(b or []) if isinstance(a, list) or isinstance(b, list) else a == b
    return {k: v for k, v in overrides.items() if not same(base.get(k), v)}


def run_point(run_dir: Path, work: Path, name: str, overrides: dict, cores: int, extra_configs: list[str],
              threads: int | None = None, reuse_upstream: bool = False) -> Path:
    """A copy of RUN_DIR with the painter's ``generator`` keys changed, rerun up to ours' scores;
    returns the folder."""
    folder = work / name
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(run_dir, folder, symlinks=True, ignore=shutil.ignore_patterns("*.tmp", ".venv", ".git"))
    override = folder / "budget.yaml"
    generator = dict(overrides)
    if threads:  # its speed (and, through the order of float sums, its weights a little)
        generator["threads"] = threads
    override.write_text(yaml.safe_dump({"generator": generator}))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--directory", str(folder),
           "--cores", str(cores), *TARGETS, "--configfile", *extra_configs, str(override)]
    if reuse_upstream:
        for out in ("model.pt", "train.json"):
            (folder / "results/generator/source" / out).unlink()
        cmd += ["--rerun-triggers", "mtime"]
    print(f"[{name}] {' '.join(cmd[3:])}", flush=True)
    subprocess.run(cmd, check=True, cwd=folder, stdout=subprocess.DEVNULL)
    return folder


def parse_lever(words: list[str]) -> tuple[str, dict]:
    """``NAME KEY=VALUE ...`` -> (NAME, {KEY: VALUE}) with each value read as YAML."""
    if len(words) < 2 or any("=" not in w for w in words[1:]):
        raise SystemExit(f"--lever {' '.join(words)}: expected NAME KEY=VALUE [KEY=VALUE ...]")
    return words[0], {k: yaml.safe_load(v) for k, v in (w.split("=", 1) for w in words[1:])}


def row(folder: Path, source_only_val: float, settings: str) -> dict:
    gen = _read(folder / "results/generator/source/train.json")
    history = gen["history"]
    surroundings = _read(folder / "results/report/source_surroundings.json")
    train = _read(folder / f"results/detector/{RUN}/train.json")
    culane = _read(folder / f"results/evaluation/{RUN}/culane.json")
    tusimple = _read(folder / f"results/evaluation/{RUN}/tusimple.json")
    bench = folder / "results/benchmarks/train_generator/source.tsv"
    seconds = float(bench.read_text().splitlines()[1].split("\t")[0]) if bench.exists() else None
    consistency = surroundings.get("label_consistency", {})
    return {"settings": settings, "iterations": gen["iterations"], "train_s": seconds,
            "iterations_per_s": history[-1].get("iterations_per_s"),
            "label_consistency": consistency.get("f1_ratio"), "ms_ssim": surroundings.get("ms_ssim_within_scene_mean"),
            "transfer": train["selected_val"]["f1"] / source_only_val if source_only_val else None,
            "val_f1": train["selected_val"]["f1"], "culane_f1": culane["total"]["f1"],
            "tusimple_acc": tusimple["accuracy"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    # Without --lever the defaults are the budget curve; with it only the points asked for run (each
    # point is a painter and a detector retrained, ~25 min on 2 cores).
    parser.add_argument("--iterations", type=int, nargs="+", default=None)
    parser.add_argument("--diffaugment", type=int, nargs="*", default=None, metavar="ITERATIONS",
                        help="points with DiffAugment (default 1800 without --lever; no value: none)")
    parser.add_argument("--lever", nargs="+", action="append", default=[], metavar="NAME KEY=VALUE",
                        help="a point with these generator keys changed (repeatable)")
    parser.add_argument("--work", type=Path, default=ROOT / "benchmarks/out/generator_budget")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--threads", type=int, default=None, help="generator.threads of the retrained painter")
    parser.add_argument("--reuse-upstream", action="store_true",
                        help="keep RUN_DIR's outputs before the painter although the library changed since")
    parser.add_argument("--configfile", nargs="*", default=[str(ROOT / "config/config.yaml")],
                        help="the config files RUN_DIR was run with (the override goes on top)")
    args = parser.parse_args()
    if args.iterations is None:
        args.iterations = [] if args.lever else [600, 1800, 5400]
    if args.diffaugment is None:
        args.diffaugment = [] if args.lever else [1800]
    run_dir = args.run_dir.resolve()
    base = point_settings(run_dir)
    source_only = _read(run_dir / "results/detector/source_only-source-s0/train.json")["selected_val"]["f1"]
    points = ([(f"it{n}", {"iterations": n, "diffaugment": []}) for n in args.iterations]
              + [(f"it{n}-diffaugment", {"iterations": n, "diffaugment": DIFFAUGMENT}) for n in args.diffaugment]
              + [parse_lever(words) for words in args.lever])
    rows = []
    for name, overrides in points:
        diff = changed(base, overrides)
        folder = run_dir if not diff else run_point(run_dir, args.work.resolve(), name, overrides, args.cores,
                                                    args.configfile, args.threads, args.reuse_upstream)
        rows.append(row(folder, source_only, ", ".join(f"{k} {v}" for k, v in diff.items()) or "RUN_DIR's"))
    print("\n| painter (changed keys) | iterations | training s | it/s | label consistency | within-scene MS-SSIM | "
          "ours val F1 (held-out photos) | transfer (x source_only) | CULane-like F1 | TuSimple-like Acc |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    for r in rows:
        print(f"| {r['settings']} | {r['iterations']} | {fmt(r['train_s'], '.0f')} | "
              f"{fmt(r['iterations_per_s'], '.2f')} | "
              f"{fmt(r['label_consistency'], '.3f')} | {fmt(r['ms_ssim'], '.3f')} | {r['val_f1']:.3f} | "
              f"{fmt(r['transfer'], '.2f')} | {100 * r['culane_f1']:.1f} | {100 * r['tusimple_acc']:.1f} |")
    print(f"\nsource_only val F1 on the held-out source photos: {source_only:.3f}; one training seed per point.")


if __name__ == "__main__":
    main()
