"""Generator variants scored as the pipeline scores its generator, on a finished run's own data.

    python benchmarks/generator_variants.py RESULTS_DIR [--variant NAME='{"key": value}' ...]
        [--scenes 40] [--candidates 5] [--threads 2] [--work DIR] [--domain source] [--detector-run RUN]

Trains one generator per variant (the run's `generator` config from config/config.yaml with the
variant's keys replaced) on RESULTS_DIR/photos/DOMAIN/photos.parquet, paints `--candidates` images
of `--scenes` scenes spread over RESULTS_DIR/surroundings/DOMAIN/scenes.parquet, and prints a table of
label consistency (CULane F1 of the run's source-only detector — `source_only-DOMAIN-s0`, or
`--detector-run`, e.g. `table3_source_only-tusimple_train-s0` for the Table III source — on the
painted images against their labels, over its F1 on the held-out source photos, as
`label_consistency` computes it), per-slot
recall and the mean within-scene MS-SSIM of the candidates (lower = more diverse). Without
`--variant` it compares the config's generator with OASIS's spectral norm on both networks.
Models, candidates and a label-consistency sheet per variant stay under `--work`.

`--probe-discriminator N` first trains the config's discriminator alone, as a segmenter of the
source photos (OASIS's class-balanced cross-entropy on real images only, the trainer's batches and
learning rate), for N iterations with and without spectral norm, at the config's Adam beta1 and
at 0.9, and prints its loss and the share of lane pixels it puts in the right slot: a
discriminator that cannot segment the photos gives its generator no lane signal.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from hdlane.config import deep_update, load_config
from hdlane.core.io import write_png
from hdlane.detector import postprocess_config
from hdlane.detector.infer import load_predictor
from hdlane.generator.synthesize import synthesize_chunk
from hdlane.generator.train import train_generator
from hdlane.surroundings.diversity import image_similarity_chunk
from hdlane.surroundings.label_consistency import consistency_scores, consistency_sheet
from hdlane.world.horizon import read_crop

DEFAULT_VARIANTS = {"config": {}, "spectral norm G + D (OASIS)": {"spectral_norm": ["generator", "discriminator"]}}


def probe_discriminator(photos: Path, cfg: dict, iterations: int) -> None:
    import torch

    from hdlane.generator import build_generator, generator_kwargs
    from hdlane.generator.losses import class_balanced_ce
    from hdlane.generator.train import load_training_pairs, training_batch

    images, labels, _, _ = load_training_pairs(photos, cfg["width"], cfg["height"])
    print(f"discriminator alone as a segmenter of {len(images)} source photos, {iterations} iterations\n")
    print("| spectral norm on D | D learning rate | Adam beta1 | loss (last 50 iterations) | "
          "lane pixels in the right slot |")
    print("|---|---|---|---|---|")
    lr = cfg["lr_d_factor"] * cfg["lr_g"]
    for sn, beta1 in ((["discriminator"], cfg["adam_beta1"]), ([], cfg["adam_beta1"]), (["discriminator"], 0.9),
                      ([], 0.9)):
        torch.manual_seed(cfg["seed"])
        _, d = build_generator(cfg["name"], **{**generator_kwargs(cfg), "spectral_norm": sn})
        opt = torch.optim.Adam(d.parameters(), lr=lr, betas=(beta1, 0.999))
        losses, right = [], []
        for it in range(iterations):
            real, lab, _, _ = training_batch(images, labels, it, cfg["seed"], cfg["batch_size"], (1,), "cpu")
            logits = d(real)
            loss = class_balanced_ce(logits, lab)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if it >= iterations - 50:
                losses.append(loss.item())
                lane = lab > 0
                right.append((logits.argmax(1)[lane] - 1 == lab[lane]).float().mean().item())
        print(f"| {'yes' if sn else 'no'} | {lr:g} | {beta1:g} | {np.mean(losses):.3f} | {np.mean(right):.1%} |",
              flush=True)
    print()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("results", type=Path)
    parser.add_argument("--config", default="config/config.yaml")
    parser.add_argument("--variant", action="append", default=[], help='NAME={"key": value, ...}')
    parser.add_argument("--scenes", type=int, default=40)
    parser.add_argument("--candidates", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--probe-discriminator", type=int, default=0, metavar="N")
    parser.add_argument("--work", type=Path, default=Path("benchmarks/out/generator_variants"))
    parser.add_argument("--domain", default="source", help="source domain whose photos and scenes to use")
    parser.add_argument("--detector-run", default=None, help="run whose detector reads the paintings "
                                                            "(default source_only-DOMAIN-s0)")
    args = parser.parse_args()
    variants = {}
    for text in args.variant:  # NAME={json}: the name may hold "=", the JSON starts at the first "={"
        name, sep, rest = text.partition("={")
        if not sep:
            parser.error(f"--variant {text!r}: expected NAME={{\"key\": value, ...}}")
        variants[name] = json.loads("{" + rest)
    variants = variants or DEFAULT_VARIANTS
    config = load_config(args.config)
    post = postprocess_config(config["detector"], config["detector"]["name"])
    res = args.results
    if args.probe_discriminator:
        import torch

        torch.set_num_threads(args.threads)
        probe_discriminator(res / f"photos/{args.domain}/photos.parquet", config["generator"], args.probe_discriminator)
    detector = res / "detector" / (args.detector_run or f"source_only-{args.domain}-s0")
    scenes = pd.read_parquet(res / f"surroundings/{args.domain}/scenes.parquet")
    pick = scenes.iloc[np.linspace(0, len(scenes) - 1, min(args.scenes, len(scenes))).astype(int)].assign(chunk=0)
    args.work.mkdir(parents=True, exist_ok=True)
    # The scene table's label paths are relative to its folder; the subset, kept under --work (the
    # results folder is not written to), names them absolutely.
    base = (res / f"surroundings/{args.domain}").resolve()
    for column in {"mask", "attributes"} & set(pick.columns):
        pick[column] = [str(base / p) for p in pick[column]]
    subset = args.work / "scenes.parquet"
    pick.to_parquet(subset)
    predictor = load_predictor(detector / "model.pt", threads=args.threads)
    cut_top = read_crop(res / f"world/{args.domain}/crop.json")

    print(f"{len(pick)} scenes x {args.candidates} candidates of {res}; detector {detector.name}\n")
    print("| variant | iterations | train s | label consistency (F1 painted / photos) | slot recall 1/2/3/4 | "
          "within-scene MS-SSIM |")
    print("|---|---|---|---|---|---|")
    for name, over in variants.items():
        cfg = deep_update(config["generator"], over)
        out = args.work / "".join(c if c.isalnum() else "_" for c in name)
        t0 = time.perf_counter()
        train_generator(res / f"photos/{args.domain}/photos.parquet", cfg, cfg["seed"], out / "model.pt", out / "checkpoints",
                        threads=args.threads)
        train_s = time.perf_counter() - t0
        synthesize_chunk(out / "model.pt", subset, 0, args.candidates, 0, out / "candidates", threads=args.threads)
        sheet: list = []
        r = consistency_scores(predictor, detector / "val.parquet", subset, [out / "candidates"],
                               res / f"masks/{args.domain}/frames.parquet", post, args.candidates, cut_top,
                               sheet=sheet)
        write_png(out / "label_consistency.png", consistency_sheet(sheet, tuple(r["canvas"])))
        # Diversity as the pipeline measures it: image_similarity's pairs, averaged per scene.
        image_similarity_chunk(out / "candidates", out / "similarity.parquet",
                               config["surroundings"]["analysis_height"], args.threads)
        within = pd.read_parquet(out / "similarity.parquet").groupby("scene_id")["ms_ssim"].mean()
        recall = "/".join(f"{r['painted']['slot_recall'].get(str(s), float('nan')):.2f}" for s in (1, 2, 3, 4))
        ratio = r["f1_ratio"]
        print(f"| {name} | {cfg['iterations']} | {train_s:.0f} | {ratio if ratio is None else f'{ratio:.3f}'} "
              f"({r['painted']['f1']:.3f} / {r['source_photos']['f1']:.3f}) | {recall} | {np.mean(within):.3f} |",
              flush=True)


if __name__ == "__main__":
    main()
