"""Synthesis of candidate images: for each scene, ``n_candidates`` images from the EMA generator,
each with its own seed derived from (global seed, scene id, candidate index), so any one image can
be regenerated alone and the same seed always gives the same image."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from ..errors import InputError
from ..ids import check_frame_id
from ..io import atomic_dir, read_table, write_png, write_table
from ..registry import pick_device
from .train import load_generator, load_label, one_hot, to_uint8


def candidate_seed(global_seed: int, scene_id: str, index: int) -> int:
    digest = hashlib.sha256(f"{global_seed}/{scene_id}/{index}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1  # 63 bits: a valid torch seed


def noise_for_seed(seed: int, shape: tuple[int, ...]):
    import torch

    return torch.randn(*shape, generator=torch.Generator().manual_seed(int(seed)))


def synthesize_images(generator, label: np.ndarray, seeds: list[int], device="cpu", batch_size: int = 8) -> np.ndarray:
    """RGB uint8 images, one per seed, painted around one label map (H x W, values 0..4)."""
    import torch

    onehot = one_hot(torch.from_numpy(label)[None]).to(device)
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

    torch.set_num_threads(max(1, threads))
    device = pick_device(device)
    generator, cfg = load_generator(model, device)
    table = read_table(scenes, {"frame_id": "scene id", "mask": "mask path", "chunk": "chunk"}).to_pandas()
    mine = table[table["chunk"] == chunk]
    base = Path(scenes).parent
    rows = []
    t0 = time.perf_counter()
    with atomic_dir(out_dir) as tmp:
        for n, r in enumerate(mine.itertuples(), 1):
            check_frame_id(r.frame_id, str(scenes))
            label = load_label(base / r.mask, cfg["width"], cfg["height"])
            seeds = [candidate_seed(global_seed, r.frame_id, i) for i in range(n_candidates)]
            images = synthesize_images(generator, label, seeds, device)
            (Path(tmp) / r.frame_id).mkdir()
            for i, (s, img) in enumerate(zip(seeds, images)):
                rel = f"{r.frame_id}/{i:03d}.png"
                write_png(Path(tmp) / rel, cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
                rows.append({"scene_id": r.frame_id, "candidate": i, "seed": s, "path": rel})
            rate = n * n_candidates / (time.perf_counter() - t0)
            print(f"scene {n}/{len(mine)} {r.frame_id}: {n_candidates} images ({rate:.1f} images/s)", flush=True)
        if not rows:
            raise InputError(scenes, f"chunk {chunk} has no scenes")
        write_table(Path(tmp) / "index.parquet", pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False),
                    metadata={"global_seed": global_seed, "n_candidates": n_candidates})
    return len(rows)
