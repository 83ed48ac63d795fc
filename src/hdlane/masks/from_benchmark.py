"""A target benchmark's train split as a source domain: Table III as the paper ran it.

The paper's ablation trains the framework on TuSimple images instead of an HD map: the generator
learns surroundings from the benchmark's photos, its lane labels are the scenes, and the detector
is scored on CULane. Here any CULane- or TuSimple-layout root (rendered or the user's own) can be
that source. Its ``train_gt.txt`` (image, seg label, four existence flags: the list the
``target_only`` runs train on) is converted into exactly the files an HD-map source's masks and
photos stages write, so structure selection, the generator, synthesis, image selection and the
detector read it unchanged:

* ``frames.parquet`` / ``lanes.parquet`` with each lane's centreline at the mask rows, a mask PNG
  redrawn from the centrelines at ``masks.line_width_px`` (a seg label's own stroke is 16-30 px
  at full size: resized, it would be far wider than an HD-map mask's), and a ``.lines.txt`` per
  frame in the benchmark image's pixels (the held-out validation frames are scored on them);
* a photo index of the images resized to the masks' resolution, each row naming the benchmark
  image it came from (``benchmark_image``), so a run's manifests show which split fed it.

Only the train list is opened: never the validation or test split of the benchmark.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ..core.errors import InputError
from ..core.io import atomic_dir, read_image, write_png, write_table
from ..datasets import split_files
from ..datasets.culane import read_train_list
from ..labels import culane_label_rows
from .from_map import FRAMES_SCHEMA, LANES_SCHEMA, MaskSpec, format_culane_lines, lanes_metadata

# Slots of a benchmark seg label (CULane / TuSimple practice): 1 = second left, 2 = ego left,
# 3 = ego right, 4 = second right: the masks' own slots (the schema holds masks.max_left and
# max_right to 2, the label contract), so a label's slot ids are kept as they are.
BENCHMARK_SLOTS = 4


def frame_id_of(entry: str) -> str:
    """A frame id from a list entry's image path: unique within the list (TuSimple's images are all
    ``20.jpg`` in their own clip folder, so the stem alone is not)."""
    stem = entry.lstrip("/").rsplit(".", 1)[0]
    return re.sub(r"[^A-Za-z0-9_-]+", "_", stem)


def slot_centrelines(label: np.ndarray, n_slots: int = BENCHMARK_SLOTS) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per benchmark slot found in a seg label: (rows, mean column of the slot's pixels in that row)."""
    out = {}
    for slot in range(1, n_slots + 1):
        ys, xs = np.nonzero(label == slot)
        if len(ys) == 0:
            continue
        rows, start = np.unique(ys, return_index=True)  # nonzero is row-major: ys sorted, xs grouped by row
        sums = np.add.reduceat(xs.astype(np.float64), start)
        counts = np.diff(np.append(start, len(ys)))
        if len(rows) >= 2:
            out[slot] = (rows.astype(np.float64), sums / counts)
    return out


