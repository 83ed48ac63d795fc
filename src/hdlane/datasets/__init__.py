"""Readers and writers of the benchmark dataset layouts (CULane, TuSimple)."""

from __future__ import annotations

from pathlib import Path


def split_files(kind: str, root: str | Path) -> dict[str, Path]:
    """The files of a benchmark root a training run may read: its training list (``image label
    e1..e4``) and its validation split. Never a test file."""
    root = Path(root)
    if kind == "culane":
        return {"train": root / "list" / "train_gt.txt", "val": root / "list" / "val_gt.txt"}
    return {"train": root / "train_gt.txt", "val": root / "label_data_val.json"}


def unlabelled_train_images(kind: str, root: str | Path) -> list[str]:
    """Images of a benchmark's train split as a list of entries relative to ``root``, read from an
    image list alone, for runs that may see the target's images but never its labels (domain
    adaptation): CULane's ``list/train.txt``; for TuSimple, the first column of ``train_gt.txt``
    (the image of each ``image label e1..e4`` line: no label file is opened, no label field used)."""
    from .culane import read_list

    root = Path(root)
    listing = root / "list" / "train.txt" if kind == "culane" else root / "train_gt.txt"
    return [e.lstrip("/") for e in read_list(listing) if e]
