"""Eigenlanes: a lane as a vector, and the basis lanes are described in.

* **Lane vector.** A lane is its x at the N fixed mask rows of ``lanes.parquet``; rows it does not
  reach are filled as Eigenlanes does (gaps linearly, beyond the ends by a straight-line fit to the
  5 nearest known rows), then divided by (W - 1) so the image width maps to 0..1.
* **Eigenlanes.** The lane matrix A (N x L, one column per source lane) is decomposed by SVD;
  U_M (first M columns) is the basis and c = U_M^T (x - mu) a lane's coefficients. Eigenlanes uses
  the *uncentered* matrix (mu = 0); ``center=True`` subtracts the mean lane first (PCA).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ..core.errors import InputError
from ..core.io import read_table, table_metadata, write_table

EXTRAPOLATION_WINDOW = 5


def fill_lane(x: np.ndarray, min_visible: int) -> tuple[np.ndarray | None, str]:
    """Fill a lane's missing rows (gaps by interpolation, ends by a 5-row linear fit).

    Returns (filled x, "") or (None, reason) for a lane that cannot be used.
    """
    x = np.asarray(x, dtype=np.float64)
    known = np.isfinite(x)
    if known.sum() < max(min_visible, 2):
        return None, f"too short ({int(known.sum())} visible rows < {max(min_visible, 2)})"
    idx = np.arange(len(x))
    k = idx[known]
    out = x.copy()
    inner = (idx > k[0]) & (idx < k[-1]) & ~known
    out[inner] = np.interp(idx[inner], k, x[known])
    for side, rows in (("top", idx[idx < k[0]]), ("bottom", idx[idx > k[-1]])):
        if len(rows) == 0:
            continue
        near = k[:EXTRAPOLATION_WINDOW] if side == "top" else k[-EXTRAPOLATION_WINDOW:]
        slope, intercept = np.polyfit(near.astype(float), x[near], 1)
        out[rows] = slope * rows + intercept
    if not np.isfinite(out).all():
        return None, "not finite after filling"
    return out, ""


@dataclass
class EigenlaneBasis:
    basis: np.ndarray  # (N, M)
    singular_values: np.ndarray  # all of them
    mean: np.ndarray  # (N,) zeros when uncentered
    rows: np.ndarray  # the N mask rows
    width: int  # mask width; vectors are x / (width - 1)
    centered: bool

    @property
    def rank(self) -> int:
        return self.basis.shape[1]

    def coefficients(self, vectors: np.ndarray) -> np.ndarray:
        return (np.asarray(vectors) - self.mean) @ self.basis

    def reconstruct(self, coefficients: np.ndarray) -> np.ndarray:
        return np.asarray(coefficients) @ self.basis.T + self.mean

    def metadata(self) -> dict[str, Any]:
        return {"hdlane:basis": self.basis.tolist(), "hdlane:singular_values": self.singular_values.tolist(),
                "hdlane:mean": self.mean.tolist(), "hdlane:rows": self.rows.tolist(), "hdlane:width": self.width,
                "hdlane:centered": self.centered, "hdlane:rank": self.rank,
                "hdlane:normalisation": "x / (width - 1)"}

    @classmethod
    def from_table(cls, table: pa.Table) -> "EigenlaneBasis":
        return cls(np.array(table_metadata(table, "hdlane:basis")), np.array(table_metadata(table, "hdlane:singular_values")),
                   np.array(table_metadata(table, "hdlane:mean")), np.array(table_metadata(table, "hdlane:rows")),
                   int(table_metadata(table, "hdlane:width")), bool(table_metadata(table, "hdlane:centered")))


def fit_eigenlanes(vectors: np.ndarray, rank: int, center: bool, rows: np.ndarray, width: int) -> EigenlaneBasis:
    vectors = np.asarray(vectors, dtype=np.float64)
    if len(vectors) < rank:
        raise InputError("structure.rank", f"rank {rank} needs at least {rank} usable lanes, have {len(vectors)}")
    mean = vectors.mean(axis=0) if center else np.zeros(vectors.shape[1])
    # A = [x_1 ... x_L] (N x L); its left singular vectors are the eigenlanes.
    u, s, _ = np.linalg.svd((vectors - mean).T, full_matrices=False)
    return EigenlaneBasis(u[:, :rank], s, mean, np.asarray(rows, float), int(width), center)


def build_eigenlanes(lanes_path: str | Path, out_path: str | Path, rank: int = 4, center: bool = False,
                     min_visible_fraction: float = 0.25) -> dict[str, int]:
    """Fit the basis on the source lanes and write one row per lane (coefficients or a rejection)."""
    table = read_table(lanes_path, {"frame_id": "frame", "slot": "lane slot", "lane_x": "x at rows"})
    rows = np.array(table_metadata(table, "hdlane:rows"), float)
    width = int(table_metadata(table, "hdlane:mask_width"))
    df = table.to_pandas()
    if len(df) == 0:
        raise InputError(lanes_path, "has no lanes: every mask is empty")
    min_visible = int(np.ceil(min_visible_fraction * len(rows)))
    filled, status = [], []
    for xs in df["lane_x"]:
        vec, reason = fill_lane(np.asarray(xs, float), min_visible)
        filled.append(None if vec is None else vec / (width - 1))
        status.append(reason)
    ok = np.array([v is not None for v in filled])
    basis = fit_eigenlanes(np.stack([v for v in filled if v is not None]), rank, center, rows, width)
    coeffs = np.full((len(df), rank), np.nan)
    error = np.full(len(df), np.nan)
    vectors = np.stack([v for v in filled if v is not None])
    coeffs[ok] = basis.coefficients(vectors)
    recon = basis.reconstruct(coeffs[ok])
    error[ok] = np.sqrt(np.mean((recon - vectors) ** 2, axis=1)) * (width - 1)  # RMS in pixels
    out = pa.table({
        "frame_id": pa.array(df["frame_id"], pa.string()),
        "slot": pa.array(df["slot"], pa.int8()),
        "usable": pa.array(ok),
        "rejected_reason": pa.array(status, pa.string()),
        "coefficients": pa.array([c.astype(np.float32).tolist() if u else None for c, u in zip(coeffs, ok)],
                                 pa.list_(pa.float32(), rank)),
        "reconstruction_error_px": pa.array(error),
    })
    write_table(out_path, out, basis.metadata())
    return {"lanes": len(df), "usable": int(ok.sum()), "rejected": int((~ok).sum())}
