"""OASIS-style semantic image synthesis (Sushko/Schönfeld et al.), sized by config.

Generator: the one-hot lane label map concatenated with a noise tensor z ("3D noise": one vector
per image broadcast over space, or optionally a spatially varying field) is resized to a small
latent grid, then SPADE residual blocks upsample it; every SPADE layer sees labels *and* z, so a
new z repaints the surroundings of the same lanes. Discriminator: a U-Net segmenter with N + 1
output classes per pixel (class 0 = fake), trained with class-balanced cross-entropy and LabelMix.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F
from torch.nn.utils.parametrizations import spectral_norm

from .registry import register

# OASIS's channel multipliers, outermost first; a model with B blocks uses the last B + 1.
CHANNEL_MULTIPLIERS = (16, 16, 16, 8, 4, 2, 1)


def _sn_conv(cin: int, cout: int, k: int = 3, bias: bool = True, sn: bool = True) -> nn.Module:
    conv = nn.Conv2d(cin, cout, k, padding=k // 2, bias=bias)
    return spectral_norm(conv) if sn else conv


class SPADE(nn.Module):
    """Parameter-free batch norm, then a per-pixel scale and shift computed from labels + z."""

    def __init__(self, channels: int, cond_channels: int, hidden: int):
        super().__init__()
        self.norm = nn.BatchNorm2d(channels, affine=False)
        self.shared = nn.Sequential(nn.Conv2d(cond_channels, hidden, 3, padding=1), nn.ReLU())
        self.gamma = nn.Conv2d(hidden, channels, 3, padding=1)
        self.beta = nn.Conv2d(hidden, channels, 3, padding=1)

    def forward(self, x, cond):
        cond = F.interpolate(cond, size=x.shape[2:], mode="nearest")
        h = self.shared(cond)
        return self.norm(x) * (1 + self.gamma(h)) + self.beta(h)


class SPADEResBlock(nn.Module):
    def __init__(self, fin: int, fout: int, cond_channels: int, hidden: int, sn: bool = True):
        super().__init__()
        middle = min(fin, fout)
        self.learned_shortcut = fin != fout
        self.norm_0 = SPADE(fin, cond_channels, hidden)
        self.conv_0 = _sn_conv(fin, middle, sn=sn)
        self.norm_1 = SPADE(middle, cond_channels, hidden)
        self.conv_1 = _sn_conv(middle, fout, sn=sn)
        if self.learned_shortcut:
            self.norm_s = SPADE(fin, cond_channels, hidden)
            self.conv_s = _sn_conv(fin, fout, k=1, bias=False, sn=sn)

    def forward(self, x, cond):
        shortcut = self.conv_s(self.norm_s(x, cond)) if self.learned_shortcut else x
        dx = self.conv_0(F.leaky_relu(self.norm_0(x, cond), 0.2))
        dx = self.conv_1(F.leaky_relu(self.norm_1(dx, cond), 0.2))
        return shortcut + dx


class OASISGenerator(nn.Module):
    def __init__(self, n_classes: int, width: int, height: int, channels: int = 8, n_blocks: int = 5,
                 z_dim: int = 32, spade_hidden: int = 32, spatial_noise: bool = False, n_attributes: int = 0,
                 sn: bool = True):
        super().__init__()
        if not 2 <= n_blocks <= len(CHANNEL_MULTIPLIERS) - 1:
            raise ValueError(f"n_blocks must be in 2..{len(CHANNEL_MULTIPLIERS) - 1}")
        scale = 2 ** (n_blocks - 1)
        if width % scale or height % scale:
            raise ValueError(f"width and height must be multiples of 2^(n_blocks-1) = {scale}")
        self.n_classes, self.z_dim, self.spatial_noise = n_classes, z_dim, spatial_noise
        self.latent = (height // scale, width // scale)
        widths = [m * channels for m in CHANNEL_MULTIPLIERS[-(n_blocks + 1):]]
        self.n_attributes = n_attributes  # marking-attribute planes after the slot planes (0 = lanes only)
        cond = n_classes + n_attributes + z_dim
        self.fc = nn.Conv2d(cond, widths[0], 3, padding=1)
        self.body = nn.ModuleList(SPADEResBlock(widths[i], widths[i + 1], cond, spade_hidden, sn)
                                  for i in range(n_blocks))
        self.conv_img = nn.Conv2d(widths[-1], 3, 3, padding=1)

    def noise_shape(self) -> tuple[int, ...]:
        """Shape of one image's z: a vector, or a field on the latent grid when spatial."""
        return (self.z_dim, *self.latent) if self.spatial_noise else (self.z_dim,)

    def forward(self, labels_onehot, z=None):
        b, _, h, w = labels_onehot.shape
        if z is None:
            z = torch.randn(b, *self.noise_shape(), device=labels_onehot.device)
        if z.dim() == 2:
            z = z[:, :, None, None].expand(b, self.z_dim, h, w)
        else:  # a spatial field, nearest-upsampled so each latent cell owns a patch
            z = F.interpolate(z, size=(h, w), mode="nearest")
        cond = torch.cat([labels_onehot, z], dim=1)
        x = self.fc(F.interpolate(cond, size=self.latent, mode="nearest"))
        for i, block in enumerate(self.body):
            x = block(x, cond)
            if i < len(self.body) - 1:
                x = F.interpolate(x, scale_factor=2, mode="nearest")
        return torch.tanh(self.conv_img(F.leaky_relu(x, 0.2)))


