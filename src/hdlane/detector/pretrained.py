"""ImageNet weights for a detector's backbone from a local file (``detector.pretrained``).

Nothing is downloaded: the user names a file they have.

* **ganet_small**: torchvision's ResNet-18 state dict (``conv1``, ``bn1``, ``layer1``..``layer4``
  with ``downsample.0/1`` on the first block of stages 2-4, ``fc``), mapped onto
  ``backbone.stem`` / ``backbone.stages.<i>.<block>`` (``downsample`` -> ``shortcut``); ``fc`` has
  no counterpart and is reported as unexpected.
* **erfnet**: the ERFNet authors' ImageNet-pretrained encoder (a training checkpoint whose
  ``state_dict`` keys read ``module.features.encoder.initial_block.*`` and
  ``module.features.encoder.layers.<i>.*``; the blocks' ``conv3x1_1`` / ``conv1x3_1`` / ``bn1`` /
  ``conv3x1_2`` / ``conv1x3_2`` / ``bn2``), mapped onto ``encoder.<i>`` (``initial_block`` is 0,
  ``layers.<i>`` is i + 1); the ImageNet classifier and extra layers are reported as unexpected.

A tensor whose shape differs from the network's (a width other than 1.0, another architecture) is
refused naming the key; a file none of whose keys maps is refused as the wrong kind of file.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Callable

from ..core.errors import InputError

ERFNET_BLOCK_NAMES = {"conv3x1_1": "c31a", "conv1x3_1": "c13a", "bn1": "bn1", "conv3x1_2": "c31b",
                      "conv1x3_2": "c13b", "bn2": "bn2", "conv": "conv", "bn": "bn"}


def _resnet18_key(key: str) -> str | None:
    key = key.removeprefix("module.")
    if m := re.fullmatch(r"(conv1|bn1)\.(.+)", key):
        return f"backbone.stem.{0 if m[1] == 'conv1' else 1}.{m[2]}"
    if m := re.fullmatch(r"layer([1-4])\.(\d+)\.downsample\.([01])\.(.+)", key):
        return f"backbone.stages.{int(m[1]) - 1}.{m[2]}.shortcut.{m[3]}.{m[4]}"
    if m := re.fullmatch(r"layer([1-4])\.(\d+)\.((?:conv|bn)[12])\.(.+)", key):
        return f"backbone.stages.{int(m[1]) - 1}.{m[2]}.{m[3]}.{m[4]}"
    return None


def _erfnet_key(key: str) -> str | None:
    key = key.removeprefix("module.").removeprefix("features.").removeprefix("encoder.")
    if m := re.fullmatch(r"initial_block\.(conv|bn)\.(.+)", key):
        return f"encoder.0.{m[1]}.{m[2]}"
    if m := re.fullmatch(r"layers\.(\d+)\.(\w+)\.(.+)", key):
        name = ERFNET_BLOCK_NAMES.get(m[2])
        return None if name is None else f"encoder.{int(m[1]) + 1}.{name}.{m[3]}"
    return None


MAPPINGS: dict[str, tuple[Callable[[str], str | None], str, str]] = {
    "ganet_small": (_resnet18_key, "backbone.", "torchvision's ResNet-18 state dict"),
    "erfnet": (_erfnet_key, "encoder.", "the ERFNet authors' ImageNet-pretrained encoder"),
}


def read_state_dict(path: str | Path) -> dict[str, Any]:
    """The tensors of a weights file: a plain state dict, or a checkpoint holding one under
    ``state_dict`` / ``model``. Loaded with ``weights_only`` (no code runs)."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "pretrained weights file does not exist")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch's own errors for files that are not (safe) checkpoints
        raise InputError(path, f"not a readable PyTorch weights file ({type(exc).__name__})") from None
    for wrapper in ("state_dict", "model"):
        if isinstance(state, dict) and isinstance(state.get(wrapper), dict):
            state = state[wrapper]
    if not isinstance(state, dict) or not all(torch.is_tensor(v) for v in state.values()):
        raise InputError(path, "holds no state dict (a mapping of names to tensors)")
    return state


def load_pretrained(net, name: str, path: str | Path) -> dict[str, Any]:
    """Copy the backbone weights of ``path`` into ``net`` (a ``name`` detector); returns what was
    loaded: the count, the network's backbone keys the file did not set (``missing``) and the
    file's keys with no place in the network (``unexpected``)."""
    if name not in MAPPINGS:
        raise InputError("detector.pretrained", f"no ImageNet backbone mapping for {name!r} "
                                                f"(known: {', '.join(sorted(MAPPINGS))})")
    to_ours, prefix, kind = MAPPINGS[name]
    state = read_state_dict(path)
    target = net.state_dict()
    loaded, unexpected = {}, []
    for key, tensor in state.items():
        ours = to_ours(key)
        if ours is None or ours not in target:
            unexpected.append(key)
            continue
        if tuple(tensor.shape) != tuple(target[ours].shape):
            raise InputError(path, f"weight '{key}' has shape {tuple(tensor.shape)} but the {name} network's "
                                   f"'{ours}' is {tuple(target[ours].shape)} (pretrained weights need width 1.0)")
        loaded[ours] = tensor
    if not loaded:
        raise InputError(path, f"none of its {len(state)} keys maps onto the {name} backbone: {kind} expected "
                               f"(its first keys: {', '.join(list(state)[:3])})")
    net.load_state_dict(loaded, strict=False)
    missing = [k for k in target if k.startswith(prefix) and k not in loaded]
    return {"file": str(path), "kind": kind, "loaded": len(loaded), "missing": missing, "unexpected": unexpected}
