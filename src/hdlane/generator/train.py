"""Training the surroundings generator on source photos + their lane masks (the model's own recipe:
OASIS's segmenter losses with LabelMix, or pix2pixHD's LSGAN + feature matching).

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
from ..labels import SLOTS
from ..core.model_files import save_model_file
from ..core.registry import adam
from ..core.resumable import ResumableRun, history_of, load_states, start_training
from ..splits import held_out
from . import build_generator, generator_kwargs
from .detector_features import DetectorFeatureTerm
from .diffaugment import DiffAugment
from .inputs import (condition_planes, label_tile, load_attributes, load_label, noise_for_seed, slot_labels,
                     to_tensor_images, to_uint8)

# What a resumable checkpoint holds (besides its config text).
RESUME_KEYS = ("g", "d", "ema", "opt_g", "opt_d", "iteration", "history")
MIRROR = SLOTS.mirror_lookup()  # label lookup of a horizontally flipped image


def training_rows(photos_index: str | Path, attributes: bool = False, holdout: dict[str, Any] | None = None):
    """The rows of the photo index the generator learns from: every photo + mask (+ attribute map)
    but the held-out source frames (:func:`hdlane.splits.held_out`), which validate the detectors."""
    columns = {"photo": "photo path", "mask": "mask path"}
    if attributes:
        columns["attributes"] = "attribute map path (generator.condition lanes_attributes needs masks.attributes)"
    table = read_table(photos_index, columns).to_pandas()
    held = held_out(table["frame_id"], holdout)
    table = table[~table["frame_id"].isin(held)].reset_index(drop=True)
    if table.empty:
        raise InputError(photos_index, "no source photos to train the generator on")
    return table


def load_training_pairs(photos_index: str | Path, width: int, height: int, attributes: bool = False,
                        holdout: dict[str, Any] | None = None):
    """(images uint8 N x H x W x 3 RGB, labels uint8 N x H x W) of every source photo + mask of
    :func:`training_rows`; with ``attributes`` the labels are N x 2 x H x W, the slots stacked with
    the marking attributes."""
    table = training_rows(photos_index, attributes, holdout)
    base = Path(photos_index).parent
    images, labels = [], []
    for r in table.itertuples():
        bgr = read_image(base / r.photo, cv2.IMREAD_COLOR)
        images.append(cv2.cvtColor(cv2.resize(bgr, (width, height), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB))
        label = load_label(base / r.mask, width, height)
        if attributes:
            label = np.stack([label, load_attributes(base / r.attributes, width, height)])
        labels.append(label)
    return np.stack(images), np.stack(labels), list(table["frame_id"])


def training_pairs_digest(photos_index: str | Path, attributes: bool = False,
                          holdout: dict[str, Any] | None = None) -> str:
    """Digest of what :func:`load_training_pairs` reads: the index's bytes, the frames it keeps and
    the content of every photo and mask (and attribute map) of those."""
    table = training_rows(photos_index, attributes, holdout)
    columns = ["photo", "mask"] + (["attributes"] if attributes else [])
    base = Path(photos_index).parent
    files = [base / p for c in columns for p in table[c]]
    kept = hashlib.sha256(" ".join(table["frame_id"]).encode()).hexdigest()
    return hashlib.sha256(f"{file_digest(photos_index, 'photo index')} {kept} {files_digest(files, 'image file')}"
                          .encode()).hexdigest()


def class_balanced_ce(logits, labels):
    """OASIS's real/generator loss: cross-entropy to class label + 1, each pixel weighted by
    numel / (#present classes x count of its class) over the batch (lanes are ~2 % of pixels)."""
    import torch
    from torch.nn import functional as F

    counts = torch.bincount(labels.flatten(), minlength=SLOTS.n_classes).float()
    present = (counts > 0).sum()
    coeff = torch.where(counts > 0, labels.numel() / (present * counts.clamp(min=1)), torch.zeros_like(counts))
    loss = F.cross_entropy(logits, labels + 1, reduction="none")
    return (loss * coeff[labels]).mean()


def fake_ce(logits):
    import torch
    from torch.nn import functional as F

    target = torch.zeros(logits.shape[0], *logits.shape[2:], dtype=torch.long, device=logits.device)
    return F.cross_entropy(logits, target)


def labelmix_mask(labels, generator):
    """Each present class is real or fake at random: 1 where the mixed image takes the real one."""
    import torch

    mask = torch.zeros_like(labels, dtype=torch.float32)
    for b in range(labels.shape[0]):
        classes = torch.unique(labels[b])
        pick = torch.randint(0, 2, (len(classes),), generator=generator).float()
        for c, p in zip(classes, pick):
            mask[b][labels[b] == c] = p
    return mask[:, None]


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
            onehot = condition_planes(torch.from_numpy(label)[None]).to(device)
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


def gan_step(g, d, ema, opt_g, opt_d, real, labels, z, gen, iteration: int, lambda_labelmix: float,
             ema_decay: float, lambda_feat: float = 10.0, precision: str = "fp32",
             paired: "PairedTerms | None" = None, diffaug: DiffAugment | None = None,
             detector_features: DetectorFeatureTerm | None = None) -> dict[str, float]:
    """One iteration of the model's own recipe (OASIS: a G step, a D step with real pixels -> their
    class, fake -> class 0, plus LabelMix; pix2pixHD: :func:`pix2pixhd_losses`), and the EMA update.
    The one update step the trainer, the benchmark and the tests run. ``precision`` 'bf16' runs the
    networks under bf16 autocast (weights, batch-norm statistics and losses stay fp32). ``paired``
    adds the photo reconstruction and diversity terms of :class:`PairedTerms` to the G step (two
    noise draws per label). ``diffaug`` (pix2pixHD) passes what D sees through DiffAugment.
    ``detector_features`` adds :class:`~hdlane.generator.detector_features.DetectorFeatureTerm` to
    the G step (on every painting of the step). Returns the losses."""
    from ..core.registry import autocast

    cast = autocast(real.device, precision)
    if paired is not None and not paired.active:
        paired = None
    if diffaug is not None and not diffaug.active:
        diffaug = None
    if getattr(g, "family", "oasis") == "pix2pixhd":
        losses = pix2pixhd_update(g, d, opt_g, opt_d, real, condition_planes(labels), z, lambda_feat, cast,
                                  paired, gen, diffaug, detector_features)
    else:
        if diffaug is not None:
            raise InputError("generator.diffaugment", "is implemented for pix2pixhd (OASIS's D labels every pixel, "
                                                      "so a translation would have to move its targets too)")
        losses = oasis_update(g, d, opt_g, opt_d, real, labels, z, gen, lambda_labelmix, cast, paired,
                              detector_features)
    update_ema(ema, g, iteration, ema_decay)
    return losses


class PairedTerms:
    """Two G-step terms for a source whose photos are taken where its labels were drawn (an HD-map
    source renders both from one pose; a benchmark's image and seg label are one frame), beyond both
    reference recipes. Each label is painted with two noise draws z1, z2:

    - ``reconstruction``: L1 between the *mean* of the two paintings and the label's own photo — the
      first-moment matching of Yang et al., "Diversity-sensitive conditional GANs" (ICLR 2019), which
      replaces pix2pix's per-sample L1: the photo fixes where and how bright the markings are and what
      the average surroundings look like, and no single sample is pulled to the conditional mean.
      With ``lane_margin`` it leaves out the label's lane strokes (widened by that many pixels): a
      lanes-only label cannot say where the photo's dashes are, and an L1 to the photo is smallest
      for the per-pixel median, which paints a dashed lane as one stroke (beyond the paper);
    - ``diversity``: their diversity-sensitive term, ``-min(mean|G(z1) - G(z2)| / mean|z1 - z2|, cap)``,
      so the noise cannot be ignored (pix2pixHD's z is otherwise all but dropped: within-scene MS-SSIM
      0.97 on the Table III source). With ``scale`` > 1 the two paintings are compared after a
      ``scale`` x ``scale`` average pool (beyond the paper): a change of texture, streaks included,
      averages out within a cell, so only changes of the look (light, tint, what stands where) are
      rewarded as diversity.
    """

    def __init__(self, reconstruction: float = 0.0, diversity: float = 0.0, cap: float = 1.0, scale: int = 1,
                 lane_margin: int | None = None):
        self.reconstruction, self.diversity, self.cap = float(reconstruction), float(diversity), float(cap)
        self.scale = int(scale)
        self.lane_margin = None if lane_margin is None else int(lane_margin)
        if self.scale < 1:
            raise ValueError("the diversity scale must be at least 1")
        if self.lane_margin is not None and self.lane_margin < 0:
            raise ValueError("the lane margin of the photo term must be at least 0")

    @property
    def active(self) -> bool:
        return self.reconstruction > 0 or self.diversity > 0

    @classmethod
    def from_config(cls, cfg: dict[str, Any]) -> "PairedTerms":
        """The terms of a filled generator config (the schema owns the defaults:
        :func:`hdlane.config.with_section_defaults` for a hand-made one)."""
        return cls(cfg["lambda_reconstruction"], cfg["lambda_diversity"], cfg["diversity_cap"], cfg["diversity_scale"],
                   cfg["reconstruction_lane_margin"])

    @staticmethod
    def second_noise(z, gen):
        import torch

        return torch.randn(z.shape, generator=gen).to(z.device)

    def off_lanes(self, onehot):
        """1 where the photo term applies, 0 on the label's lane strokes widened by ``lane_margin``
        (``onehot``: the condition planes, background first, then the slots)."""
        import torch

        lanes = onehot[:, 1:1 + SLOTS.count].amax(dim=1, keepdim=True)
        m = self.lane_margin
        return 1.0 - (torch.nn.functional.max_pool2d(lanes, 2 * m + 1, stride=1, padding=m) if m else lanes)

    def loss(self, fakes, real, z1, z2, onehot=None) -> tuple[Any, dict[str, float]]:
        """``fakes`` is the 2B batch G painted from (z1; z2); returns the weighted sum and its parts.
        ``onehot`` (the B labels' condition planes) is needed with a ``lane_margin``."""
        import torch

        f1, f2 = fakes.float().chunk(2)
        if self.lane_margin is None:
            rec = torch.nn.functional.l1_loss(0.5 * (f1 + f2), real)
        else:
            keep = self.off_lanes(onehot.float())
            rec = (torch.abs(0.5 * (f1 + f2) - real) * keep).sum() / (keep.sum() * real.shape[1]).clamp_min(1.0)
        if z1.numel() == 0:  # a deterministic generator (pix2pixhd z_dim 0) has no noise to be sensitive to
            spread = torch.zeros((), device=f1.device)
        else:
            a, b = (f1, f2) if self.scale == 1 else (torch.nn.functional.avg_pool2d(f1, self.scale, ceil_mode=True),
                                                     torch.nn.functional.avg_pool2d(f2, self.scale, ceil_mode=True))
            spread = torch.mean(torch.abs(a - b)) / torch.mean(torch.abs(z1 - z2)).clamp_min(1e-8)
        spread = torch.clamp(spread, max=self.cap)
        total = self.reconstruction * rec - self.diversity * spread
        return total, {"loss_g_reconstruction": float(rec.detach()), "noise_sensitivity": float(spread.detach())}


def _with_detector_features(extra, parts: dict[str, float], term: DetectorFeatureTerm | None, fakes, real,
                            copies: int):
    """The G step's extra loss and its parts, plus the detector-feature term's when there is one."""
    if term is None:
        return extra, parts
    loss, more = term.loss(fakes, real, copies)
    return extra + loss, {**parts, **more}


def paint_for_g_step(g, onehot, z, gen, paired: PairedTerms | None):
    """G's paintings for its step: one per label, or with ``paired`` two (z, then a second draw
    from ``gen``), stacked. Returns (paintings, copies per label, the second noise or None)."""
    import torch

    if paired is None:
        return g(onehot, z), 1, None
    z2 = paired.second_noise(z, gen)
    return g(torch.cat([onehot, onehot]), torch.cat([z, z2])), 2, z2


def stack_copies(x, copies: int):
    """``x`` stacked ``copies`` times along the batch, to pair each painting with its label or
    photo (no copy when there is one painting per label)."""
    import torch

    return x if copies == 1 else torch.cat([x] * copies)


def update_ema(ema, g, iteration: int, ema_decay: float) -> None:
    """EMA with a warm-up, so a short CPU run does not sample from near-initial weights."""
    import torch

    decay = min(ema_decay, (1 + iteration) / (10 + iteration))
    with torch.no_grad():
        for pe, p in zip(ema.parameters(), g.parameters()):
            pe.lerp_(p, 1 - decay)
        for be, b in zip(ema.buffers(), g.buffers()):
            be.copy_(b)


def _lsgan(maps, target: float):
    """LSGAN loss of the last (patch) map of every discriminator scale, averaged over scales."""
    import torch

    return sum(torch.mean((feats[-1].float() - target) ** 2) for feats in maps) / len(maps)


def feature_matching(fake_maps, real_maps):
    """pix2pixHD's discriminator feature matching: L1 between the intermediate maps of fake and real
    pairs, weighted 4 / (layers + 1) per layer and 1 / scales per scale."""
    import torch

    total = 0.0
    for fake, real in zip(fake_maps, real_maps):
        for f, r in zip(fake[:-1], real[:-1]):
            total = total + torch.nn.functional.l1_loss(f.float(), r.detach().float()) * 4.0 / len(fake)
    return total / len(fake_maps)


def pix2pixhd_update(g, d, opt_g, opt_d, real, onehot, z, lambda_feat: float, cast,
                     paired: PairedTerms | None = None, gen=None, diffaug: DiffAugment | None = None,
                     detector_features: DetectorFeatureTerm | None = None) -> dict[str, float]:
    """A G step (LSGAN towards "real" + lambda_feat x feature matching; no VGG term; + ``paired``'s
    terms, both paintings scored by D) then a D step (LSGAN: real pairs -> 1, fake pairs -> 0, halved
    as in the reference; on the first painting). The networks run inside ``cast``
    (:func:`hdlane.core.registry.autocast`, a no-op for fp32); the losses are taken in fp32."""
    import torch

    g.train()
    opt_g.zero_grad(set_to_none=True)
    # What D sees: the pairs as they are, or through one DiffAugment draw shared by real and fake.
    seen = (lambda c, x, params: (c, x)) if diffaug is None else diffaug  # noqa: E731
    with cast:
        fakes, copies, z2 = paint_for_g_step(g, onehot, z, gen, paired)
        cond = stack_copies(onehot, copies)
        params = diffaug.draw(fakes, gen) if diffaug is not None else {}
        fake_maps = d(*seen(cond, fakes, params))
        with torch.no_grad():
            real_maps = d(*seen(cond, stack_copies(real, copies), params))
    extra, parts = paired.loss(fakes, real, z, z2, onehot) if paired is not None else (0.0, {})
    extra, parts = _with_detector_features(extra, parts, detector_features, fakes, real, copies)
    fake = fakes.float()[: len(real)]
    loss_gan = _lsgan(fake_maps, 1.0)
    loss_feat = feature_matching(fake_maps, real_maps)
    loss_g = loss_gan + lambda_feat * loss_feat + extra
    loss_g.backward()
    opt_g.step()

    opt_d.zero_grad(set_to_none=True)
    with cast:
        if diffaug is None:
            fake_maps, real_maps = d(onehot, fake.detach()), d(onehot, real)
        else:  # a draw each for the fake and the real pairs
            fake_maps = d(*diffaug(onehot, fake.detach(), diffaug.draw(fake, gen)))
            real_maps = d(*diffaug(onehot, real, diffaug.draw(real, gen)))
    loss_d_fake = _lsgan(fake_maps, 0.0)
    loss_d_real = _lsgan(real_maps, 1.0)
    (0.5 * (loss_d_fake + loss_d_real)).backward()
    opt_d.step()
    return {"loss_g": loss_g.item(), "loss_d_real": loss_d_real.item(), "loss_d_fake": loss_d_fake.item(),
            "loss_g_feat": float(loss_feat.detach()) if torch.is_tensor(loss_feat) else float(loss_feat), **parts}


def oasis_update(g, d, opt_g, opt_d, real, labels, z, gen, lambda_labelmix: float, cast,
                 paired: PairedTerms | None = None, detector_features: DetectorFeatureTerm | None = None
                 ) -> dict[str, float]:
    """OASIS's G step then D step (see :func:`gan_step`), the networks inside ``cast`` as in
    :func:`pix2pixhd_update`; ``paired``'s terms join the G step (both paintings segmented)."""
    import torch

    device = real.device
    onehot = condition_planes(labels)
    labels = slot_labels(labels)  # the segmenter's classes are the lane slots, whatever G is conditioned on

    # Generator step: fool the segmenter into seeing the right lane classes.
    g.train()
    opt_g.zero_grad(set_to_none=True)
    with cast:
        fakes, copies, z2 = paint_for_g_step(g, onehot, z, gen, paired)
        logits = d(fakes)
    extra, parts = paired.loss(fakes, real, z, z2, onehot) if paired is not None else (0.0, {})
    extra, parts = _with_detector_features(extra, parts, detector_features, fakes, real, copies)
    loss_g = class_balanced_ce(logits.float(), stack_copies(labels, copies)) + extra
    loss_g.backward()
    opt_g.step()

    # Discriminator step: real pixels -> their class, fake pixels -> class 0, LabelMix.
    opt_d.zero_grad(set_to_none=True)
    with torch.no_grad(), cast:
        fake = g(onehot, z)
    fake = fake.float()
    with cast:
        out_fake, out_real = d(fake), d(real)
    out_fake, out_real = out_fake.float(), out_real.float()
    loss_d_fake, loss_d_real = fake_ce(out_fake), class_balanced_ce(out_real, labels)
    loss_d = loss_d_fake + loss_d_real
    if lambda_labelmix > 0:
        mask = labelmix_mask(labels.cpu(), gen).to(device)
        mixed = mask * real + (1 - mask) * fake
        target = mask * out_real + (1 - mask) * out_fake
        with cast:
            out_mixed = d(mixed)
        loss_d = loss_d + lambda_labelmix * torch.nn.functional.mse_loss(out_mixed.float(), target)
    loss_d.backward()
    opt_d.step()
    return {"loss_g": loss_g.item(), "loss_d_real": loss_d_real.item(), "loss_d_fake": loss_d_fake.item(), **parts}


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

    from ..config import with_section_defaults

    # The schema's defaults for what a hand-made config leaves out (they pass its range checks).
    cfg = with_section_defaults(cfg, "generator")
    device, precision = start_training(cfg, "generator", seed, threads, stop_after_iterations, "stop_after_iterations")
    width, height = cfg["width"], cfg["height"]
    attributes = cfg["condition"] == "lanes_attributes"
    images, labels, _ = load_training_pairs(photos_index, width, height, attributes=attributes, holdout=holdout)
    g, d = build_generator(cfg["name"], **generator_kwargs(cfg))
    g, d = g.to(device), d.to(device)
    ema = copy.deepcopy(g).eval()
    betas = (float(cfg["adam_beta1"]), 0.999)
    opt_g = adam(g.parameters(), device, lr=cfg["lr_g"], betas=betas)
    opt_d = adam(d.parameters(), device, lr=cfg["lr_d_factor"] * cfg["lr_g"], betas=betas)
    config_text = json.dumps({**cfg, "seed": seed}, sort_keys=True)
    detector_features, data_digest = None, training_pairs_digest(photos_index, attributes, holdout)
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
    start, history = 0, []
    state = run.restore(device)
    if state is not None:
        load_states(state, nets)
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
            yield condition_planes(torch.from_numpy(labels[chunk])).to(device)

    def save_checkpoint(iteration: int):
        # The resumable state holds what decides the result, not how fast this attempt went: a
        # resumed run's checkpoint equals an uninterrupted run's (benchmarks/kill_resume.py).
        without_speed = [{k: v for k, v in h.items() if k != "iterations_per_s"} for h in history]
        run.save({**{k: v.state_dict() for k, v in nets.items()}, "iteration": iteration, "config": config_text,
                  "history": json.dumps(without_speed)})
        if cfg["keep_every"] and iteration % cfg["keep_every"] == 0:
            run.keep(f"iter_{iteration:06d}.pt")

    total = cfg["iterations"]
    paired = PairedTerms.from_config(cfg)
    diffaug = DiffAugment(cfg.get("diffaugment") or ())
    t0 = time.perf_counter()

    def iteration_step(it: int) -> None:
        real, lab_t, z, gen = training_batch(images, labels, it, seed, cfg["batch_size"], g.noise_shape(), device)
        losses = gan_step(g, d, ema, opt_g, opt_d, real, lab_t, z, gen, it, cfg["lambda_labelmix"], cfg["ema_decay"],
                          cfg["lambda_feat"], precision, paired, diffaug, detector_features)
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
             "kwargs": json.dumps(generator_kwargs(cfg)), "iterations": total}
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
