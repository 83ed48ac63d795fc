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
