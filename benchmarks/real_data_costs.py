"""Per-frame costs of the real-data path (config/real.yaml), and what they come to at CULane's and
TuSimple's sizes: the figures the README's "Using real data" estimates its disk, memory and CPU
time from.

    python benchmarks/real_data_costs.py [--frames 24] [--threads 2]

Writes miniature roots in the downloads' layouts at the real image sizes (tests/real_layouts.py:
1640 x 590 CULane and 1280 x 720 TuSimple JPEGs of a road with its labelled lanes painted on, plus
sensor-like noise), then times each CPU step of the real-data path on them and weighs what it
writes:

* ``tusimple_conversion``: an official TuSimple root's JSON labels to seg labels and lists;
* ``benchmark_source``: a train split to 768 x 256 masks, photos and ``.lines.txt``
  (config/gpu.yaml's mask size), the source Table III learns from;
* the detector's decode + cut + resize of one CULane training image to 768 x 192, what a loader
  worker does per image once a set is over ``detector.image_cache_gb``;
* the CULane metric on one test frame (predictions = the ground truth, so every lane is matched).

The second table multiplies the per-frame figures by the real splits' frame counts: estimates,
not measurements of a real run (the synthetic images compress differently from photos, and
nothing here is a GPU step: no GPU was at hand when this was written).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The miniature roots are the tests' (tests/real_layouts.py): one writer, owned there.
sys.path.insert(0, str(ROOT / "tests"))

# The real splits (CULane: list/*.txt of the download; TuSimple: label_data_* / test_label.json).
CULANE = {"train": 88880, "val": 9675, "test": 34680}
TUSIMPLE = {"train": 3268, "val": 358, "test": 2782}


def _bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=24, help="train frames of each miniature root")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    import cv2
    import numpy as np
    from real_layouts import write_culane_root, write_tusimple_root

    from hdlane.config import load_config
    from hdlane.datasets.tusimple_official import convert_official_root
    from hdlane.detector.data import prepare_image, prepare_label
    from hdlane.masks.from_benchmark import convert_train_split
    from hdlane.metrics.culane import evaluate_culane

    cv2.setNumThreads(args.threads)
    n = args.frames
    masks = load_config(ROOT / "config" / "config.yaml", {"masks": {"width": 768, "height": 256,
                                                                    "line_width_px": 8}})["masks"]
    masks = {k: v for k, v in masks.items() if k != "n_chunks"}  # as the workflow hands it (no shard count)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        culane = write_culane_root(tmp / "CULane", n_train=n, n_val=2, n_test=n)
        tusimple = write_tusimple_root(tmp / "TuSimple", counts={"0313": n, "0531": 2, "0601": 2}, n_test=2)
        counts, seconds = _timed(lambda: convert_official_root(tusimple, tmp / "converted"))
        per = counts["train"] + counts["val"]
        rows.append(("tusimple_conversion (seg label + lists)", seconds / per,
                     _bytes(tmp / "converted" / "seg_label") / per, "tusimple_trainval"))
        (frames, _), seconds = _timed(lambda: convert_train_split("tusimple", tmp / "converted", masks,
                                                                 tmp / "masks", tmp / "photos"))
        rows.append(("benchmark_source (768 x 256 mask, photo, lines)", seconds / frames,
                     (_bytes(tmp / "masks") + _bytes(tmp / "photos")) / frames, "tusimple_train"))
        images = sorted(culane.glob("driver_23_30frame/*/*.jpg"))[:n]
        def decode():
            return [prepare_image(cv2.imread(str(p), cv2.IMREAD_COLOR), (768, 192), 240 / 590) for p in images]

        decode()  # warm the page cache: a loader reads from disk once per epoch at best
        decoded, seconds = _timed(decode)
        rows.append(("decode + cut + resize to 768 x 192 (one loader image; memory: image + label)",
                     seconds / len(images), decoded[0].nbytes + 768 * 192, "culane_train"))
        labels = [prepare_label(cv2.imread(str(p), cv2.IMREAD_UNCHANGED), (768, 192), 240 / 590, p)
                  for p in sorted(culane.rglob("laneseg_label_w16/**/*.png"))]
        with open(tmp / "cache.npz", "wb") as fh:  # the in-memory cache's file, as load_cached writes it
            np.savez_compressed(fh, images=np.stack(decoded), labels=np.stack(labels[:len(decoded)]))
        rows.append(("detector cache on disk (npz, image + label), a set under image_cache_gb", None,
                     (tmp / "cache.npz").stat().st_size / len(decoded), "tusimple_train"))
        _, seconds = _timed(lambda: evaluate_culane(culane / "list" / "test.txt", culane, culane))
        rows.append(("CULane metric, one test frame", seconds / n, None, "culane_test"))
    totals = {"culane_train": CULANE["train"], "culane_test": CULANE["test"],
              "tusimple_train": TUSIMPLE["train"], "tusimple_trainval": TUSIMPLE["train"] + TUSIMPLE["val"]}
    print(f"Measured on {n} frames per root, {args.threads} threads (per frame):\n")
    print("| step | ms / frame | bytes / frame |")
    print("|---|---|---|")
    for name, sec, size, _ in rows:
        print(f"| {name} | {'' if sec is None else f'{sec * 1e3:.1f}'} | "
              f"{'' if size is None else f'{size / 1e3:.0f} kB'} |")
    print("\nEstimated at the real sizes (per-frame figures x frames; one process):\n")
    print("| step | frames | CPU time | disk / memory |")
    print("|---|---|---|---|")
    for name, sec, size, split in rows:
        count = totals[split]
        time_text = "" if sec is None else f"{sec * count / 60:.1f} min"
        size_text = "" if size is None else f"{size * count / 1e9:.2f} GB"
        print(f"| {name} | {count:,} | {time_text} | {size_text} |")


if __name__ == "__main__":
    main()
