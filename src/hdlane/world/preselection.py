"""Source pre-selection: thin a large pose set to the N least similar frames before anything is rendered.

The paper's source set is 7,184 frames "selectively sampled [from more than 100,000] only the data
that exhibited minimum similarity and removed duplicates". Here that step runs on the lane
structure alone, which the map gives for every pose without rendering a pixel:

1. every pose's lanes are projected at the mask rows (the masks stage's own projector, no drawing);
2. the lanes get eigenlane coefficients (a basis fitted on all of them, as the structure stage does)
   and the frames' scene distances (eq. 5) are computed on demand (:class:`SceneDistance`);
3. frames are picked by farthest-first traversal (``kcenter``: each pick is the frame least similar
   to everything picked so far) or by the max-sum greedy of Algorithm 1 (``greedy``); with
   ``kcenter``, a frame closer than ``duplicate_distance`` to a picked frame is a duplicate and is
   never picked, so the result can hold fewer than N frames (the count is reported).

Frames without a usable lane carry no lane structure and are left out. The output is the input
pose table restricted to the picked frames, in their original order, so every later stage reads it
as it reads the full table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import InputError
from ..core.io import write_json


def frame_lane_vectors(tiles_dir: str | Path, poses_path: str | Path, camera_path: str | Path,
                       mask_spec: dict[str, Any], progress_every: int = 5000
                       ) -> tuple[list[list[tuple[int, np.ndarray]]], Any, Any]:
    """Per pose: (slot, x at the mask rows in mask pixels) of each lane the masks stage would draw."""
    from ..maps.tiles import read_tiles
    from ..masks.from_map import MaskProjector, MaskSpec, _x_at_rows
    from .camera import Camera
    from .poses import load_poses

    spec = MaskSpec.from_dict(mask_spec)
    camera = Camera.load(camera_path)
    poses = load_poses(poses_path)
    features = read_tiles(tiles_dir)
    projector = MaskProjector(features, camera, spec)
    rotations = poses.rotation
    frames = []
    for i in range(len(poses)):
        lanes = []
        for slot, runs in projector.select_lanes(rotations[i], poses.translation[i]):
            pieces = projector.project_runs(runs)
            if not pieces:
                continue
            x_rows = _x_at_rows([(uv * projector.scale, d) for uv, d in pieces], projector.rows, spec.width)
            if not np.isnan(x_rows).all():
                lanes.append((int(slot), x_rows))
        frames.append(lanes)
        if progress_every and (i + 1) % progress_every == 0:
            print(f"preselection: projected {i + 1}/{len(poses)} poses", flush=True)
    return frames, poses, spec


def scene_lanes_of(frames: list[list[tuple[int, np.ndarray]]], frame_ids: list[str], rows: np.ndarray, width: int,
                   rank: int, center: bool, min_visible_fraction: float):
    """Eigenlane coefficients of every frame's lanes (basis fitted on all of them) as SceneLanes;
    returns (scenes, indices of the frames kept in ``frame_ids``)."""
    from ..structure.distance import MAX_LANES, SceneLanes
    from ..structure.eigenlanes import fill_lane, fit_eigenlanes

    min_visible = int(np.ceil(min_visible_fraction * len(rows)))
    filled: list[list[tuple[int, np.ndarray]]] = []
    for lanes in frames:
        kept = []
        for slot, xs in lanes:
            vec, _ = fill_lane(xs, min_visible)
            if vec is not None:
                kept.append((slot, vec / (width - 1)))
        filled.append(sorted(kept, key=lambda t: t[0])[:MAX_LANES])
    vectors = [v for lanes in filled for _, v in lanes]
    if not vectors:
        raise InputError("source_preselection", "no pose sees a usable lane")
    basis = fit_eigenlanes(np.stack(vectors), rank, center, rows, width)
    keep = [i for i, lanes in enumerate(filled) if lanes]
    coeffs = np.zeros((len(keep), MAX_LANES, rank), np.float32)
    valid = np.zeros((len(keep), MAX_LANES), bool)
    for k, i in enumerate(keep):
        c = basis.coefficients(np.stack([v for _, v in filled[i]]))
        coeffs[k, :len(c)] = c
        valid[k, :len(c)] = True
    return SceneLanes([frame_ids[i] for i in keep], coeffs, valid), keep


def farthest_first(source, k: int, duplicate_distance: float) -> tuple[list[int], float]:
    """k-center traversal from the most distant pair; stops before picking a duplicate (a frame
    within ``duplicate_distance`` of a picked one). Returns the picks and the last pick's distance."""
    a, b = source.farthest_pair()
    chosen = [a] if k == 1 or a == b else [a, b]
    nearest = source.row32(a).astype(np.float64)
    if len(chosen) == 2:
        np.minimum(nearest, source.row32(b), out=nearest)
    nearest[chosen] = -np.inf
    last = float("inf")
    while len(chosen) < k:
        v = int(np.argmax(nearest))
        if not nearest[v] > duplicate_distance:
            break
        last = float(nearest[v])
        chosen.append(v)
        np.minimum(nearest, source.row32(v), out=nearest)
        nearest[chosen] = -np.inf
    return chosen, last


def preselect_poses(tiles_dir: str | Path, poses_path: str | Path, camera_path: str | Path,
                    mask_spec: dict[str, Any], n_frames: int, method: str, duplicate_distance: float,
                    rank: int, center: bool, min_visible_fraction: float, kappa: float | str, seed: int,
                    workers: int, out_poses: str | Path, out_json: str | Path) -> dict[str, Any]:
    """Write the pre-selected pose table and a summary (counts, kappa, the stopping distance)."""
    import pyarrow.parquet as pq

    from ..selection.core_set import select_diverse
    from ..structure.distance import SceneDistance, auto_kappa

    if n_frames < 1:
        raise InputError("source_preselection.n_frames", f"must be a positive integer, got {n_frames}")
    if method not in ("kcenter", "greedy"):
        raise InputError("source_preselection.method", f"must be 'kcenter' or 'greedy', got {method!r}")
    frames, poses, spec = frame_lane_vectors(tiles_dir, poses_path, camera_path, mask_spec)
    scenes, keep = scene_lanes_of(frames, poses.frame_ids, spec.sample_rows(), spec.width, rank, center,
                                  min_visible_fraction)
    k_value = auto_kappa(scenes, seed) if kappa == "auto" else float(kappa)
    source = SceneDistance(scenes, k_value, workers=workers)
    k = min(n_frames, source.n)
    if method == "kcenter":
        picked, last = farthest_first(source, k, duplicate_distance)
    else:
        picked, last = select_diverse(source, k, method="greedy"), float("nan")
    index = np.sort(np.asarray([keep[p] for p in picked], np.int64))
    # The world's table metadata (map frame, seed) travels with the subset.
    schema_meta = pq.read_schema(poses_path).metadata or {}
    metadata = {key.decode(): value.decode() for key, value in schema_meta.items()}
    poses.subset(index).save(out_poses, {**metadata, "hdlane:preselected_from": len(poses)})
    summary = {"poses_in": len(poses), "poses_with_lanes": len(keep), "selected": int(len(index)),
               "asked": n_frames, "method": method, "kappa": k_value, "duplicate_distance": duplicate_distance,
               "stopped_at_duplicates": bool(method == "kcenter" and len(index) < k),
               "last_pick_distance": last}
    write_json(out_json, summary)
    return summary
