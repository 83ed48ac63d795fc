"""Lane continuity: a decoded lane is one curve, not a path that hops between ridges.

The slot decoder (the ERFNet / SCNN reference) takes each output row's most probable column on its
own. Where a slot's map has two ridges — two markings given one slot, a kerb, a painted streak —
the lane then alternates between them from row to row (a zig-zag across the road), or jumps back
to a far column near the horizon, where the map is weakest. No real lane does either. A real lane
may turn fast in the image — near the horizon a curve's slope swings by 100 degrees between 10-px
label rows — and may turn back once (a curve seen beyond the vanishing region), but its x never
reverses direction twice, nor between two steep adjacent steps. On the default run's test labels
(975 lanes) no lane breaks either rule; per-row decoding breaks them in 2-17 % of a run's lanes.

:func:`smooth_chain` keeps, of a lane's points, the subsequence (in row order, rows may be
skipped) with the largest total probability that keeps both rules: at most ``max_reversals``
reversals of horizontal direction (steps of at most ``flat_dx`` pixels have none), and none
between two consecutive steps both steeper than ``reversal_slope`` (|dx / dy|). That is the most
probable lane among the points the decoder found. :func:`zigzag_lanes` counts what it is for.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

# A zig-zag, as the issue that asked for this measured it: x reverses direction between adjacent
# points of a lane with both steps steeper than 30 px per 20 px row (CULane's output rows).
ZIGZAG_SLOPE = 1.5
# A curve seen beyond the vanishing region turns back once; two turns back are a hop to another ridge.
MAX_REVERSALS = 1


def slopes(points: Sequence[tuple[float, float]]) -> np.ndarray:
    """dx / dy of each step between consecutive points, ordered bottom-up (dy > 0 going up)."""
    pts = sorted(points, key=lambda p: -p[1])
    xs, ys = np.array([p[0] for p in pts], float), np.array([p[1] for p in pts], float)
    return np.diff(xs) / np.maximum(-np.diff(ys), 1e-9)


def is_zigzag(points: Sequence[tuple[float, float]], min_slope: float = ZIGZAG_SLOPE) -> bool:
    """Whether the lane reverses direction between two adjacent steps that are both steeper than
    ``min_slope`` (|dx / dy|)."""
    s = slopes(points)
    return bool(np.any((s[:-1] * s[1:] < 0) & (np.abs(s[:-1]) > min_slope) & (np.abs(s[1:]) > min_slope)))


def zigzag_lanes(lanes: Sequence[Sequence[tuple[float, float]]], min_slope: float = ZIGZAG_SLOPE) -> int:
    """How many of ``lanes`` (each a list of (x, y)) zig-zag (:func:`is_zigzag`)."""
    return sum(is_zigzag(lane, min_slope) for lane in lanes if len(lane) >= 3)


def smooth_chain(xs: Sequence[float], ys: Sequence[float], weights: Sequence[float],
                 reversal_slope: float = ZIGZAG_SLOPE, flat_dx: float = 0.0,
                 max_reversals: int = MAX_REVERSALS) -> list[int]:
    """Indices of the kept points, in the input's order.

    Points are taken bottom-up (decreasing y; every y distinct). Among all subsequences with at
    most ``max_reversals`` reversals of direction (a step of at most ``flat_dx`` has no direction
    and keeps the one before it) and no reversal between two consecutive steps both steeper than
    ``reversal_slope``, the one with the largest sum of ``weights`` (the decoder's probabilities)
    is returned; ties go to the first found. Dynamic programming over (last point, last direction,
    reversals so far, last step's steep direction): at most 18 states per point, so O(n^2) steps
    (n ≤ 56 rows of TuSimple's labels).
    """
    n = len(xs)
    if n <= 2:
        return list(range(n))
    order = sorted(range(n), key=lambda i: -float(ys[i]))
    x = [float(xs[i]) for i in order]
    y = [float(ys[i]) for i in order]
    w = [float(weights[i]) for i in order]
    # best[j][(direction, reversals, steep direction)] = (score, (previous point, its state) or None)
    best: list[dict] = [{(0, 0, 0): (w[j], None)} for j in range(n)]
    for j in range(n - 1):
        for state, (score, _) in list(best[j].items()):
            direction, reversals, steep_before = state
            for k in range(j + 1, n):
                dx = x[k] - x[j]
                step = 0 if abs(dx) <= flat_dx else (1 if dx > 0 else -1)
                steep = step if abs(dx) > reversal_slope * (y[j] - y[k]) else 0
                if steep and steep_before and steep != steep_before:
                    continue  # a zig-zag: two steep steps in opposite directions
                turned = reversals + (1 if step and direction and step != direction else 0)
                if turned > max_reversals:
                    continue
                key = (step or direction, turned, steep)
                candidate = score + w[k]
                if key not in best[k] or candidate > best[k][key][0]:
                    best[k][key] = (candidate, (j, state))
    end, end_state = max(((j, st) for j in range(n) for st in best[j]), key=lambda js: best[js[0]][js[1]][0])
    chain = [end]
    link = best[end][end_state][1]
    while link is not None:
        j, state = link
        chain.append(j)
        link = best[j][state][1]
    return sorted(order[k] for k in chain)
