"""What the detector sees of a painted set with its strokes broken (issue 40; ``augment: map_gaps``
and ``augment: stroke_gaps``, hdlane.detector.augment): one row per image, at the network's input
(the run's cut and size): the image as painted, with the map's gaps erased, with random stretches
erased (the config's ``detector.stroke_gaps``).

    python benchmarks/stroke_gaps_figure.py RUN_DIR [--runs ours-source-s0 ours_attributes-source-s0
        photos_of_scenes-source-s0] [--images 2] [--out benchmarks/out/stroke_gaps/stroke_gaps.png]

RUN_DIR holds a finished run's ``results/`` (the runs' training manifests and the source crop).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdlane.config import load_config  # noqa: E402
from hdlane.core.schema import block_with_defaults  # noqa: E402
from hdlane.detector.augment import erase_paint, stroke_gaps  # noqa: E402
from hdlane.detector.data import PaintMaps, load_cached  # noqa: E402
from hdlane.world.horizon import read_crop  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--runs", nargs="+",
                        default=["ours-source-s0", "ours_attributes-source-s0", "photos_of_scenes-source-s0"])
    parser.add_argument("--images", type=int, default=2, help="images per run (spread over its set)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks/out/stroke_gaps/stroke_gaps.png")
    args = parser.parse_args()
    config = load_config(ROOT / "config" / "config.yaml")
    det = config["detector"]
    size = (det["input_width"], det["input_height"])
    spec = block_with_defaults(det.get("stroke_gaps"), "detector", "stroke_gaps")
    results = args.run_dir.resolve() / "results"
    cut = read_crop(results / "world" / "source" / "crop.json")
    rows = []
    for run in args.runs:
        manifest = results / "detector" / run / "train.parquet"
        data = load_cached(manifest, size, with_labels=True, cut_top=cut, max_bytes=0)
        paint = PaintMaps(manifest, size, cut)
        for i in np.linspace(0, len(paint) - 1, args.images).round().astype(int):
            image, label = data["images"][i], data["labels"][i]
            broken = stroke_gaps(image, label, np.random.default_rng([0, 3, int(i)]), spec)
            rows.append(np.concatenate([image, erase_paint(image, label, paint[i]), broken], axis=1))
            cv2.putText(rows[-1], f"{run} #{i}", (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    grid = np.concatenate(rows, axis=0)
    cv2.imwrite(str(args.out), cv2.resize(grid, None, fx=1.5, fy=1.5, interpolation=cv2.INTER_NEAREST))
    print(f"{args.out}: columns as painted | map_gaps | stroke_gaps, {len(rows)} rows")


if __name__ == "__main__":
    main()
