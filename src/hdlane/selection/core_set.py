"""Diverse core sets: ``select_diverse`` and its ablation variants (Algorithm 1 of the paper).

The consistent reading of Algorithm 1 is greedy max-sum dispersion (Ravi, Rosenkrantz & Tayi
1994): seed with the most distant pair, then repeatedly add the vertex whose summed distance to the
chosen set is largest, keeping running sums so each step costs O(N). An optional 1-swap local
search then exchanges a chosen and an unchosen vertex while that raises the objective (the sum of
pairwise distances within the set) — it never lowers it. Variants for ablation:

* ``literal`` — the algorithm as printed: scores sum over V \\ Q and k is never added to Q, so the
  scores never change; read as "take the K vertices with the largest total distance to the
  unselected rest" (after the seed pair), i.e. outliers.
* ``kcenter`` — farthest-first traversal (Gonzalez 1985): add the vertex farthest from the set.
* ``random`` — a seeded random subset.

Ties always go to the lowest index, so results are deterministic. A similarity matrix
(``kind='similarity'``, e.g. MS-SSIM in [0, 1]) is turned into the distance 1 - s.
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence

import numpy as np

from ..core.checks import check_number
from ..core.errors import InputError

METHODS = ("greedy", "greedy_swap", "literal", "kcenter", "random")


class RowSource(Protocol):
    """Rows of an n x n distance matrix, read one at a time (float64 arrays of length n). A source
    may also set ``row_dtype = np.float32`` when its values are float32 numbers: the swap step then
    keeps the chosen rows in half the memory, with the same values."""

    n: int

    def row(self, i: int) -> np.ndarray: ...

    def farthest_pair(self) -> tuple[int, int]: ...

    def row_sums(self) -> np.ndarray: ...


class DenseMatrix:
    """A RowSource over an in-memory square matrix."""

    def __init__(self, matrix: np.ndarray, kind: str = "distance"):
        try:
            m = np.asarray(matrix, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError("matrix", f"must be a numeric square matrix, got {type(matrix).__name__}") from None
        if m.ndim != 2 or m.shape[0] != m.shape[1]:
            raise InputError("matrix", f"must be square, got shape {m.shape}")
        if kind not in ("distance", "similarity"):
            raise InputError("kind", f"must be 'distance' or 'similarity', got {kind!r}")
        if m.size == 0:
            raise InputError("matrix", "is empty (0 x 0): nothing to select from")
        bad = ~np.isfinite(m)
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            raise InputError("matrix", f"entry ({i}, {j}) is {m[i, j]}; distances must be finite")
        d = 1.0 - m if kind == "similarity" else m
        # A float32 MS-SSIM of near-identical images can exceed 1 by rounding: tolerated.
        if (d < -1e-5).any():
            i, j = (int(v) for v in np.argwhere(d < -1e-5)[0])
            what = f"similarity ({i}, {j}) = {m[i, j]:g} is above 1" if kind == "similarity" else \
                f"entry ({i}, {j}) is {m[i, j]:g}"
            raise InputError("matrix", f"{what}: distances must be >= 0")
        # A one-sided matrix would make the picks depend on the order rows are read in. A table
        # computed in float32 row by row (the scene distances) differs from its transpose by
        # rounding only: up to ~1e-5 relative, ~2e-3 absolute where two lanes coincide.
        asym = np.abs(m - m.T) > 1e-2 * np.maximum(1.0, np.abs(m))
        if asym.any():
            i, j = (int(v) for v in np.argwhere(asym)[0])
            raise InputError("matrix", f"is not symmetric: ({i}, {j}) = {m[i, j]:g} but ({j}, {i}) = {m[j, i]:g}")
        self.m = d
        self.n = len(m)

    def row(self, i: int) -> np.ndarray:
        return self.m[i]

    def farthest_pair(self) -> tuple[int, int]:
        masked = self.m.copy()
        np.fill_diagonal(masked, -np.inf)
        i, j = np.unravel_index(int(np.argmax(masked)), masked.shape)
        return tuple(sorted((int(i), int(j))))

    def row_sums(self) -> np.ndarray:
        return self.m.sum(axis=1) - np.diag(self.m)


class SubsetRows:
    """The rows and columns ``keep`` (indices into ``source``) of a row source, as a row source of
    its own: selection from a pool that leaves some items out (held-out frames) without a copy of
    the table. Indices it returns are positions in ``keep``."""

    def __init__(self, source: RowSource, keep: Sequence[int]):
        self.inner, self.keep = source, np.asarray(keep, dtype=np.int64)
        self.n = len(self.keep)
        self.row_dtype = getattr(source, "row_dtype", np.float64)

    def row(self, i: int) -> np.ndarray:
        return np.asarray(self.inner.row(int(self.keep[i])))[self.keep]

    def farthest_pair(self) -> tuple[int, int]:
        best, pair = -np.inf, (0, min(1, self.n - 1))
        for i in range(self.n):
            values = self.row(i)
            values[i] = -np.inf
            j = int(np.argmax(values))
            if values[j] > best:
                best, pair = values[j], (i, j)
        return tuple(sorted(pair))

    def row_sums(self) -> np.ndarray:
        return np.array([self.row(i).sum() - self.row(i)[i] for i in range(self.n)])


class _CheckedRows:
    """A row source whose rows are checked as they are read (a NaN in a stored block would
    otherwise win every "most distant" comparison)."""

    def __init__(self, source: RowSource):
        self.inner, self.n = source, int(source.n)
        self.row_dtype = getattr(source, "row_dtype", np.float64)  # the precision its values have
        if self.n < 1:
            raise InputError("matrix", "has no rows: nothing to select from")

    def _checked(self, values: np.ndarray, what: str) -> np.ndarray:
        if values.shape != (self.n,):
            raise InputError("matrix", f"{what} has shape {values.shape}, expected ({self.n},)")
        # The sum is finite when every entry is (for rows from float32 tables it cannot overflow),
        # and one reduction halves the check's cost (17 instead of 34 us per row at N = 7,184); only
        # a non-finite sum (a bad entry, or an overflow of huge values) is looked at element by element.
        with np.errstate(over="ignore", invalid="ignore"):
            total = values.sum()
        if not np.isfinite(total) and not np.isfinite(values).all():
            j = int(np.flatnonzero(~np.isfinite(values))[0])
            raise InputError("matrix", f"{what} has a non-finite entry at column {j} ({values[j]})")
        return values

    def row(self, i: int) -> np.ndarray:
        return self._checked(np.asarray(self.inner.row(i)), f"row {i}")

    def farthest_pair(self) -> tuple[int, int]:
        return self.inner.farthest_pair()

    def row_sums(self) -> np.ndarray:
        return self._checked(np.asarray(self.inner.row_sums()), "row sums")


def _check_k(k: int, n: int) -> None:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise InputError("K", f"must be a positive integer, got {k!r}")
    if k > n:
        raise InputError("K", f"{k} is larger than the number of candidates ({n})")


def objective(source: RowSource, chosen: list[int]) -> float:
    """Sum of pairwise distances within ``chosen`` (each pair once)."""
    idx = np.asarray(chosen)
    return float(sum(source.row(i)[idx].sum() for i in idx) / 2.0)


def _greedy(source: RowSource, k: int, keep_rows: bool = False) -> tuple[list[int], list[float], np.ndarray | None]:
    """Greedy picks and their gains; with ``keep_rows`` also the picks' rows (K, n), in pick order,
    for the swap step (fetched once, not twice)."""
    n = source.n
    if k == 1:
        return [source.farthest_pair()[0] if n > 1 else 0], [0.0], None
    a, b = source.farthest_pair()
    row_a, row_b = source.row(a), source.row(b)
    # Rows of a float32 table are kept as float32 (exact: they are float32 values), half the memory
    rows = np.empty((k, n), getattr(source, "row_dtype", np.float64)) if keep_rows else None
    if rows is not None:
        rows[0], rows[1] = row_a, row_b
    chosen, gains = [a, b], [0.0, float(row_a[b])]
    sums = row_a + row_b
    masked = sums.copy()  # sums with the chosen set at -inf
    masked[[a, b]] = -np.inf
    while len(chosen) < k:
        v = int(np.argmax(masked))
        chosen.append(v)
        gains.append(float(sums[v]))
        row = source.row(v)
        if rows is not None:
            rows[len(chosen) - 1] = row
        sums += row
        masked += row
        masked[v] = -np.inf
    return chosen, gains, rows


SWAP_CHUNK = 64  # rows of the K x N swap gains computed at a time (stays in the CPU cache)


def _swap(source: RowSource, chosen: list[int], max_passes: int, tol: float = 1e-9,
          rows: np.ndarray | None = None) -> list[int]:
    n = source.n
    chosen = list(chosen)
    if rows is None:
        rows = np.stack([source.row(q) for q in chosen])  # (K, n)
    sums = rows.sum(axis=0)  # S(x) = sum over the set of d(x, q)
    buf = np.empty((min(SWAP_CHUNK, len(chosen)), n))
    for _ in range(max_passes):
        masked = sums.copy()
        masked[chosen] = -np.inf  # v must come from outside the set
        s_u = sums[chosen]  # includes d(u, u) = 0
        # Swapping u out and v in changes the objective by S(v) - d(u, v) - S(u); the best swap is
        # the first maximum in (u, v) order, found chunk by chunk of u.
        best, u_pos, v = -np.inf, -1, -1
        for c0 in range(0, len(chosen), SWAP_CHUNK):
            c1 = min(c0 + SWAP_CHUNK, len(chosen))
            part = buf[:c1 - c0]
            np.subtract(masked, rows[c0:c1], out=part)
            part -= s_u[c0:c1, None]
            flat = int(np.argmax(part))
            value = part.flat[flat]
            if value > best:
                best, u_pos, v = value, c0 + flat // n, flat % n
        if best <= tol:
            break
        new_row = source.row(int(v))
        sums -= rows[u_pos]  # (S - old) + new, in this order: the same sums as before
        sums += new_row
        rows[u_pos] = new_row
        chosen[u_pos] = int(v)
    return chosen


def select_diverse(matrix: Any, k: int, kind: str = "distance", method: str = "greedy_swap", seed: int = 0,
                   max_swap_passes: int = 1000, return_gains: bool = False):
    """Pick ``k`` diverse items from a distance (or similarity) matrix; indices in selection order.

    ``matrix`` is a square array or a row source (e.g. :class:`hdlane.structure.distance.BlockedMatrix`).
    With ``return_gains`` the marginal gain of each pick (its summed distance to the earlier picks;
    for ``greedy_swap`` recomputed on the final order) is returned too.
    """
    source = _CheckedRows(matrix) if hasattr(matrix, "row") else DenseMatrix(matrix, kind)
    if method not in METHODS:
        raise InputError("method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    _check_k(k, source.n)
    check_number("max_swap_passes", max_swap_passes, 0, integer=True)
    check_number("seed", seed, 0, integer=True)
    if method == "random":
        chosen = np.random.default_rng(seed).choice(source.n, size=k, replace=False).tolist()
    elif method in ("greedy", "greedy_swap"):
        swap = method == "greedy_swap" and k > 1
        chosen, _, rows = _greedy(source, k, keep_rows=swap)
        if swap:
            chosen = _swap(source, chosen, max_swap_passes, rows=rows)
    elif method == "kcenter":
        a, b = source.farthest_pair() if source.n > 1 else (0, 0)
        chosen = [a]
        nearest = source.row(a).copy()
        taken = np.zeros(source.n, bool)
        taken[a] = True
        while len(chosen) < k:
            v = int(np.argmax(np.where(taken, -np.inf, nearest)))
            chosen.append(v)
            taken[v] = True
            nearest = np.minimum(nearest, source.row(v))
    else:  # literal
        if k == 1:
            chosen = [source.farthest_pair()[0] if source.n > 1 else 0]
        else:
            a, b = source.farthest_pair()
            seedset = [a, b]
            totals = source.row_sums() - source.row(a) - source.row(b)  # sum over V \ Q of the seed Q
            totals[seedset] = -np.inf
            order = np.argsort(-totals, kind="stable")
            chosen = seedset + [int(v) for v in order[: k - 2]]
    chosen = [int(c) for c in chosen]
    if not return_gains:
        return chosen
    gains, running = [], np.zeros(source.n)
    for c in chosen:
        gains.append(float(running[c]))
        running += source.row(c)
    return chosen, gains
