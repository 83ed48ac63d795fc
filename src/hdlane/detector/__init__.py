"""Lane detectors by config name (a small registry, so a second detector can be added by name)."""

from __future__ import annotations

from typing import Any, Callable

from ..errors import InputError

_REGISTRY: dict[str, Callable[..., Any]] = {}


def register(name: str):
    def wrap(builder):
        _REGISTRY[name] = builder
        return builder

    return wrap


def build_detector(name: str, **kwargs: Any):
    from . import erfnet  # noqa: F401  (registers "erfnet")

    if name not in _REGISTRY:
        raise InputError("detector.name", f"unknown detector '{name}' (known: {', '.join(sorted(_REGISTRY))})")
    return _REGISTRY[name](**kwargs)


def known_detectors() -> list[str]:
    from . import erfnet  # noqa: F401

    return sorted(_REGISTRY)
