"""Resumable training, written once for every trainer (detector, generator).

A run is keyed by **what decides its result**: its config text, a digest of the data it trains on
(the trainer says what that is: a manifest and every image and label it lists, a photo index and
its photos and masks) and a digest of the library code that trains
(:func:`hdlane.source_hash`). Its checkpoint folder is ``checkpoint_dir/<hash of the three>``, so
only an interrupted run of the same config, on the same data, with the same code resumes; a run
with any of them changed starts at step 0. Keying by the config alone let a rerun after the data
changed "resume" the finished checkpoint of the old data and keep the old model.

``latest.pt`` in the folder holds whatever the trainer needs to continue (models, optimizers,
step, history) plus the three identities, and one whose identities differ from the run's is
refused rather than silently mixed in. ``run.json`` beside it records them in plain text, so a
later run can say why an old folder is not resumed; such folders are removed, not left to grow.
:meth:`ResumableRun.loop` runs the steps inside :func:`~hdlane.core.preemption.stop_on_sigterm`: on
SIGTERM (or after ``stop_after`` steps, as a preempted job would) it saves the state at the step
boundary and stops.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any, Callable, Sequence

from .errors import InputError
from .io import atomic_path, write_json
from .model_files import load_model_file, save_model_file
from .preemption import stop_on_sigterm
from .schema import config_hash

# The identities of a run, in the order a stale folder's differences are told, with what each means.
IDENTITY = {"config": "another {what} training config",
            "data": "other training data (the training set, its images or labels changed)",
            "code": "other {what} training code (the hdlane library changed)"}
RECORD = "run.json"


class ResumableRun:
    """The checkpoint of one training run (``what``: "detector", "generator") of ``config_text`` on
    the data whose digest is ``data_digest``, trained by the code whose digest is ``code_digest``."""

    def __init__(self, checkpoint_dir: str | Path, config_text: str, what: str, keys: Sequence[str],
                 data_digest: str, code_digest: str, unit: str = "step"):
        self.identity = {"config": config_text, "data": data_digest, "code": code_digest}
        self.config_text = config_text
        self.what, self.keys, self.unit = what, tuple(keys), unit
        self.root = Path(checkpoint_dir)
        self.dir = self.root / config_hash(self.identity)
        self.latest = self.dir / "latest.pt"

    def restore(self, device: Any = "cpu") -> dict[str, Any] | None:
        """The saved state of this run, or None when there is none yet. Folders of other runs
        (another config, other data or code) are removed first, each with a line saying why."""
        removed = self.remove_stale()
        self.mark()
        if not self.latest.is_file():
            if removed:
                print(f"training this {self.what} from the start ({self.dir})", flush=True)
            return None
        state = load_model_file(self.latest, f"{self.what} training checkpoint", (*self.keys, *IDENTITY), device,
                                remedy="delete it to start training over")
        for key, meaning in IDENTITY.items():
            if state[key] != self.identity[key]:
                raise InputError(self.latest, f"checkpoint was made with {meaning.format(what=self.what)}; "
                                              "delete it to start over")
        return state

    def remove_stale(self) -> list[Path]:
        """Remove the checkpoint folders under ``checkpoint_dir`` that are not this run's (a folder
        is one when it holds ``latest.pt`` or ``run.json``; anything else is left alone)."""
        if not self.root.is_dir():
            return []
        removed = []
        for folder in sorted(p for p in self.root.iterdir() if p.is_dir() and p != self.dir):
            if not ((folder / "latest.pt").exists() or (folder / RECORD).exists()):
                continue
            print(f"not resuming {folder}: made with {self.why_stale(folder)}; removed it", flush=True)
            shutil.rmtree(folder)
            removed.append(folder)
        return removed

    def why_stale(self, folder: Path) -> str:
        try:
            recorded = json.loads((folder / RECORD).read_text())
        except (OSError, ValueError):
            return "an unrecorded config, data or code (no readable run.json: an older hdlane?)"
        if not isinstance(recorded, dict):
            recorded = {}
        reasons = [meaning.format(what=self.what) for key, meaning in IDENTITY.items()
                   if recorded.get(key) != self.identity[key]]
        return " and ".join(reasons) or "the same identities under another folder name"

    def mark(self) -> None:
        """Create the run's folder with its ``run.json`` (so anything the trainer keeps there, such
        as sample grids, is known to be this run's)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        if not (self.dir / RECORD).is_file():
            write_json(self.dir / RECORD, self.identity)

    def save(self, state: dict[str, Any]) -> None:
        """Write ``state`` plus the run's identities as ``latest.pt``, atomically. ``state`` holds
        the run's config text under ``config``, placed by the trainer (the file's bytes follow the
        dict's order)."""
        if state.get("config") != self.config_text:
            raise ValueError("a checkpoint of this run must hold this run's config text")
        self.mark()
        save_model_file(self.latest, {**state, "data": self.identity["data"], "code": self.identity["code"]})

    def keep(self, name: str) -> Path:
        """A copy of ``latest.pt`` under ``name`` in the run's folder (a kept snapshot)."""
        with atomic_path(self.dir / name) as tmp:
            shutil.copyfile(self.latest, tmp)
        return self.dir / name

    def loop(self, start: int, total: int, step: Callable[[int], None], save: Callable[[int], None],
             stop_after: int | None = None) -> int | None:
        """Run ``step(i)`` for i = start..total-1. Returns None when all ran, or the step at which
        ``stop_after`` steps of this call ended it (``save`` called there). On SIGTERM ``save(i)``
        is called at the next step boundary and :class:`~hdlane.core.preemption.Preempted` raised."""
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


def start_training(cfg: dict[str, Any], section: str, seed: int, threads: int, stop_after: int | None = None,
                   stop_name: str = "stop_after_steps"):
    """The setup every trainer starts with: the config section's ranges checked (a hand-made config
    gets them too), the call's own numbers checked, torch seeded and given its threads, the device
    and precision the config names resolved, and cuDNN's autotuner on for a CUDA device. Returns
    ``(device, precision)``."""
    import torch

    from .checks import check_number
    from .registry import pick_device, resolve_precision
    from .schema import check_section

    check_section(cfg, section)
    check_number("seed", seed, 0, integer=True)
    check_number("threads", threads, 1, integer=True)
    if stop_after is not None:
        check_number(stop_name, stop_after, 0, integer=True)
    torch.manual_seed(seed)
    torch.set_num_threads(max(1, threads))
    device = pick_device(cfg["device"])
    if device.type == "cuda":
        # Fixed input sizes throughout a run: let cuDNN time its convolution algorithms once and keep
        # the fastest (the chosen algorithms may differ between runs in their last bits).
        torch.backends.cudnn.benchmark = True
    return device, resolve_precision(cfg["precision"], device)
