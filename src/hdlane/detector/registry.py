"""The detector registry: models register themselves here by config name (``detector.name``)."""

from __future__ import annotations

from ..core.registry import Registry

DETECTORS = Registry("detector.name")
register = DETECTORS.register
