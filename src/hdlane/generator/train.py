"""Training the surroundings generator on source photos + their lane masks (the model's own recipe:
OASIS's segmenter losses with LabelMix, or pix2pixHD's LSGAN + feature matching; one iteration is
:func:`.steps.gan_step`, its loss terms :mod:`.losses`).

One G step then one D step per iteration; Adam(``adam_beta1``, 0.999) with lr_D = 4 lr_G (from config); an EMA
copy of G whose batch-norm statistics are recomputed before it samples or is saved. Seeded;
progress printed; ``latest.pt`` (G, D, EMA, both optimizers, iteration, config text) every
``checkpoint_every`` iterations plus a kept ``iter_<n>.pt`` snapshot; a sample grid of fixed
labels and seeds every ``sample_every`` iterations. Training with the same config on the same
photos and masks (:func:`training_pairs_digest`) with the same code resumes from the latest
checkpoint, any other starts afresh (:class:`~hdlane.core.resumable.ResumableRun`); the final EMA
generator is written with its config, loadable with ``weights_only=True``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import shutil
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .. import source_hash
from ..core.errors import InputError
from ..core.io import atomic_dir, file_digest, files_digest, read_image, read_table, write_json, write_png
from ..core.model_files import save_model_file
from ..core.registry import adam, grad_scaler
from ..core.resumable import ResumableRun, history_of, load_states, start_training
from ..labels import SLOTS
from ..splits import held_out
from . import build_generator, generator_kwargs, pack_occluder_bank
from .detector_features import DetectorFeatureTerm
from .diffaugment import DiffAugment
from .inputs import (condition_planes, label_tile, load_attributes, load_label, load_occluders, noise_for_seed,
                     slot_labels, to_tensor_images, to_uint8, with_occluders)
from .losses import PairedTerms
from .steps import gan_step

# What a resumable checkpoint holds (besides its config text).
RESUME_KEYS = ("g", "d", "ema", "opt_g", "opt_d", "iteration", "history")
MIRROR = SLOTS.mirror_lookup()  # label lookup of a horizontally flipped image


def training_rows(photos_index: str | Path, attributes: bool = False, holdout: dict[str, Any] | None = None,
                  occluders: bool = False):
    """The rows of the photo index the generator learns from: every photo + mask (+ attribute map,
    + occluder mask) but the held-out source frames (:func:`hdlane.splits.held_out`), which
    validate the detectors."""
    columns = {"photo": "photo path", "mask": "mask path"}
    if attributes:
        columns["attributes"] = "attribute map path (generator.condition lanes_attributes needs masks.attributes)"
    if occluders:
        columns["occluders"] = ("occluder mask path (generator.occluders needs the source photos' occluder masks, "
                                "which rendered source photos have and a folder or table of photos has not)")
    table = read_table(photos_index, columns).to_pandas()
    held = held_out(table["frame_id"], holdout)
    table = table[~table["frame_id"].isin(held)].reset_index(drop=True)
    if table.empty:
        raise InputError(photos_index, "no source photos to train the generator on")
    return table


def load_training_pairs(photos_index: str | Path, width: int, height: int, attributes: bool = False,
                        holdout: dict[str, Any] | None = None, occluders: bool = False):
    """(images uint8 N x H x W x 3 RGB, labels uint8 N x H x W, frame ids, occluder masks) of every
    source photo + mask of :func:`training_rows`; with ``attributes`` the labels are N x 2 x H x W,
    the slots stacked with the marking attributes; with ``occluders`` each label has its photo's
    vehicles drawn over it (:func:`~.inputs.with_occluders`) and the masks (N x H x W bool) are
    returned, else ``None``."""
    table = training_rows(photos_index, attributes, holdout, occluders)
    base = Path(photos_index).parent
    images, labels, masks = [], [], []
    for r in table.itertuples():
        bgr = read_image(base / r.photo, cv2.IMREAD_COLOR)
        images.append(cv2.cvtColor(cv2.resize(bgr, (width, height), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB))
        label = load_label(base / r.mask, width, height)
        if attributes:
            label = np.stack([label, load_attributes(base / r.attributes, width, height)])
        if occluders:
            masks.append(load_occluders(base / r.occluders, width, height))
            label = with_occluders(label, masks[-1])
        labels.append(label)
    return np.stack(images), np.stack(labels), list(table["frame_id"]), (np.stack(masks) if occluders else None)


def training_pairs_digest(photos_index: str | Path, attributes: bool = False,
                          holdout: dict[str, Any] | None = None, occluders: bool = False) -> str:
    """Digest of what :func:`load_training_pairs` reads: the index's bytes, the frames it keeps and
    the content of every photo and mask (and attribute map, occluder mask) of those."""
    table = training_rows(photos_index, attributes, holdout, occluders)
    columns = ["photo", "mask"] + (["attributes"] if attributes else []) + (["occluders"] if occluders else [])
    base = Path(photos_index).parent
    files = [base / p for c in columns for p in table[c]]
    kept = hashlib.sha256(" ".join(table["frame_id"]).encode()).hexdigest()
    return hashlib.sha256(f"{file_digest(photos_index, 'photo index')} {kept} {files_digest(files, 'image file')}"
                          .encode()).hexdigest()


def refresh_batch_norm(ema, labels_onehot_batches) -> None:
    """Recompute the EMA generator's BN statistics as plain averages over a few forwards (the EMA
    of running statistics lags the EMA weights)."""
    import torch

    norms = [m for m in ema.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    saved = [m.momentum for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average
    ema.train()
    noise = torch.Generator().manual_seed(0)  # fixed, so the statistics do not depend on the global RNG
    with torch.no_grad():
        for batch in labels_onehot_batches:
            z = torch.randn(batch.shape[0], *ema.noise_shape(), generator=noise).to(batch.device)
            ema(batch, z)
    for m, momentum in zip(norms, saved):
        m.momentum = momentum
    ema.eval()


def sample_grid(ema, labels: np.ndarray, seeds: list[int], device) -> np.ndarray:
    """Rows = labels, columns = seeds; the label itself drawn as the first column (RGB)."""
    import torch

    rows = []
    with torch.no_grad():
        for label in labels:
            onehot = condition_planes(torch.from_numpy(label)[None], ema.n_classes).to(device)
            tiles = [label_tile(slot_labels(label[None])[0])[..., ::-1]]
            for s in seeds:
                z = noise_for_seed(s, ema.noise_shape())[None].to(device)
                tiles.append(to_uint8(ema(onehot, z))[0])
            rows.append(np.concatenate(tiles, axis=1))
    return np.concatenate(rows, axis=0)


def training_batch(images: np.ndarray, labels: np.ndarray, iteration: int, seed: int, batch_size: int,
                   noise_shape: tuple[int, ...], device):
    """The batch of one iteration, a function of (seed, iteration) alone so a resumed run draws
    the same: ``batch_size`` random pairs, each flipped with probability 1/2 (slots mirrored;
    stacked attributes, which have no side, flipped as they are),
    their noise, and the torch generator LabelMix draws from. Returns (real images in [-1, 1],
    labels as long, noise, generator)."""
    import torch

    rng = np.random.default_rng([seed, iteration])
    idx = rng.choice(len(images), size=min(batch_size, len(images)), replace=False)
    img, lab = images[idx], labels[idx]
    flip = rng.random(len(idx)) < 0.5
    img = np.where(flip[:, None, None, None], img[:, :, ::-1], img)
    if lab.ndim == 4:
        flipped = lab[..., ::-1].copy()
        flipped[:, 0] = MIRROR[flipped[:, 0]]
        lab = np.where(flip[:, None, None, None], flipped, lab)
    else:
        lab = np.where(flip[:, None, None], MIRROR[lab[:, :, ::-1]], lab)
    real = to_tensor_images(np.ascontiguousarray(img)).to(device)
    lab_t = torch.from_numpy(np.ascontiguousarray(lab)).long().to(device)
    gen = torch.Generator().manual_seed(int(rng.integers(2**62)))
    z = torch.randn(len(idx), *noise_shape, generator=gen).to(device)
    return real, lab_t, z, gen


def train_generator(photos_index: str | Path, cfg: dict[str, Any], seed: int, out_model: str | Path,
                    checkpoint_dir: str | Path, out_log: str | Path | None = None,
                    out_samples: str | Path | None = None, threads: int = 1,
                    stop_after_iterations: int | None = None, holdout: dict[str, Any] | None = None,
                    feature_detector: str | Path | None = None) -> dict:
    """Train (or resume) the generator on the source photos but the ``holdout`` frames (see
    :func:`training_rows`). ``stop_after_iterations`` ends this call after that many iterations with
    a checkpoint and no final model, as a preempted job would. ``feature_detector`` is the detector
    checkpoint whose encoder judges the paintings (needed when ``lambda_detector_features`` > 0)."""
    import torch

    from ..core.schema import with_section_defaults

    # The schema's defaults for what a hand-made config leaves out (they pass its range checks).
    cfg = with_section_defaults(cfg, "generator")
    device, precision = start_training(cfg, "generator", seed, threads, stop_after_iterations, "stop_after_iterations")
    width, height = cfg["width"], cfg["height"]
    attributes, occluders = cfg["condition"] == "lanes_attributes", bool(cfg["occluders"])
    images, labels, frame_ids, occluder_masks = load_training_pairs(photos_index, width, height, attributes, holdout,
                                                                    occluders)
    g, d = build_generator(cfg["name"], **generator_kwargs(cfg))
    g, d = g.to(device), d.to(device)
    ema = copy.deepcopy(g).eval()
    betas = (float(cfg["adam_beta1"]), 0.999)
    opt_g = adam(g.parameters(), device, lr=cfg["lr_g"], betas=betas)
    opt_d = adam(d.parameters(), device, lr=cfg["lr_d_factor"] * cfg["lr_g"], betas=betas)
    config_text = json.dumps({**cfg, "seed": seed}, sort_keys=True)
    detector_features, data_digest = None, training_pairs_digest(photos_index, attributes, holdout, occluders)
    if cfg["lambda_detector_features"] > 0:
        if feature_detector is None:
            raise InputError("generator.lambda_detector_features", "is > 0 but no detector checkpoint was given "
                                                                   "to judge the paintings")
        detector_features = DetectorFeatureTerm.from_file(feature_detector, cfg["lambda_detector_features"], device)
        # A retrained judge is new data: the run restarts instead of resuming on the old one's terms.
        data_digest = hashlib.sha256(f"{data_digest} {file_digest(feature_detector, 'detector checkpoint')}"
                                     .encode()).hexdigest()
    run = ResumableRun(checkpoint_dir, config_text, "generator", RESUME_KEYS, unit="iteration",
                       data_digest=data_digest,
                       code_digest=source_hash("hdlane.generator.train"))
    nets = {"g": g, "d": d, "ema": ema, "opt_g": opt_g, "opt_d": opt_d}
    scaler = grad_scaler(device, precision)  # fp16 only; a pass-through otherwise
    start, history = 0, []
    state = run.restore(device)
    if state is not None:
        load_states(state, nets)
        if scaler.is_enabled() and "scaler" in state:
            scaler.load_state_dict(state["scaler"])
        start, history = int(state["iteration"]), history_of(state)
        print(f"resuming from {run.latest} after iteration {start}", flush=True)
    samples_dir = run.dir / "samples"
    samples_dir.mkdir(parents=True, exist_ok=True)
    # Fixed labels (spread over the training set) and seeds for the progress grids.
    grid_labels = labels[np.linspace(0, len(labels) - 1, min(4, len(labels))).astype(int)]
    grid_seeds = [1000 + i for i in range(4)]

    def bn_batches():
        picks = np.random.default_rng(seed).choice(len(labels), size=min(len(labels), cfg["bn_refresh_batches"]
                                                                         * cfg["batch_size"]), replace=False)
        for chunk in np.array_split(picks, max(1, len(picks) // cfg["batch_size"])):
            yield condition_planes(torch.from_numpy(labels[chunk]), g.n_classes).to(device)

    def save_checkpoint(iteration: int):
        # The resumable state holds what decides the result, not how fast this attempt went: a
        # resumed run's checkpoint equals an uninterrupted run's (benchmarks/kill_resume.py).
        without_speed = [{k: v for k, v in h.items() if k != "iterations_per_s"} for h in history]
        run.save({**{k: v.state_dict() for k, v in nets.items()}, "iteration": iteration, "config": config_text,
                  "history": json.dumps(without_speed),
                  **({"scaler": scaler.state_dict()} if scaler.is_enabled() else {})})
        if cfg["keep_every"] and iteration % cfg["keep_every"] == 0:
            run.keep(f"iter_{iteration:06d}.pt")

    total = cfg["iterations"]
    paired = PairedTerms.from_config(cfg)
    diffaug = DiffAugment(cfg.get("diffaugment") or ())
    t0 = time.perf_counter()

    def iteration_step(it: int) -> None:
        real, lab_t, z, gen = training_batch(images, labels, it, seed, cfg["batch_size"], g.noise_shape(), device)
        losses = gan_step(g, d, ema, opt_g, opt_d, real, lab_t, z, gen, it, cfg["lambda_labelmix"], cfg["ema_decay"],
                          cfg["lambda_feat"], precision, paired, diffaug, detector_features, scaler)
        done = it + 1
        if done % cfg["log_every"] == 0 or done == total:
            rate = (done - start) / (time.perf_counter() - t0)
            history.append({"iteration": done, **losses, "iterations_per_s": rate})
            print(f"iteration {done}/{total}  G {losses['loss_g']:.3f}  D real {losses['loss_d_real']:.3f} "
                  f"fake {losses['loss_d_fake']:.3f}  {rate:.2f} it/s", flush=True)
        if cfg["sample_every"] and (done % cfg["sample_every"] == 0 or done == total):
            # Sample from a refreshed copy: the training EMA keeps its own statistics.
            sampler = copy.deepcopy(ema)
            refresh_batch_norm(sampler, bn_batches())
            write_png(samples_dir / f"iter_{done:06d}.png",
                      cv2.cvtColor(sample_grid(sampler, grid_labels, grid_seeds, device), cv2.COLOR_RGB2BGR))
        if done % cfg["checkpoint_every"] == 0 or done == total:
            save_checkpoint(done)

    stopped = run.loop(start, total, iteration_step, save_checkpoint, stop_after_iterations)
    if stopped is not None:
        return {"interrupted_after_iteration": stopped, "history": history}

    sampler = copy.deepcopy(ema)
    refresh_batch_norm(sampler, bn_batches())
    final = {"ema": sampler.state_dict(), "config": config_text, "name": cfg["name"],
             "kwargs": json.dumps(generator_kwargs(cfg)), "iterations": total,
             # What an occluder-conditioned painter's paintings borrow their traffic from (synthesis).
             **({"occluder_bank": pack_occluder_bank(frame_ids, occluder_masks)} if occluders else {})}
    save_model_file(out_model, final)
    summary = {"iterations": total, "seed": seed, "config": json.loads(config_text), "history": history,
               "n_training_pairs": int(len(images)), "holdout": holdout, "device": str(device), "precision": precision}
    if out_samples is not None:
        with atomic_dir(out_samples) as tmp:
            for p in sorted(samples_dir.glob("iter_*.png")):
                shutil.copyfile(p, Path(tmp) / p.name)
    if out_log is not None:
        write_json(out_log, summary)
    return summary
