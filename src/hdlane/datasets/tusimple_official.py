"""The TuSimple lane benchmark as TuSimple distributes it, converted into the layout the workflow reads.

The download is ``train_set.zip`` (``clips/0313-1``, ``0313-2``, ``0531``, ``0601`` and the label
files ``label_data_0313.json``, ``label_data_0531.json``, ``label_data_0601.json``: 2,858 + 358 +
410 labelled frames, the 20th frame of each clip), ``test_set.zip`` (``clips/0530``, ``0531``,
``0601`` and ``test_tasks_0627.json``) and ``test_label.json`` (2,782 frames), unpacked into one
root, as lanedet and LaneATT expect it: their ``clips/`` folders merge, and every ``raw_file`` is a
path relative to that root. The labels are JSON lines of lanes as x per h_sample, in no particular
order; the detector trains on seg labels whose values are lane slots, which the download does not
have (SCNN's and lanedet's conversion scripts write them). :func:`convert_official_root` writes
that conversion itself, into a folder of its own (the user's root is only read):

* ``clips`` — a symbolic link to the root's ``clips`` (no image is copied);
* ``seg_label/<raw_file>.png`` — each lane of a train or validation frame drawn ``seg_width`` px
  wide with its slot (:func:`assign_slots`), at the image's size;
* ``train_gt.txt`` / ``val_gt.txt`` — ``image label e1 e2 e3 e4``, the lists ``target_only`` and a
  benchmark source train on;
* ``label_data_train.json`` / ``label_data_val.json`` — the JSON labels of each split (the
  validation scorer reads the latter);
* ``test_label.json`` — the test labels, checked line by line and copied unchanged.

Which label files make which split is the caller's (``domains.<d>.benchmark.tusimple_labels``):
by default SCNN's and lanedet's split, 0313 + 0601 to train (3,268 frames) and 0531 to validate
(358), so no training frame ever validates.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core.errors import InputError
from ..core.io import atomic_dir, write_png
from ..labels import SLOTS
from .culane import TrainEntry, write_train_list
from .tusimple import TuSimpleFrame, lane_points, read_labels, write_labels

OFFICIAL_TRAIN = ("label_data_0313.json", "label_data_0601.json")
OFFICIAL_VAL = ("label_data_0531.json",)
OFFICIAL_TEST = "test_label.json"
# The seg-label stroke of the workflow's rendered TuSimple layout (hdlane.photos.domain.assemble_tusimple).
SEG_WIDTH = 16
# A lane meets the bottom row along the straight line through its lowest points: enough points
# to smooth an annotator's clicks, few enough to stay on the straight part near the car.
BOTTOM_FIT_POINTS = 5


def bottom_x(points: np.ndarray, height: int) -> float:
    """x where a lane (``(n, 2)`` points, n >= 2) meets the image's bottom row, from the straight
    line through its ``BOTTOM_FIT_POINTS`` lowest points."""
    low = points[np.argsort(points[:, 1])[-BOTTOM_FIT_POINTS:]]
    if np.ptp(low[:, 1]) == 0:
        return float(low[:, 0].mean())
    slope, intercept = np.polyfit(low[:, 1], low[:, 0], 1)
    return float(slope * (height - 1) + intercept)


def assign_slots(lanes: Sequence[np.ndarray], width: int, height: int) -> list[int]:
    """The lane slot of each lane (0 = none): lanes meeting the bottom row left of the image's
    centre column are the ego-left (2) and second-left (1) lanes, nearest first; those right of it
    the ego-right (3) and second-right (4). A third lane on one side and a lane of fewer than two
    points get 0 (the detector has four slots; the JSON labels keep every lane)."""
    centre = (width - 1) / 2.0
    left, right = [], []
    for k, pts in enumerate(lanes):
        if len(pts) < 2:
            continue
        x = bottom_x(pts, height)
        (left if x < centre else right).append((abs(x - centre), k))
    slots = [0] * len(lanes)
    for side, ids in ((sorted(left), SLOTS.ids[:SLOTS.left][::-1]), (sorted(right), SLOTS.ids[SLOTS.left:])):
        for (_, k), slot in zip(side, ids):
            slots[k] = slot
    return slots


def _frames_of(root: Path, names: Sequence[str], what: str) -> list[tuple[Path, int, TuSimpleFrame]]:
    """(label file, line, frame) of every frame of the named label files, each image present."""
    out = []
    seen: dict[str, str] = {}
    for name in names:
        path = root / name
        if not path.is_file():
            raise InputError(path, f"{what} label file does not exist (the TuSimple download has it at the root; "
                                   "domains.<d>.benchmark.tusimple_labels names the files)")
        for line, frame in enumerate(read_labels(path), start=1):
            if frame.raw_file in seen:
                raise InputError(path, f"line {line}: {frame.raw_file} is labelled again (first in {seen[frame.raw_file]})")
            seen[frame.raw_file] = name
            if not (root / frame.raw_file).is_file():
                raise InputError(path, f"line {line}: image {frame.raw_file} does not exist under {root}")
            out.append((path, line, frame))
    return out


def _image_size(path: Path) -> tuple[int, int]:
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)  # ~5 ms a 1280 x 720 frame: 20 s for the train split
    if image is None:
        raise InputError(path, "not a readable image")
    return image.shape[1], image.shape[0]


def seg_label(frame: TuSimpleFrame, size: tuple[int, int], seg_width: int = SEG_WIDTH) -> tuple[np.ndarray, list[int]]:
    """A frame's seg label (slot ids, ``size`` = (width, height)) and the slots it holds."""
    import cv2

    width, height = size
    lanes = [lane_points(lane, frame.h_samples) for lane in frame.lanes]
    slots = assign_slots(lanes, width, height)
    label = np.zeros((height, width), np.uint8)
    for pts, slot in zip(lanes, slots):
        if slot:
            cv2.polylines(label, [np.round(pts * 8).astype(np.int32).reshape(-1, 1, 2)], False, int(slot), seg_width,
                          lineType=cv2.LINE_8, shift=3)
    return label, sorted(s for s in slots if s)


