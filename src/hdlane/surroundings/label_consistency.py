"""Label consistency of painted surroundings: does a lane detector read the painted lanes where the
label says they are?

Semantic-image-synthesis papers score label consistency with a pretrained segmenter run on the
generated images; nothing can be downloaded here, so the segmenter is the project's own
``source_only`` detector (trained on the source photos only). It is run on

* the **painted candidates** of every scene, scored against the map lanes of the scene they were
  painted from, and
* the **held-out source photos** (that run's validation split), scored against their map lanes,

with the CULane matching (IoU 0.5, 30-px lanes) on the source camera's canvas, as checkpoint
selection scores it. The ratio of the two F1s says how much of what the detector reads on real
photos it still reads on painted ones (1.0: the painted lanes are as readable as photographed ones).
Per-slot recall says which lanes the generator loses (the outer slots first, typically).

The source reference is the split the detector's checkpoint was selected on, so it is a little
optimistic; the painted scenes were drawn from all source frames, most of whose photos the detector
trained on (the painted images themselves it never saw)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from ..core.errors import InputError
from ..core.io import read_image, read_table, write_json, write_png
from ..datasets.culane import read_lines_file
from ..detector.data import crop_rows, prepare_image, read_val_lanes
from ..metrics.culane import counts_at, match_frame


def _slot_recall(results, slots: Sequence[Sequence[int] | None]) -> dict[str, float | None]:
    """Recall of the GT lanes of each slot (a lane counts when matched at IoU > 0.5); frames whose
    slot list does not line up with their lanes are left out of this figure."""
    hit: dict[int, int] = {}
    seen: dict[int, int] = {}
    for r, s in zip(results, slots):
        if s is None or len(s) != r.n_gt:
            continue
        for slot, iou in zip(s, r.matched_iou):
            seen[int(slot)] = seen.get(int(slot), 0) + 1
            hit[int(slot)] = hit.get(int(slot), 0) + int(iou > 0.5)
    return {str(k): hit[k] / seen[k] for k in sorted(seen)}


def score_lanes(predictor, images_bgr: Sequence[np.ndarray], gts: Sequence[list[np.ndarray]],
                slots: Sequence[Sequence[int] | None], canvas: tuple[int, int], cut_top: float,
                post: dict[str, Any], batch: int = 16, keep: list | None = None) -> dict[str, Any]:
    """CULane counts and per-slot recall of ``predictor`` on full images (any resolution covering the
    camera's field of view), their lanes mapped onto the ``canvas`` (width, height) of ``gts``.
    ``keep`` (a list) receives every frame's predicted lanes, for drawing."""
    from ..detector.infer import sample_rows

    w, h = canvas
    rows = sample_rows(h, cut_top)
    results = []
    for start in range(0, len(images_bgr), batch):
        chunk = images_bgr[start:start + batch]
        inputs = np.stack([prepare_image(im, predictor.size, cut_top) for im in chunk])
        found = predictor.lanes_of_inputs(inputs, [rows] * len(chunk), [canvas] * len(chunk),
                                          [cut_top] * len(chunk), post)
        for k, lanes in enumerate(found):
            results.append(match_frame(gts[start + k], [np.asarray(p) for _, p in lanes], w, h))
            if keep is not None:
                keep.append(lanes)
    c = counts_at(results, 0.5)
    return {"frames": c.frames, "f1": c.f1, "precision": c.precision, "recall": c.recall, "tp": c.tp,
            "fp": c.fp, "fn": c.fn, "slot_recall": _slot_recall(results, slots)}


def label_consistency(model: str | Path, val_manifest: str | Path, scenes: str | Path,
                      chunk_dirs: Sequence[str | Path], frames: str | Path, out_json: str | Path,
                      post: dict[str, Any], candidates_per_scene: int, cut_top: float, detector_run: str = "",
                      threads: int = 1, device: str = "cpu", out_png: str | Path | None = None) -> dict[str, Any]:
    """Score the ``source_only`` detector ``model`` on the first ``candidates_per_scene`` painted
    candidates of every scene and on the held-out source photos of ``val_manifest``, both cut by
    the source camera's ``cut_top``; write both and their F1 ratio to ``out_json``."""
    from ..detector.infer import load_predictor

    sheet: list = []
    out = consistency_scores(load_predictor(model, threads=threads, device=device), val_manifest, scenes, chunk_dirs,
                             frames, post, candidates_per_scene, cut_top,
                             sheet=sheet if out_png is not None else None)
    out = {"detector_run": detector_run, **out}
    if out_png is not None:
        write_png(out_png, consistency_sheet(sheet, tuple(out["canvas"])))
    write_json(out_json, out)
    return out


def consistency_sheet(frames: list, canvas: tuple[int, int], n: int = 12, cols: int = 3,
                      tile_width: int = 384) -> np.ndarray:
    """Painted candidates (one per scene, spread over the scenes) with the scene's map lanes in
    green and the detector's lanes in magenta: where they part, the painted lanes are not where
    their label says."""
    picks = np.linspace(0, len(frames) - 1, min(n, len(frames))).astype(int) if frames else []
    scale = tile_width / canvas[0]  # lanes are in canvas pixels; the tile is drawn at its own size
    size = (tile_width, round(canvas[1] * scale))
    tiles = []
    for i in picks:
        image, gt, lanes = frames[i]
        tile = cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)
        for colour, thick, polylines in (((60, 200, 60), 3, gt), ((230, 40, 230), 1, [p for _, p in lanes])):
            for pts in polylines:
                xy = np.round(np.asarray(pts, float) * scale).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(tile, [xy], False, colour, thick, cv2.LINE_AA)
        tiles.append(np.pad(tile, ((1, 1), (1, 1), (0, 0))))
    if not tiles:
        return np.zeros((8, 8, 3), np.uint8)
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    return np.concatenate([np.concatenate(tiles[r:r + cols], 1) for r in range(0, len(tiles), cols)], 0)


