"""One training iteration of the surroundings generator: a G step then a D step of the model's own
recipe (OASIS or pix2pixHD), with the optional paired, DiffAugment and detector-feature terms, and
the EMA update (:func:`gan_step`, the one update step the trainer, the speed benchmark and the
tests run). The loss terms are :mod:`.losses`'."""

from __future__ import annotations

from ..core.errors import InputError
from ..core.registry import grad_scaler, scaled_step
from .detector_features import DetectorFeatureTerm
from .diffaugment import DiffAugment
from .inputs import condition_planes, slot_labels
from .losses import (PairedTerms, class_balanced_ce, fake_ce, feature_matching, labelmix_mask, lsgan,
                     with_detector_features)


def gan_step(g, d, ema, opt_g, opt_d, real, labels, z, gen, iteration: int, lambda_labelmix: float,
             ema_decay: float, lambda_feat: float = 10.0, precision: str = "fp32",
             paired: "PairedTerms | None" = None, diffaug: DiffAugment | None = None,
             detector_features: DetectorFeatureTerm | None = None, scaler=None) -> dict[str, float]:
    """One iteration of the model's own recipe (OASIS: a G step, a D step with real pixels -> their
    class, fake -> class 0, plus LabelMix; pix2pixHD: :func:`pix2pixhd_losses`), and the EMA update.
    The one update step the trainer, the benchmark and the tests run. ``precision`` 'bf16' runs the
    networks under bf16 autocast (weights, batch-norm statistics and losses stay fp32). ``paired``
    adds the photo reconstruction and diversity terms of :class:`PairedTerms` to the G step (two
    noise draws per label). ``diffaug`` (pix2pixHD) passes what D sees through DiffAugment.
    ``detector_features`` adds :class:`~hdlane.generator.detector_features.DetectorFeatureTerm` to
    the G step (on every painting of the step). With 'fp16' both networks' steps go through one
    gradient ``scaler`` (:func:`hdlane.core.registry.grad_scaler`; the trainer's, so its scale is
    resumed with the run), updated once per iteration. Returns the losses."""
    from ..core.registry import autocast

    cast = autocast(real.device, precision)
    scaler = scaler if scaler is not None else grad_scaler(real.device, precision)
    if paired is not None and not paired.active:
        paired = None
    if diffaug is not None and not diffaug.active:
        diffaug = None
    if getattr(g, "family", "oasis") == "pix2pixhd":
        losses = pix2pixhd_update(g, d, opt_g, opt_d, real, condition_planes(labels, g.n_classes), z, lambda_feat, cast,
                                  paired, gen, diffaug, detector_features, scaler)
    else:
        if diffaug is not None:
            raise InputError("generator.diffaugment", "is implemented for pix2pixhd (OASIS's D labels every pixel, "
                                                      "so a translation would have to move its targets too)")
        losses = oasis_update(g, d, opt_g, opt_d, real, labels, z, gen, lambda_labelmix, cast, paired,
                              detector_features, scaler)
    scaler.update()
    update_ema(ema, g, iteration, ema_decay)
    return losses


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


def pix2pixhd_update(g, d, opt_g, opt_d, real, onehot, z, lambda_feat: float, cast,
                     paired: PairedTerms | None = None, gen=None, diffaug: DiffAugment | None = None,
                     detector_features: DetectorFeatureTerm | None = None, scaler=None) -> dict[str, float]:
    """A G step (LSGAN towards "real" + lambda_feat x feature matching; no VGG term; + ``paired``'s
    terms, both paintings scored by D) then a D step (LSGAN: real pairs -> 1, fake pairs -> 0, halved
    as in the reference; on the first painting). The networks run inside ``cast``
    (:func:`hdlane.core.registry.autocast`, a no-op for fp32); the losses are taken in fp32."""
    if scaler is None:  # a caller of this step alone: no scaling (fp16 needs gan_step's scaler)
        scaler = grad_scaler(real.device, "fp32")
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
    extra, parts = with_detector_features(extra, parts, detector_features, fakes, real, copies)
    fake = fakes.float()[: len(real)]
    loss_gan = lsgan(fake_maps, 1.0)
    loss_feat = feature_matching(fake_maps, real_maps)
    loss_g = loss_gan + lambda_feat * loss_feat + extra
    scaled_step(loss_g, opt_g, scaler)

    opt_d.zero_grad(set_to_none=True)
    with cast:
        if diffaug is None:
            fake_maps, real_maps = d(onehot, fake.detach()), d(onehot, real)
        else:  # a draw each for the fake and the real pairs
            fake_maps = d(*diffaug(onehot, fake.detach(), diffaug.draw(fake, gen)))
            real_maps = d(*diffaug(onehot, real, diffaug.draw(real, gen)))
    loss_d_fake = lsgan(fake_maps, 0.0)
    loss_d_real = lsgan(real_maps, 1.0)
    scaled_step(0.5 * (loss_d_fake + loss_d_real), opt_d, scaler)
    return {"loss_g": loss_g.item(), "loss_d_real": loss_d_real.item(), "loss_d_fake": loss_d_fake.item(),
            "loss_g_feat": float(loss_feat.detach()) if torch.is_tensor(loss_feat) else float(loss_feat), **parts}


def oasis_update(g, d, opt_g, opt_d, real, labels, z, gen, lambda_labelmix: float, cast,
                 paired: PairedTerms | None = None, detector_features: DetectorFeatureTerm | None = None,
                 scaler=None) -> dict[str, float]:
    """OASIS's G step then D step (see :func:`gan_step`), the networks inside ``cast`` as in
    :func:`pix2pixhd_update`; ``paired``'s terms join the G step (both paintings segmented)."""
    if scaler is None:  # a caller of this step alone: no scaling (fp16 needs gan_step's scaler)
        scaler = grad_scaler(real.device, "fp32")
    import torch

    device = real.device
    onehot = condition_planes(labels, g.n_classes)
    labels = slot_labels(labels)  # the segmenter's classes are the lane slots, whatever G is conditioned on

    # Generator step: fool the segmenter into seeing the right lane classes.
    g.train()
    opt_g.zero_grad(set_to_none=True)
    with cast:
        fakes, copies, z2 = paint_for_g_step(g, onehot, z, gen, paired)
        logits = d(fakes)
    extra, parts = paired.loss(fakes, real, z, z2, onehot) if paired is not None else (0.0, {})
    extra, parts = with_detector_features(extra, parts, detector_features, fakes, real, copies)
    loss_g = class_balanced_ce(logits.float(), stack_copies(labels, copies)) + extra
    scaled_step(loss_g, opt_g, scaler)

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
    scaled_step(loss_d, opt_d, scaler)
    return {"loss_g": loss_g.item(), "loss_d_real": loss_d_real.item(), "loss_d_fake": loss_d_fake.item(), **parts}
