"""The CULane metric, reimplemented to give the official tool's counts, and faster.

Rules (see docs/metrics-spec.md of the design): each lane is drawn as the official tool draws it
(:mod:`.culane_spline`: a natural cubic spline through its points; :mod:`.lane_pixels`: 30-px
8-connected OpenCV lines on a 590x1640 canvas, IoU counted in pixels). Per frame, the official
Kuhn-Munkres (:mod:`.assignment`, with its 0.01 tightness tolerance) assigns GT to predictions
maximising the summed IoU, and an assigned GT lane is a TP if its IoU is strictly greater than the
threshold. Results record the OpenCV version that drew the lanes (:mod:`.lane_pixels` says why).
Frames are scored in batches (their lanes rasterized together), the assignment is computed once
for all thresholds, and batches of frames are spread over processes.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import cv2
import numpy as np

from ..core.checks import check_number, check_workers
from ..core.errors import InputError
from ..datasets.culane import ParseIssue, category_lists, join_root, lines_name, read_lines_file, read_list
from .assignment import official_assignment
from .lane_pixels import frames_iou

SWEEP = tuple(round(0.5 + 0.05 * i, 2) for i in range(10))  # 0.50:0.05:0.95


@dataclass
class FrameResult:
    n_gt: int
    n_pred: int
    matched_iou: np.ndarray  # IoU of each assigned GT lane (unassigned: -1; NaN: both lanes draw no pixel)


def match_frame(gt: Sequence[np.ndarray], pred: Sequence[np.ndarray], width: int = 1640, height: int = 590,
                lane_width: int = 30) -> FrameResult:
    check_culane_args(lane_width=lane_width, width=width, height=height)
    return _match_frame(gt, pred, width, height, lane_width)


def _match_frame(gt: Sequence[np.ndarray], pred: Sequence[np.ndarray], width: int, height: int,
                 lane_width: int) -> FrameResult:
    """match_frame without the argument checks (score_frames checks them once for all frames)."""
    if not gt or not pred:
        return FrameResult(len(gt), len(pred), np.full(len(gt), -1.0))
    return _assign(gt, pred, frames_iou([(gt, pred)], width, height, lane_width)[0])


def _assign(gt: Sequence[np.ndarray], pred: Sequence[np.ndarray], sim: np.ndarray) -> FrameResult:
    if not gt or not pred:
        return FrameResult(len(gt), len(pred), np.full(len(gt), -1.0))
    assign = official_assignment(sim)
    ious = np.array([sim[i, j] if j >= 0 else -1.0 for i, j in enumerate(assign)])
    return FrameResult(len(gt), len(pred), ious)


@dataclass
class CulaneCounts:
    """Summed counts over frames at one IoU threshold, and the official derived rates."""

    tp: int = 0
    fp: int = 0
    fn: int = 0
    frames: int = 0

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else -1.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else -1.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    def add(self, other: "CulaneCounts") -> "CulaneCounts":
        return CulaneCounts(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn, self.frames + other.frames)

    def as_dict(self) -> dict:
        return {"tp": self.tp, "fp": self.fp, "fn": self.fn, "precision": self.precision, "recall": self.recall,
                "f1": self.f1, "frames": self.frames}


def counts_at(results: Iterable[FrameResult], threshold: float) -> CulaneCounts:
    total = CulaneCounts()
    for r in results:
        tp = int((r.matched_iou > threshold).sum())
        total.tp += tp
        total.fp += r.n_pred - tp
        total.fn += r.n_gt - tp
        total.frames += 1
    return total


def _score_entries(args: tuple[list[str], str, str, int, int, int]) -> tuple[list[FrameResult], list[ParseIssue]]:
    entries, anno_dir, detect_dir, width, height, lane_width = args
    issues: list[ParseIssue] = []
    results: list[FrameResult] = []
    for start in range(0, len(entries), FRAMES_PER_BATCH):
        frames = []
        for entry in entries[start:start + FRAMES_PER_BATCH]:
            name = lines_name(entry)
            frames.append((read_lines_file(join_root(anno_dir, name), issues=issues),
                           read_lines_file(join_root(detect_dir, name), issues=issues)))
        for (gt, pred), sim in zip(frames, frames_iou(frames, width, height, lane_width)):
            results.append(_assign(gt, pred, sim))
    return results, issues


FRAMES_PER_BATCH = 64  # frames whose lanes are rasterized together (numpy calls per batch, not per lane)


# Largest canvas side accepted: far above any benchmark, small enough that a typo cannot ask for
# a canvas of gigabytes.
MAX_CANVAS = 16384


def check_culane_args(iou: float = 0.5, lane_width: int = 30, width: int = 1640, height: int = 590,
                      workers: int | None = None) -> None:
    """The documented ranges: IoU threshold in [0, 1) (a lane is a TP if its IoU is strictly above
    it, so 1 could never be met), lane width and canvas size positive integers, workers >= 1."""
    check_number("iou", iou, 0.0, 1.0, hi_open=True)
    check_number("lane_width", lane_width, 1, MAX_CANVAS, integer=True)
    check_number("width", width, 1, MAX_CANVAS, integer=True)
    check_number("height", height, 1, MAX_CANVAS, integer=True)
    check_workers("workers", workers)


def check_roots(anno_dir: str | Path, detect_dir: str | Path) -> None:
    """The annotation and detection roots must be folders. (A missing lane file inside them
    means "no lanes", as officially; a missing root is a typo, and would score every lane as missed.)"""
    for name, root in (("anno_dir", anno_dir), ("detect_dir", detect_dir)):
        if str(root) and not Path(root).is_dir():
            raise InputError(root, f"{name} is not an existing folder")


def score_frames(entries: Sequence[str], anno_dir: str | Path, detect_dir: str | Path, width: int = 1640,
                 height: int = 590, lane_width: int = 30, workers: int | None = None
                 ) -> tuple[list[FrameResult], list[ParseIssue]]:
    """Match every listed frame; results keep list order. ``workers`` processes (default: CPUs)."""
    check_culane_args(lane_width=lane_width, width=width, height=height, workers=workers)
    workers = workers or os.cpu_count() or 1
    entries = list(entries)
    if workers <= 1 or len(entries) < 64:
        return _score_entries((entries, str(anno_dir), str(detect_dir), width, height, lane_width))
    size = max(16, len(entries) // (workers * 8))
    chunks = [entries[i:i + size] for i in range(0, len(entries), size)]
    results, issues = [], []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for res, iss in pool.map(_score_entries, [(c, str(anno_dir), str(detect_dir), width, height, lane_width)
                                                  for c in chunks]):
            results.extend(res)
            issues.extend(iss)
    return results, issues


def summarize(results: Sequence[FrameResult], iou: float, sweep: bool) -> dict:
    out = counts_at(results, iou).as_dict()
    out["iou_threshold"] = iou
    if sweep:
        per = {f"{t:.2f}": counts_at(results, t).f1 for t in SWEEP}
        out["f1_by_iou"] = per
        out["mf1_50_95"] = float(np.mean(list(per.values())))
    return out


def evaluate_culane(list_file: str | Path, anno_dir: str | Path, detect_dir: str | Path, iou: float = 0.5,
                    lane_width: int = 30, width: int = 1640, height: int = 590, sweep: bool = False,
                    workers: int | None = None) -> dict:
    """Official CULane counts and rates for one list file."""
    check_culane_args(iou, lane_width, width, height, workers)
    check_roots(anno_dir, detect_dir)
    entries = read_list(list_file)
    results, issues = score_frames(entries, anno_dir, detect_dir, width, height, lane_width, workers)
    out = summarize(results, iou, sweep)
    out["parse_issues"] = len(issues)
    out["opencv"] = cv2.__version__
    return out


def evaluate_culane_lists(lists: Sequence[str | Path], anno_dir: str | Path, detect_dir: str | Path,
                          iou: float = 0.5, lane_width: int = 30, width: int = 1640, height: int = 590,
                          sweep: bool = False, workers: int | None = None, per_frame: bool = False) -> dict:
    """Per-list (category) results plus their total (counts summed over the lists).

    Each element of ``lists`` is a list file or a folder of category lists (``test_split``).
    The total over the nine official categories equals the result on ``list/test.txt``.
    ``per_frame`` adds ``per_frame``: ``[entry, category, n_gt, n_pred, tp at iou]`` of every frame.
    """
    check_culane_args(iou, lane_width, width, height, workers)
    check_roots(anno_dir, detect_dir)
    if not lists:
        raise InputError("lists", "no list file or folder given")
    named: dict[str, Path] = {}
    for item in lists:
        item = Path(item)
        if item.is_dir():
            named.update(category_lists(item))
        elif item.is_file():
            named[item.stem] = item
        else:
            raise InputError(item, "list file or folder does not exist")
    all_results: list[FrameResult] = []
    categories, issues_total, frames = {}, 0, []
    for name, path in named.items():
        entries = read_list(path)
        results, issues = score_frames(entries, anno_dir, detect_dir, width, height, lane_width, workers)
        categories[name] = summarize(results, iou, sweep)
        all_results.extend(results)
        issues_total += len(issues)
        frames += [[e, name, r.n_gt, r.n_pred, int((r.matched_iou > iou).sum())] for e, r in zip(entries, results)]
    total = summarize(all_results, iou, sweep)
    out = {"categories": categories, "total": total, "parse_issues": issues_total, "opencv": cv2.__version__}
    if per_frame:
        out["per_frame"] = frames
    return out
