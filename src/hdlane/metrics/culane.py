"""The CULane metric, reimplemented to give the official tool's counts, and faster.

Rules (see docs/metrics-spec.md of the design): each lane with >= 3 points becomes a natural cubic
spline through its points in file order (parameter = chord length, x and y separately), sampled
50 times per piece plus the last point; a 2-point lane stays a segment. Samples are float32,
rounded half-to-even to pixels and joined by 8-connected OpenCV lines of width 30 on a 590x1640
canvas. IoU is counted in pixels; a lane with < 2 points has IoU 0 with everything. Per frame, the
official Kuhn-Munkres (with its 0.01 tightness tolerance) assigns GT to predictions maximising the
summed IoU, and an assigned GT lane is a TP if its IoU is strictly greater than the threshold.

Exactness depends on OpenCV's thick-line rasterizer: OpenCV 4.6-4.12 draw the pixels the official
build draws; 4.13+ moved a few pixels of lines that leave the canvas, which changes IoUs near a
threshold. hdlane therefore requires opencv-python-headless < 4.13 and records the version it used.

Speed without changing a count: each lane is drawn once per frame (not once per pair), on a crop
around itself (OpenCV's polygon filling is exact under integer translation, and the crop keeps the
canvas edges where the lane is clipped), pairwise intersections are counted on the crops' overlap,
the assignment is computed once for all thresholds, and frames are spread over processes.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import cv2
import numpy as np

from ..datasets.culane import ParseIssue, category_lists, join_root, lines_name, read_list, read_lines_file
from ..checks import check_number, check_workers
from ..errors import InputError

SAMPLES_PER_PIECE = 50
SWEEP = tuple(round(0.5 + 0.05 * i, 2) for i in range(10))  # 0.50:0.05:0.95


def _second_derivatives(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chord differences d (2, n-1), chord lengths h (n-1) and the natural spline's second
    derivatives m (2, n) of one lane with n >= 3 float32 points, as the official tool computes them."""
    n = len(pts)
    # Differences in float32, as in the C++ (float minus float), then double arithmetic.
    d = (pts[1:] - pts[:-1]).T.astype(np.float64)
    h = np.sqrt(d[0] ** 2 + d[1] ** 2)
    slope = d / h
    r = (6 * (slope[:, 1:] - slope[:, :-1])).tolist()
    # Tridiagonal (Thomas) solve; natural ends (m = 0). A serial recurrence: on Python floats
    # (the same IEEE doubles) it runs ~10x faster than on numpy scalars.
    hl = h.tolist()
    a = hl[:-1]
    b = [2 * (hl[i] + hl[i + 1]) for i in range(n - 2)]
    c = hl[1:]
    rx, ry = r
    c[0] /= b[0]
    rx[0] /= b[0]
    ry[0] /= b[0]
    for i in range(1, n - 2):
        tmp = b[i] - a[i] * c[i - 1]
        c[i] /= tmp
        rx[i] = (rx[i] - a[i] * rx[i - 1]) / tmp
        ry[i] = (ry[i] - a[i] * ry[i - 1]) / tmp
    mx = [0.0] * n
    my = [0.0] * n
    mx[n - 2], my[n - 2] = rx[n - 3], ry[n - 3]
    for i in range(n - 4, -1, -1):
        mx[i + 1] = rx[i] - c[i] * mx[i + 2]
        my[i + 1] = ry[i] - c[i] * my[i + 2]
    m = np.array([mx, my])
    m[:, 0] = m[:, n - 1] = 0.0
    return d, h, m


