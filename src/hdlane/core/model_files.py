"""One rule for every model file hdlane reads or writes (trained detectors and generators, and the
``latest.pt`` checkpoints training resumes from).

Files are read with ``torch.load(weights_only=True)``: tensors and plain containers only, so a
file from elsewhere cannot run code. Whatever is wrong with a file — missing, truncated, not a
PyTorch file, holding other Python objects, or lacking the keys its kind needs — ends in one
InputError naming the file and what to do. The message never suggests ``weights_only=False``:
a file refused for safety must not be loaded another way.
"""

from __future__ import annotations

import pickle
import sys
import zipfile
from pathlib import Path
from typing import Any, Sequence

from .errors import InputError
from .io import atomic_path


def load_model_file(path: str | Path, what: str, required: Sequence[str] = (), device: Any = "cpu",
                    remedy: str = "") -> dict[str, Any]:
    """The state dict stored in ``path`` (a ``what``: "detector checkpoint", ...), checked to be a
    dict with the ``required`` keys. ``remedy`` is appended to every refusal (e.g. how to redo it)."""
    import torch

    path = Path(path)
    tail = f"; {remedy}" if remedy else ""
    if not path.is_file():
        raise InputError(path, f"{what} does not exist{tail}")
    if path.stat().st_size == 0:
        raise InputError(path, f"{what} is empty (a write that did not finish?){tail}")
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except pickle.UnpicklingError as exc:
        if "unsupported global" in str(exc).lower():
            # weights_only refused a global: the file holds Python objects, not only tensors.
            raise InputError(path, f"{what} refused: it holds Python objects other than tensors and plain "
                                   f"containers, which hdlane does not load{tail}") from None
        raise InputError(path, f"{what} is truncated or not a PyTorch file (UnpicklingError){tail}") from None
    except (RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile, KeyError, AttributeError,
            ImportError, IndexError, TypeError) as exc:
        # torch reports truncation and foreign formats with several exception types and messages
        # (zip reader errors, EOFError, OSError EINVAL from seeking past the end, ...).
        raise InputError(path, f"{what} is truncated or not a PyTorch file ({type(exc).__name__}){tail}") from None
    if not isinstance(state, dict):
        raise InputError(path, f"not a hdlane {what} (holds a {type(state).__name__}, not a dict){tail}")
    missing = [k for k in required if k not in state]
    if missing:
        raise InputError(path, f"not a hdlane {what} (no {missing[0]!r}){tail}")
    return state


def canonical_strings(value: Any) -> Any:
    """``value`` with every string in its dicts, lists and tuples replaced by its interned copy.
    Pickle writes a string once and refers back to it wherever the *same object* recurs, so the
    bytes of a state depend on which of its equal strings are one object: a resumed run's
    optimizer state holds the key "step" as read from its checkpoint, the uninterrupted run's the
    code's own "step" — equal states, different files (the random-kill test found it)."""
    if isinstance(value, str):
        return sys.intern(value)
    if isinstance(value, dict):
        out = type(value)((canonical_strings(k), canonical_strings(v)) for k, v in value.items())
        if hasattr(value, "_metadata"):  # a module state dict's per-module versions, read by load_state_dict
            out._metadata = canonical_strings(value._metadata)
        return out
    if isinstance(value, list):
        return [canonical_strings(v) for v in value]
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        return tuple(canonical_strings(v) for v in value)
    return value


def save_model_file(path: str | Path, state: dict[str, Any]) -> None:
    """Write ``state`` atomically: a reader sees the old file or the whole new one. Equal states
    give equal bytes: torch names the zip's inner folder after the file it is given a path to (the
    temporary file's random name here), but "archive" when given a file object, and the strings
    are made canonical first (:func:`canonical_strings`)."""
    import torch

    state = canonical_strings(state)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            torch.save(state, fh)
