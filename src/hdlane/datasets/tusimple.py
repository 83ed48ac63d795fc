"""The TuSimple layout: json-lines label and prediction files.

Labels (``test_label.json``): one object per line with ``raw_file``, ``h_samples`` (rows) and
``lanes`` (x per h_sample, -2 where absent). Predictions: ``raw_file``, ``lanes`` on the GT's
h_samples, and ``run_time`` in milliseconds (a single number).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..core.errors import InputError
from ..core.io import atomic_path, read_text


@dataclass
class TuSimpleFrame:
    raw_file: str
    lanes: list[list[float]]
    h_samples: list[int] = field(default_factory=list)
    run_time: float | None = None


def lane_points(lane: Sequence[float], h_samples: Sequence[float]):
    """A lane given as x per h_sample (negative = absent) as an (n, 2) array of (x, y) points."""
    import numpy as np

    return np.array([(x, y) for x, y in zip(lane, h_samples) if x >= 0], float).reshape(-1, 2)


def _load_lines(path: Path) -> list[tuple[int, Any]]:
    out = []
    for number, line in enumerate(read_text(path, "JSON-lines file").split("\n"), start=1):
        if not line.strip():
            continue
        try:
            out.append((number, json.loads(line)))
        except json.JSONDecodeError as exc:
            raise InputError(path, f"line {number}: not valid JSON ({exc.msg})") from None
        except RecursionError:  # json decodes nested arrays recursively
            raise InputError(path, f"line {number}: JSON nested too deeply to be a label") from None
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def read_labels(path: str | Path) -> list[TuSimpleFrame]:
    """Read and check a label file; each problem names the file and line."""
    path = Path(path)
    frames = []
    for number, obj in _load_lines(path):
        where = f"line {number}"
        if not isinstance(obj, dict) or not {"raw_file", "lanes", "h_samples"} <= set(obj):
            raise InputError(path, f"{where}: needs raw_file, lanes and h_samples")
        h = obj["h_samples"]
        if not isinstance(h, list) or not all(_is_number(v) for v in h):
            raise InputError(path, f"{where}: h_samples must be a list of numbers")
        if not isinstance(obj["lanes"], list):
            raise InputError(path, f"{where}: lanes must be a list of lanes")
        for k, lane in enumerate(obj["lanes"]):
            if not isinstance(lane, list) or len(lane) != len(h) or not all(_is_number(v) for v in lane):
                raise InputError(path, f"{where}: lane {k} must have one number per h_sample ({len(h)})")
        frames.append(TuSimpleFrame(str(obj["raw_file"]), obj["lanes"], list(h)))
    return frames


def read_predictions(path: str | Path) -> list[TuSimpleFrame]:
    path = Path(path)
    frames = []
    for number, obj in _load_lines(path):
        where = f"line {number}"
        if not isinstance(obj, dict) or not {"raw_file", "lanes", "run_time"} <= set(obj):
            raise InputError(path, f"{where}: needs raw_file, lanes and run_time")
        if not _is_number(obj["run_time"]):
            raise InputError(path, f"{where}: run_time must be a single number (milliseconds)")
        if not isinstance(obj["lanes"], list) or not all(isinstance(l, list) for l in obj["lanes"]):
            raise InputError(path, f"{where}: lanes must be a list of lanes")
        frames.append(TuSimpleFrame(str(obj["raw_file"]), obj["lanes"], run_time=float(obj["run_time"])))
    return frames


def _dump(frame: TuSimpleFrame, prediction: bool) -> str:
    obj: dict[str, Any] = {"raw_file": frame.raw_file, "lanes": [[round(float(x), 3) if x != -2 else -2 for x in lane]
                                                                for lane in frame.lanes]}
    if prediction:
        obj["run_time"] = frame.run_time if frame.run_time is not None else 0
    else:
        obj["h_samples"] = [int(v) for v in frame.h_samples]
    return json.dumps(obj)


def write_labels(path: str | Path, frames: Sequence[TuSimpleFrame]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text("".join(_dump(f, False) + "\n" for f in frames))


def write_predictions(path: str | Path, frames: Sequence[TuSimpleFrame]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text("".join(_dump(f, True) + "\n" for f in frames))