def spline_points_many(lanes: Sequence[np.ndarray], times: int = SAMPLES_PER_PIECE) -> list[np.ndarray]:
    """Interpolated float32 points of each lane, as the official tool draws it.

    The pieces of all lanes are sampled together (one set of numpy calls per frame, not per lane);
    element by element the arithmetic is the formula the C++ evaluates for each piece."""
    pts_all = [np.asarray(lane, dtype=np.float32) for lane in lanes]
    out: list[np.ndarray | None] = [p if len(p) <= 2 else None for p in pts_all]
    curved = [k for k, p in enumerate(pts_all) if len(p) > 2]
    if not curved:
        return out
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        parts = [_second_derivatives(pts_all[k]) for k in curved]
        d = np.concatenate([q[0] for q in parts], axis=1)
        h = np.concatenate([q[1] for q in parts])
        m_left = np.concatenate([q[2][:, :-1] for q in parts], axis=1)
        m_right = np.concatenate([q[2][:, 1:] for q in parts], axis=1)
        p0 = np.concatenate([pts_all[k][:-1] for k in curved]).T.astype(np.float64)
        lin = d / h - (2 * h * m_left + h * m_right) / 6
        quad = m_left / 2
        cubic = (m_right - m_left) / (6 * h)
        t = (h / times)[:, None] * np.arange(times)[None, :]
        t2, t3 = t ** 2, t ** 3
        xy = p0[:, :, None] + lin[:, :, None] * t + quad[:, :, None] * t2 + cubic[:, :, None] * t3
    samples = xy.reshape(2, -1).T.astype(np.float32)
    start = 0
    for k in curved:
        pieces = len(pts_all[k]) - 1
        lane_out = np.empty((pieces * times + 1, 2), dtype=np.float32)
        lane_out[:-1] = samples[start:start + pieces * times]
        lane_out[-1] = pts_all[k][-1]
        out[k] = lane_out
        start += pieces * times
    return out


def spline_points(lane: np.ndarray, times: int = SAMPLES_PER_PIECE) -> np.ndarray:
    """Interpolated float32 points of a lane, as the official tool draws it."""
    return spline_points_many([lane], times)[0]


@dataclass
class LaneRaster:
    """A lane drawn on a crop of the canvas: pixels set in ``mask`` at offset (x0, y0)."""

    x0: int = 0
    y0: int = 0
    mask: np.ndarray | None = None
    area: int = 0


def rasterize_lane(lane: np.ndarray, width: int, height: int, lane_width: int,
                   pts: np.ndarray | None = None) -> LaneRaster:
    """One lane drawn as the official tool draws it (``pts``: its spline samples, if already made)."""
    if len(lane) < 2:
        return LaneRaster()
    pts = spline_points(lane) if pts is None else pts
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(pts).all()
    if not finite:  # e.g. repeated points make the official spline divide by zero
        return LaneRaster()
    ipts = np.rint(pts).astype(np.int64)  # cvRound: nearest, ties to even
    # 50 samples per piece land on the same pixel ~60 % of the time. A zero-length segment of a
    # thick polyline only repeats the round cap already drawn at that pixel, so dropping repeated
    # consecutive points leaves every pixel as it was (checked on the adversarial fixtures and on
    # random lanes against the official counts) and draws ~2.5x fewer segments.
    if len(ipts) > 2:
        moved = np.empty(len(ipts), bool)
        moved[0] = True
        np.any(ipts[1:] != ipts[:-1], axis=1, out=moved[1:])
        ipts = ipts[moved]
    margin = lane_width // 2 + 2
    lo, hi = ipts.min(axis=0), ipts.max(axis=0)
    x0 = int(max(lo[0] - margin, 0))
    y0 = int(max(lo[1] - margin, 0))
    x1 = int(min(hi[0] + margin, width - 1))
    y1 = int(min(hi[1] + margin, height - 1))
    if x1 < x0 or y1 < y0:
        return LaneRaster()
    if max(hi[0] - x0, hi[1] - y0, x0 - lo[0], y0 - lo[1]) > 2 ** 20:
        return _rasterize_full(ipts, width, height, lane_width)
    # Draw on a crop that keeps the canvas edges wherever the lane reaches them.
    crop = np.zeros((y1 - y0 + 1, x1 - x0 + 1), dtype=np.uint8)
    shifted = (ipts - [x0, y0]).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(crop, [shifted], False, 1, thickness=lane_width, lineType=cv2.LINE_8)
    return LaneRaster(x0, y0, crop, cv2.countNonZero(crop))


def _rasterize_full(ipts: np.ndarray, width: int, height: int, lane_width: int) -> LaneRaster:
    canvas = np.zeros((height, width), dtype=np.uint8)
    clipped = np.clip(ipts, -(2 ** 20), 2 ** 20).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(canvas, [clipped], False, 1, thickness=lane_width, lineType=cv2.LINE_8)
    return LaneRaster(0, 0, canvas, cv2.countNonZero(canvas))


