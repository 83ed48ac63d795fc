"""The pixels of a CULane lane and the IoU of two lanes, exactly as the official tool counts them.

A lane's spline samples (:mod:`.culane_spline`) are rounded half-to-even to pixels and joined by
8-connected OpenCV lines of width 30 on the canvas (590 x 1640); IoU is counted in pixels, and a
lane with < 2 points has IoU 0 with everything.

Exactness depends on OpenCV's thick-line rasterizer: OpenCV 4.6-4.12 draw the pixels the official
build draws; 4.13+ moved a few pixels of lines that leave the canvas, which changes IoUs near a
threshold (hdlane therefore requires opencv-python-headless < 4.13).

Speed without changing a pixel: every step runs on all lanes of a batch of frames at once, and the
lanes' pixels are one run of columns per row (stencils of OpenCV's thick line away from the canvas
edges, OpenCV itself along them; see "Lanes as row spans" below), so IoUs are counted row by row
instead of on drawn masks. Lanes outside that case are drawn once each, on a crop around themselves
that keeps the canvas edges. Tests compare every path with per-segment cv::line drawing.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Sequence

import cv2
import numpy as np

from .culane_spline import spline_points, spline_samples


@dataclass
class LaneRaster:
    """A lane drawn on a crop of the canvas: pixels set in ``mask`` at offset (x0, y0)."""

    x0: int = 0
    y0: int = 0
    mask: np.ndarray | None = None
    area: int = 0


INT_MIN = -(2 ** 31)


def cv_round(values: np.ndarray) -> np.ndarray:
    """OpenCV's cvRound of float32 values as the official tool's Point2f -> Point conversion does
    it (SSE2 cvtss2si): nearest, ties to even; NaN, infinities and values outside int32 become
    INT_MIN. The official tool then draws lines to those far-away points (a lane whose spline
    divides by zero on a repeated point is drawn as thick lines towards (INT_MIN, INT_MIN)), and so
    does hdlane."""
    values = np.asarray(values, np.float32)
    with np.errstate(invalid="ignore"):
        rounded = np.rint(values.astype(np.float64))
        ok = np.isfinite(rounded) & (rounded >= INT_MIN) & (rounded <= 2 ** 31 - 1)
    return np.where(ok, np.nan_to_num(rounded), INT_MIN).astype(np.int64)


def _lane_pixels(lane: np.ndarray, pts: np.ndarray | None) -> np.ndarray | None:
    """The integer points the official tool joins with thick lines (None: nothing is drawn);
    ``_pixels_many`` for one lane."""
    if len(lane) < 2:
        return None
    pts = spline_points(lane) if pts is None else np.asarray(pts, np.float32)
    ipts, _, _ = _pixels_many(pts, np.array([len(pts)]))
    return ipts


def rasterize_lane(lane: np.ndarray, width: int, height: int, lane_width: int,
                   pts: np.ndarray | None = None) -> LaneRaster:
    """One lane drawn as the official tool draws it (``pts``: its spline samples, if already made)."""
    ipts = _lane_pixels(lane, pts)
    if ipts is None:
        return LaneRaster()
    return _rasterize_points(ipts, width, height, lane_width)


def _rasterize_points(ipts: np.ndarray, width: int, height: int, lane_width: int) -> LaneRaster:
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
    # Points far outside (up to int32, as the official tool passes them) on the whole canvas.
    canvas = np.zeros((height, width), dtype=np.uint8)
    cv2.polylines(canvas, [ipts.astype(np.int32).reshape(-1, 1, 2)], False, 1, thickness=lane_width,
                  lineType=cv2.LINE_8)
    return LaneRaster(0, 0, canvas, cv2.countNonZero(canvas))


def lane_iou(a: LaneRaster, b: LaneRaster) -> float:
    if a.mask is None and b.mask is None:
        return float("nan")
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
    return inter / union if union > 0 else float("nan")  # 0 / 0 (both drawn off the canvas), as officially


# --- Lanes as row spans -------------------------------------------------------------------------
#
# Drawing dominates the metric's time: a thick polyline of ~250 one-pixel segments paints a 30-px
# round cap per segment, ~15x more pixel writes than the lane has. The pixels can be had without
# drawing, exactly, for most lanes:
#
# * Away from the canvas edges OpenCV's thick line is translation-invariant under integer shifts
#   (fixed-point arithmetic on integer end points), so the pixels of a segment p -> p + d are one
#   stencil per step d, and a polyline's pixels are the union of its segments' stencils (the
#   start cap of a segment is the end cap of the one before).
# * For the short steps that spline samples take, every stencil row is one run of pixels, and each
#   stencil contains the round caps at both of its ends. Along a lane whose rows are monotone, the
#   segments reaching a row form one index range, and neighbours in it share the cap at their
#   common point, which reaches that row too, so the union in each row is one run: [L, R].
# * A stencil is its two caps plus a few pixels of its quadrilateral (diagonal steps). So
#   L[y] = min(min over points of (x_i + cap_lo[y - y_i]), min over segments of their extra
#   pixels), one sliding-window minimum over the rows and a small scatter; R likewise.
#
# Near the canvas edges OpenCV clips polygons in a way that moves pixels (not translation-
# invariant), so segments there are drawn with OpenCV on a crop that keeps the canvas edges, and
# their rows joined to the runs (checked to be one run per row). Lanes that leave the monotone or
# short-step case, or come near the left or right edge, are drawn whole as before. Every path
# gives the official pixels; tests compare them with per-segment cv::line drawing.

_BIG = 1 << 40
_BIG32 = 1 << 29  # "no pixel" in int32 sums (|x| <= 2^20 for every lane on this path)
_LANES_PER_GROUP = 64
MAX_SPAN_STEP = 3  # longest stencil step (pixels per axis); longer steps draw the lane whole


@dataclass(frozen=True)
class _Stencils:
    radius: int              # rows of a round cap: -radius..radius
    cap_lo: np.ndarray       # (2 radius + 1,) first pixel of the cap's row, relative to its centre
    cap_hi: np.ndarray
    supported: np.ndarray    # (n_steps,) bool: every stencil row is one run
    extra_rows: np.ndarray   # (n_steps, k) row offsets of pixels beyond both caps (0 where unused)
    extra_lo: np.ndarray     # (n_steps, k) run start there (_BIG where unused)
    extra_hi: np.ndarray     # (n_steps, k) run end there (-_BIG where unused)
    has_extra: np.ndarray    # (n_steps,) bool
    margin: int              # farthest pixel of any stencil beyond its end points


def _row_runs(img: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Rows with pixels, their first and last pixel, and whether each such row is one run."""
    rows = np.flatnonzero(img.any(axis=1))
    sub = img[rows]
    lo = sub.argmax(axis=1)
    hi = img.shape[1] - 1 - sub[:, ::-1].argmax(axis=1)
    count = np.count_nonzero(sub, axis=1)
    return rows, lo, hi, bool((count == hi - lo + 1).all())