def consistency_scores(predictor, val_manifest: str | Path, scenes: str | Path, chunk_dirs: Sequence[str | Path],
                       frames: str | Path, post: dict[str, Any], candidates_per_scene: int, cut_top: float,
                       sheet: list | None = None) -> dict[str, Any]:
    """:func:`label_consistency` with a loaded predictor (anything with ``size`` and
    ``lanes_of_inputs`` like :class:`hdlane.detector.infer.LanePredictor`); returns the figures.
    ``sheet`` (a list) receives (image, map lanes, predicted lanes) of each scene's first candidate."""
    from .diversity import candidate_index, fully_kept

    if candidates_per_scene < 1:
        raise InputError("surroundings.consistency_candidates", f"must be at least 1, got {candidates_per_scene}")
    val = read_table(val_manifest, {"frame_id": "frame id", "image": "image path", "lanes": "ground-truth lanes",
                                    "gt_width": "canvas width", "gt_height": "canvas height"}).to_pandas()
    if val.empty:
        raise InputError(val_manifest, "validation split is empty: nothing to compare the painted images with")
    sizes = set(zip(val["gt_width"].astype(int), val["gt_height"].astype(int)))
    if len(sizes) != 1:
        raise InputError(val_manifest, f"source frames of one camera expected, found canvases {sorted(sizes)}")
    canvas = sizes.pop()
    frame_table = read_table(frames, {"frame_id": "frame id", "slots": "lane slots", "lines": "lane file"}).to_pandas()
    frame_table = frame_table.set_index("frame_id")

    base = Path(val_manifest).parent
    src_images = [read_image(base / p, cv2.IMREAD_COLOR) for p in val["image"]]
    src_slots = [list(frame_table.loc[f, "slots"]) if f in frame_table.index else None for f in val["frame_id"]]
    source = score_lanes(predictor, src_images, [read_val_lanes(t) for t in val["lanes"]], src_slots, canvas,
                         cut_top, post)

    scene_table = read_table(scenes, {"frame_id": "scene"}).to_pandas()
    # Every scene's candidates, or (keep_candidates: selected) those of the scenes kept whole: the
    # selected images of the others would be a biased sample.
    index = candidate_index(chunk_dirs)
    scene_ids = list(scene_table["frame_id"])
    if not index["kept"].all():
        index = fully_kept(index)
        scene_ids = [f for f in scene_ids if f in set(index["scene_id"])]
        if not scene_ids:
            raise InputError(scenes, "no scene of this table keeps all its candidate images "
                                     "(surroundings.keep_all_scenes is 0?)")
    index = index.sort_values(["scene_id", "candidate"], kind="stable")
    frames_dir = Path(frames).parent
    images, gts, slots, scene_of = [], [], [], []
    for n_scene, fid in enumerate(scene_ids):
        if fid not in frame_table.index:
            raise InputError(frames, f"scene {fid} is not a frame of this table")
        picks = index[index["scene_id"] == fid].head(candidates_per_scene)
        if picks.empty:
            raise InputError(scenes, f"scene {fid} has no candidate images")
        lanes = read_lines_file(frames_dir / frame_table.loc[fid, "lines"])
        for e in picks.itertuples():
            images.append(read_image(Path(e.root) / e.path, cv2.IMREAD_COLOR))
            gts.append(lanes)
            slots.append(list(frame_table.loc[fid, "slots"]))
            scene_of.append(n_scene)
    found: list = []
    painted = score_lanes(predictor, images, gts, slots, canvas, cut_top, post, keep=found)
    if sheet is not None:
        firsts = np.flatnonzero(np.r_[True, np.diff(scene_of) != 0])
        sheet.extend((images[i], gts[i], found[i]) for i in firsts)

    ratio = painted["f1"] / source["f1"] if source["f1"] > 0 else None  # nothing read on real photos
    return {"canvas": list(canvas), "cut_top": cut_top, "first_network_row": crop_rows(canvas[1], cut_top),
            "candidates_per_scene": candidates_per_scene, "painted": painted, "source_photos": source,
            "f1_ratio": ratio,
            "note": "CULane F1 (IoU 0.5) of the source-only detector on painted candidates against the lanes of "
                    "the scene they were painted from, and on the held-out source photos against theirs; "
                    "f1_ratio = painted / source photos."}
