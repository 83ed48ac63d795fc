"""A lane-aware perceptual term for the painter (beyond the paper): the two paintings of a label,
seen through the encoder of a detector trained on the source photos, must on average give the
features that detector sees in the label's own photo.

Why a detector and not VGG: nothing may be downloaded, and a source-trained lane detector is the
network whose features say what a lane looks like to a detector — where the paint of a marking
breaks, how wide and bright it is — which is what paintings lose against photos
(docs/experiments.md, "What do the paintings lack?"). As with the photo term of
:class:`~hdlane.generator.losses.PairedTerms` the *mean* of the two paintings' features is matched
(first-moment matching, Yang et al. ICLR 2019), so the noise keeps its freedom; each layer's L1 is
divided by the photo features' mean magnitude so layers weigh alike.

The detector is frozen and in eval mode (its batch-norm statistics are the source photos'); the
paintings are turned into its input exactly as a photo is at inference: the rows above its
horizon cut dropped, resized to its input size, BGR less the Caffe means.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch.nn import functional as F

from ..core.errors import InputError
from ..core.model_files import load_model_file
# The ERFNet module and the input rules alone, not hdlane.detector.checkpoint's loader (it builds
# any detector through the package's registry): the painter's code hash (hdlane.source_hash)
# follows these imports, and an edit of another detector must not retrain the painter.
from ..detector.erfnet import ERFNet
from ..detector.inputs import BGR_MEAN, crop_rows
from ..labels import SLOTS

# Encoder stages whose outputs are matched: ERFNet's 1/4-resolution features (after its five
# 64-channel blocks, where markings are a few cells wide) and its last 1/8 features (what the
# segmentation decoder and the existence head read).
ERFNET_TAPS = (6, 15)


class DetectorFeatureTerm:
    """``weight`` x the layer-normalized L1 of :func:`loss`, on a frozen slot detector's encoder."""

    def __init__(self, encoder: torch.nn.Sequential, cut_top: float, input_size: tuple[int, int], weight: float,
                 taps: tuple[int, ...] = ERFNET_TAPS):
        if not 0.0 <= cut_top < 1.0:
            raise ValueError(f"the detector's horizon cut must be in [0, 1), got {cut_top}")
        if max(taps) >= len(encoder):
            raise ValueError(f"the encoder has {len(encoder)} stages, a tap asks for stage {max(taps)}")
        encoder.eval()
        for p in encoder.parameters():
            p.requires_grad_(False)
        self.encoder = encoder[: max(taps) + 1]  # the stages after the last tap need not run
        self.cut_top, self.input_size, self.weight, self.taps = float(cut_top), tuple(input_size), float(weight), taps
        device = next(self.encoder.parameters()).device
        self.mean = torch.tensor(BGR_MEAN / 255.0, dtype=torch.float32, device=device).view(1, 3, 1, 1)

    @classmethod
    def from_file(cls, path: str | Path, weight: float, device) -> "DetectorFeatureTerm":
        """The term on the encoder of the detector checkpoint ``path`` (``results/detector/<run>/model.pt``)."""
        state = load_model_file(path, "detector checkpoint", ("model", "config", "cut_top"), "cpu")
        try:
            cfg = json.loads(state["config"])
            name, size, width = cfg["name"], (int(cfg["input_height"]), int(cfg["input_width"])), float(cfg["width"])
        except (TypeError, ValueError, KeyError) as exc:
            raise InputError(path, f"not a hdlane detector checkpoint (its config is unreadable: "
                                   f"{type(exc).__name__} {exc})") from None
        if name != "erfnet":
            raise InputError(path, f"generator.lambda_detector_features needs an ERFNet checkpoint (its encoder's "
                                   f"stages are the matched features), this one is {name!r}")
        model = ERFNet(*size, num_lanes=SLOTS.count, width=width)
        try:
            model.load_state_dict(state["model"])
        except RuntimeError as exc:
            raise InputError(path, f"weights do not fit its configured ERFNet ({str(exc).splitlines()[0]})") from None
        return cls(model.encoder.to(device), float(state["cut_top"]), size, weight)

    def inputs(self, images: torch.Tensor) -> torch.Tensor:
        """Painter images (N x 3 x H x W RGB in [-1, 1]) -> the detector's input, differentiably."""
        x = images[:, :, crop_rows(images.shape[2], self.cut_top):, :]
        if tuple(x.shape[2:]) != self.input_size:
            # Inference shrinks with an area filter (cv2.INTER_AREA), which "area" is for a shrink.
            shrink = x.shape[2] >= self.input_size[0] and x.shape[3] >= self.input_size[1]
            x = F.interpolate(x, size=self.input_size, mode="area" if shrink else "bilinear")
        return (x.flip(1) + 1.0) * 0.5 - self.mean

    def features(self, images: torch.Tensor) -> list[torch.Tensor]:
        out, x = [], self.inputs(images)
        for i, stage in enumerate(self.encoder):
            x = stage(x)
            if i in self.taps:
                out.append(x)
        return out

    def loss(self, fakes: torch.Tensor, real: torch.Tensor, copies: int = 2) -> tuple[torch.Tensor, dict[str, float]]:
        """``fakes``: ``copies`` paintings of each of B labels (one noise draw after the other,
        stacked); ``real``: their B photos. Returns (weight x the mean over taps of L1(mean painting
        features, photo features) / mean |photo features|, its unweighted value)."""
        with torch.no_grad():
            target = self.features(real.float())
        painted = self.features(fakes.float())
        total = 0.0
        for p, t in zip(painted, target):
            mean = p.view(copies, *t.shape).mean(dim=0)
            total = total + F.l1_loss(mean, t) / t.abs().mean().clamp_min(1e-6)
        total = total / len(self.taps)
        return self.weight * total, {"loss_g_detector_features": float(total.detach())}