@lru_cache(maxsize=8)
def _stencils(lane_width: int) -> _Stencils:
    step = MAX_SPAN_STEP
    size = 2 * (lane_width + step) + 9
    c = size // 2

    def drawn(dx: int, dy: int) -> np.ndarray:
        img = np.zeros((size, size), np.uint8)
        cv2.line(img, (c, c), (c + dx, c + dy), 1, lane_width)  # as the official tool draws
        return img

    cap = drawn(0, 0)
    rows, lo, hi, one_run = _row_runs(cap)
    radius = c - int(rows[0])
    if not one_run or int(rows[-1]) - c != radius or len(rows) != 2 * radius + 1:
        raise RuntimeError(f"OpenCV {cv2.__version__} draws a round cap unlike the official build")
    cap_lo = lo - c
    cap_hi = hi - c
    n = (2 * step + 1) ** 2
    supported = np.zeros(n, bool)
    extras: list[list[tuple[int, int, int]]] = []
    margin = 0
    for i in range(n):
        dx, dy = divmod(i, 2 * step + 1)
        dx, dy = dx - step, dy - step
        img = drawn(dx, dy)
        rows, lo, hi, one_run = _row_runs(img)
        off = rows - c
        # Rows of the two caps, and where the caps alone start and end in each of them.
        top, bottom = min(0, dy) - radius, max(0, dy) + radius
        caps_lo = np.full(len(off), _BIG)
        caps_hi = np.full(len(off), -_BIG)
        for cx, cy in ((0, 0), (dx, dy)):
            k = off - cy + radius
            inside = (k >= 0) & (k <= 2 * radius)
            caps_lo[inside] = np.minimum(caps_lo[inside], cx + cap_lo[k[inside]])
            caps_hi[inside] = np.maximum(caps_hi[inside], cx + cap_hi[k[inside]])
        covers_caps = bool((lo - c <= caps_lo).all() and (hi - c >= caps_hi).all())
        supported[i] = one_run and covers_caps and off[0] == top and off[-1] == bottom and len(off) == bottom - top + 1
        extras.append([(int(o), int(a - c), int(b - c)) for o, a, b, cl, ch in zip(off, lo, hi, caps_lo, caps_hi)
                       if a - c < cl or b - c > ch])
        margin = max(margin, -int(off[0]) + min(0, dy), int(off[-1]) - max(0, dy),
                     -int(lo.min() - c) + min(0, dx), int(hi.max() - c) - max(0, dx))
    k = max(1, max(len(e) for e in extras))
    extra_rows = np.zeros((n, k), np.int64)
    extra_lo = np.full((n, k), _BIG)
    extra_hi = np.full((n, k), -_BIG)
    for i, e in enumerate(extras):
        for j, (o, a, b) in enumerate(e):
            extra_rows[i, j], extra_lo[i, j], extra_hi[i, j] = o, a, b
    return _Stencils(radius, cap_lo, cap_hi, supported, extra_rows, extra_lo, extra_hi,
                     np.array([len(e) > 0 for e in extras]), margin)


