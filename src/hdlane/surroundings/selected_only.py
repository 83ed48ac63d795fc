"""``keep_candidates: selected``: paint, score and select one chunk of scenes in one pass, keeping
on disk only the images something reads.

The three-rule path (``synthesize`` -> ``image_similarity`` -> ``select_images_chunk``) writes every
candidate as a PNG and reads it back to score it: at the paper's 100 candidates per scene, 95 of
every 100 images are written only to be read once and never used. Here each scene's candidates are
painted in memory, scored (all-pairs MS-SSIM, on the GPU when there is one) and selected for every
K the config asks for; what is written is

* the candidates folder, laid out as ``synthesize`` lays it out, holding the images the config's
  synthetic runs train on (each run's diverse selection or random draw, on the scenes of its scene
  set) and every candidate of ``keep_all_scenes`` scenes (spread over the scene table; label consistency and
  the Fig. 5 grid read those), with ``index.parquet`` listing *every* candidate, its seed and
  ``kept`` (so any image not kept can be repainted from its seed alone);
* the similarity table and one selection table per K, identical byte for byte to the three-rule
  path's for the same model, scenes and seeds (the images are the same pixels: PNG is lossless).

A changed K_image or a new random-image run repaints here (the images it needs were not kept); in
the three-rule path only the selection reruns. That is the price of not keeping 20x the images.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from ..core.checks import check_number
from ..core.errors import InputError
from ..core.ids import check_frame_id
from ..core.io import atomic_dir, read_table, write_png, write_table
from ..core.registry import pick_device
from ..generator import load_generator
from ..generator.inputs import load_attributes, load_label
from ..generator.synthesize import borrowed_occluders, candidate_seed, synthesize_images, traffic_of
from .diversity import (analysis_images, fully_kept_scenes, random_images, scene_matrix, scene_similarity, select_scene,
                        write_similarity)


def paint_and_select_chunk(model: str | Path, scenes: str | Path, chunk: int, n_candidates: int, global_seed: int,
                           ks: Sequence[int], method: str, selection_seed: int, runs: Sequence[dict],
                           keep_all_scenes: int, out_dir: str | Path, similarity_out: str | Path,
                           selected_outs: Sequence[str | Path], analysis_height: int | None = None,
                           threads: int = 1, device: str = "cpu", ms_ssim_device: str = "cpu") -> dict[str, int]:
    """Paint the scenes of chunk ``chunk`` of ``scenes``, score and select them, keep what is read.

    ``ks`` and ``selected_outs`` pair each K_image with its selection table (every scene's, as the
    three-rule path writes them). ``runs`` are the synthetic runs that read this painting, each a
    dict ``images`` (diverse / random), ``K``, ``seed`` and ``scenes`` (the scene set, a column of
    ``scenes``): the images each takes are kept. ``device`` paints,
    ``ms_ssim_device`` scores (:func:`hdlane.selection.ms_ssim.ms_ssim_device`). Returns counts:
    scenes, candidates painted, images kept, bytes written.
    """
    import torch

    check_number("chunk", chunk, 0, integer=True)
    check_number("n_candidates", n_candidates, 2, integer=True)
    check_number("global_seed", global_seed, 0, integer=True)
    check_number("keep_all_scenes", keep_all_scenes, 0, integer=True)
    check_number("threads", threads, 1, integer=True)
    if analysis_height is not None:
        check_number("analysis_height", analysis_height, 11, integer=True)
    if len(ks) != len(selected_outs) or not ks:
        raise InputError("selected_outs", f"one selection table per K_image expected: {len(ks)} K, "
                                          f"{len(selected_outs)} tables")
    for i, k in enumerate(ks):
        check_number(f"ks[{i}]", k, 1, integer=True)
        if k > n_candidates:
            raise InputError("surroundings.K_image", f"{k} is larger than n_candidates ({n_candidates})")
    readers = []
    for i, run in enumerate(runs):
        if set(run) != {"images", "K", "seed", "scenes"} or run["images"] not in ("diverse", "random") \
                or run["scenes"] not in ("diverse", "random"):
            raise InputError(f"runs[{i}]", "must be {images: diverse|random, K, seed, scenes: diverse|random}, "
                                           f"got {run!r}")
        check_number(f"runs[{i}].K", run["K"], 1, integer=True)
        check_number(f"runs[{i}].seed", run["seed"], 0, integer=True)
        if run["images"] == "diverse" and run["K"] not in ks:
            raise InputError(f"runs[{i}]", f"reads the diverse selection at K {run['K']}, which ks {list(ks)} lacks")
        readers.append(run)
    torch.set_num_threads(max(1, threads))
    device = pick_device(device)
    generator, cfg = load_generator(model, device)
    with_attributes = getattr(generator, "n_attributes", 0) > 0
    columns = {"frame_id": "scene id", "mask": "mask path", "chunk": "chunk"}
    columns.update({r["scenes"]: "scene set flag" for r in readers})
    if with_attributes:
        columns["attributes"] = "attribute map path (the generator is conditioned on marking attributes)"
    table = read_table(scenes, columns).to_pandas()
    whole = set(fully_kept_scenes(list(table["frame_id"]), keep_all_scenes))
    mine = table[table["chunk"] == chunk].sort_values("frame_id", kind="stable")
    if mine.empty:
        raise InputError(scenes, f"chunk {chunk} has no scenes")
    base = Path(scenes).parent
    candidates = np.arange(n_candidates)

    index_rows, similarity, selections = [], [], {k: [] for k in ks}
    shape = None
    seconds = {"paint": 0.0, "score": 0.0, "select": 0.0, "write": 0.0}
    kept_total = 0
    with atomic_dir(out_dir) as tmp:
        for n, r in enumerate(mine.itertuples(), 1):
            check_frame_id(r.frame_id, str(scenes))
            t0 = time.perf_counter()
            seeds = [candidate_seed(global_seed, r.frame_id, i) for i in candidates]
            label = load_label(base / r.mask, cfg["width"], cfg["height"])
            if with_attributes:
                label = np.stack([label, load_attributes(base / r.attributes, cfg["width"], cfg["height"])])
            images = synthesize_images(generator, label, seeds, device)  # RGB uint8, n x H x W x 3
            picks = borrowed_occluders(generator, seeds)
            t1 = time.perf_counter()
            x = analysis_images(images, analysis_height)
            shape = x.shape[2:]
            pairs = scene_similarity(r.frame_id, candidates, x, ms_ssim_device)
            similarity.append(pairs)
            t2 = time.perf_counter()
            # The matrix the three-rule path rebuilds from the stored table (float32 values, float64 matrix).
            cands, m = scene_matrix(pairs)
            chosen = {k: select_scene(r.frame_id, cands, m, k, method, selection_seed, scenes) for k in ks}
            for k in ks:
                selections[k].extend(chosen[k])
            keep = set(range(n_candidates)) if r.frame_id in whole else set()
            for run in readers:
                if not getattr(r, run["scenes"]):
                    continue
                if run["images"] == "diverse":
                    keep.update(row["candidate"] for row in chosen[run["K"]])
                else:
                    keep.update(int(c) for c in random_images(candidates, r.frame_id, run["K"], run["seed"], scenes))
            t3 = time.perf_counter()
            (Path(tmp) / r.frame_id).mkdir()
            for i, (img, s) in enumerate(zip(images, seeds)):
                path = f"{r.frame_id}/{i:03d}.png"
                if i in keep:
                    write_png(Path(tmp) / path, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
                index_rows.append({"scene_id": r.frame_id, "candidate": i, "seed": s,
                                   "path": path if i in keep else None, "kept": i in keep,
                                   **traffic_of(generator, picks, i)})
            kept_total += len(keep)
            t4 = time.perf_counter()
            for key, dt in zip(seconds, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
                seconds[key] += dt
            print(f"scene {n}/{len(mine)} {r.frame_id}: painted {n_candidates} ({t1 - t0:.2f} s), scored "
                  f"{len(pairs)} pairs ({t2 - t1:.2f} s), kept {len(keep)}", flush=True)
        write_table(Path(tmp) / "index.parquet", pa.Table.from_pandas(pd.DataFrame(index_rows), preserve_index=False),
                    metadata={"global_seed": global_seed, "n_candidates": n_candidates,
                              "keep_candidates": "selected", "seconds": {k: round(v, 3) for k, v in seconds.items()}})
        # Tables before the folder is committed: a failure leaves no candidates folder behind.
        write_similarity(similarity_out, similarity, shape, analysis_height, scenes)
        for k, out in zip(ks, selected_outs):
            write_table(out, pa.Table.from_pandas(pd.DataFrame(selections[k]), preserve_index=False))
        written = sum(p.stat().st_size for p in Path(tmp).rglob("*") if p.is_file())
    written += Path(similarity_out).stat().st_size + sum(Path(o).stat().st_size for o in selected_outs)
    print(f"{len(mine)} scenes, {len(index_rows)} candidates painted, {kept_total} kept; {written} bytes; "
          + ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items()), flush=True)
    return {"scenes": len(mine), "painted": len(index_rows), "kept": kept_total, "bytes": written}
