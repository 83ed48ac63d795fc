"""The generator budget curve: what more painter training buys the detector, measured through the
pipeline itself on a finished default run.

    python benchmarks/generator_budget.py RUN_DIR [--iterations 600 1800 5400] [--diffaugment 1800]
        [--work benchmarks/out/generator_budget] [--cores 2] [--threads N] [--configfile CONFIG.yaml ...]

RUN_DIR is a folder in which the default pipeline finished (it holds ``results/`` and
``.snakemake/``). For each point the folder is copied to ``WORK/<point>`` and Snakemake is run
there with the lanes-only painter's ``generator.iterations`` (and, for ``--diffaugment`` points,
``generator.diffaugment: [color, translation, cutout]``) changed, asking only for what ``ours``
needs: Snakemake reruns the painter, its candidates, their selection and the ``ours`` detector, and
nothing else (the attribute painter, the photos, the other detectors are reused). A point whose
settings equal RUN_DIR's is read from RUN_DIR itself.

Prints one row per point: generator iterations and training seconds, label consistency of the
painted candidates and their within-scene MS-SSIM (the surroundings report), painting → photo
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
    cfg = _read(run_dir / "results/generator/source/train.json")["config"]
    return {"iterations": cfg["iterations"], "diffaugment": list(cfg.get("diffaugment") or [])}


def run_point(run_dir: Path, work: Path, iterations: int, diffaugment: list[str], cores: int,
              extra_configs: list[str], threads: int | None = None) -> Path:
    """A copy of RUN_DIR with the painter changed, rerun up to ours' scores; returns the folder."""
    name = f"it{iterations}" + ("-diffaugment" if diffaugment else "")
    folder = work / name
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(run_dir, folder, symlinks=True, ignore=shutil.ignore_patterns("*.tmp", ".venv", ".git"))
    override = folder / "budget.yaml"
    generator = {"iterations": iterations, "diffaugment": diffaugment}
    if threads:  # its speed (and, through the order of float sums, its weights a little)
        generator["threads"] = threads
    override.write_text(yaml.safe_dump({"generator": generator}))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--directory", str(folder),
           "--cores", str(cores), *TARGETS, "--configfile", *extra_configs, str(override)]
    print(f"[{name}] {' '.join(cmd[3:])}", flush=True)
    subprocess.run(cmd, check=True, cwd=folder, stdout=subprocess.DEVNULL)
    return folder


def row(folder: Path, source_only_val: float) -> dict:
    gen = _read(folder / "results/generator/source/train.json")
    history = gen["history"]
    surroundings = _read(folder / "results/report/source_surroundings.json")
    train = _read(folder / f"results/detector/{RUN}/train.json")
    culane = _read(folder / f"results/evaluation/{RUN}/culane.json")
    tusimple = _read(folder / f"results/evaluation/{RUN}/tusimple.json")
    consistency = surroundings.get("label_consistency", {})
    return {"iterations": gen["iterations"], "diffaugment": ", ".join(gen["config"].get("diffaugment") or []) or "-",
            "iterations_per_s": history[-1].get("iterations_per_s"),
            "label_consistency": consistency.get("f1_ratio"), "ms_ssim": surroundings.get("ms_ssim_within_scene_mean"),
            "transfer": train["selected_val"]["f1"] / source_only_val if source_only_val else None,
            "val_f1": train["selected_val"]["f1"], "culane_f1": culane["total"]["f1"],
            "tusimple_acc": tusimple["accuracy"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--iterations", type=int, nargs="+", default=[600, 1800, 5400])
    parser.add_argument("--diffaugment", type=int, nargs="*", default=[1800], metavar="ITERATIONS")
    parser.add_argument("--work", type=Path, default=ROOT / "benchmarks/out/generator_budget")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--threads", type=int, default=None, help="generator.threads of the retrained painter")
    parser.add_argument("--configfile", nargs="*", default=[str(ROOT / "config/config.yaml")],
                        help="the config files RUN_DIR was run with (the override goes on top)")
    args = parser.parse_args()
    run_dir = args.run_dir.resolve()
    base = point_settings(run_dir)
    source_only = _read(run_dir / "results/detector/source_only-source-s0/train.json")["selected_val"]["f1"]
    points = [(n, []) for n in args.iterations] + [(n, DIFFAUGMENT) for n in args.diffaugment]
    rows = []
    for iterations, diffaugment in points:
        same = iterations == base["iterations"] and sorted(diffaugment) == sorted(base["diffaugment"])
        folder = run_dir if same else run_point(run_dir, args.work.resolve(), iterations, diffaugment, args.cores,
                                                args.configfile, args.threads)
        rows.append(row(folder, source_only))
    print("\n| generator iterations | DiffAugment | it/s | label consistency | within-scene MS-SSIM | "
          "ours val F1 (held-out photos) | transfer (x source_only) | CULane-like F1 | TuSimple-like Acc |")
    print("|---|---|---|---|---|---|---|---|---|")
    fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    for r in rows:
        print(f"| {r['iterations']} | {r['diffaugment']} | {fmt(r['iterations_per_s'], '.2f')} | "
              f"{fmt(r['label_consistency'], '.3f')} | {fmt(r['ms_ssim'], '.3f')} | {r['val_f1']:.3f} | "
              f"{fmt(r['transfer'], '.2f')} | {100 * r['culane_f1']:.1f} | {100 * r['tusimple_acc']:.1f} |")
    print(f"\nsource_only val F1 on the held-out source photos: {source_only:.3f}; one training seed per point.")


if __name__ == "__main__":
    main()
