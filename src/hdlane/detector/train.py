"""Training: a fixed number of optimizer steps on the model's own loss — weighted cross-entropy +
existence BCE for slot models (erfnet), heatmap focal loss + offsets + LFA for keypoint models
(ganet_small, :func:`.ganet.ganet_loss`) — with checkpoint selection on the validation split of
the training domain. Both kinds share everything else below.

* **Budget.** Training length is ``steps`` optimizer steps of ``batch_size`` images, whatever the
  size of the training set, so experiments that train on different data get the same budget.
* **Schedule.** Linear warm-up over ``warmup_steps``, then poly decay (``poly_power``) to zero.
* **Speed.** Every image is decoded, cut and resized once (``data.load_cached``; a set larger than
  ``image_cache_gb`` decoded is decoded per batch, in the loader's workers); ``precision``
  ``auto`` trains under bf16 autocast where the CPU / GPU computes bf16 natively (weights, loss and
  batch-norm statistics stay fp32), fp16 with a gradient scaler on a GPU without bf16, and
  ``channels_last`` uses the NHWC layout oneDNN is fastest in. ``loader_workers`` processes build the
  augmented batches ahead of the step (:class:`StepBatches`: a batch is a function of its step, so
  the workers change the speed, never the weights).
* **Selection.** Every ``val_every`` steps (and at the end) the model is scored on the validation
  manifest (CULane F1 with the run's post-processing); ``model.pt`` holds the best-scoring weights,
  ``train.json`` the step chosen and every score. No test split is ever read.
* **Resume.** ``checkpoint_dir/<run hash>/latest.pt`` (model, optimizer, step, best weights,
  history) is written at every validation; a run of the same config on the same data (both
  manifests and every file they list) with the same code resumes from it, any other starts afresh
  (:class:`~hdlane.core.resumable.ResumableRun`, shared with the generator's trainer).
"""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import source_hash
from ..core.checks import check_number
from ..core.errors import InputError
from ..core.io import file_digest, write_json
from ..core.model_files import save_model_file
from ..core.registry import adam, autocast, grad_scaler, scaled_step
from ..core.resumable import ResumableRun, history_of, load_states, start_training
from ..labels import SLOTS
from . import KEYPOINT_DETECTORS, build_detector, detector_kwargs, pretrained_file
from .adapt import LOSSES as ADAPT_LOSSES
from .adapt import adaptation_weight
from .augment import erase_paint, photometric, randconv, stroke_gaps
from .data import PaintMaps, augment, load_cached, training_data_digest, training_set_counts
from .infer import LanePredictor
from .inputs import to_input
from .pretrained import load_pretrained
from .validate import ValidationSet

# What a resumable checkpoint (``latest.pt``) holds besides its config text.
# The target batches of an adaptation run come from their own stream of per-epoch permutations.
ADAPT_STREAM = 7919
RESUME_KEYS = ("model", "optimizer", "step", "history", "losses", "best_step", "best_f1", "best_model", "torch_rng")


