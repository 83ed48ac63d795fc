"""Vehicle poses: a table of 6-DoF vehicle-to-world transforms, and sampling them along lanes.

Table columns (Parquet, or CSV with a header): ``frame_id`` (string, safe as a file name),
``x``, ``y``, ``z`` (metres, map frame), ``qw``, ``qx``, ``qy``, ``qz`` (unit quaternion,
vehicle-to-world), and optionally ``sequence`` (the drive or lane a frame belongs to).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from ..core.errors import InputError
from ..core.ids import check_frame_id
from ..core.io import not_a_file, read_dataframe, write_table
from .geometry import matrix_to_quat, quat_to_matrix, resample_polyline, rpy_to_matrix

POSE_COLUMNS = ["frame_id", "x", "y", "z", "qw", "qx", "qy", "qz"]
QUATERNION_TOLERANCE = 1e-3


@dataclass
class Poses:
    frame_ids: list[str]
    translation: np.ndarray  # (n, 3)
    quaternion: np.ndarray  # (n, 4) w, x, y, z
    sequence: list[str]

    def __len__(self) -> int:
        return len(self.frame_ids)

    @property
    def rotation(self) -> np.ndarray:
        return quat_to_matrix(self.quaternion)

    def subset(self, index: np.ndarray) -> "Poses":
        index = np.asarray(index, dtype=np.int64)
        return Poses([self.frame_ids[i] for i in index], self.translation[index], self.quaternion[index],
                     [self.sequence[i] for i in index])

    def to_table(self) -> pa.Table:
        return pa.table({
            "frame_id": pa.array(self.frame_ids, pa.string()),
            "x": self.translation[:, 0], "y": self.translation[:, 1], "z": self.translation[:, 2],
            "qw": self.quaternion[:, 0], "qx": self.quaternion[:, 1],
            "qy": self.quaternion[:, 2], "qz": self.quaternion[:, 3],
            "sequence": pa.array(self.sequence, pa.string()),
        })

    def save(self, path: str | Path, metadata: dict | None = None) -> None:
        write_table(path, self.to_table(), metadata)


def validate_poses(df: pd.DataFrame, where: str | Path) -> Poses:
    missing = [c for c in POSE_COLUMNS if c not in df.columns]
    if missing:
        raise InputError(where, f"missing pose column(s): {', '.join(missing)}")
    if len(df) == 0:
        raise InputError(where, "has no poses")
    frame_ids = [str(f) for f in df["frame_id"]]
    for i, fid in enumerate(frame_ids):
        check_frame_id(fid, f"{where} row {i}")
    dup = pd.Series(frame_ids)[pd.Series(frame_ids).duplicated()]
    if len(dup):
        raise InputError(where, f"frame id '{dup.iloc[0]}' occurs more than once")
    try:
        values = df[POSE_COLUMNS[1:]].to_numpy(dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(where, "pose columns x..qz must be numbers") from None
    bad = np.nonzero(~np.isfinite(values).all(axis=1))[0]
    if len(bad):
        col = POSE_COLUMNS[1 + int(np.nonzero(~np.isfinite(values[bad[0]]))[0][0])]
        raise InputError(where, f"row {bad[0]} (frame '{frame_ids[bad[0]]}'): {col} is not finite")
    norm = np.linalg.norm(values[:, 3:], axis=1)
    bad = np.nonzero(np.abs(norm - 1.0) > QUATERNION_TOLERANCE)[0]
    if len(bad):
        raise InputError(where, f"row {bad[0]} (frame '{frame_ids[bad[0]]}'): quaternion norm {norm[bad[0]]:.6f} "
                                "is not 1 (tolerance 1e-3)")
    quat = values[:, 3:] / norm[:, None]
    sequence = [str(s) for s in df["sequence"]] if "sequence" in df.columns else [""] * len(df)
    return Poses(frame_ids, values[:, :3], quat, sequence)


def load_poses(path: str | Path) -> Poses:
    path = Path(path)
    if path.suffix.lower() == ".csv":
        if not path.is_file():
            raise InputError(path, not_a_file(path))
        try:
            df = pd.read_csv(path, dtype={"frame_id": str, "sequence": str})
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise InputError(path, f"not a readable CSV file ({exc})") from None
    else:
        df = read_dataframe(path)
    return validate_poses(df, path)


def sample_poses_along(centerlines: list[np.ndarray], sequence_ids: list[str], n_frames: int, spacing_m: float,
                       rng: np.random.Generator, lateral_jitter_m: float = 0.25, yaw_jitter_deg: float = 1.0,
                       pitch_jitter_deg: float = 0.4, roll_jitter_deg: float = 0.3, min_length_m: float = 0.0,
                       frame_prefix: str = "f") -> Poses:
    """Poses of a vehicle driving the given lane centre lines (each in its travel direction).

    Candidates are placed every ``spacing_m`` along each line; ``n_frames`` of them are drawn
    without replacement (all of them if fewer). Heading follows the lane tangent, pitch the road
    slope; small yaw/pitch/roll and lateral jitter mimic a real drive (suspension, steering).
    """
    positions, tangents, seqs = [], [], []
    for line, seq in zip(centerlines, sequence_ids):
        line = np.asarray(line, dtype=np.float64)
        if len(line) < 2:
            continue
        length = float(np.sum(np.linalg.norm(np.diff(line, axis=0), axis=1)))
        if length < max(min_length_m, spacing_m):
            continue
        dense = resample_polyline(line, 0.5)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        offset = rng.uniform(0, spacing_m)
        stations = np.arange(offset, s[-1] - 1.0, spacing_m)
        if len(stations) == 0:
            continue
        idx = np.clip(np.searchsorted(s, stations), 1, len(s) - 1)
        t = (stations - s[idx - 1]) / np.maximum(s[idx] - s[idx - 1], 1e-9)
        pos = dense[idx - 1] + t[:, None] * (dense[idx] - dense[idx - 1])
        tan = dense[idx] - dense[idx - 1]
        positions.append(pos)
        tangents.append(tan)
        seqs.extend([seq] * len(pos))
    if not positions:
        raise InputError("poses", "no lane centre line is long enough to place poses on")
    pos = np.concatenate(positions)
    tan = np.concatenate(tangents)
    pick = np.arange(len(pos))
    if n_frames < len(pos):
        pick = np.sort(rng.choice(len(pos), size=n_frames, replace=False))
    pos, tan = pos[pick], tan[pick]
    seqs = [seqs[i] for i in pick]
    n = len(pos)
    yaw = np.arctan2(tan[:, 1], tan[:, 0]) + np.radians(rng.normal(0, yaw_jitter_deg, n))
    slope = np.arctan2(tan[:, 2], np.linalg.norm(tan[:, :2], axis=1))
    pitch = -slope + np.radians(rng.normal(0, pitch_jitter_deg, n))  # nose up on a climb
    roll = np.radians(rng.normal(0, roll_jitter_deg, n))
    rot = rpy_to_matrix(roll, pitch, yaw)
    lateral = rng.uniform(-lateral_jitter_m, lateral_jitter_m, n)
    left = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros(n)], axis=1)
    pos = pos + lateral[:, None] * left
    frame_ids = [f"{frame_prefix}{i:06d}" for i in range(n)]
    return Poses(frame_ids, pos, matrix_to_quat(rot), seqs)