def lane_iou(a: LaneRaster, b: LaneRaster) -> float:
    if a.mask is None or b.mask is None:
        return 0.0
    xa, ya = max(a.x0, b.x0), max(a.y0, b.y0)
    xb = min(a.x0 + a.mask.shape[1], b.x0 + b.mask.shape[1])
    yb = min(a.y0 + a.mask.shape[0], b.y0 + b.mask.shape[0])
    inter = 0
    if xb > xa and yb > ya:
        pa = a.mask[ya - a.y0:yb - a.y0, xa - a.x0:xb - a.x0]
        pb = b.mask[ya - b.y0:yb - b.y0, xa - b.x0:xb - b.x0]
        inter = cv2.countNonZero(cv2.bitwise_and(pa, pb))
    union = a.area + b.area - inter
    return inter / union if union > 0 else 0.0


def official_assignment(similarity: np.ndarray) -> np.ndarray:
    """GT -> prediction assignment (-1 = none) by the official Kuhn-Munkres, tolerance included.

    The smaller side is the left side; left labels start at each row's maximum, right labels at 0;
    rows are matched in order by depth-first search over columns in index order along edges with
    |l_u + r_v - w_uv| < 0.01; a failed search lowers the visited rows' labels and raises the
    visited columns' labels by the smallest slack, then retries the row. If no slack exists the
    official code stops matching altogether, and so does this.
    """
    m, n = similarity.shape
    exchange = m > n
    mat = (similarity.T if exchange else similarity).astype(np.float64)
    left_n, right_n = mat.shape
    left_match = [-1] * left_n
    right_match = [-1] * right_n
    right_w = [0.0] * right_n
    left_w = [max(-1e5, float(mat[i].max())) if right_n else -1e5 for i in range(left_n)]
    w = mat.tolist()

    def dfs(u: int, left_used: list[bool], right_used: list[bool]) -> bool:
        left_used[u] = True
        for v in range(right_n):
            if not right_used[v] and abs(left_w[u] + right_w[v] - w[u][v]) < 1e-2:
                right_used[v] = True
                if right_match[v] == -1 or dfs(right_match[v], left_used, right_used):
                    right_match[v] = u
                    left_match[u] = v
                    return True
        return False

    for u in range(left_n):
        while True:
            left_used = [False] * left_n
            right_used = [False] * right_n
            if dfs(u, left_used, right_used):
                break
            d = 1e10
            for i in range(left_n):
                if left_used[i]:
                    for j in range(right_n):
                        if not right_used[j]:
                            d = min(d, left_w[i] + right_w[j] - w[i][j])
            if d == 1e10:
                return _finish(left_match, right_match, exchange)
            for i in range(left_n):
                if left_used[i]:
                    left_w[i] -= d
            for j in range(right_n):
                if right_used[j]:
                    right_w[j] += d
    return _finish(left_match, right_match, exchange)


def _finish(left_match: list[int], right_match: list[int], exchange: bool) -> np.ndarray:
    return np.array(right_match if exchange else left_match, dtype=np.int64)


@dataclass
class FrameResult:
    n_gt: int
    n_pred: int
    matched_iou: np.ndarray  # IoU of each assigned GT lane (unassigned: -1)


def match_frame(gt: Sequence[np.ndarray], pred: Sequence[np.ndarray], width: int = 1640, height: int = 590,
                lane_width: int = 30) -> FrameResult:
    check_culane_args(lane_width=lane_width, width=width, height=height)
    return _match_frame(gt, pred, width, height, lane_width)


def _match_frame(gt: Sequence[np.ndarray], pred: Sequence[np.ndarray], width: int, height: int,
                 lane_width: int) -> FrameResult:
    """match_frame without the argument checks (score_frames checks them once for all frames)."""
    if not gt or not pred:
        return FrameResult(len(gt), len(pred), np.full(len(gt), -1.0))
    samples = spline_points_many(list(gt) + list(pred))
    rasters = [rasterize_lane(l, width, height, lane_width, pts) for l, pts in zip(list(gt) + list(pred), samples)]
    g, p = rasters[:len(gt)], rasters[len(gt):]
    sim = np.array([[lane_iou(a, b) for b in p] for a in g])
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
    results, issues = [], []
    for entry in entries:
        name = lines_name(entry)
        gt = read_lines_file(join_root(anno_dir, name), issues=issues)
        pred = read_lines_file(join_root(detect_dir, name), issues=issues)
        results.append(_match_frame(gt, pred, width, height, lane_width))
    return results, issues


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