def _x_at(rows_known: np.ndarray, xs_known: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """x of a centreline at ``rows``; NaN above or below the rows the label covers."""
    x = np.interp(rows, rows_known, xs_known)
    x[(rows < rows_known[0]) | (rows > rows_known[-1])] = np.nan
    return x


def convert_train_split(kind: str, root: str | Path, masks: dict[str, Any], masks_dir: str | Path,
                        photos_dir: str | Path, chunk_name: str = "train_split") -> tuple[int, int]:
    """Write the source-domain tables and images of a benchmark's train split (see the module
    docstring): ``masks_dir/{frames,lanes}.parquet`` + ``masks_dir/<chunk_name>/``, and
    ``photos_dir/photos.parquet`` + ``photos_dir/<chunk_name>/``. Returns (frames, lanes)."""
    import cv2

    spec = MaskSpec.from_dict(masks)
    root, masks_dir, photos_dir = Path(root), Path(masks_dir), Path(photos_dir)
    listing = split_files(kind, root)["train"]  # the list target_only runs train on
    if not listing.is_file():
        raise InputError(listing, f"the {kind} benchmark has no train list here, which a source made of its train "
                                  "split reads")
    entries = read_train_list(listing)
    if not entries:
        raise InputError(listing, "train list is empty: nothing to learn from")
    sample_rows = spec.sample_rows()
    lane_rows: dict[str, list] = {f.name: [] for f in LANES_SCHEMA}
    frame_rows: dict[str, list] = {f.name: [] for f in FRAMES_SCHEMA}
    photo_rows: dict[str, list] = {k: [] for k in ("frame_id", "split", "category", "photo", "mask",
                                                   "benchmark_image")}
    size = None
    seen: dict[str, str] = {}
    mask_folder = os.path.relpath((masks_dir / chunk_name).resolve(), photos_dir.resolve())  # as the index names it
    with atomic_dir(masks_dir / chunk_name) as mask_tmp, atomic_dir(photos_dir / chunk_name) as photo_tmp:
        for entry in entries:
            fid = frame_id_of(entry.image)
            if fid in seen:
                raise InputError(listing, f"'{entry.image}' and '{seen[fid]}' give the same frame id '{fid}'")
            seen[fid] = entry.image
            image_path, label_path = root / entry.image.lstrip("/"), root / entry.label.lstrip("/")
            image = read_image(image_path, cv2.IMREAD_COLOR)
            label = read_image(label_path, cv2.IMREAD_UNCHANGED)
            if label.ndim != 2:
                raise InputError(label_path, f"seg label has {label.shape[2]} channels; a lane label is one channel "
                                             "of slot ids 0..4")
            if label.shape != image.shape[:2]:
                raise InputError(label_path, f"seg label is {label.shape[1]} x {label.shape[0]} px but its image "
                                             f"{entry.image} is {image.shape[1]} x {image.shape[0]}")
            h, w = label.shape
            if size is None:
                size = (w, h)
            elif (w, h) != size:
                raise InputError(image_path, f"image is {w} x {h} px but the split's first is {size[0]} x {size[1]}; "
                                             "a source domain has one camera")
            scale = np.array([spec.width / w, spec.height / h])
            mask = np.zeros((spec.height, spec.width), np.uint8)
            lines, slots = [], []
            label_rows = culane_label_rows(h, spec.culane_row_step).astype(np.float64)
            for slot, (ys, xs) in sorted(slot_centrelines(label, spec.n_slots).items()):
                lane_x = _x_at(ys * scale[1], xs * scale[0], sample_rows)
                if np.isfinite(lane_x).sum() < 2:
                    continue
                poly = np.round(np.column_stack([xs, ys]) * scale * 8).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(mask, [poly], False, int(slot), thickness=spec.line_width_px, lineType=cv2.LINE_8,
                              shift=3)
                xl = _x_at(ys, xs, label_rows)
                lines.append([(float(x), int(y)) for x, y in zip(xl, label_rows) if np.isfinite(x)])
                slots.append(slot)
                lane_rows["frame_id"].append(fid)
                lane_rows["slot"].append(slot)
                lane_rows["lane_x"].append(lane_x.astype(np.float32))
                lane_rows["n_visible"].append(int(np.isfinite(lane_x).sum()))
                lane_rows["curvature_per_m"].append(float("nan"))  # image labels carry no metric geometry
                lane_rows["feature_ids"].append([])
                for col in ("pose_x", "pose_y", "pose_z", "pose_qw", "pose_qx", "pose_qy", "pose_qz"):
                    lane_rows[col].append(float("nan"))
            write_png(mask_tmp / f"{fid}.png", mask)
            (mask_tmp / f"{fid}.lines.txt").write_text(format_culane_lines(lines))
            photo = cv2.resize(image, (spec.width, spec.height), interpolation=cv2.INTER_AREA)
            write_png(photo_tmp / f"{fid}.png", photo)
            frame_rows["frame_id"].append(fid)
            frame_rows["n_lanes"].append(len(slots))
            frame_rows["slots"].append(slots)
            frame_rows["mask"].append(f"{chunk_name}/{fid}.png")
            frame_rows["lines"].append(f"{chunk_name}/{fid}.lines.txt")
            photo_rows["frame_id"].append(fid)
            photo_rows["split"].append("train")
            photo_rows["category"].append("")
            photo_rows["photo"].append(f"{chunk_name}/{fid}.png")
            photo_rows["mask"].append(f"{mask_folder}/{fid}.png")
            photo_rows["benchmark_image"].append(entry.image)
    meta = {**lanes_metadata(spec, *size), "hdlane:benchmark_root": str(root), "hdlane:benchmark_split": "train"}
    write_table(masks_dir / "lanes.parquet", pa.Table.from_pydict(lane_rows, schema=LANES_SCHEMA), meta)
    write_table(masks_dir / "frames.parquet", pa.Table.from_pydict(frame_rows, schema=FRAMES_SCHEMA), meta)
    write_table(photos_dir / "photos.parquet", pa.Table.from_pydict(photo_rows), meta)
    return len(frame_rows["frame_id"]), len(lane_rows["frame_id"])
