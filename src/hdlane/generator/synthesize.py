"""Synthesis of candidate images: for each scene, ``n_candidates`` images from the EMA generator,
each with its own seed derived from (global seed, scene id, candidate index), so any one image can
be regenerated alone and the same seed always gives the same image."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from .. import source_hash
from ..core.checks import check_number
from ..core.errors import InputError
from ..core.ids import check_frame_id
from ..core.io import atomic_dir, file_digest, files_digest, read_table, write_png, write_table, write_text
from ..core.preemption import stop_on_sigterm
from ..core.registry import pick_device
from . import load_generator
from .inputs import condition_planes, load_attributes, load_label, noise_for_seed, to_uint8


def candidate_seed(global_seed: int, scene_id: str, index: int) -> int:
    digest = hashlib.sha256(f"{global_seed}/{scene_id}/{index}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1  # 63 bits: a valid torch seed


def synthesize_images(generator, label: np.ndarray, seeds: list[int], device="cpu", batch_size: int = 8) -> np.ndarray:
    """RGB uint8 images, one per seed, painted around one label map (H x W, background and slot
    ids; 2 x H x W with the marking attributes stacked, for an attribute-conditioned generator)."""
    import torch

    onehot = condition_planes(torch.from_numpy(label)[None]).to(device)
    out = []
    with torch.no_grad():
        for start in range(0, len(seeds), batch_size):
            chunk = seeds[start:start + batch_size]
            z = torch.stack([noise_for_seed(s, generator.noise_shape()) for s in chunk]).to(device)
            out.append(to_uint8(generator(onehot.expand(len(chunk), -1, -1, -1), z)))
    return np.concatenate(out)


def synthesize_chunk(model: str | Path, scenes: str | Path, chunk: int, n_candidates: int, global_seed: int,
                     out_dir: str | Path, threads: int = 1, device: str = "cpu") -> int:
    """Paint every scene of ``scenes`` (Parquet: frame_id, mask, chunk) whose chunk is ``chunk``.

    Writes ``out_dir/<scene>/<index>.png`` (at the generator's resolution) and ``out_dir/index.parquet``
    with scene id, candidate index, seed and path."""
    import torch

    check_number("chunk", chunk, 0, integer=True)
    check_number("n_candidates", n_candidates, 1, integer=True)
    check_number("global_seed", global_seed, 0, integer=True)
    check_number("threads", threads, 1, integer=True)
    torch.set_num_threads(max(1, threads))
    device = pick_device(device)
    generator, cfg = load_generator(model, device)
    with_attributes = getattr(generator, "n_attributes", 0) > 0
    columns = {"frame_id": "scene id", "mask": "mask path", "chunk": "chunk"}
    if with_attributes:
        columns["attributes"] = "attribute map path (the generator is conditioned on marking attributes)"
    table = read_table(scenes, columns).to_pandas()
    mine = table[table["chunk"] == chunk]
    base = Path(scenes).parent
    rows = []
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    # Scenes painted before a preemption wait here (keyed by everything that decides their pixels)
    # and are taken up by the rerun instead of painted again.
    partial = out_dir.parent / f".{out_dir.name}.partial"
    label_files = [base / f for c in ("mask", "attributes") if c in columns for f in mine[c]]
    key = {"model": file_digest(model, "generator"), "scenes": file_digest(scenes, "scene table"), "chunk": chunk,
           "labels": files_digest(label_files, "label file"), "code": source_hash("hdlane.generator.synthesize"),
           "n_candidates": n_candidates, "global_seed": global_seed}
    with stop_on_sigterm() as stop, atomic_dir(out_dir) as tmp:
        resumed = _take_partial(partial, key, Path(tmp), n_candidates)
        if resumed:
            print(f"resuming: {len(resumed)} scene(s) painted before the job was stopped", flush=True)
        for n, r in enumerate(mine.itertuples(), 1):
            if stop.requested:
                done = _keep_partial(Path(tmp), partial, key, list(mine["frame_id"].iloc[: n - 1]))
                raise stop.stop(f"{done} painted scene(s) kept in {partial}")
            check_frame_id(r.frame_id, str(scenes))
            seeds = [candidate_seed(global_seed, r.frame_id, i) for i in range(n_candidates)]
            if r.frame_id not in resumed:
                label = load_label(base / r.mask, cfg["width"], cfg["height"])
                if with_attributes:
                    label = np.stack([label, load_attributes(base / r.attributes, cfg["width"], cfg["height"])])
                images = synthesize_images(generator, label, seeds, device)
                (Path(tmp) / r.frame_id).mkdir()
                for i, img in enumerate(images):
                    write_png(Path(tmp) / f"{r.frame_id}/{i:03d}.png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            rows.extend({"scene_id": r.frame_id, "candidate": i, "seed": s, "path": f"{r.frame_id}/{i:03d}.png"}
                        for i, s in enumerate(seeds))
            rate = n * n_candidates / (time.perf_counter() - t0)
            print(f"scene {n}/{len(mine)} {r.frame_id}: {n_candidates} images ({rate:.1f} images/s)", flush=True)
        if not rows:
            raise InputError(scenes, f"chunk {chunk} has no scenes")
        write_table(Path(tmp) / "index.parquet", pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False),
                    metadata={"global_seed": global_seed, "n_candidates": n_candidates})
    shutil.rmtree(partial, ignore_errors=True)
    return len(rows)


def _take_partial(partial: Path, key: dict, work: Path, n_candidates: int) -> set[str]:
    """Move the complete scene folders of a matching ``partial`` into ``work``; a partial made with
    another model, scene table or seed is discarded."""
    if not partial.is_dir():
        return set()
    try:
        saved = json.loads((partial / "key.json").read_text())
    except (OSError, ValueError):
        saved = None
    taken = set()
    if saved == key:
        expected = [f"{i:03d}.png" for i in range(n_candidates)]
        for scene in sorted(p for p in partial.iterdir() if p.is_dir()):
            if sorted(f.name for f in scene.iterdir()) == expected:
                os.replace(scene, work / scene.name)
                taken.add(scene.name)
    shutil.rmtree(partial, ignore_errors=True)
    return taken


def _keep_partial(work: Path, partial: Path, key: dict, scenes: list[str]) -> int:
    """Move the painted scenes out of the job's temporary folder before it is removed."""
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    for scene in scenes:
        if (work / scene).is_dir():
            os.replace(work / scene, partial / scene)
    write_text(partial / "key.json", json.dumps(key, sort_keys=True))
    return len(scenes)
