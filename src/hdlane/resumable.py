"""Resumable training, written once for every trainer (detector, generator).

A run is keyed by its config text: its checkpoint folder is ``checkpoint_dir/<config hash>``, so
a changed config starts afresh and the same config resumes where an interrupted job stopped.
``latest.pt`` there holds whatever the trainer needs to continue (models, optimizers, step,
history) plus the config text, and a ``latest.pt`` whose config differs from the run's is refused
rather than silently mixed in. :meth:`ResumableRun.loop` runs the steps inside
:func:`~hdlane.preemption.stop_on_sigterm`: on SIGTERM (or after ``stop_after`` steps, as a
preempted job would) it saves the state at the step boundary and stops.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any, Callable, Sequence

from .config import config_hash
from .errors import InputError
from .io import atomic_path
from .model_files import load_model_file, save_model_file
from .preemption import stop_on_sigterm


class ResumableRun:
    """The checkpoint of one training run (``what``: "detector", "generator") of ``config_text``."""

    def __init__(self, checkpoint_dir: str | Path, config_text: str, what: str, keys: Sequence[str],
                 unit: str = "step"):
        self.config_text = config_text
        self.what, self.keys, self.unit = what, tuple(keys), unit
        self.dir = Path(checkpoint_dir) / config_hash(config_text)
        self.latest = self.dir / "latest.pt"

    def restore(self, device: Any = "cpu") -> dict[str, Any] | None:
        """The saved state of this run, or None when there is none yet."""
        if not self.latest.is_file():
            return None
        state = load_model_file(self.latest, f"{self.what} training checkpoint", (*self.keys, "config"), device,
                                remedy="delete it to start training over")
        if state["config"] != self.config_text:
            raise InputError(self.latest, f"checkpoint was made with another {self.what} training config; "
                                          "delete it to start over")
        return state

    def save(self, state: dict[str, Any]) -> None:
        """Write ``state`` as ``latest.pt``, atomically. It holds the run's config text under
        ``config``, placed by the trainer (the file's bytes follow the dict's order)."""
        if state.get("config") != self.config_text:
            raise ValueError("a checkpoint of this run must hold this run's config text")
        self.dir.mkdir(parents=True, exist_ok=True)
        save_model_file(self.latest, state)

    def keep(self, name: str) -> Path:
        """A copy of ``latest.pt`` under ``name`` in the run's folder (a kept snapshot)."""
        with atomic_path(self.dir / name) as tmp:
            shutil.copyfile(self.latest, tmp)
        return self.dir / name

    def loop(self, start: int, total: int, step: Callable[[int], None], save: Callable[[int], None],
             stop_after: int | None = None) -> int | None:
        """Run ``step(i)`` for i = start..total-1. Returns None when all ran, or the step at which
        ``stop_after`` steps of this call ended it (``save`` called there). On SIGTERM ``save(i)``
        is called at the next step boundary and :class:`~hdlane.preemption.Preempted` raised."""
        with stop_on_sigterm() as stop:
            for i in range(start, total):
                if stop_after is not None and i - start >= stop_after:
                    save(i)
                    return i
                if stop.requested:  # preempted: the state after `i` steps is saved, the rerun resumes there
                    save(i)
                    raise stop.stop(f"checkpoint {self.latest} holds {self.unit} {i} of {total}")
                step(i)
        return None


def load_states(state: dict[str, Any], modules: dict[str, Any]) -> None:
    """``modules[k].load_state_dict(state[k])`` for every key: models and optimizers alike."""
    for key, module in modules.items():
        module.load_state_dict(state[key])


def history_of(state: dict[str, Any] | None, key: str = "history") -> list:
    return json.loads(state[key]) if state is not None and key in state else []