class DResBlock(nn.Module):
    """Discriminator residual block: optional 2x nearest upsample before, 2x average pool after."""

    def __init__(self, fin: int, fout: int, mode: str, first: bool = False, sn: bool = True):
        super().__init__()
        self.mode, self.first = mode, first
        self.conv1 = _sn_conv(fin, fout, sn=sn)
        self.conv2 = _sn_conv(fout, fout, sn=sn)
        self.conv_s = _sn_conv(fin, fout, k=1, sn=sn) if fin != fout else None

    def _resample(self, x, before: bool):
        if self.mode == "up" and before:
            return F.interpolate(x, scale_factor=2, mode="nearest")
        if self.mode == "down" and not before:
            return F.avg_pool2d(x, 2)
        return x

    def forward(self, x):
        shortcut = self._resample(x, True)
        shortcut = self._resample(self.conv_s(shortcut) if self.conv_s is not None else shortcut, False)
        dx = x if self.first else F.leaky_relu(x, 0.2)
        dx = self.conv1(self._resample(dx, True))
        dx = self._resample(self.conv2(F.leaky_relu(dx, 0.2)), False)
        return shortcut + dx


class OASISDiscriminator(nn.Module):
    """U-Net segmenter: encoder blocks halve the resolution, decoder blocks double it and take the
    encoder features of the same size; a 1x1 conv gives n_classes + 1 logits per pixel."""

    def __init__(self, n_classes: int, channels: tuple[int, ...] = (32, 32, 64, 64, 128), sn: bool = True):
        super().__init__()
        enc = [3, *channels]
        self.encoder = nn.ModuleList(DResBlock(enc[i], enc[i + 1], "down", first=i == 0, sn=sn)
                                     for i in range(len(channels)))
        dec_out = list(reversed(channels[:-1])) + [channels[0]]
        decoder, fin = [], channels[-1]
        for i, fout in enumerate(dec_out):
            decoder.append(DResBlock(fin, fout, "up", sn=sn))
            skip = channels[-2 - i] if i < len(channels) - 1 else 0
            fin = fout + skip
        self.decoder = nn.ModuleList(decoder)
        self.head = nn.Conv2d(fin, n_classes + 1, 1)
        self.depth = len(channels)

    def forward(self, image):
        feats, x = [], image
        for block in self.encoder:
            x = block(x)
            feats.append(x)
        x = feats[-1]
        for i, block in enumerate(self.decoder):
            x = block(x)
            if i < self.depth - 1:
                x = torch.cat([x, feats[-2 - i]], dim=1)
        return self.head(x)


def init_weights(module: nn.Module, gain: float = 0.02) -> None:
    """Xavier-normal with OASIS's small gain on every conv, biases zero."""
    for m in module.modules():
        if isinstance(m, nn.Conv2d):
            weight = m.parametrizations.weight.original if hasattr(m, "parametrizations") else m.weight
            nn.init.xavier_normal_(weight, gain=gain)
            if m.bias is not None:
                nn.init.zeros_(m.bias)


@register("oasis")
def build_oasis(n_classes: int, width: int, height: int, channels: int = 8, n_blocks: int = 5, z_dim: int = 32,
                spade_hidden: int = 32, spatial_noise: bool = False,
                d_channels: tuple[int, ...] = (32, 32, 64, 64, 128), n_attributes: int = 0,
                spectral_norm: tuple[str, ...] = ("generator", "discriminator"), style_dim: int = 0, **_: object):
    if style_dim:  # SPADE already modulates every norm with the noise it is given
        raise ValueError("style_dim is a pix2pixhd option: OASIS's SPADE layers already read a global noise vector "
                         "(spatial_noise: false)")
    g = OASISGenerator(n_classes, width, height, channels, n_blocks, z_dim, spade_hidden, spatial_noise, n_attributes,
                       sn="generator" in spectral_norm)
    d = OASISDiscriminator(n_classes, tuple(d_channels), sn="discriminator" in spectral_norm)
    init_weights(g)
    init_weights(d)
    return g, d
