"""The scene distance of eq. 5 between two masks' lane sets, and its table in blocks.

* **Scene distance (eq. 5).** For masks with m >= n lanes: the sum over the n lanes of the smaller
  mask of the distance (in coefficient space) to the nearest lane of the larger one, plus
  |m - n| * kappa. When m = n the two directions can differ, so the mean of both is used, which
  makes the distance symmetric. ``kappa='auto'`` is the 95th percentile of the distances between
  lanes of randomly paired masks (seeded), stored with the table.
* **Blocks.** The N x N table is computed and written in row blocks (Parquet, one fixed-size
  float32 row per mask, uncompressed so it can be memory-mapped); the selection reads the rows it
  needs from the blocks and never rebuilds the table.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..core.errors import InputError
from ..core.io import atomic_path, read_table, table_metadata
from ..labels import SLOTS

MAX_LANES = SLOTS.count  # a scene has at most one lane per slot


@dataclass
class SceneLanes:
    """Coefficients of every scene (mask), padded to MAX_LANES: (S, 4, M) and a validity mask."""

    frame_ids: list[str]
    coefficients: np.ndarray
    valid: np.ndarray

    @property
    def counts(self) -> np.ndarray:
        return self.valid.sum(axis=1)


def load_scene_lanes(eigenlanes_path: str | Path, frames_path: str | Path) -> tuple[SceneLanes, list[str]]:
    """Scenes in frame order with their usable lanes; frames with none are left out (returned)."""
    lanes = read_table(eigenlanes_path).to_pandas()
    frames = read_table(frames_path, {"frame_id": "frame"}).to_pandas()
    rank = int(table_metadata(read_table(eigenlanes_path), "hdlane:rank"))
    usable = lanes[lanes["usable"]]
    by_frame = {fid: g for fid, g in usable.groupby("frame_id", sort=False)}
    ids, coeffs, valid, empty = [], [], [], []
    for fid in frames["frame_id"]:
        g = by_frame.get(fid)
        if g is None:
            empty.append(fid)
            continue
        c = np.zeros((MAX_LANES, rank), np.float32)
        v = np.zeros(MAX_LANES, bool)
        for k, (slot, coef) in enumerate(sorted(zip(g["slot"], g["coefficients"]))[:MAX_LANES]):
            c[k] = np.asarray(coef, np.float32)
            v[k] = True
        ids.append(fid)
        coeffs.append(c)
        valid.append(v)
    if not ids:
        raise InputError(eigenlanes_path, "no mask has a usable lane")
    return SceneLanes(ids, np.stack(coeffs), np.stack(valid)), empty


def auto_kappa(scenes: SceneLanes, seed: int = 0, pairs: int = 20000, percentile: float = 95.0) -> float:
    """The ``percentile`` of distances between a lane of one mask and a lane of another, over
    seeded random pairs: a missing lane costs as much as a very different one."""
    rng = np.random.default_rng(seed)
    lanes = scenes.coefficients[scenes.valid]
    if len(lanes) < 2:
        return 1.0
    a, b = rng.integers(0, len(lanes), pairs), rng.integers(0, len(lanes), pairs)
    d = np.linalg.norm(lanes[a] - lanes[b], axis=1)
    return float(np.percentile(d[a != b], percentile))


def _gemm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b through BLAS's matrix-matrix product whatever the shapes: numpy hands a product with
    one row or one column to gemv, whose rounding differs from gemm's in the last bit on some CPUs
    (measured: AMD EPYC with OpenBLAS), which would make a single greedy row differ from the same
    row of a stored block. A lone row or column is doubled and the copy dropped."""
    if a.shape[0] > 1 and b.shape[1] > 1:
        return a @ b
    rows, cols = a.shape[0], b.shape[1]
    a2 = a if rows > 1 else np.concatenate([a, a])
    b2 = b if cols > 1 else np.concatenate([b, b], 1)
    return (a2 @ b2)[:rows, :cols]


