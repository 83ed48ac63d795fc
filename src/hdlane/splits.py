"""Which source frames are held out: the one definition every stage that learns from the source
reads, so a held-out frame is outside *every* training set — the detectors' (photos or paintings of
its mask), the surroundings generator's, and the scene pools the core sets are drawn from. The
held-out frames validate every source and synthetic run and measure painting → photo transfer.
"""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from .core.errors import InputError


def source_val_frames(frame_ids: Iterable[str], fraction: float, block: int, seed: int) -> set[str]:
    """Held-out source frames: every k-th block of ``block`` consecutive frames (frame-id order =
    drive order), with a seeded offset, so validation frames span the whole drive (every session of
    it) and a validation frame's near-duplicate neighbours are mostly held out with it. The held-out
    share stays near ``fraction`` on short drives too (the block shrinks to fit)."""
    if not 0.0 < fraction < 1.0:
        raise InputError("detector.source_val_fraction", f"must be in (0, 1), got {fraction}")
    ids = sorted(frame_ids)
    # A drive shorter than block / fraction frames holds out blocks of its fraction's size instead:
    # one whole block of 10 would be most of a 12-frame benchmark split, and nothing would be left
    # to select scenes from or train on.
    block = max(1, min(block, int(len(ids) * fraction)))
    n_blocks = int(np.ceil(len(ids) / block))
    every = max(2, int(round(1.0 / fraction)))
    # A small set still holds out one block (the offset wraps to the blocks there are).
    offset = int(np.random.default_rng(seed).integers(every)) % min(every, n_blocks)
    held = [b for b in range(n_blocks) if b % every == offset]
    out = {fid for b in held for fid in ids[b * block:(b + 1) * block]}
    if not out or len(out) == len(ids):
        raise InputError("detector.source_val_fraction", f"leaves no frames to validate or train on ({len(ids)} frames)")
    return out


def held_out(frame_ids: Iterable[str], holdout: dict[str, Any] | None) -> set[str]:
    """:func:`source_val_frames` from a ``holdout`` spec (``fraction``, ``block``, ``seed``: the
    workflow's ``source_holdout()``); None holds nothing out."""
    if holdout is None:
        return set()
    return source_val_frames(frame_ids, holdout["fraction"], holdout["block"], holdout["seed"])
