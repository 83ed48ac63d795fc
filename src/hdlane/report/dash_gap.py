"""Are the missing dashes what a lanes-only painted set lacks? A lanes-only label draws a dashed
marking as one continuous line, and the painter paints it so (issue 40; docs/experiments.md "What
do the paintings lack?": paint on 64-73 % of the label rows against the photos' 50-57 %). This
module breaks the painted strokes of a detector training set afterwards and writes it as a new set,
so one detector trained on it answers the question without a new painter:

* ``map_gaps`` erases a painting's paint where the HD map has none — the label pixels outside the
  mask's attribute map (``masks.attributes``: the lines drawn only along their painted stretches),
  which is where the photo of the same mask shows asphalt between dashes;
* ``random_gaps`` erases the same share of each lane's label rows in random stretches instead: a
  control for whether the breaks must fall where the photos' do.

Erased pixels take the colour of the road beside the strokes in their row; the labels (the
lanes the detector must find, continuous through the gaps as CULane annotates them) are not
touched. The library knows nothing of which runs these are: ``benchmarks/dash_gap.py`` names them.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pyarrow as pa

from ..core.errors import InputError
from ..core.io import atomic_dir, read_image, read_table, write_png, write_table
from ..detector.augment import erase_paint, kept_stretches
from ..detector.data import paint_map_paths
from ..labels import SLOTS

VARIANTS = ("map_gaps", "random_gaps")
# Random stretches: runs of this many label rows, kept or erased by lot.
RANDOM_RUN_ROWS = (3, 9)


def random_keep(label: np.ndarray, keep: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A keep mask that erases, per lane slot, the same share of the slot's label rows as ``keep``
    does, in random stretches of 3-9 rows."""
    share = {}
    for slot in SLOTS.ids:
        on = label == slot
        rows = np.flatnonzero(on.any(axis=1))
        if len(rows):
            share[slot] = len(np.flatnonzero((on & keep).any(axis=1))) / len(rows)
    return kept_stretches(label, share, rng, RANDOM_RUN_ROWS)


def gap_set(manifest: str | Path, variant: str, out_dir: str | Path, seed: int = 0) -> int:
    """Write ``out_dir/train.parquet`` and its images: every image of the training ``manifest``
    with its paint erased by ``variant`` (module docstring), the other columns as they were, paths
    relative to the new manifest. The attribute map of each label is its ``.attributes.png``."""
    if variant not in VARIANTS:
        raise InputError("variant", f"'{variant}' is not one of {', '.join(VARIANTS)}")
    manifest = Path(manifest)
    table = read_table(manifest, {"image": "image path", "label": "label path"})
    rows = table.to_pylist()
    base, out_dir = manifest.parent, Path(out_dir)
    rng = np.random.default_rng(seed)
    paint_maps = paint_map_paths(manifest)  # refuses a label without its map before anything is written
    with atomic_dir(out_dir) as tmp:
        (tmp / "images").mkdir()
        images = []
        for k, (row, attributes_path) in enumerate(zip(rows, paint_maps)):
            label_path = base / row["label"]
            label = read_image(label_path, cv2.IMREAD_UNCHANGED)
            keep = read_image(attributes_path, cv2.IMREAD_UNCHANGED) > 0
            if variant == "random_gaps":
                keep = random_keep(label, keep, rng)
            image = read_image(base / row["image"], cv2.IMREAD_COLOR)
            if image.shape[:2] != label.shape:
                raise InputError(base / row["image"], f"is {image.shape[1]} x {image.shape[0]} px, its label "
                                                      f"{label.shape[1]} x {label.shape[0]}")
            name = f"images/{k:06d}.png"
            write_png(tmp / name, erase_paint(image, label, keep))
            images.append(name)
        out_base = out_dir.resolve()
        labels = [os.path.relpath((base / r["label"]).resolve(), out_base) for r in rows]
        table = table.set_column(table.column_names.index("image"), "image", pa.array(images, pa.string()))
        table = table.set_column(table.column_names.index("label"), "label", pa.array(labels, pa.string()))
        write_table(tmp / "train.parquet", table)
    return len(rows)
