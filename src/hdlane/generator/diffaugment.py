"""Differentiable augmentation for data-efficient GAN training (DiffAugment: Zhao, Liu, Lin, Zhu &
Han, NeurIPS 2020), for the conditional case: the same random transform T is applied to what the
discriminator sees, real pairs and fake pairs alike, and it is differentiable, so G learns through
it. D then cannot memorise a few hundred photos, the failure of GANs trained on small sets.

Policies (any of them, in this order): ``color`` (brightness +-0.5, saturation x [0, 2], contrast
x [0.5, 1.5], on images in [-1, 1]), ``translation`` (a shift of up to 1/8 of the size, zero
padded) and ``cutout`` (a zeroed square of half the size), as in the paper. A conditional D sees
the label planes beside the image: translation moves both together (the pair stays aligned);
colour and cutout change the image only.

In the G step the real and fake pairs share one draw, so pix2pixHD's feature matching compares
like with like; the D step draws anew for each.
"""

from __future__ import annotations

from typing import Any, Sequence

POLICIES = ("color", "translation", "cutout")


def draw(n: int, height: int, width: int, policies: Sequence[str], generator) -> dict[str, Any]:
    """The random parameters of one transform of a batch of ``n`` (``generator``: a seeded torch.Generator)."""
    import torch

    params: dict[str, Any] = {}
    if "color" in policies:
        params["brightness"] = torch.rand(n, 1, 1, 1, generator=generator) - 0.5
        params["saturation"] = torch.rand(n, 1, 1, 1, generator=generator) * 2.0
        params["contrast"] = torch.rand(n, 1, 1, 1, generator=generator) + 0.5
    if "translation" in policies:
        sy, sx = int(height * 0.125 + 0.5), int(width * 0.125 + 0.5)
        params["shift"] = (torch.randint(-sy, sy + 1, (n,), generator=generator),
                           torch.randint(-sx, sx + 1, (n,), generator=generator))
    if "cutout" in policies:
        cy, cx = int(height * 0.5 + 0.5), int(width * 0.5 + 0.5)
        params["cutout"] = (torch.randint(0, height + (1 - cy % 2), (n,), generator=generator),
                            torch.randint(0, width + (1 - cx % 2), (n,), generator=generator), cy, cx)
    return params


def _translate(x, shift):
    """Shift each image of ``x`` by (dy, dx) pixels, zero padded (differentiable: a gather)."""
    import torch

    n, _, h, w = x.shape
    dy, dx = (s.to(x.device) for s in shift)
    ys = torch.arange(h, device=x.device)[None, :] - dy[:, None]  # (n, h): source row of each output row
    xs = torch.arange(w, device=x.device)[None, :] - dx[:, None]
    valid = ((ys >= 0) & (ys < h))[:, :, None] & ((xs >= 0) & (xs < w))[:, None, :]
    ys, xs = ys.clamp(0, h - 1), xs.clamp(0, w - 1)
    rows = torch.gather(x, 2, ys[:, None, :, None].expand(n, x.shape[1], h, w))
    out = torch.gather(rows, 3, xs[:, None, None, :].expand(n, x.shape[1], h, w))
    return out * valid[:, None].to(x.dtype)


def apply(params: dict[str, Any], cond, image):
    """(cond, image) after the transform ``params`` (:func:`draw`); cond (label planes) moves with
    the image but keeps its values."""
    import torch

    if "brightness" in params:
        dev = image.device
        image = image + params["brightness"].to(dev)
        mean = image.mean(dim=1, keepdim=True)
        image = (image - mean) * params["saturation"].to(dev) + mean
        mean = image.mean(dim=(1, 2, 3), keepdim=True)
        image = (image - mean) * params["contrast"].to(dev) + mean
    if "shift" in params:
        image, cond = _translate(image, params["shift"]), _translate(cond, params["shift"])
    if "cutout" in params:
        cy0, cx0, cy, cx = params["cutout"]
        n, _, h, w = image.shape
        ys = torch.arange(h, device=image.device)[None, :]
        xs = torch.arange(w, device=image.device)[None, :]
        top, left = (cy0.to(image.device) - cy // 2)[:, None], (cx0.to(image.device) - cx // 2)[:, None]
        inside = ((ys >= top) & (ys < top + cy))[:, :, None] & ((xs >= left) & (xs < left + cx))[:, None, :]
        image = image * (~inside)[:, None].to(image.dtype)
    return cond, image


class DiffAugment:
    """The transform a discriminator's inputs go through (no-op without policies)."""

    def __init__(self, policies: Sequence[str] = ()):
        unknown = sorted(set(policies) - set(POLICIES))
        if unknown:
            raise ValueError(f"unknown DiffAugment policies {unknown}; known: {', '.join(POLICIES)}")
        self.policies = tuple(p for p in POLICIES if p in policies)

    @property
    def active(self) -> bool:
        return bool(self.policies)

    def draw(self, image, generator) -> dict[str, Any]:
        n, _, h, w = image.shape
        return draw(n, h, w, self.policies, generator) if self.active else {}

    def __call__(self, cond, image, params: dict[str, Any]):
        return apply(params, cond, image) if params else (cond, image)
