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
    AMX, see :func:`cpu_has_native_bf16`); on a CUDA GPU without bf16 (before Ampere) fp16 with a
    gradient scaler (:func:`grad_scaler`); else fp32. 'bf16' / 'fp16' / 'fp32' are taken as given."""
    import torch

    if name != "auto":
        return name
    if device.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp16"
    return "bf16" if cpu_has_native_bf16() else "fp32"


def cpu_has_native_bf16() -> bool:
    """Whether this CPU computes bf16 in hardware (x86: AVX512-BF16 or AMX).

    oneDNN's own ``_is_mkldnn_bf16_supported`` is true on any AVX512 core and then *emulates*
    bf16: measured on an AVX512 Xeon without AVX512-BF16, bf16 autocast trained ERFNet at 2.3
    images/s against ~17 in fp32. So ask for the instruction set, not for the code path."""
    import torch

    probes = [getattr(torch.cpu, name, None) for name in ("_is_avx512_bf16_supported", "_is_amx_tile_supported")]
    if any(probes):
        return any(bool(probe()) for probe in probes if probe is not None)
    try:  # a torch without the probes (or not x86): fall back to oneDNN's answer
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # a torch build without oneDNN
        return False


def autocast(device, precision: str):
    """The autocast context of a precision: bf16 or fp16 autocast (weights, losses and batch-norm
    statistics stay fp32) or a no-op for fp32."""
    import torch

    return torch.autocast(device_type=device.type, dtype=torch.float16 if precision == "fp16" else torch.bfloat16,
                          enabled=precision in ("bf16", "fp16"))


def grad_scaler(device, precision: str):
    """fp16's dynamic loss scale: fp16 gradients underflow to zero without it (bf16 has fp32's
    range and needs none). The scaler skips a step whose gradients overflowed and lowers the scale;
    disabled (every call a pass-through) for any other precision."""
    import torch

    return torch.amp.GradScaler(device.type, enabled=precision == "fp16")


def scaled_step(loss, optimizer, scaler) -> None:
    """``loss.backward(); optimizer.step()`` through ``scaler`` (a pass-through when disabled);
    the caller updates the scale once per iteration (``scaler.update()``)."""
    scaler.scale(loss).backward()
    scaler.step(optimizer)


# Devices whose fused (single-kernel) Adam torch implements; elsewhere the per-tensor loop.
FUSED_ADAM_DEVICES = ("cpu", "cuda")


def adam(params, device, **options):
    """``torch.optim.Adam`` in its fused form where the device has one: one kernel over all
    tensors instead of a Python loop over ~240 small ones (ERFNet's Adam step took 21 ms of a
    330-ms training step on one CPU core, fused 6 ms). Same update rule; the last bits of the
    weights differ from the looped form, so a change to it retrains on purpose (code digest)."""
    import torch

    return torch.optim.Adam(params, fused=device.type in FUSED_ADAM_DEVICES, **options)
