"""Surroundings generators: semantic image synthesis from lane label maps.

Models are built by config name from a registry (``oasis`` now); every model takes a one-hot label
map (background + lane slots) and a noise tensor, and paints an RGB image in [-1, 1].
"""

from __future__ import annotations

from typing import Any

from ..registry import Registry

GENERATORS = Registry("generator.name")
register = GENERATORS.register


def build_generator(name: str, **kwargs: Any):
    """(generator, discriminator) pair for the named model."""
    from . import oasis  # noqa: F401  (registers "oasis")

    return GENERATORS.build(name, **kwargs)


def known_generators() -> list[str]:
    from . import oasis  # noqa: F401

    return GENERATORS.names()
