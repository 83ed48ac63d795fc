"""Paintings of an occluder-conditioned painter (``generator.occluders``, issue 40) against the
photos whose vehicles they borrow: how much of the image and of the lane labels the vehicles hide
in each set, and a figure of the paintings with the most traffic — the painting, the painting with
its vehicles tinted (the borrowed mask moved onto its lanes, as its painter was given it), and the
photo the vehicles came from.

    python benchmarks/occluder_paintings.py RUN_DIR [--painting source+occluders] [--images 6]
        [--out benchmarks/out/occluders/source+occluders.png]

RUN_DIR holds a finished run's ``results/`` with that painting (e.g. the default config plus
``config/occluders.yaml``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdlane.generator.inputs import load_label, load_occluders  # noqa: E402
from hdlane.generator.synthesize import on_the_lanes  # noqa: E402


def occlusion(masks: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """Share of images with a vehicle, of pixels hidden, and of lane-label pixels hidden."""
    lanes = labels > 0
    return {"with a vehicle": float(masks.reshape(len(masks), -1).any(1).mean()),
            "pixels hidden": float(masks.mean()),
            "lane-label pixels hidden": float((masks & lanes).sum() / max(lanes.sum(), 1))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--painting", default="source+occluders")
    parser.add_argument("--images", type=int, default=6, help="rows of the figure")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    results = args.run_dir / "results"
    domain = args.painting.split("+")[0]
    photos_path = results / "photos" / domain / "photos.parquet"
    photos = pd.read_parquet(photos_path).set_index("frame_id")
    if "occluders" not in photos.columns:
        raise SystemExit(f"{photos_path}: no occluders column (photos rendered before generator.occluders?)")
    scenes_path = results / "surroundings" / domain / "scenes.parquet"
    scenes = pd.read_parquet(scenes_path).set_index("frame_id")
    parts = []
    for index in sorted((results / "surroundings" / args.painting / "candidates").glob("chunk*/index.parquet")):
        part = pd.read_parquet(index)
        part["file"] = [str(index.parent / p) for p in part["path"]]
        parts.append(part)
    if not parts:
        raise SystemExit(f"{results / 'surroundings' / args.painting}: no painted candidates")
    painted = pd.concat(parts, ignore_index=True)
    if "occluders_from" not in painted.columns:
        raise SystemExit(f"{args.painting} was not painted by an occluder-conditioned generator")
    first = cv2.imread(painted["file"].iloc[0], cv2.IMREAD_COLOR)
    height, width = first.shape[:2]
    base = photos_path.parent
    bank = {f: load_occluders(base / photos.loc[f, "occluders"], width, height) for f in photos.index}
    photo_labels = np.stack([load_label(base / photos.loc[f, "mask"], width, height) for f in photos.index])
    scene_labels = {s: load_label(scenes_path.parent / scenes.loc[s, "mask"], width, height)
                    for s in painted["scene_id"].unique()}
    # Each painting's vehicles as its painter drew them: the borrowed mask moved onto its lanes.
    placed = [on_the_lanes(bank[f], scene_labels[s]) for f, s in zip(painted["occluders_from"], painted["scene_id"])]
    rows = [("source photos (all frames)", len(photos),
             occlusion(np.stack([bank[f] for f in photos.index]), photo_labels)),
            (f"{args.painting} paintings", len(painted),
             occlusion(np.stack(placed), np.stack([scene_labels[s] for s in painted["scene_id"]])))]
    print(f"| set | images | with a vehicle | pixels hidden | lane-label pixels hidden |\n|---|---|---|---|---|")
    for name, n, stats in rows:
        print(f"| {name} | {n} | {stats['with a vehicle']:.2f} | {stats['pixels hidden']:.4f} | "
              f"{stats['lane-label pixels hidden']:.4f} |")

    area = np.array([bank[f].mean() for f in painted["occluders_from"]])
    picks = np.argsort(-area, kind="stable")
    picks = picks[np.unique(painted["occluders_from"].to_numpy()[picks], return_index=True)[1]]  # one per photo
    picks = picks[np.argsort(-area[picks], kind="stable")][: args.images]
    tiles = []
    for k in picks:
        row = painted.iloc[k]
        image = cv2.imread(row["file"], cv2.IMREAD_COLOR)
        tinted = image.copy()
        hidden = placed[k]
        tinted[hidden] = (0.5 * tinted[hidden] + np.array([0, 0, 127])).astype(np.uint8)
        photo = cv2.resize(cv2.imread(str(base / photos.loc[row["occluders_from"], "photo"]), cv2.IMREAD_COLOR),
                           (width, height), interpolation=cv2.INTER_AREA)
        tiles.append(np.concatenate([image, tinted, photo], axis=1))
    out = args.out or ROOT / "benchmarks" / "out" / "occluders" / f"{args.painting}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), np.concatenate(tiles, axis=0))
    print(f"\nfigure: {out} (painting | its vehicles tinted | the photo they came from)")


if __name__ == "__main__":
    main()
