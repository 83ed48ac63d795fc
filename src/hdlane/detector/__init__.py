"""Lane detectors by config name (a small registry, so a second detector can be added by name).

The models register in :mod:`.registry`; their loader is :func:`.checkpoint.load_detector`,
training :mod:`.train`, inference :mod:`.infer` (which does not import the trainer).
"""

from __future__ import annotations

from typing import Any

from .registry import DETECTORS


def build_detector(name: str, **kwargs: Any):
    from . import erfnet  # noqa: F401  (registers "erfnet")

    return DETECTORS.build(name, **kwargs)


def known_detectors() -> list[str]:
    from . import erfnet  # noqa: F401

    return DETECTORS.names()
