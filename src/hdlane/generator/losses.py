"""The loss terms of the generator's update steps (:mod:`.steps`): OASIS's class-balanced
segmenter cross-entropy and LabelMix, pix2pixHD's LSGAN and discriminator feature matching, and
the paired terms beyond both recipes (:class:`PairedTerms`: the photo term and the
diversity-sensitive term; the detector-feature term lives in :mod:`.detector_features`)."""

from __future__ import annotations

from typing import Any

from ..labels import SLOTS
from .detector_features import DetectorFeatureTerm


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
        :func:`hdlane.core.schema.with_section_defaults` for a hand-made one)."""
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


def with_detector_features(extra, parts: dict[str, float], term: DetectorFeatureTerm | None, fakes, real,
                            copies: int):
    """The G step's extra loss and its parts, plus the detector-feature term's when there is one."""
    if term is None:
        return extra, parts
    loss, more = term.loss(fakes, real, copies)
    return extra + loss, {**parts, **more}


def lsgan(maps, target: float):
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
