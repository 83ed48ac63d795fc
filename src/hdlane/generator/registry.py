"""The generator registry: models register themselves here by config name (``generator.name``)."""

from __future__ import annotations

from ..core.registry import Registry

GENERATORS = Registry("generator.name")
register = GENERATORS.register
