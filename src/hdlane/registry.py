"""Models by config name: a registry each model family (detectors, generators) keeps, and the
torch device a config names."""

from __future__ import annotations

from typing import Any, Callable

from .errors import InputError


class Registry:
    """Builders by name; ``config_key`` is named in the error for an unknown name."""

    def __init__(self, config_key: str):
        self.config_key = config_key
        self._builders: dict[str, Callable[..., Any]] = {}

    def register(self, name: str):
        def wrap(builder):
            self._builders[name] = builder
            return builder

        return wrap

    def build(self, name: str, **kwargs: Any):
        if name not in self._builders:
            raise InputError(self.config_key, f"unknown model '{name}' (known: {', '.join(self.names())})")
        return self._builders[name](**kwargs)

    def names(self) -> list[str]:
        return sorted(self._builders)


def pick_device(name: str):
    """'auto' = CUDA when available, else CPU; anything else is a torch device string."""
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def resolve_precision(name: str, device) -> str:
    """'auto' = bf16 where the device computes it natively (CUDA with bf16, a CPU with AVX512-BF16 /
    AMX as oneDNN reports it), else fp32; 'bf16' / 'fp32' are taken as given."""
    import torch

    if name != "auto":
        return name
    if device.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    try:
        native = bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # a torch build without oneDNN
        native = False
    return "bf16" if native else "fp32"


def autocast(device, precision: str):
    """The autocast context of a precision: bf16 autocast (weights, losses and batch-norm
    statistics stay fp32) or a no-op for fp32."""
    import torch

    return torch.autocast(device_type=device.type, dtype=torch.bfloat16, enabled=precision == "bf16")
