"""CULane-layout test data that tests generate (the tests own their fixtures; no import from
benchmarks/ — benchmarks/culane_metric_speed.py times the metric on these same frames)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hdlane.datasets.culane import format_lines


def random_lane(rng: np.random.Generator, slot: int) -> np.ndarray:
    """A smooth road-like lane of ``slot`` (0..3, left to right) from the bottom of a 1640 x 590
    frame towards a vanishing point, 10 px rows, cut at a random top."""
    ys = np.arange(590, 260, -10.0)
    bottom = 300 + 350 * slot + rng.normal(0, 60)
    vanish = 820 + rng.normal(0, 40)
    t = (590 - ys) / 330.0
    xs = bottom + (vanish - bottom) * t + rng.normal(0, 80) * t ** 2
    top = rng.integers(10, len(ys))
    return np.stack([xs[:top], ys[:top]], 1)


def write_random_frames(root: Path, frames: int, seed: int = 0) -> Path:
    """``root/list/test.txt``, ``root/gt`` and ``root/pred`` (``.lines.txt`` trees) of ``frames``
    frames: 4 GT lanes each and predictions shifted by 0, 5, 15 or 40 px (some every other point),
    so that a run has true positives, false positives and false negatives."""
    rng = np.random.default_rng(seed)
    entries = []
    for i in range(frames):
        entry = f"/driver_{i // 1000:02d}/{i:05d}.jpg"
        entries.append(entry)
        gt = [random_lane(rng, s) for s in range(4)]
        pred = []
        for lane in gt:
            shift = rng.choice([0.0, 5.0, 15.0, 40.0], p=[0.4, 0.3, 0.2, 0.1])
            p = lane + [rng.normal(0, shift), 0]
            pred.append(p[::2] if rng.random() < 0.5 else p)
        for name, lanes in (("gt", gt), ("pred", pred)):
            path = root / name / entry.lstrip("/")
            path = path.with_name(path.stem + ".lines.txt")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(format_lines(lanes))
    (root / "list").mkdir(exist_ok=True)
    (root / "list" / "test.txt").write_text("".join(e + "\n" for e in entries))
    return root
