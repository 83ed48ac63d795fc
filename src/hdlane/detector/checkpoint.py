"""Loading a trained detector (``model.pt``: state dict + the training config text), with
``weights_only=True``; kept apart from training so inference code does not hash the trainer."""

from __future__ import annotations

import json
from pathlib import Path

from ..core.errors import InputError
from ..core.model_files import load_model_file
from ..labels import SLOTS
from . import KEYPOINT_DETECTORS, build_detector, detector_kwargs


def load_detector(path: str | Path, device: str = "cpu"):
    """(model in eval mode, training config) of a file written by ``train_detector``."""
    path = Path(path)
    return detector_from_state(load_model_file(path, "detector checkpoint", ("model", "config"), device), path)


def detector_from_state(state: dict, path: str | Path):
    """(model in eval mode, training config) of a loaded checkpoint ``state`` read from ``path``."""
    try:
        cfg = json.loads(state["config"])
    except (TypeError, ValueError) as exc:
        raise InputError(path, f"not a hdlane detector checkpoint (its config is unreadable: "
                               f"{type(exc).__name__} {exc})") from None
    missing = [k for k in ("name", "input_height", "input_width", "width") if not isinstance(cfg, dict) or k not in cfg]
    if missing:
        raise InputError(path, f"not a hdlane detector checkpoint (its config is unreadable: KeyError {missing[0]!r})")
    if cfg["name"] in KEYPOINT_DETECTORS and not isinstance(cfg.get("ganet"), dict):
        raise InputError(path, "not a hdlane detector checkpoint (a ganet_small config without its 'ganet' block)")
    model = build_detector(cfg["name"], num_lanes=SLOTS.count, **detector_kwargs(cfg))
    try:
        model.load_state_dict(state["model"])
    except RuntimeError as exc:
        raise InputError(path, f"weights do not fit the configured detector ({str(exc).splitlines()[0]})") from None
    return model.eval(), cfg
