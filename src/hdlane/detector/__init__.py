"""Lane detectors by config name (a small registry, so a second detector can be added by name).

The models register in :mod:`.registry`; their loader is :func:`.checkpoint.load_detector`,
training :mod:`.train`, inference :mod:`.infer` (which does not import the trainer).
"""

from __future__ import annotations

from typing import Any

from .registry import DETECTORS

# Post-processing options by how a model outputs lanes: per-slot probability maps (erfnet) or
# keypoints with start-point offsets (ganet_small, options under ``detector.ganet``).
SLOT_POSTPROCESS_KEYS = ("existence_threshold", "point_threshold", "blur", "lane_probability", "point_search",
                         "track_window", "reversal_slope")
KEYPOINT_POSTPROCESS_KEYS = ("keypoint_threshold", "start_radius", "assign_radius", "min_points")
KEYPOINT_DETECTORS = ("ganet_small",)
# Options of the run, not of the training itself (they do not enter the checkpoint's config hash).
NOT_TRAINING_KEYS = ("threads", "loader_workers", "image_cache_gb", "horizon_margin", "source_val_fraction", "source_val_block",
                     "painted_augment")  # painted_augment: read per run (hdlane.experiments.run_augment)


def _register_all() -> None:
    from . import erfnet, ganet  # noqa: F401  (they register "erfnet" and "ganet_small")


def build_detector(name: str, **kwargs: Any):
    _register_all()
    return DETECTORS.build(name, **kwargs)


def known_detectors() -> list[str]:
    _register_all()
    return DETECTORS.names()


def detector_kwargs(cfg: dict[str, Any]) -> dict[str, Any]:
    """The builder arguments of a training config (``train.json`` / a checkpoint's config text)."""
    kwargs = {"input_height": cfg["input_height"], "input_width": cfg["input_width"], "width": cfg["width"]}
    if cfg["name"] in KEYPOINT_DETECTORS:
        kwargs.update({k: cfg["ganet"][k] for k in ("neck_channels", "lfa_points")})
    return kwargs


def training_config(detector: dict[str, Any], name: str | None = None) -> dict[str, Any]:
    """The training config of a run of detector ``name`` (default ``detector.name``) from the
    config's ``detector`` section: without post-processing and run options, and with only its own
    model's block (an erfnet run's config — hence its checkpoint hash and its rule's params — does
    not change with ``detector.ganet``). ganet_small takes its own ``width`` / ``lr`` /
    ``input_width`` / ``input_height`` when set (as the paper trains each detector at its own size)."""
    name = name or detector["name"]
    cfg = {k: v for k, v in detector.items()
           if k not in SLOT_POSTPROCESS_KEYS + NOT_TRAINING_KEYS + ("ganet", "pretrained")}
    cfg["name"] = name
    # Only this detector's backbone file, and only when there is one: a run without one keeps the
    # config (and so the checkpoint key) it had before the option existed.
    if (detector.get("pretrained") or {}).get(name):
        cfg["pretrained"] = {name: detector["pretrained"][name]}
    if name in KEYPOINT_DETECTORS:
        own = detector["ganet"]
        cfg["ganet"] = {k: v for k, v in own.items() if k not in KEYPOINT_POSTPROCESS_KEYS + OWN_OVERRIDES}
        cfg.update({k: own[k] for k in OWN_OVERRIDES if own.get(k) is not None})
    return cfg


def pretrained_file(cfg: dict[str, Any]) -> str | None:
    """The ImageNet backbone file a training config starts from (``detector.pretrained``), or None."""
    return (cfg.get("pretrained") or {}).get(cfg["name"])


# detector.ganet keys that replace the detector section's value for ganet_small runs when set.
OWN_OVERRIDES = ("width", "lr", "input_width", "input_height")


def postprocess_config(detector: dict[str, Any], name: str | None = None) -> dict[str, Any]:
    """The post-processing options of detector ``name`` (default ``detector.name``): validation
    during training and ``predict``."""
    if (name or detector["name"]) in KEYPOINT_DETECTORS:
        return {k: detector["ganet"][k] for k in KEYPOINT_POSTPROCESS_KEYS}
    return {k: detector[k] for k in SLOT_POSTPROCESS_KEYS}