class StepBatches:
    """The augmented batch of every training step — network input (float, normalized), slot labels,
    lane existence — computed from the step number alone, so a data-loader worker builds the batch
    the training process would (and a resumed run the batch an uninterrupted one did)."""

    def __init__(self, data: dict[str, Any], batch: int, seed: int, cfg: dict[str, Any], photometric_spec=None,
                 stroke_gaps_spec=None, paint=None):
        self.data, self.batch, self.seed, self.cfg = data, batch, seed, cfg
        self.photometric_spec = photometric_spec  # None = no photometric augmentation
        self.stroke_gaps_spec = stroke_gaps_spec  # None = strokes as painted
        self.paint = paint  # the map's paint per image (PaintMaps: augment map_gaps), None = strokes as painted
        self.n = len(data["exists"])

    def __len__(self) -> int:
        return int(self.cfg["steps"])

    def __getitem__(self, step: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        data, cfg = self.data, self.cfg
        rng = np.random.default_rng([self.seed, 1, step])
        indices = batch_indices(self.n, self.batch, step, self.seed)
        images = [data["images"][i] for i in indices]
        if self.paint is not None:
            images = [erase_paint(image, data["labels"][i], self.paint[i]) for image, i in zip(images, indices)]
        if self.stroke_gaps_spec is not None:  # its own stream: the other draws stay those of a run without it
            gaps_rng = np.random.default_rng([self.seed, 3, step])
            images = [stroke_gaps(image, data["labels"][i], gaps_rng, self.stroke_gaps_spec)
                      for image, i in zip(images, indices)]
        items = [augment(image, data["labels"][i], data["exists"][i], rng, cfg["rotation_deg"],
                         cfg["flip_probability"]) for image, i in zip(images, indices)]
        if self.photometric_spec is not None:
            items = [(photometric(a, rng, self.photometric_spec), b, c) for a, b, c in items]
        return (step, to_input(np.stack([a for a, _, _ in items])),
                np.stack([b for _, b, _ in items]).astype(np.int64), np.stack([c for _, _, c in items]))


def step_batches(source: StepBatches, start: int, stop: int, workers: int, pin_memory: bool):
    """The batches of steps start..stop-1 in order: built here (``workers`` 0) or by a torch
    DataLoader's worker processes, ahead of the step that takes them."""
    import torch

    if workers == 0:
        for step in range(start, stop):
            yield tuple(torch.from_numpy(v) if isinstance(v, np.ndarray) else v for v in source[step])
        return
    # Its own generator: the loader draws its workers' base seed from it, and drawing it from the
    # global RNG would shift every later dropout mask (the batches use no torch RNG).
    loader = torch.utils.data.DataLoader(source, batch_size=None, sampler=range(start, stop), num_workers=workers,
                                         pin_memory=pin_memory, prefetch_factor=2,
                                         generator=torch.Generator().manual_seed(source.seed))
    yield from loader


def learning_rate(step: int, cfg: dict[str, Any]) -> float:
    """Warm-up from lr/warmup to lr, then poly decay over the remaining steps."""
    lr, total, warm = cfg["lr"], cfg["steps"], min(cfg["warmup_steps"], cfg["steps"] - 1)
    if step < warm:
        return lr * (step + 1) / warm
    return lr * (1 - (step - warm) / max(1, total - warm)) ** cfg["poly_power"]


def batch_indices(n: int, batch: int, step: int, seed: int) -> np.ndarray:
    """Images of one step: consecutive slices of seeded per-epoch permutations (an epoch = one
    pass over the set), so any step can be recomputed on resume."""
    start = step * batch
    out = []
    while len(out) < batch:
        epoch, pos = divmod(start + len(out), n)
        order = np.random.default_rng([seed, epoch]).permutation(n)
        out.extend(order[pos:pos + batch - len(out)].tolist())
    return np.asarray(out)


def class_weights(cfg: dict[str, Any]) -> list[float]:
    return [cfg["background_weight"]] + [1.0] * SLOTS.count


def train_detector(manifest: str | Path, cfg: dict[str, Any], seed: int, out_model: str | Path,
                   checkpoint_dir: str | Path, val_manifest: str | Path, post: dict[str, Any], cut_top: float,
                   out_log: str | Path | None = None, threads: int = 1, stop_after_steps: int | None = None,
                   adapt_manifest: str | Path | None = None, adapt_cut_top: float | None = None,
                   loader_workers: int = 0, image_cache_gb: float | None = None) -> dict:
    """Train (or resume) a detector for ``cfg['steps']`` steps; keep the weights that score best
    on ``val_manifest``. Both manifests are of the training domain and cut by its ``cut_top``
    (:mod:`hdlane.world.horizon`). ``stop_after_steps`` ends this call after that many steps of
    this call (checkpoint written, no final model), as a preempted job would; the next call resumes.
    With ``cfg['adapt']`` each step also takes a batch of the unlabelled target images of
    ``adapt_manifest``, cut by the target's ``adapt_cut_top`` (:mod:`.adapt`). A set larger than
    ``image_cache_gb`` decoded is read per batch instead of held in memory (None = no limit); the
    batches, and so the weights, are the same either way."""
    import torch
    from torch.nn import functional as F

    from ..core.schema import block_with_defaults

    device, precision = start_training(cfg, "detector", seed, threads, stop_after_steps, "stop_after_steps")
    check_number("loader_workers", loader_workers, 0, integer=True)
    max_bytes = None
    if image_cache_gb is not None:
        check_number("image_cache_gb", image_cache_gb, 0)
        max_bytes = image_cache_gb * 1e9
    size = (cfg["input_width"], cfg["input_height"])
    adapt = cfg.get("adapt")
    if adapt and adapt_manifest is None:
        raise InputError("detector.adapt", f"'{adapt}' needs the target images to adapt to (adapt_manifest)")
    if adapt and adapt_cut_top is None:
        raise InputError("detector.adapt", f"'{adapt}' needs the target's cut (adapt_cut_top)")
    if adapt and cfg["name"] in KEYPOINT_DETECTORS:
        raise InputError("detector.adapt", f"acts on slot probabilities; {cfg['name']} has none (erfnet only)")
    augment_with = set(cfg.get("augment") or ())
    # The ranges of each augmentation, with the schema's defaults for what a hand-made config leaves out.
    photometric_spec = block_with_defaults(cfg.get("photometric"), "detector", "photometric")
    randconv_spec = block_with_defaults(cfg.get("randconv"), "detector", "randconv")
    stroke_gaps_spec = block_with_defaults(cfg.get("stroke_gaps"), "detector", "stroke_gaps")
    t0 = time.perf_counter()
    data = load_cached(manifest, size, with_labels=True, cut_top=cut_top, max_bytes=max_bytes)
    exists = data["exists"]
    paint = PaintMaps(manifest, size, cut_top) if "map_gaps" in augment_with else None
    step_paint = paint  # erased per batch, in the loader's workers, for a set decoded per batch
    if paint is not None and isinstance(data["images"], np.ndarray):
        # Held in memory: the erasing has no draw, so do it once instead of at every step (the same batches).
        data = {**data, "images": np.stack([erase_paint(data["images"][i], data["labels"][i], paint[i])
                                            for i in range(len(paint))])}
        step_paint = None
    val = ValidationSet(val_manifest, size, cut_top, max_bytes=max_bytes)
    target_images = load_cached(adapt_manifest, size, with_labels=False, cut_top=adapt_cut_top,
                                max_bytes=max_bytes)["images"] \
        if adapt else None
    prep_seconds = time.perf_counter() - t0
    model = build_detector(cfg["name"], num_lanes=SLOTS.count, **detector_kwargs(cfg))
    pretrained, weights_file = None, pretrained_file(cfg)
    if weights_file:  # ImageNet backbone weights (a resumed run then restores its own)
        pretrained = load_pretrained(model, cfg["name"], weights_file)
        print(f"backbone from {pretrained['file']}: {pretrained['loaded']} tensors, {len(pretrained['missing'])} "
              f"missing, {len(pretrained['unexpected'])} unexpected", flush=True)
    model = model.to(device)
    keypoints = cfg["name"] in KEYPOINT_DETECTORS
    if keypoints:
        from .ganet import ganet_loss, keypoint_targets, stack_targets
    if cfg["channels_last"]:
        model = model.to(memory_format=torch.channels_last)
    if cfg["optimizer"] == "sgd":  # the reference setup (it starts from ImageNet weights)
        optimizer = torch.optim.SGD(model.parameters(), lr=cfg["lr"], momentum=cfg["momentum"],
                                    weight_decay=cfg["weight_decay"])
    else:  # from scratch on a few hundred images, Adam converges within a CPU budget
        optimizer = adam(model.parameters(), device, lr=cfg["lr"], weight_decay=cfg["weight_decay"])
    scaler = grad_scaler(device, precision)
    weights = torch.tensor(class_weights(cfg), device=device)
    steps, batch, n = cfg["steps"], cfg["batch_size"], len(exists)
    config_text = json.dumps({**cfg, "seed": seed}, sort_keys=True)
    # Keyed by what decides the weights, so a rerun after the data or the trainer changed trains
    # afresh instead of "resuming" the finished checkpoint of the old data.
    run = ResumableRun(checkpoint_dir, config_text, "detector", RESUME_KEYS,
                       data_digest=training_data_digest(manifest, val_manifest, cut_top,
                                                        (adapt_manifest, adapt_cut_top) if adapt else None,
                                                        paint_maps=paint.paths if paint is not None else None)
                       # the file's bytes, not its path: new weights under the same name start afresh
                       + (f"/pretrained {file_digest(weights_file, 'pretrained weights')}" if weights_file else ""),
                       code_digest=source_hash("hdlane.detector.train"))
    start_step, history, best, losses = 0, [], {"step": -1, "f1": -1.0, "state": None}, []
    state = run.restore(device)
    if state is not None:
        load_states(state, {"model": model, "optimizer": optimizer})
        if scaler.is_enabled() and "scaler" in state:  # fp16: the loss scale the run had reached
            scaler.load_state_dict(state["scaler"])
        start_step, history = int(state["step"]), history_of(state)
        losses[:] = history_of(state, "losses")  # losses since the last validation
        best = {"step": int(state["best_step"]), "f1": float(state["best_f1"]), "state": state["best_model"]}
        torch.set_rng_state(state["torch_rng"])  # dropout continues as in an uninterrupted run
        print(f"resuming from {run.latest} after step {start_step}", flush=True)
    predictor = LanePredictor(model, cfg, device=device, precision=precision, channels_last=cfg["channels_last"])
    start_time, seen = time.perf_counter(), 0

    def save_checkpoint(step: int) -> None:
        run.save({"model": model.state_dict(), "optimizer": optimizer.state_dict(), "step": step,
                  "config": config_text, "history": json.dumps(history), "losses": json.dumps(losses), "best_step": best["step"],
                  "best_f1": best["f1"], "best_model": best["state"], "torch_rng": torch.get_rng_state(),
                  **({"scaler": scaler.state_dict()} if scaler.is_enabled() else {})})

    def validate(step: int) -> None:
        score = val.score(predictor, post)
        model.train()
        history.append({"step": step, "loss": float(np.mean(losses)) if losses else None,
                        "lr": learning_rate(step - 1, cfg), "val": score})
        if score["f1"] > best["f1"]:  # ties keep the earlier step
            best.update(step=step, f1=score["f1"], state=copy.deepcopy(model.state_dict()))
        elapsed = time.perf_counter() - start_time
        print(f"step {step}/{steps}: loss {history[-1]['loss']:.4f}, val F1 {score['f1']:.3f} "
              f"(P {score['precision']:.3f} R {score['recall']:.3f}), {seen / max(elapsed, 1e-9):.1f} images/s",
              flush=True)
        losses.clear()
        save_checkpoint(step)

    def train_step(step: int) -> None:
        nonlocal seen
        lr = learning_rate(step, cfg)
        for group in optimizer.param_groups:
            group["lr"] = lr
        built_for, x, y, e = next(batches)
        if built_for != step:  # the loader runs in step order; anything else is a bug, not bad input
            raise RuntimeError(f"the batch of step {built_for} arrived for step {step}")
        labels = y  # on the host: the keypoint targets are drawn there
        x, y, e = (t.to(device, non_blocking=pin) for t in (x, y, e))
        if "randconv" in augment_with:
            x = randconv(x, torch.Generator().manual_seed(int(seed) * 1_000_003 + step), randconv_spec)
        if cfg["channels_last"]:
            x = x.contiguous(memory_format=torch.channels_last)
        with autocast(device, precision):
            outputs = model(x)
        if keypoints:  # targets from the augmented labels; losses in fp32
            targets = stack_targets([keypoint_targets(b, cfg["ganet"]["lfa_points"], cfg["ganet"]["heatmap_radius"])
                                     for b in labels.numpy()], device)
            loss, _ = ganet_loss(outputs, targets)
        else:
            seg, exist = outputs
            loss = F.cross_entropy(seg.float(), y, weight=weights, ignore_index=255) + \
                cfg["existence_weight"] * F.binary_cross_entropy(exist.float(), e)
        if adapt:  # a batch of unlabelled target images through the same network; no label read
            picks = batch_indices(len(target_images), batch, step, seed + ADAPT_STREAM)
            xt = torch.from_numpy(to_input(target_images[picks])).to(device)
            if cfg["channels_last"]:
                xt = xt.contiguous(memory_format=torch.channels_last)
            with autocast(device, precision):
                seg_t, _ = model(xt)
            loss = loss + adapt_weight * ADAPT_LOSSES[adapt](seg_t)
        if not torch.isfinite(loss):
            raise InputError(manifest, f"training loss became {loss.item()} at step {step + 1}; lower detector.lr "
                                       "or use detector.precision: fp32")
        optimizer.zero_grad(set_to_none=True)
        scaled_step(loss, optimizer, scaler)
        scaler.update()
        losses.append(loss.item())
        seen += len(y)
        if (step + 1) % cfg["val_every"] == 0 or step + 1 == steps:
            validate(step + 1)

    adapt_weight = adaptation_weight(cfg) if adapt else 0.0
    pin = device.type == "cuda"
    source = StepBatches(data, batch, seed, cfg, photometric_spec if "photometric" in augment_with else None,
                         stroke_gaps_spec if "stroke_gaps" in augment_with else None, step_paint)
    last = steps if stop_after_steps is None else min(steps, start_step + stop_after_steps)
    batches = step_batches(source, start_step, last, loader_workers, pin)
    model.train()
    stopped = run.loop(start_step, steps, train_step, save_checkpoint, stop_after_steps)
    if stopped is not None:
        return {"interrupted_after_step": stopped, "history": history}
    train_seconds = time.perf_counter() - start_time
    final = history[-1]
    chosen = best["state"] if best["state"] is not None else model.state_dict()
    # The crop the network was trained with, so running it elsewhere (hdlane detect) can use it.
    save_model_file(out_model, {"model": chosen, "config": config_text, "step": best["step"],
                                "history": json.dumps(history), "cut_top": float(cut_top)})
    summary = {"images": n, "steps": steps, "batch_size": batch, "images_seen": steps * batch,
               "epochs_equivalent": steps * batch / n, "selected_step": best["step"], "selected_val": next(
                   h["val"] for h in history if h["step"] == best["step"]), "final_val": final["val"],
               "selection": "best validation F1 (IoU 0.5) on the training domain's validation split",
               "val_frames": len(val), "history": history, "device": str(device), "precision": precision,
               "channels_last": bool(cfg["channels_last"]), "threads": threads,
               "train_seconds": train_seconds, "prepare_seconds": prep_seconds, "seed": seed, "cut_top": float(cut_top),
               **training_set_counts(manifest), "augment": sorted(augment_with), "pretrained": pretrained,
               "adapt": ({"method": adapt, "weight": adapt_weight, "target_images": len(target_images)}
                         if adapt else None)}
    if out_log:
        write_json(out_log, summary)
    return summary

