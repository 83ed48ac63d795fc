"""Surroundings generators: semantic image synthesis from lane label maps.

Models are built by config name from a registry (``oasis``, ``pix2pixhd``); every model takes a one-hot label
map (background + lane slots) and a noise tensor, and paints an RGB image in [-1, 1]. The package
is split so each workflow rule hashes only the code it runs: the models and their loader here,
label and noise inputs in :mod:`.inputs`, training in :mod:`.train`, synthesis in
:mod:`.synthesize` (which does not import the trainer).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from ..core.model_files import load_model_file
from ..labels import SLOTS
from .registry import GENERATORS


def build_generator(name: str, **kwargs: Any):
    """(generator, discriminator) pair for the named model."""
    from . import oasis, pix2pixhd  # noqa: F401  (register "oasis", "pix2pixhd")

    return GENERATORS.build(name, **kwargs)


def known_generators() -> list[str]:
    from . import oasis, pix2pixhd  # noqa: F401

    return GENERATORS.names()


def generator_kwargs(cfg: dict[str, Any]) -> dict[str, Any]:
    """The model arguments of a ``generator`` config block (recorded in the model file)."""
    from ..maps.markings import N_ATTRIBUTES

    keys = ("channels", "n_blocks", "z_dim", "spade_hidden", "spatial_noise", "d_channels", "n_downsample",
            "n_discriminators", "spectral_norm", "upsample", "style_dim")
    n_attributes = N_ATTRIBUTES if cfg.get("condition", "lanes") == "lanes_attributes" else 0
    n_classes = SLOTS.n_classes + (1 if cfg.get("occluders", False) else 0)  # + inputs.OCCLUDER
    return {"n_classes": n_classes, "width": cfg["width"], "height": cfg["height"],
            "n_attributes": n_attributes, **{k: cfg[k] for k in keys}}


def load_generator(path: str | Path, device: str = "cpu"):
    """The trained EMA generator of a model file written by ``train_generator``, in eval mode,
    and its training config. An occluder-conditioned generator (``generator.occluders``) carries
    the occluder masks of the photos it learned from, which its paintings borrow: ``occluder_bank``
    (frame ids, N x H x W bool) on the returned generator; ``None`` for any other."""
    state = load_model_file(path, "generator checkpoint", ("ema", "config", "name", "kwargs"), device)
    try:
        g, _ = build_generator(state["name"], **json.loads(state["kwargs"]))
        cfg = json.loads(state["config"])
    except (TypeError, ValueError, KeyError) as exc:
        raise InputError(path, f"not a hdlane generator checkpoint (its config is unreadable: "
                               f"{type(exc).__name__} {exc})") from None
    try:
        g.load_state_dict(state["ema"])
    except RuntimeError as exc:
        raise InputError(path, f"checkpoint does not fit its recorded generator config: "
                               f"{str(exc).splitlines()[0]}") from None
    g.occluder_bank = None
    if g.n_classes > SLOTS.n_classes:
        if "occluder_bank" not in state:
            raise InputError(path, "occluder-conditioned generator checkpoint holds no occluder masks to paint "
                                   "with (train it again)")
        g.occluder_bank = unpack_occluder_bank(state["occluder_bank"], cfg["width"], cfg["height"])
    return g.to(device).eval(), cfg


def pack_occluder_bank(frame_ids: list[str], masks) -> dict[str, Any]:
    """What a model file keeps of its training photos' occluder masks (N x H x W bool): the
    frame ids and the masks' bits, packed (540 masks at 384 x 128 are 3.3 MB)."""
    import numpy as np
    import torch

    return {"frame_ids": json.dumps(list(frame_ids)),
            "bits": torch.from_numpy(np.packbits(np.asarray(masks, bool), axis=-1))}


def unpack_occluder_bank(bank: dict[str, Any], width: int, height: int):
    """(frame ids, N x height x width bool masks) of :func:`pack_occluder_bank`."""
    import numpy as np

    ids = json.loads(bank["frame_ids"])
    masks = np.unpackbits(bank["bits"].cpu().numpy(), axis=-1, count=width).astype(bool)
    return ids, masks.reshape(len(ids), height, width)