def _spans_many(pts: np.ndarray, counts: np.ndarray, width: int, height: int,
                lane_width: int) -> tuple[np.ndarray, np.ndarray]:
    """The official pixels of many lanes as row runs, in one set of numpy calls. ``pts``: the
    lanes' integer points one lane after another (``counts`` each, >= 2). Returns spans
    (n, 2, height): [L, R] per canvas row (L > R: no pixel), and ok (n,): False where the shortcut
    does not apply (the lane is then drawn whole; its spans are meaningless)."""
    n = len(counts)
    st = _stencils(lane_width)
    r, guard, step = st.radius, st.margin + 1, MAX_SPAN_STEP
    x, y = pts[:, 0], pts[:, 1]
    lane_of = np.repeat(np.arange(n), counts)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    ymin, ymax = np.minimum.reduceat(y, starts), np.maximum.reduceat(y, starts)
    ok = ((np.minimum.reduceat(x, starts) >= guard) & (np.maximum.reduceat(x, starts) <= width - 1 - guard)
          & (ymax >= 0) & (ymin <= height - 1) & (np.maximum(-ymin, ymax) <= 2 ** 20))
    # Segment k joins points k and k + 1 of one lane.
    same = lane_of[1:] == lane_of[:-1]
    seg_lane = lane_of[:-1]
    d = pts[1:] - pts[:-1]
    too_long = same & (np.abs(d).max(axis=1) > step)
    step_id = (np.clip(d[:, 0], -step, step) + step) * (2 * step + 1) + (np.clip(d[:, 1], -step, step) + step)
    bad = too_long | (same & ~st.supported[step_id])
    ok[seg_lane[bad]] = False
    rising = np.zeros(n, bool)
    falling = np.zeros(n, bool)
    rising[seg_lane[same & (d[:, 1] > 0)]] = True
    falling[seg_lane[same & (d[:, 1] < 0)]] = True
    ok &= ~(rising & falling)
    seg_ok = same & ok[seg_lane]
    near = (y < guard) | (y > height - 1 - guard)
    edge_seg = seg_ok & (near[:-1] | near[1:])
    inner_seg = seg_ok & ~edge_seg
    big = np.int64(_BIG)
    spans = np.empty((n, 2, height), np.int64)
    spans[:, 0], spans[:, 1] = big, -big
    left, right = spans[:, 0], spans[:, 1]  # views
    if inner_seg.any():
        inner_pt = np.zeros(len(pts), bool)
        inner_pt[:-1] |= inner_seg
        inner_pt[1:] |= inner_seg
        # Caps of the end points of interior segments: a sliding-window minimum over rows, done on
        # the rows the lanes reach, in int32 and in groups of lanes small enough for the CPU cache.
        y_lo = max(int(y[inner_pt].min()) - r, 0)
        y_hi = min(int(y[inner_pt].max()) + r, height - 1)
        rows_n = y_hi - y_lo + 1
        span = rows_n + 2 * r
        flat = lane_of[inner_pt] * span + (y[inner_pt] - y_lo + r)
        xmin = np.full(n * span, _BIG32, np.int32)
        xmax = np.full(n * span, -_BIG32, np.int32)
        np.minimum.at(xmin, flat, x[inner_pt].astype(np.int32))
        np.maximum.at(xmax, flat, x[inner_pt].astype(np.int32))
        xmin, xmax = xmin.reshape(n, span), xmax.reshape(n, span)
        cap_lo = st.cap_lo.astype(np.int32)
        cap_hi = st.cap_hi.astype(np.int32)
        for g0 in range(0, n, _LANES_PER_GROUP):
            g1 = min(n, g0 + _LANES_PER_GROUP)
            lo_g = np.full((g1 - g0, rows_n), _BIG32, np.int32)
            hi_g = np.full((g1 - g0, rows_n), -_BIG32, np.int32)
            tmp = np.empty_like(lo_g)
            # Row y sees the cap of a point in row y + r - j through cap row r - j (window index j).
            for j in range(2 * r + 1):
                np.add(xmin[g0:g1, j:j + rows_n], cap_lo[2 * r - j], out=tmp)
                np.minimum(lo_g, tmp, out=lo_g)
                np.add(xmax[g0:g1, j:j + rows_n], cap_hi[2 * r - j], out=tmp)
                np.maximum(hi_g, tmp, out=hi_g)
            empty = lo_g > _BIG32 // 2
            left[g0:g1, y_lo:y_hi + 1] = np.where(empty, big, lo_g)
            right[g0:g1, y_lo:y_hi + 1] = np.where(empty, -big, hi_g)
        extra = inner_seg & st.has_extra[step_id]
        if extra.any():
            ids = step_id[extra]
            used = st.extra_lo[ids] < _BIG
            # Flat indices into spans (n, 2, height): left runs at lane * 2h + row, right at + h.
            flat = (seg_lane[extra][:, None] * (2 * height) + y[:-1][extra, None] + st.extra_rows[ids])[used]
            flat_spans = spans.reshape(-1)  # a view: spans is contiguous
            np.minimum.at(flat_spans, flat, (x[:-1][extra, None] + st.extra_lo[ids])[used])
            np.maximum.at(flat_spans, flat + height, (x[:-1][extra, None] + st.extra_hi[ids])[used])
    if edge_seg.any():
        # Segments near the top or bottom edge: OpenCV draws them, clipped as on the canvas.
        ks = np.flatnonzero(edge_seg)
        cut = np.flatnonzero((np.diff(ks) != 1) | (np.diff(seg_lane[ks]) != 0)) + 1
        runs = np.split(ks, cut)  # consecutive edge segments of one lane: one polyline each
        strip_rows = 2 * guard + 2 * step + 4  # reaches every pixel of a run along one edge
        if height >= 2 * strip_rows:
            bottom = [run for run in runs if y[run[0]] > height // 2]
            top = [run for run in runs if y[run[0]] <= height // 2]
            for group, y0 in ((bottom, height - strip_rows), (top, 0)):
                for part in _strips(group, pts, guard):
                    _draw_edge_runs(part, pts, seg_lane, y0, strip_rows, guard, lane_width, left, right, ok)
        else:  # a canvas too small for strips: each lane's runs on a crop of its own
            _draw_edge_runs_per_lane(runs, pts, seg_lane, height, guard, lane_width, left, right, ok)
    return spans, ok


def _strips(runs: list[np.ndarray], pts: np.ndarray, guard: int, max_cols: int = 1 << 14) -> list[list[np.ndarray]]:
    """Runs split into groups whose bands fit a strip of about ``max_cols`` columns."""
    groups: list[list[np.ndarray]] = []
    cols = max_cols
    for run in runs:
        xs = pts[run[0]:run[-1] + 2, 0]
        need = int(xs.max() - xs.min()) + 2 * guard + 3
        if cols + need > max_cols:
            groups.append([])
            cols = 0
        groups[-1].append(run)
        cols += need
    return groups


def _draw_edge_runs(runs: list[np.ndarray], pts: np.ndarray, seg_lane: np.ndarray, y0: int, rows: int,
                    guard: int, lane_width: int, left: np.ndarray, right: np.ndarray, ok: np.ndarray) -> None:
    """Draw the edge runs of many lanes in one OpenCV call on a strip of canvas rows y0..y0+rows-1
    that keeps the canvas edge: each lane in a band of its own, far enough from its neighbours that
    no pixel reaches another band; then the row runs of every band at once."""
    lanes = sorted({int(seg_lane[run[0]]) for run in runs})
    band_of = {li: k for k, li in enumerate(lanes)}
    lane_x0 = np.full(len(lanes), 1 << 40)
    lane_x1 = np.full(len(lanes), -(1 << 40))
    for run in runs:
        k = band_of[int(seg_lane[run[0]])]
        xs = pts[run[0]:run[-1] + 2, 0]
        lane_x0[k] = min(lane_x0[k], int(xs.min()))
        lane_x1[k] = max(lane_x1[k], int(xs.max()))
    widths = lane_x1 - lane_x0 + 2 * (guard + 1) + 1
    band_start = np.concatenate([[0], np.cumsum(widths)[:-1]])
    shift = band_start + guard + 1 - lane_x0  # canvas x -> strip x, per band
    strip = np.zeros((rows, int(widths.sum())), np.uint8)
    polys = []
    for run in runs:
        k = band_of[int(seg_lane[run[0]])]
        polys.append((pts[run[0]:run[-1] + 2] + [shift[k], -y0]).astype(np.int32).reshape(-1, 1, 2))
    cv2.polylines(strip, polys, False, 1, thickness=lane_width, lineType=cv2.LINE_8)
    cols = np.arange(strip.shape[1], dtype=np.int32)
    drawn = strip.astype(bool)
    lo = np.minimum.reduceat(np.where(drawn, cols, np.int32(_BIG32)), band_start, axis=1).astype(np.int64)
    hi = np.maximum.reduceat(np.where(drawn, cols, np.int32(-_BIG32)), band_start, axis=1).astype(np.int64)
    count = np.add.reduceat(strip, band_start, axis=1, dtype=np.int64)
    some = count > 0
    one_run = (~some | (count == hi - lo + 1)).all(axis=0)
    lane_ids = np.array(lanes)
    ok[lane_ids[~one_run]] = False
    sl = slice(y0, y0 + rows)
    lo_canvas = np.where(some, lo - shift, _BIG).T  # (lanes, rows)
    hi_canvas = np.where(some, hi - shift, -_BIG).T
    left[lane_ids, sl] = np.minimum(left[lane_ids, sl], lo_canvas)
    right[lane_ids, sl] = np.maximum(right[lane_ids, sl], hi_canvas)


def _draw_edge_runs_per_lane(runs: list[np.ndarray], pts: np.ndarray, seg_lane: np.ndarray, height: int,
                             guard: int, lane_width: int, left: np.ndarray, right: np.ndarray,
                             ok: np.ndarray) -> None:
    """The edge runs of each lane on a crop of its own that keeps the canvas edges."""
    by_lane: dict[int, list[np.ndarray]] = {}
    for run in runs:
        by_lane.setdefault(int(seg_lane[run[0]]), []).append(run)
    x, y = pts[:, 0], pts[:, 1]
    for li, lane_runs in by_lane.items():
        idx = np.concatenate([np.arange(run[0], run[-1] + 2) for run in lane_runs])
        ex0 = int(x[idx].min()) - guard - 1
        ex1 = int(x[idx].max()) + guard + 1
        ey0 = max(int(y[idx].min()) - guard - 1, 0)
        ey1 = min(int(y[idx].max()) + guard + 1, height - 1)
        if ey1 < ey0:
            continue
        crop = np.zeros((ey1 - ey0 + 1, ex1 - ex0 + 1), np.uint8)
        polys = [(pts[run[0]:run[-1] + 2] - [ex0, ey0]).astype(np.int32).reshape(-1, 1, 2) for run in lane_runs]
        cv2.polylines(crop, polys, False, 1, thickness=lane_width, lineType=cv2.LINE_8)
        rows, lo, hi, one_run = _row_runs(crop)
        if not one_run:
            ok[li] = False
            continue
        at = rows + ey0
        left[li, at] = np.minimum(left[li, at], lo + ex0)
        right[li, at] = np.maximum(right[li, at], hi + ex0)


def _spans_of_raster(r: LaneRaster, height: int) -> np.ndarray | None:
    """A drawn lane as (2, height) row runs, if each of its rows is one run."""
    spans = np.empty((2, height), np.int64)
    spans[0], spans[1] = _BIG, -_BIG
    if r.mask is None:
        return spans
    rows, lo, hi, one_run = _row_runs(r.mask)
    if not one_run:
        return None
    spans[0, rows + r.y0] = lo + r.x0
    spans[1, rows + r.y0] = hi + r.x0
    return spans


def _raster_of_spans(spans: np.ndarray) -> LaneRaster:
    rows = np.flatnonzero(spans[0] <= spans[1])
    if len(rows) == 0:
        return LaneRaster()
    x0, x1 = int(spans[0, rows].min()), int(spans[1, rows].max())
    cols = np.arange(x0, x1 + 1)
    sl = slice(rows[0], rows[-1] + 1)
    mask = ((cols >= spans[0, sl, None]) & (cols <= spans[1, sl, None])).astype(np.uint8)
    return LaneRaster(x0, int(rows[0]), mask, int(np.clip(spans[1] - spans[0] + 1, 0, None).sum()))


def spans_iou(gt: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """IoU of every GT lane with every predicted lane from their row runs (n, 2, rows), row by row."""
    inter = np.clip(np.minimum(gt[:, None, 1], pred[None, :, 1]) - np.maximum(gt[:, None, 0], pred[None, :, 0]) + 1,
                    0, None).sum(axis=2)
    ga = np.clip(gt[:, 1] - gt[:, 0] + 1, 0, None).sum(axis=1)
    pa = np.clip(pred[:, 1] - pred[:, 0] + 1, 0, None).sum(axis=1)
    union = ga[:, None] + pa[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1), np.nan)  # 0 / 0, as the official tool


def _pixels_many(samples: np.ndarray, sample_counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_lane_pixels`` of many lanes at once, from ``spline_samples``: the integer points of the
    drawable lanes one after another, their counts, and which lanes are drawable."""
    drawable = sample_counts >= 2
    counts = sample_counts[drawable]
    keep_pt = np.repeat(drawable, sample_counts)
    pts = samples[keep_pt]
    if len(pts) == 0:
        return np.zeros((0, 2), np.int64), np.zeros(0, np.int64), drawable
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    ipts = cv_round(pts)
    # 50 samples per piece land on the same pixel ~60 % of the time. A zero-length segment of a
    # thick polyline only repeats the round cap already drawn at that pixel, so dropping repeated
    # consecutive points of lanes with > 2 points leaves every pixel as it was (checked on the
    # adversarial fixtures and on random lanes against the official counts) and draws ~2.5x fewer
    # segments.
    moved = np.ones(len(ipts), bool)
    moved[1:] = np.any(ipts[1:] != ipts[:-1], axis=1)
    moved[starts] = True
    moved[np.repeat(counts <= 2, counts)] = True
    new_counts = np.add.reduceat(moved, starts).astype(np.int64)
    ipts = ipts[moved]
    single = new_counts == 1
    if single.any():  # all samples on one pixel: the official zero-length lines draw its cap
        ipts = np.repeat(ipts, np.where(single, 2, 1).repeat(new_counts), axis=0)
        new_counts = np.where(single, 2, new_counts)
    return ipts, new_counts, drawable


def frames_iou(frames: Sequence[tuple[Sequence[np.ndarray], Sequence[np.ndarray]]], width: int, height: int,
               lane_width: int) -> list[np.ndarray]:
    """The official IoU matrix (GT x predictions) of each frame; all lanes of all frames go
    through the spline, the pixels and the row runs together."""
    lanes = [lane for gt, pred in frames for lane in (*gt, *pred)]
    ipts, counts, drawable = _pixels_many(*spline_samples(lanes))
    spans = np.empty((len(lanes), 2, height), np.int64)
    spans[:, 0], spans[:, 1] = _BIG, -_BIG
    is_run = np.ones(len(lanes), bool)  # every row of the lane is one run
    rasters: dict[int, LaneRaster] = {}
    if len(counts):
        idx = np.flatnonzero(drawable)
        got, ok = _spans_many(ipts, counts, width, height, lane_width)
        spans[idx[ok]] = got[ok]
        bounds = np.concatenate([[0], np.cumsum(counts)])
        for k in np.flatnonzero(~ok):
            i = int(idx[k])
            rasters[i] = _rasterize_points(ipts[bounds[k]:bounds[k + 1]], width, height, lane_width)
            sp = _spans_of_raster(rasters[i], height)
            if sp is None:
                is_run[i] = False
            else:
                spans[i] = sp
    out, at = [], 0
    for gt, pred in frames:
        ng, npred = len(gt), len(pred)
        if not ng or not npred:
            out.append(np.zeros((ng, npred)))
        elif is_run[at:at + ng + npred].all():
            out.append(spans_iou(spans[at:at + ng], spans[at + ng:at + ng + npred]))
        else:  # a drawn lane with two runs in a row: count this frame on pixels
            full = [rasters[i] if i in rasters else _raster_of_spans(spans[i]) for i in range(at, at + ng + npred)]
            out.append(np.array([[lane_iou(a, b) for b in full[ng:]] for a in full[:ng]]).reshape(ng, npred))
        # A lane of < 2 points is never compared (IoU 0); two drawable lanes without a pixel on
        # the canvas give 0 / 0 = NaN, which the official assignment passes over.
        if ng and npred:
            out[-1][~drawable[at:at + ng], :] = 0.0
            out[-1][:, ~drawable[at + ng:at + ng + npred]] = 0.0
        at += ng + npred
    return out
