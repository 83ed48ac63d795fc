"""pix2pixHD (Wang et al., CVPR 2018), the global generator and its multi-scale PatchGAN critics,
sized by config for CPU.

Generator: 7 x 7 conv stem, ``n_downsample`` stride-2 convs doubling the width, ``n_blocks``
residual blocks, as many 2x upsamplings back, 7 x 7 conv to RGB, tanh; instance norm (no affine) and
reflection padding as in the reference. The reference upsamples with 3 x 3 stride-2 transposed convs
(``upsample: transposed``), whose uneven kernel overlap paints a checkerboard (Odena et al.,
"Deconvolution and checkerboard artifacts", Distill 2016) that a short CPU run does not train away;
``upsample: resize`` is their fix, a nearest-neighbour 2x resize followed by a 3 x 3 conv. pix2pixHD
paints one image per label; the reference gets its variety from an instance-wise feature encoder
trained on instance maps, which lane labels do not have, so here a noise field of ``z_dim`` channels
on the bottleneck grid (nearest-upsampled, each cell owning a patch) is stacked onto the one-hot
label (``z_dim: 0`` is the deterministic reference). It is always a field: a vector broadcast over
the image would add a constant to each channel of the first convolution, which the instance norm
after it subtracts again.

That same instance norm (no affine) removes every per-image channel mean and scale at each layer,
so nothing in the noise field can set an image's global look (its light, its overall tint) except
through spatial patterns — the field paints texture. ``style_dim`` > 0 (beyond the reference) adds
a per-image style vector that sets them back: after each of the generator's top-level instance
norms, a scale and shift are read from it by a linear map (adaptive instance normalisation, Huang &
Belongie, ICCV 2017, as in MUNIT's decoder), zero-initialised so training starts from the style-free
painter. The noise is then one flat vector per image (the field's cells, then the style).

Discriminator: ``n_discriminators`` PatchGANs on the (label, image) pair at full, 1/2, 1/4 ...
resolution (3 x 3 average pool, stride 2, between them), each conv 4 x 4 with the widths of
``d_channels`` (stride 2 except the last), instance norm after the first, LeakyReLU 0.2, then a
1-channel patch map; every intermediate map is returned for the feature-matching loss. The
reference's VGG perceptual loss needs ImageNet weights, which cannot be downloaded here: it is left
out (the training step uses the LSGAN and feature-matching terms only)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .registry import register


class ResidualBlock(nn.Module):
    def __init__(self, channels: int):
        super().__init__()
        self.body = nn.Sequential(
            nn.ReflectionPad2d(1), nn.Conv2d(channels, channels, 3), nn.InstanceNorm2d(channels), nn.ReLU(True),
            nn.ReflectionPad2d(1), nn.Conv2d(channels, channels, 3), nn.InstanceNorm2d(channels))

    def forward(self, x):
        return x + self.body(x)


def _transposed_up(fin: int, fout: int) -> list[nn.Module]:
    return [nn.ConvTranspose2d(fin, fout, 3, stride=2, padding=1, output_padding=1)]


def _resize_up(fin: int, fout: int) -> list[nn.Module]:
    return [nn.Upsample(scale_factor=2, mode="nearest"), nn.ReflectionPad2d(1), nn.Conv2d(fin, fout, 3)]


UPSAMPLERS = {"transposed": _transposed_up, "resize": _resize_up}


class Pix2PixHDGenerator(nn.Module):
    family = "pix2pixhd"

    def __init__(self, n_classes: int, width: int, height: int, channels: int = 8, n_blocks: int = 4,
                 z_dim: int = 16, n_downsample: int = 3, n_attributes: int = 0, upsample: str = "transposed",
                 style_dim: int = 0):
        super().__init__()
        if n_downsample < 1 or n_blocks < 1:
            raise ValueError("n_downsample and n_blocks must be at least 1")
        if upsample not in UPSAMPLERS:
            raise ValueError(f"upsample must be one of {sorted(UPSAMPLERS)}, not {upsample!r}")
        scale = 2 ** n_downsample
        if width % scale or height % scale:
            raise ValueError(f"width and height must be multiples of 2^n_downsample = {scale}")
        if style_dim < 0:
            raise ValueError("style_dim must be at least 0")
        self.n_classes, self.z_dim, self.n_attributes, self.style_dim = n_classes, z_dim, n_attributes, style_dim
        self.latent = (height // scale, width // scale)
        layers: list[nn.Module] = [nn.ReflectionPad2d(3), nn.Conv2d(n_classes + n_attributes + z_dim, channels, 7),
                                   nn.InstanceNorm2d(channels), nn.ReLU(True)]
        ch = channels
        for _ in range(n_downsample):
            layers += [nn.Conv2d(ch, 2 * ch, 3, stride=2, padding=1), nn.InstanceNorm2d(2 * ch), nn.ReLU(True)]
            ch *= 2
        layers += [ResidualBlock(ch) for _ in range(n_blocks)]
        for _ in range(n_downsample):
            layers += [*UPSAMPLERS[upsample](ch, ch // 2), nn.InstanceNorm2d(ch // 2), nn.ReLU(True)]
            ch //= 2
        layers += [nn.ReflectionPad2d(3), nn.Conv2d(ch, 3, 7), nn.Tanh()]
        self.body = nn.Sequential(*layers)
        if style_dim:
            # One (scale, shift) head per top-level norm, keyed by its index in body.
            self.style = nn.ModuleDict({str(i): nn.Linear(style_dim, 2 * layer.num_features)
                                        for i, layer in enumerate(layers) if isinstance(layer, nn.InstanceNorm2d)})
            for head in self.style.values():
                nn.init.zeros_(head.weight)
                nn.init.zeros_(head.bias)

    def noise_shape(self) -> tuple[int, ...]:
        if not self.style_dim:
            return (self.z_dim, *self.latent)
        return (self.z_dim * self.latent[0] * self.latent[1] + self.style_dim,)

    def split_noise(self, z):
        """(noise field or None, style vector or None) of a batch of noise."""
        if not self.style_dim:
            return (z if self.z_dim else None), None
        cells = self.z_dim * self.latent[0] * self.latent[1]
        field = z[:, :cells].reshape(z.shape[0], self.z_dim, *self.latent) if self.z_dim else None
        return field, z[:, cells:]

    def forward(self, labels_onehot, z=None):
        b, _, h, w = labels_onehot.shape
        x = labels_onehot
        if z is None and (self.z_dim or self.style_dim):
            z = torch.randn(b, *self.noise_shape(), device=labels_onehot.device)
        field, style = self.split_noise(z) if z is not None else (None, None)
        if field is not None:
            x = torch.cat([labels_onehot, F.interpolate(field, size=(h, w), mode="nearest")], dim=1)
        if style is None:
            return self.body(x)
        for i, layer in enumerate(self.body):
            x = layer(x)
            if str(i) in self.style:
                scale, shift = self.style[str(i)](style).chunk(2, dim=1)
                x = x * (1 + scale[:, :, None, None]) + shift[:, :, None, None]
        return x


class PatchDiscriminator(nn.Module):
    """One PatchGAN; returns every intermediate map, the patch map last."""

    def __init__(self, in_channels: int, channels: tuple[int, ...]):
        super().__init__()
        blocks, fin = [], in_channels
        for i, fout in enumerate(channels):
            stride = 1 if i == len(channels) - 1 and len(channels) > 1 else 2
            layer: list[nn.Module] = [nn.Conv2d(fin, fout, 4, stride=stride, padding=2)]
            if i > 0:
                layer.append(nn.InstanceNorm2d(fout))
            layer.append(nn.LeakyReLU(0.2, True))
            blocks.append(nn.Sequential(*layer))
            fin = fout
        blocks.append(nn.Conv2d(fin, 1, 4, stride=1, padding=2))
        self.blocks = nn.ModuleList(blocks)

    def forward(self, x):
        out = []
        for block in self.blocks:
            x = block(x)
            out.append(x)
        return out


class MultiscaleDiscriminator(nn.Module):
    family = "pix2pixhd"

    def __init__(self, n_classes: int, channels: tuple[int, ...] = (64, 128, 256, 512), n_discriminators: int = 2,
                 n_attributes: int = 0):
        super().__init__()
        if n_discriminators < 1:
            raise ValueError("n_discriminators must be at least 1")
        # The critics judge the image against the whole condition (slots and, if used, attributes).
        self.scales = nn.ModuleList(PatchDiscriminator(n_classes + n_attributes + 3, tuple(channels))
                                    for _ in range(n_discriminators))

    def forward(self, labels_onehot, image):
        """Feature lists of each scale (full resolution first) for the (label, image) pair."""
        x = torch.cat([labels_onehot, image], dim=1)
        out = []
        for i, d in enumerate(self.scales):
            if i:
                x = F.avg_pool2d(x, 3, stride=2, padding=1, count_include_pad=False)
            out.append(d(x))
        return out


def init_weights(module: nn.Module) -> None:
    """The reference initialisation: conv weights N(0, 0.02), biases zero."""
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
            nn.init.normal_(m.weight, 0.0, 0.02)
            if m.bias is not None:
                nn.init.zeros_(m.bias)


@register("pix2pixhd")
def build_pix2pixhd(n_classes: int, width: int, height: int, channels: int = 8, n_blocks: int = 4, z_dim: int = 16,
                    n_downsample: int = 3,
                    d_channels: tuple[int, ...] = (64, 128, 256, 512), n_discriminators: int = 2,
                    n_attributes: int = 0, upsample: str = "transposed", style_dim: int = 0, **_: object):
    g = Pix2PixHDGenerator(n_classes, width, height, channels, n_blocks, z_dim, n_downsample, n_attributes, upsample,
                           style_dim)
    d = MultiscaleDiscriminator(n_classes, tuple(d_channels), n_discriminators, n_attributes)
    init_weights(g)
    init_weights(d)
    return g, d