def convert_official_root(root: str | Path, out: str | Path, train: Sequence[str] = OFFICIAL_TRAIN,
                          val: Sequence[str] = OFFICIAL_VAL, test: str = OFFICIAL_TEST,
                          seg_width: int = SEG_WIDTH) -> dict[str, int]:
    """Write the converted layout of a TuSimple root as distributed (see the module docstring) to
    ``out``; returns the frames per split. A missing label file or image, a malformed label line,
    a frame labelled twice or an image of another size than its split's first stops with the file
    and line named, and leaves no ``out``."""
    root, out = Path(root), Path(out)
    clips = root / "clips"
    if not clips.is_dir():
        raise InputError(clips, "no clips folder: unpack train_set.zip and test_set.zip into the dataset root")
    splits = {"train": _frames_of(root, train, "train"), "val": _frames_of(root, val, "validation")}
    for name, listed in splits.items():
        if not listed:
            raise InputError(root / (train if name == "train" else val)[0], f"the {name} split has no frames")
    train_images = {f.raw_file for _, _, f in splits["train"]}
    overlap = [f.raw_file for _, _, f in splits["val"] if f.raw_file in train_images]
    if overlap:
        raise InputError(root / val[0], f"{overlap[0]} is in both the train and the validation split")
    test_path = root / test
    if not test_path.is_file():
        raise InputError(test_path, "test label file does not exist (TuSimple distributes test_label.json apart "
                                    "from test_set.zip; put it at the dataset root)")
    test_frames = read_labels(test_path)
    if not test_frames:
        raise InputError(test_path, "no test frames")
    for line, frame in enumerate(test_frames, start=1):
        if frame.raw_file in train_images:
            raise InputError(test_path, f"line {line}: {frame.raw_file} is also a training frame")
    counts = {}
    with atomic_dir(out) as tmp:
        os.symlink(clips.resolve(), tmp / "clips", target_is_directory=True)
        for name, listed in splits.items():
            entries, frames, size = [], [], None
            for label_file, line, frame in listed:
                frame_size = _image_size(root / frame.raw_file)
                if size is None:
                    size = frame_size
                elif frame_size != size:
                    raise InputError(label_file, f"line {line}: image {frame.raw_file} is {frame_size[0]} x "
                                                 f"{frame_size[1]} px but the split's first is {size[0]} x {size[1]}")
                label, slots = seg_label(frame, frame_size, seg_width)
                rel = "seg_label/" + frame.raw_file.rsplit(".", 1)[0] + ".png"
                (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
                write_png(tmp / rel, label)
                entries.append(TrainEntry("/" + frame.raw_file, "/" + rel, tuple(SLOTS.exists(slots))))
                frames.append(frame)
            write_train_list(tmp / f"{name}_gt.txt", entries)
            write_labels(tmp / f"label_data_{name}.json", frames)
            counts[name] = len(entries)
        shutil.copyfile(test_path, tmp / "test_label.json")
        counts["test"] = len(test_frames)
    return counts