class SceneDistance:
    """Eq. 5 computed on demand: single rows, row ranges, the farthest pair and row sums, without
    ever holding the N x N table (a RowSource for :func:`hdlane.selection.core_set.select_diverse`).

    Scenes are grouped by lane count and a group's lanes are laid out lane by lane, so a batch of
    rows with m lanes against a group with g lanes is one matrix product (squared lane distances
    from [a, |a|^2, 1] . [-2b, 1, |b|^2], on coefficients centred on the mean lane so the float32
    cancellation error stays ~1e-5 of a typical distance) followed by two minimum reductions, with
    no padding or masking. Rows are computed in batches of scenes with the same lane count, against
    chunks of each group's columns sized so the products stay in cache; a single row is a batch
    of one. Every output element goes through the same
    arithmetic whatever the batch (each product entry is one 6-term dot product, checked equal
    across batch sizes in the tests; minima, square roots and the lane sums are elementwise), so a
    stored block, one row for a greedy pick and a streamed pass agree bit for bit.
    Cost: ~10 lane pairs per scene pair on average (lane counts 1-4), memory O(N) per row.
    """

    # A batch is at most BATCH_LANE_ROWS lanes of i against a chunk of at most CHUNK_VALUES / (that x g)
    # scenes j: its squared distances (<= 768 KB) are made, reduced and summed while in the 1-2 MB
    # L2 cache. Measured (N = 7,184, one core): 2.2 s for the table at these sizes, 3.6 s with
    # chunks a quarter as large (call overhead), 2.9 s with one scene per batch and no chunks.
    BATCH_LANE_ROWS = 32
    CHUNK_VALUES = 192 * 1024
    row_dtype = np.float32  # rows are float32 values (returned as float64 by :meth:`row`)

    def __init__(self, scenes: SceneLanes, kappa: float, workers: int = 1):
        self.workers = workers  # threads of the streamed passes (farthest pair, row sums)
        self._farthest: tuple[int, int] | None = None
        valid = np.asarray(scenes.valid, bool)
        coefficients = np.asarray(scenes.coefficients, np.float64)
        self.n = len(valid)
        self.frame_ids = list(scenes.frame_ids)
        self.kappa = float(kappa)
        self.counts = valid.sum(axis=1).astype(np.int64)
        # Centring leaves distances unchanged and keeps the float32 cancellation error small.
        mean = coefficients[valid].mean(axis=0) if valid.any() else np.zeros(coefficients.shape[-1])
        # Every valid lane, scene after scene in slot order (one array, not one per scene).
        lanes = coefficients[valid] - mean
        # per lane: [a, |a|^2, 1]; scene i's lanes are rows first_lane[i] : first_lane[i] + counts[i]
        self._lane_rows = np.concatenate(
            [lanes, (lanes ** 2).sum(1, keepdims=True), np.ones((len(lanes), 1))], 1).astype(np.float32)
        self._first_lane = np.concatenate([[0], np.cumsum(self.counts)[:-1]]).astype(np.int64)
        self.groups = []  # (lane count g, original indices, column chunks (start, stop, (M + 2, g * size)))
        for g in range(0, MAX_LANES + 1):
            idx = np.flatnonzero(self.counts == g)
            if len(idx) == 0:
                continue
            # columns [-2b; 1; |b|^2] of the group's lanes, lane-major within chunks of scenes
            step = max(1, self.CHUNK_VALUES // (self.BATCH_LANE_ROWS * max(g, 1)))
            chunks = []
            for c0 in range(0, len(idx), step):
                part = idx[c0:c0 + step]
                cols = np.zeros((coefficients.shape[-1] + 2, g * len(part)), np.float32)
                for l in range(g):
                    b = lanes[self._first_lane[part] + l]  # lane l of each scene of the chunk
                    cols[:, l * len(part):(l + 1) * len(part)] = np.concatenate(
                        [-2 * b, np.ones((len(part), 1)), (b ** 2).sum(1, keepdims=True)], 1).T
                chunks.append((c0, c0 + len(part), cols))
            self.groups.append((g, idx, chunks))
        # Rows are first filled with the columns group after group (group g from _group_offsets[g]);
        # _column_order gathers them back into frame order.
        self._group_offsets = np.concatenate([[0], np.cumsum([len(group[1]) for group in self.groups])])[:-1]
        self._column_order = np.argsort(np.concatenate([group[1] for group in self.groups]))

    def _batch_against_chunk(self, a: np.ndarray, r: int, m: int, g: int, n: int, cols: np.ndarray,
                             out: np.ndarray) -> None:
        """out = d(i, j) for r scenes i with m lanes each (their lane rows ``a``, (r * m, M + 2)) and
        n scenes j with g lanes each (their columns ``cols``, (M + 2, g * n)); out is (r, n) float32."""
        if m == 0 or g == 0:
            out[...] = np.float32(abs(m - g) * self.kappa)
            return
        d2 = _gemm(a, cols).reshape(r, m, g, n)  # squared distance: scene i, lane of i, lane of j, scene j
        if m <= g:  # each lane of i to its nearest lane of j, summed over i's lanes
            i_to_j = _sum_lanes(_clamped_sqrt(d2.min(axis=2)))
        if m >= g:  # each lane of j to its nearest lane of i, summed over j's lanes
            j_to_i = _sum_lanes(_clamped_sqrt(d2.min(axis=1)))
        if m < g:
            smaller = i_to_j
        elif m > g:
            smaller = j_to_i
        else:
            smaller = np.float32(0.5) * (i_to_j + j_to_i)
        np.add(smaller, np.float32(abs(m - g) * self.kappa), out=out)

    def _fill(self, scenes: np.ndarray, out: np.ndarray) -> None:
        """out[k] = the row of scenes[k] (float32, frame order), batch by batch of equal lane count."""
        counts = self.counts[scenes]
        order = np.argsort(counts, kind="stable")  # rows of equal lane count next to each other
        # Rows in that order, columns group after group (contiguous slices, no scatter per batch);
        # one gather puts the columns back in frame order at the end.
        grouped = np.empty((len(scenes), self.n), np.float32)
        start = 0
        for m, size in zip(*np.unique(counts[order], return_counts=True)):
            step = max(1, self.BATCH_LANE_ROWS // max(int(m), 1))
            for lo in range(start, start + size, step):
                hi = min(lo + step, start + size)
                first = self._first_lane[scenes[order[lo:hi]]]
                a = self._lane_rows[(first[:, None] + np.arange(m)).ravel()]
                for (g, _, chunks), offset in zip(self.groups, self._group_offsets):
                    for c0, c1, cols in chunks:
                        self._batch_against_chunk(a, hi - lo, int(m), g, c1 - c0, cols,
                                                  grouped[lo:hi, offset + c0:offset + c1])
            start += size
        out[order] = np.take(grouped, self._column_order, axis=1)

    def rows_of(self, scenes) -> np.ndarray:
        """The rows of ``scenes`` (indices): (len, N) float32."""
        scenes = np.asarray(scenes, np.int64).reshape(-1)
        out = np.empty((len(scenes), self.n), np.float32)
        self._fill(scenes, out)
        return out

    def row32(self, i: int) -> np.ndarray:
        return self.rows_of([int(i)])[0]

    def row(self, i: int) -> np.ndarray:
        return self.row32(int(i)).astype(np.float64)

    def rows(self, rows: slice) -> np.ndarray:
        return self.rows_of(np.arange(rows.start, rows.stop))

    def _chunk_max(self, chunk: np.ndarray) -> list[tuple[float, int]]:
        block = self.rows_of(chunk)
        block[np.arange(len(chunk)), chunk] = -np.inf
        j = np.argmax(block, axis=1)
        return [(float(block[k, j[k]]), int(j[k])) for k in range(len(chunk))]

    def farthest_pair(self, workers: int | None = None) -> tuple[int, int]:
        """The most distant pair, by one streamed pass over every row (first row, then first column,
        holding the maximum: the pair :meth:`BlockedMatrix.farthest_pair` finds in the stored table)."""
        if self.n < 2:
            return (0, 0)
        if self._farthest is None:  # one streamed pass, remembered (greedy and k-center both start here)
            best, pair = -np.inf, (0, 1)
            maxima = _map_chunks(self._chunk_max, self.n, workers or self.workers, self._chunk_rows())
            for i, (value, j) in enumerate(maxima):
                if value > best:
                    best, pair = value, (i, j)
            self._farthest = tuple(sorted(pair))
        return self._farthest

    def row_sums(self, workers: int | None = None) -> np.ndarray:
        return np.array(_map_chunks(lambda c: list(self.rows_of(c).astype(np.float64).sum(axis=1)), self.n,
                                    workers or self.workers, self._chunk_rows()))

    def _chunk_rows(self) -> int:
        """Rows per chunk of a streamed pass: ~16 MB of float32 per buffer (at N = 100,000 a chunk
        of 256 rows was 100 MB per buffer, and allocating it page by page cost a fifth of the pass)."""
        return int(max(8, min(256, (1 << 22) // max(self.n, 1))))


_ZEROS = np.zeros(0, np.float32)


def _clamped_sqrt(x: np.ndarray) -> np.ndarray:
    global _ZEROS
    if _ZEROS.size < x.size:
        _ZEROS = np.zeros(x.size, np.float32)
    # rounding can leave a tiny negative square; maximum against an array of zeros, not the scalar
    # 0 (numpy's scalar-broadcast maximum is ~4x slower than the elementwise one)
    np.maximum(x, _ZEROS[:x.size].reshape(x.shape), out=x)
    return np.sqrt(x, out=x)


def _sum_lanes(x: np.ndarray) -> np.ndarray:
    """x[:, 0] + x[:, 1] + ... in that order (elementwise, so the same in any batch)."""
    out = x[:, 0].copy()
    for l in range(1, x.shape[1]):
        out += x[:, l]
    return out


def _map_chunks(fn, n: int, workers: int, size: int) -> list:
    """``fn`` over consecutive index chunks of range(n), results concatenated in order, on
    ``workers`` threads (numpy releases the GIL in its kernels)."""
    chunks = [np.arange(k, min(n, k + size)) for k in range(0, n, size)]
    if workers <= 1:
        return [r for c in chunks for r in fn(c)]

    with ThreadPoolExecutor(max_workers=workers) as pool:
        return [r for part in pool.map(fn, chunks) for r in part]


def scene_distance_rows(scenes: SceneLanes, rows: slice, kappa: float) -> np.ndarray:
    """Eq. 5 between scenes ``rows`` and all scenes: (len(rows), S) float32."""
    return SceneDistance(scenes, kappa).rows(rows)


DISTANCE_BLOCK_SCHEMA_DOC = ("frame_index int32, frame_id string, distance fixed_size_binary[4 S] "
                             "(one table row: S little-endian float32)")


def block_ranges(n: int, n_blocks: int) -> list[slice]:
    return [slice(b * n // n_blocks, (b + 1) * n // n_blocks) for b in range(n_blocks)]


def write_distance_block(eigenlanes_path: str | Path, frames_path: str | Path, kappa: float | str, n_blocks: int,
                         block: int, out_path: str | Path, seed: int = 0) -> dict[str, Any]:
    scenes, empty = load_scene_lanes(eigenlanes_path, frames_path)
    k = auto_kappa(scenes, seed) if kappa == "auto" else float(kappa)
    rows = block_ranges(len(scenes.frame_ids), n_blocks)[block]
    dist = scene_distance_rows(scenes, rows, k)
    n = len(scenes.frame_ids)
    # One fixed-size binary value per row (little-endian float32 x S): Parquet stores it as plain
    # bytes, without the per-element repetition levels a list column costs (5x faster to read).
    raw = np.ascontiguousarray(dist, dtype="<f4")
    table = pa.table({
        "frame_index": pa.array(np.arange(rows.start, rows.stop, dtype=np.int32)),
        "frame_id": pa.array(scenes.frame_ids[rows], pa.string()),
        "distance": pa.FixedSizeBinaryArray.from_buffers(pa.binary(4 * n), len(raw), [None, pa.py_buffer(raw)]),
    })
    meta = {"hdlane:kappa": k, "hdlane:kappa_rule": ("auto: 95th percentile of distances between lanes of random "
                                                      "mask pairs" if kappa == "auto" else "fixed"),
            "hdlane:n_scenes": n, "hdlane:block": block, "hdlane:n_blocks": n_blocks,
            "hdlane:excluded_frames": empty, "hdlane:schema": DISTANCE_BLOCK_SCHEMA_DOC}
    meta = {k_: json.dumps(v) for k_, v in meta.items()}
    table = table.replace_schema_metadata({k_.encode(): v.encode() for k_, v in meta.items()})

    with atomic_path(out_path) as tmp:
        pq.write_table(table, tmp, compression="none", use_dictionary=False, write_statistics=False)
    return {"rows": rows.stop - rows.start, "scenes": n, "kappa": k}


class BlockedMatrix:
    """Read-only access to a distance table stored in row blocks (memory-mapped)."""

    row_dtype = np.float32  # rows are float32 values (returned as float64)

    def __init__(self, block_paths: Sequence[str | Path]):
        self.blocks, self.starts = [], []
        ids: list[str] = []
        for path in block_paths:
            path = Path(path)
            if not path.is_file():
                raise InputError(path, "distance block does not exist")
            try:
                table = pq.read_table(path, memory_map=True)
            except (pa.ArrowInvalid, OSError) as exc:
                raise InputError(path, f"not a readable distance block ({exc})") from None
            kind = table.schema.field("distance").type
            if not pa.types.is_fixed_size_binary(kind) or kind.byte_width % 4:
                raise InputError(path, f"distance column is {kind}, expected {DISTANCE_BLOCK_SCHEMA_DOC}")
            column = table.column("distance")
            # one chunk (as the block writer makes it) is used as it is: combining copies the block
            column = column.chunk(0) if column.num_chunks == 1 else column.combine_chunks()
            values = np.frombuffer(column.buffers()[1], "<f4", count=len(column) * (kind.byte_width // 4),
                                   offset=column.offset * kind.byte_width)
            self.blocks.append(values.reshape(len(column), kind.byte_width // 4))
            self.starts.append(len(ids))
            ids += table.column("frame_id").to_pylist()
            self.kappa = json.loads(table.schema.metadata[b"hdlane:kappa"])
        self.frame_ids = ids
        self.n = len(ids)
        if any(b.shape[1] != self.n for b in self.blocks):
            raise InputError(block_paths[0], "blocks do not add up to a square table")

    def row(self, i: int) -> np.ndarray:
        b = int(np.searchsorted(self.starts, i, side="right") - 1)
        return np.asarray(self.blocks[b][i - self.starts[b]], dtype=np.float64)

    def farthest_pair(self) -> tuple[int, int]:
        best, pair = -np.inf, (0, 1)
        for start, block in zip(self.starts, self.blocks):
            rows = np.arange(len(block))
            j = np.argmax(block, axis=1)  # float32 comparisons are exact: no float64 copy of the table
            on_diagonal = j == start + rows  # only for an all-zero row; the pair is then any other column
            j[on_diagonal] = np.where(start + rows[on_diagonal] == 0, 1, 0)
            v = block[rows, j].astype(np.float64)
            k = int(np.argmax(v))
            if v[k] > best:
                best, pair = v[k], (start + k, int(j[k]))
        return tuple(sorted(pair))

    def row_sums(self) -> np.ndarray:
        return np.concatenate([b.astype(np.float64).sum(axis=1) for b in self.blocks])


def open_distances(block_paths: Sequence[str | Path] | None = None, eigenlanes_path: str | Path | None = None,
                   frames_path: str | Path | None = None, kappa: float | str = "auto", seed: int = 0):
    """The scene distances as a row source: the stored blocks when given, else computed on demand
    from the eigenlane coefficients (:class:`SceneDistance`, with ``kappa`` resolved as the blocks do)."""
    if block_paths:
        return BlockedMatrix(block_paths)
    if eigenlanes_path is None or frames_path is None:
        raise InputError("structure.distances", "on-demand distances need the eigenlanes and frames tables")
    scenes, _ = load_scene_lanes(eigenlanes_path, frames_path)
    k = auto_kappa(scenes, seed) if kappa == "auto" else float(kappa)
    return SceneDistance(scenes, k)
