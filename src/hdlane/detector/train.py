"""Training: SGD (or Adam) with a poly schedule on weighted cross-entropy + 0.1 x existence BCE.

Seeded (torch, numpy, order of samples, augmentation); progress is printed; a checkpoint with the
model, optimizer state, epoch and the training config text is written after every epoch to
``checkpoint_dir/<config hash>/latest.pt`` and training with the same config resumes from it. The final weights are written to the
output (state dict + config), loadable with ``weights_only=True``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io import atomic_path, write_json
from ..registry import pick_device
from . import build_detector
from .data import LaneDataset


def train_detector(manifest: str | Path, cfg: dict[str, Any], seed: int, out_model: str | Path,
                   checkpoint_dir: str | Path, out_log: str | Path | None = None, threads: int = 1,
                   stop_after_epochs: int | None = None) -> dict:
    """Train (or resume) a detector. ``stop_after_epochs`` ends this call after that many epochs
    (checkpoint written, no final model), as a preempted job would; the next call resumes."""
    import torch
    from torch.nn import functional as F

    torch.manual_seed(seed)
    torch.set_num_threads(max(1, threads))
    device = pick_device(cfg["device"])
    width, height = cfg["input_width"], cfg["input_height"]
    data = LaneDataset(manifest, width, height, cfg["rotation_deg"])
    model = build_detector(cfg["name"], input_height=height, input_width=width, width=cfg["width"]).to(device)
    if cfg["optimizer"] == "sgd":  # the reference setup (it starts from ImageNet weights)
        optimizer = torch.optim.SGD(model.parameters(), lr=cfg["lr"], momentum=cfg["momentum"],
                                    weight_decay=cfg["weight_decay"])
    else:  # from scratch on a few hundred images, Adam converges within a CPU budget
        optimizer = torch.optim.Adam(model.parameters(), lr=cfg["lr"], weight_decay=cfg["weight_decay"])
    class_weights = torch.tensor([cfg["background_weight"], 1.0, 1.0, 1.0, 1.0], device=device)
    epochs, batch = cfg["epochs"], cfg["batch_size"]
    steps_per_epoch = int(np.ceil(len(data) / batch))
    total_steps = epochs * steps_per_epoch
    config_text = json.dumps({**cfg, "seed": seed}, sort_keys=True)
    # One checkpoint folder per training config: a changed config starts afresh, the same config
    # resumes where an interrupted job stopped.
    from ..config import config_hash

    checkpoint_dir = Path(checkpoint_dir) / config_hash(config_text)
    latest = checkpoint_dir / "latest.pt"
    start_epoch, history = 0, []
    if latest.is_file():
        state = torch.load(latest, map_location=device, weights_only=True)
        if state["config"] != config_text:
            raise InputError(latest, "checkpoint was made with another training config; delete it to start over")
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        start_epoch, history = int(state["epoch"]), json.loads(state["history"])
        print(f"resuming from {latest} after epoch {start_epoch}", flush=True)
    start_time = time.perf_counter()
    images_seen = 0
    for epoch in range(start_epoch, epochs):
        if stop_after_epochs is not None and epoch - start_epoch >= stop_after_epochs:
            return {"interrupted_after_epoch": epoch, "history": history}
        model.train()
        rng = np.random.default_rng([seed, epoch])
        order = rng.permutation(len(data))
        losses = []
        for step in range(steps_per_epoch):
            it = epoch * steps_per_epoch + step
            lr = cfg["lr"] * (1 - it / total_steps) ** cfg["poly_power"]
            for group in optimizer.param_groups:
                group["lr"] = lr
            items = [data.load(int(i), rng) for i in order[step * batch:(step + 1) * batch]]
            x = torch.from_numpy(np.stack([a for a, _, _ in items])).to(device)
            y = torch.from_numpy(np.stack([b for _, b, _ in items])).to(device)
            e = torch.from_numpy(np.stack([c for _, _, c in items])).to(device)
            seg, exist = model(x)
            loss = F.cross_entropy(seg, y, weight=class_weights, ignore_index=255) + \
                cfg["existence_weight"] * F.binary_cross_entropy(exist, e)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
            images_seen += len(items)
        history.append({"epoch": epoch + 1, "loss": float(np.mean(losses)), "lr": lr})
        elapsed = time.perf_counter() - start_time
        print(f"epoch {epoch + 1}/{epochs}: loss {history[-1]['loss']:.4f}, "
              f"{images_seen / max(elapsed, 1e-9):.1f} images/s", flush=True)
        checkpoint_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(latest) as tmp:
            torch.save({"model": model.state_dict(), "optimizer": optimizer.state_dict(), "epoch": epoch + 1,
                        "config": config_text, "history": json.dumps(history)}, tmp)
    with atomic_path(out_model) as tmp:
        torch.save({"model": model.state_dict(), "config": config_text, "epochs": epochs,
                    "history": json.dumps(history)}, tmp)
    summary = {"images": len(data), "epochs": epochs, "history": history, "device": str(device),
               "train_seconds": time.perf_counter() - start_time, "seed": seed}
    if out_log:
        write_json(out_log, summary)
    return summary


def load_detector(path: str | Path, device: str = "cpu"):
    """Load weights saved by :func:`train_detector` (``weights_only=True``) and rebuild the model."""
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "detector checkpoint does not exist")
    try:
        state = torch.load(path, map_location=device, weights_only=True)
        cfg = json.loads(state["config"])
    except Exception as exc:  # corrupt or foreign file
        raise InputError(path, f"not a hdlane detector checkpoint ({exc})") from None
    model = build_detector(cfg["name"], input_height=cfg["input_height"], input_width=cfg["input_width"],
                           width=cfg["width"])
    try:
        model.load_state_dict(state["model"])
    except RuntimeError as exc:
        raise InputError(path, f"weights do not fit the configured detector ({str(exc).splitlines()[0]})") from None
    return model.eval(), cfg
