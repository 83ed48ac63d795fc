"""The surroundings stage at scale: per-scene paint / score / select time and bytes written, both
MS-SSIM paths and both ``keep_candidates`` modes, and the estimate for the paper's 7,184 scenes.

    python benchmarks/surroundings_scale.py RUN_DIR [--model MODEL.pt | --config config/gpu.yaml]
        [--scenes 3] [--candidates 100] [--k 5] [--device auto] [--ms-ssim-device auto]
        [--threads 2] [--paper-scenes 7184] [--work benchmarks/out/surroundings_scale]

RUN_DIR holds a finished run's ``results/``: its scene table (``results/surroundings/source/
scenes.parquet``) gives the masks. The painter is ``--model`` (a trained checkpoint; default the
run's own ``results/generator/source/model.pt``) or, with ``--config``, a freshly initialized one
of that config's ``generator`` section (e.g. the GPU config's 768 x 256 OASIS): its times are real,
its PNG sizes are not (untrained paintings compress differently), and the table says so.

Both modes run the library's own functions on the same ``--scenes`` scenes: ``all`` is
``synthesize_chunk`` -> ``image_similarity_chunk`` -> ``select_images_chunk`` (the three rules),
``selected`` is ``paint_and_select_chunk`` (one rule); the MS-SSIM paths are the OpenCV one and the
torch one on ``--ms-ssim-device`` (when that is not the CPU). The extrapolation to
``--paper-scenes`` scenes multiplies the per-scene figures and is printed as an estimate.
Run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import pandas as pd  # noqa: E402
import pyarrow as pa  # noqa: E402
import torch  # noqa: E402

from hdlane.core.io import read_table, write_table  # noqa: E402
from hdlane.core.model_files import save_model_file  # noqa: E402
from hdlane.generator.synthesize import synthesize_chunk  # noqa: E402
from hdlane.selection.ms_ssim import ms_ssim_device  # noqa: E402
from hdlane.surroundings.diversity import image_similarity_chunk, select_images_chunk  # noqa: E402
from hdlane.surroundings.selected_only import paint_and_select_chunk  # noqa: E402


def untrained_model(config: Path, out: Path) -> Path:
    """A model file of a freshly initialized generator of ``config``'s generator section."""
    import yaml

    from hdlane.core.schema import with_section_defaults
    from hdlane.generator import build_generator, generator_kwargs

    section = yaml.safe_load(config.read_text()).get("generator", {})
    cfg = with_section_defaults(section, "generator")
    torch.manual_seed(0)
    g, _ = build_generator(cfg["name"], **generator_kwargs(cfg))
    save_model_file(out, {"ema": g.state_dict(), "config": json.dumps(cfg, sort_keys=True), "name": cfg["name"],
                          "kwargs": json.dumps(generator_kwargs(cfg)), "iterations": 0})
    return out


def tree_bytes(*paths: Path) -> int:
    total = 0
    for p in paths:
        total += p.stat().st_size if p.is_file() else sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
    return total


def sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--model", type=Path)
    parser.add_argument("--config", type=Path, help="paint with an untrained generator of this config")
    parser.add_argument("--scenes", type=int, default=3)
    parser.add_argument("--candidates", type=int, default=100)
    parser.add_argument("--k", type=int, default=5)
    parser.add_argument("--device", default="auto", help="where the painter runs")
    parser.add_argument("--ms-ssim-device", default="auto")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--paper-scenes", type=int, default=7184)
    parser.add_argument("--work", type=Path, default=ROOT / "benchmarks/out/surroundings_scale")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    results = args.run_dir / "results"
    shutil.rmtree(args.work, ignore_errors=True)
    args.work.mkdir(parents=True)
    if args.config is not None:
        model, trained = untrained_model(args.config, args.work / "untrained.pt"), False
    else:
        model, trained = args.model or results / "generator/source/model.pt", True
    scenes_all = read_table(results / "surroundings/source/scenes.parquet").to_pandas()
    pick = scenes_all.iloc[:args.scenes].copy()
    pick["chunk"] = 0
    pick["diverse"] = True  # the scenes a diverse-images run reads: their selections are kept
    pick["mask"] = [str((results / "surroundings/source" / m).resolve()) for m in pick["mask"]]
    if "attributes" in pick:
        pick = pick.drop(columns="attributes")
    scenes = args.work / "scenes.parquet"
    write_table(scenes, pa.Table.from_pandas(pick, preserve_index=False))
    painter = "cuda" if args.device == "auto" and torch.cuda.is_available() else args.device
    painter = "cpu" if painter == "auto" else painter
    scorer = ms_ssim_device(args.ms_ssim_device)
    n = len(pick)
    runs = [{"images": "diverse", "K": args.k, "seed": 0, "scenes": "diverse"}]

    rows = []
    paths = ["cpu"] + ([scorer] if scorer != "cpu" else [])
    for path in paths:
        out = args.work / f"all-{path}"
        sync(painter)
        t0 = time.perf_counter()
        synthesize_chunk(model, scenes, 0, args.candidates, 0, out / "candidates", threads=args.threads, device=painter)
        sync(painter)
        t1 = time.perf_counter()
        image_similarity_chunk(out / "candidates", out / "similarity.parquet", threads=args.threads, device=path)
        sync(path)
        t2 = time.perf_counter()
        select_images_chunk(out / "similarity.parquet", [args.k], "greedy_swap", 0, out / "selected.parquet")
        t3 = time.perf_counter()
        rows.append(("all (3 rules)", path, (t1 - t0) / n, (t2 - t1) / n, (t3 - t2) / n,
                     tree_bytes(out) / n, args.candidates))
    for path in paths:
        out = args.work / f"selected-{path}"
        sync(painter)
        t0 = time.perf_counter()
        counts = paint_and_select_chunk(model, scenes, 0, args.candidates, 0, [args.k], "greedy_swap", 0, runs, 0,
                                        out / "candidates", out / "similarity.parquet", [out / "selected.parquet"],
                                        threads=args.threads, device=painter, ms_ssim_device=path)
        sync(painter)
        total = time.perf_counter() - t0
        seconds = json.loads(pa.parquet.read_schema(out / "candidates/index.parquet").metadata[b"seconds"])
        rows.append(("selected (1 rule)", path, seconds["paint"] / n, seconds["score"] / n,
                     (total - seconds["paint"] - seconds["score"]) / n, counts["bytes"] / n, counts["kept"] / n))
        same = {name: pd.read_parquet(out / name).equals(pd.read_parquet(args.work / f"all-{path}" / name))
                for name in ("similarity.parquet", "selected.parquet")}
        print(f"selected-{path}: the same tables as the three-rule path on this MS-SSIM path: {same}")

    g = torch.load(model, map_location="cpu", weights_only=True)
    size = json.loads(g["kwargs"])
    device_name = torch.cuda.get_device_name(0) if painter.startswith("cuda") else f"CPU, {args.threads} threads"
    print(f"\n{n} scenes x {args.candidates} candidates at {size['width']} x {size['height']}, K_image {args.k}; "
          f"painter {g['name']} ({'trained' if trained else 'untrained: bytes not representative'}) on {painter}; "
          f"{device_name}; torch {torch.__version__}\n")
    print("| mode | MS-SSIM path | paint s/scene | score s/scene | select + write s/scene | bytes/scene | "
          "images kept/scene |")
    print("|---|---|---|---|---|---|---|")
    for mode, path, paint, score, rest, size_b, kept in rows:
        label = "OpenCV (CPU)" if path == "cpu" else f"torch ({path})"
        print(f"| {mode} | {label} | {paint:.2f} | {score:.2f} | {rest:.2f} | {size_b / 1e6:.2f} MB | {kept:g} |")
    print(f"\nEstimate for {args.paper_scenes} scenes (per-scene figures x {args.paper_scenes}, one device, no overlap):")
    for mode, path, paint, score, rest, size_b, _ in rows:
        hours = (paint + score + rest) * args.paper_scenes / 3600
        print(f"- {mode}, {path}: {hours:.1f} h, {size_b * args.paper_scenes / 1e9:.1f} GB")


if __name__ == "__main__":
    main()
