"""Training sets: a manifest of (image, label mask, lane existence) rows, and the torch dataset.

A manifest (Parquet) has ``frame_id, image, label, exists`` with paths relative to the manifest's
folder, so every experiment — source photos now, selected synthetic images later, a target's own
training split for the upper bound — trains through the same code.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from ..datasets.culane import read_train_list
from ..errors import InputError
from ..io import read_image, read_table, write_table

# Caffe-style BGR means of the reference ERFNet setup; inputs are (BGR - mean) / 255.
BGR_MEAN = np.array([103.939, 116.779, 123.68], np.float32)


def manifest_from_source(photos_index: str | Path, frames_path: str | Path, out: str | Path) -> int:
    photos = read_table(photos_index, {"photo": "photo path", "mask": "mask path"}).to_pandas()
    frames = read_table(frames_path, {"slots": "lane slots"}).to_pandas().set_index("frame_id")
    base_in, base_out = Path(photos_index).parent, Path(out).parent
    rows = []
    for r in photos.itertuples():
        slots = set(frames.loc[r.frame_id, "slots"])
        rows.append({"frame_id": r.frame_id,
                     "image": os.path.relpath((base_in / r.photo).resolve(), base_out.resolve()),
                     "label": os.path.relpath((base_in / r.mask).resolve(), base_out.resolve()),
                     "exists": [int(s in slots) for s in (1, 2, 3, 4)]})
    return _write(rows, out)


def manifest_from_culane_list(root: str | Path, train_list: str | Path, out: str | Path) -> int:
    """From a CULane-layout ``train_gt.txt`` (``image label e1..e4``, paths relative to ``root``)."""
    root, base_out = Path(root), Path(out).parent
    rows = []
    for e in read_train_list(train_list):
        image, label = root / e.image.lstrip("/"), root / e.label.lstrip("/")
        rows.append({"frame_id": Path(e.image).stem, "image": os.path.relpath(image.resolve(), base_out.resolve()),
                     "label": os.path.relpath(label.resolve(), base_out.resolve()), "exists": list(e.exists)})
    return _write(rows, out)


def manifest_from_synthetic(scenes: str | Path, candidate_dirs: list[str | Path], selected: str | Path | None,
                            frames_path: str | Path, scene_set: str, images: str, k: int, seed: int,
                            out: str | Path) -> int:
    """Painted candidates of a scene set (diverse or random scenes; diverse or random K images each),
    labelled with their scene's lane mask."""
    from ..surroundings import synthetic_training_rows

    frames = read_table(frames_path, {"slots": "lane slots"}).to_pandas().set_index("frame_id")
    base_out = Path(out).parent.resolve()
    rows = []
    for r in synthetic_training_rows(scenes, candidate_dirs, selected, scene_set, images, k, seed):
        slots = set(frames.loc[r["scene_id"], "slots"])
        rows.append({"frame_id": r["frame_id"],
                     "image": os.path.relpath(Path(r["image"]).resolve(), base_out),
                     "label": os.path.relpath(Path(r["label"]).resolve(), base_out),
                     "exists": [int(s in slots) for s in (1, 2, 3, 4)]})
    return _write(rows, out)


def _write(rows: list[dict], out: str | Path) -> int:
    if not rows:
        raise InputError(out, "training set would be empty")
    table = pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False)
    write_table(out, table)
    return len(rows)


class LaneDataset:
    """Images resized to the network input, labels with nearest-neighbour resizing; optional
    rotation by up to ``rotation_deg`` (the paper's only augmentation)."""

    def __init__(self, manifest: str | Path, width: int, height: int, rotation_deg: float = 0.0):
        table = read_table(manifest, {"image": "image path", "label": "label path", "exists": "lane flags"})
        self.rows = table.to_pandas()
        self.base = Path(manifest).parent
        self.size = (width, height)
        self.rotation = rotation_deg

    def __len__(self) -> int:
        return len(self.rows)

    def load(self, i: int, rng: np.random.Generator | None = None):
        row = self.rows.iloc[i]
        image = read_image(self.base / row["image"], cv2.IMREAD_COLOR)
        label = read_image(self.base / row["label"], cv2.IMREAD_UNCHANGED)
        if label.ndim != 2:
            raise InputError(self.base / row["label"], "label mask must be single-channel")
        image = cv2.resize(image, self.size, interpolation=cv2.INTER_AREA)
        label = cv2.resize(label, self.size, interpolation=cv2.INTER_NEAREST)
        if rng is not None and self.rotation > 0:
            angle = rng.uniform(-self.rotation, self.rotation)
            m = cv2.getRotationMatrix2D((self.size[0] / 2, self.size[1] / 2), angle, 1.0)
            image = cv2.warpAffine(image, m, self.size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
            label = cv2.warpAffine(label, m, self.size, flags=cv2.INTER_NEAREST, borderValue=255)
        label = label.astype(np.int64)
        label[(label > 4) & (label != 255)] = 0  # slots beyond 4 (a 5th TuSimple lane) are background
        return to_input(image), label, np.asarray(row["exists"], np.float32)


def to_input(image_bgr: np.ndarray) -> np.ndarray:
    return ((image_bgr.astype(np.float32) - BGR_MEAN) / 255.0).transpose(2, 0, 1)
