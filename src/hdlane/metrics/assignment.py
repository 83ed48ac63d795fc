"""The official CULane tool's GT -> prediction assignment: its Kuhn-Munkres (maximum summed IoU)
with the 0.01 tightness tolerance that decides ties the way the official counts do."""

from __future__ import annotations

import numpy as np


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
    w = mat.tolist()
    # Each row's maximum as the C++ loop finds it: `if (lw < w) lw = w` from -1e5, so a NaN IoU
    # (0 / 0: two lanes that draw no pixel) is passed over; NaN is never a tight edge, and min()
    # keeps d over NaN, as std::min does.
    left_w = []
    for i in range(left_n):
        best = -1e5
        for value in w[i]:
            if best < value:
                best = value
        left_w.append(best)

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
