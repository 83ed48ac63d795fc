"""The points the official CULane tool draws for a lane: a lane with >= 3 points becomes a natural
cubic spline through its points in file order (parameter = chord length, x and y separately),
sampled 50 times per piece plus the last point, in float32; a 2-point lane stays a segment. All
lanes of a batch are solved together (tridiagonal systems side by side)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

SAMPLES_PER_PIECE = 50


def spline_samples(lanes: Sequence[np.ndarray], times: int = SAMPLES_PER_PIECE) -> tuple[np.ndarray, np.ndarray]:
    """Interpolated float32 points of many lanes, as the official tool draws them, one lane after
    another: (points, counts). A lane with <= 2 points keeps its points.

    All lanes are solved together: the tridiagonal systems side by side (one numpy step per row of
    the recurrence, for every lane at once) and the pieces sampled in one set of calls. Element by
    element the arithmetic is the C++'s (double, in its order), so the samples are the same."""
    pts_all = [np.asarray(lane, dtype=np.float32).reshape(-1, 2) for lane in lanes]
    n_pts = np.array([len(p) for p in pts_all], dtype=np.int64)
    counts = np.where(n_pts > 2, (n_pts - 1) * times + 1, n_pts)
    out = np.empty((int(counts.sum()), 2), np.float32)
    if len(out) == 0:
        return out, counts
    lane_of_out = np.repeat(np.arange(len(lanes)), counts)
    curved_lane = n_pts > 2
    straight_rows = ~curved_lane[lane_of_out]
    if straight_rows.any():
        out[straight_rows] = np.concatenate([p for p, c in zip(pts_all, curved_lane) if not c])
    curved = np.flatnonzero(curved_lane)
    if not len(curved):
        return out, counts
    pts = np.concatenate([pts_all[k] for k in curved])
    nc = n_pts[curved]
    first = np.concatenate([[0], np.cumsum(nc)[:-1]])
    last = first + nc - 1
    in_lane = np.ones(len(pts) - 1, bool)
    in_lane[last[:-1]] = False  # no piece from one lane's last point to the next lane's first
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # Differences in float32, as in the C++ (float minus float), then double arithmetic.
        d = (pts[1:] - pts[:-1])[in_lane].T.astype(np.float64)
        h = np.sqrt(d[0] ** 2 + d[1] ** 2)
        slope = d / h
        pieces = nc - 1
        piece_first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
        eq = np.ones(len(h) - 1, bool)
        eq[(piece_first + pieces - 1)[:-1]] = False  # equation g joins pieces g and g + 1 of one lane
        rx, ry = (6 * (slope[:, 1:] - slope[:, :-1]))[:, eq]
        a_, c_ = h[:-1][eq], h[1:][eq]
        b_ = 2 * (a_ + c_)
        # Side by side: lane j's equations in row j, from column 0 (padding never reaches them).
        n_eq = nc - 2
        width = int(n_eq.max())
        row = np.repeat(np.arange(len(nc)), n_eq)
        col = np.arange(len(row)) - np.repeat(np.concatenate([[0], np.cumsum(n_eq)[:-1]]), n_eq)
        A, B, Cc, RX, RY = (np.ones((len(nc), width)) for _ in range(5))
        for grid, vals in ((A, a_), (B, b_), (Cc, c_), (RX, rx), (RY, ry)):
            grid[row, col] = vals
        # Thomas forward sweep, natural ends (m = 0).
        Cc[:, 0] /= B[:, 0]
        RX[:, 0] /= B[:, 0]
        RY[:, 0] /= B[:, 0]
        for i in range(1, width):
            tmp = B[:, i] - A[:, i] * Cc[:, i - 1]
            Cc[:, i] /= tmp
            RX[:, i] = (RX[:, i] - A[:, i] * RX[:, i - 1]) / tmp
            RY[:, i] = (RY[:, i] - A[:, i] * RY[:, i - 1]) / tmp
        # Back substitution: m[n-2] = r[n-3]; m[i+1] = r[i] - c[i] m[i+2] for i = n-4 .. 0.
        MX = np.zeros((len(nc), width + 2))
        MY = np.zeros((len(nc), width + 2))
        lanes_idx = np.arange(len(nc))
        MX[lanes_idx, nc - 2] = RX[lanes_idx, nc - 3]
        MY[lanes_idx, nc - 2] = RY[lanes_idx, nc - 3]
        for i in range(width - 2, -1, -1):
            active = i <= nc - 4
            if not active.any():
                continue
            MX[active, i + 1] = RX[active, i] - Cc[active, i] * MX[active, i + 2]
            MY[active, i + 1] = RY[active, i] - Cc[active, i] * MY[active, i + 2]
        point_col = np.arange(len(pts)) - np.repeat(first, nc)
        point_row = np.repeat(lanes_idx, nc)
        m = np.stack([MX[point_row, point_col], MY[point_row, point_col]])
        m[:, first] = 0.0
        m[:, last] = 0.0
        m_left = m[:, :-1][:, in_lane]
        m_right = m[:, 1:][:, in_lane]
        p0 = pts[:-1][in_lane].T.astype(np.float64)
        lin = d / h - (2 * h * m_left + h * m_right) / 6
        quad = m_left / 2
        cubic = (m_right - m_left) / (6 * h)
        t = (h / times)[:, None] * np.arange(times)[None, :]
        t2, t3 = t ** 2, t ** 3
        xy = p0[:, :, None] + lin[:, :, None] * t + quad[:, :, None] * t2 + cubic[:, :, None] * t3
    samples = xy.reshape(2, -1).T.astype(np.float32)
    # Each curved lane's rows: its pieces' samples, then its last point.
    out_first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    is_last = np.zeros(len(out), bool)
    is_last[out_first[curved] + counts[curved] - 1] = True
    curved_rows = curved_lane[lane_of_out]
    out[curved_rows & ~is_last] = samples
    out[is_last] = pts[last]
    return out, counts


def spline_points_many(lanes: Sequence[np.ndarray], times: int = SAMPLES_PER_PIECE) -> list[np.ndarray]:
    """Interpolated float32 points of each lane, as the official tool draws it."""
    pts, counts = spline_samples(lanes, times)
    return np.split(pts, np.cumsum(counts)[:-1]) if len(lanes) else []


def spline_points(lane: np.ndarray, times: int = SAMPLES_PER_PIECE) -> np.ndarray:
    """Interpolated float32 points of a lane, as the official tool draws it."""
    return spline_points_many([lane], times)[0]
