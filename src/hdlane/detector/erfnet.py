"""ERFNet for lane detection as used for CULane (SCNN codebase layout, rewritten from its description).

Encoder: downsampler 3->16, downsampler 16->64, 5 non-bottleneck-1d (64), downsampler 64->128,
8 non-bottleneck-1d (128) with dilations 2, 4, 8, 16 twice; decoder: two transposed-conv
upsamplers with 2 non-bottleneck-1d each and a final 2x2 transposed conv to 5 channels
(background + 4 lane slots). The lane-existence head works on the 1/8 encoder features:
conv3x3 (dilation 4) -> BN -> ReLU -> Dropout2d -> conv1x1 -> softmax -> maxpool 2 -> FC -> ReLU ->
FC(4) -> sigmoid, its first FC sized from the input resolution. ``width`` scales every channel
count (1.0 = the paper's network) for CPU runs.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from .registry import register


class Downsampler(nn.Module):
    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout - cin, 3, stride=2, padding=1, bias=True)
        self.bn = nn.BatchNorm2d(cout, eps=1e-3)

    def forward(self, x):
        return F.relu(self.bn(torch.cat([self.conv(x), F.max_pool2d(x, 2, 2)], 1)))


class NonBottleneck1d(nn.Module):
    def __init__(self, channels: int, dropout: float, dilation: int):
        super().__init__()
        self.c31a = nn.Conv2d(channels, channels, (3, 1), padding=(1, 0))
        self.c13a = nn.Conv2d(channels, channels, (1, 3), padding=(0, 1))
        self.bn1 = nn.BatchNorm2d(channels, eps=1e-3)
        self.c31b = nn.Conv2d(channels, channels, (3, 1), padding=(dilation, 0), dilation=(dilation, 1))
        self.c13b = nn.Conv2d(channels, channels, (1, 3), padding=(0, dilation), dilation=(1, dilation))
        self.bn2 = nn.BatchNorm2d(channels, eps=1e-3)
        self.drop = nn.Dropout2d(dropout)

    def forward(self, x):
        y = F.relu(self.c31a(x))
        y = F.relu(self.bn1(self.c13a(y)))
        y = F.relu(self.c31b(y))
        y = self.drop(self.bn2(self.c13b(y)))
        return F.relu(y + x)


class Upsampler(nn.Module):
    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.conv = nn.ConvTranspose2d(cin, cout, 3, stride=2, padding=1, output_padding=1)
        self.bn = nn.BatchNorm2d(cout, eps=1e-3)

    def forward(self, x):
        return F.relu(self.bn(self.conv(x)))


class ERFNet(nn.Module):
    def __init__(self, input_height: int, input_width: int, num_lanes: int = 4, width: float = 1.0,
                 dropout: float = 0.1):
        super().__init__()
        if input_height % 16 or input_width % 16:
            raise ValueError(f"ERFNet needs input sizes divisible by 16, got {input_width}x{input_height}")
        c16, c64, c128 = (max(4, int(round(c * width))) for c in (16, 64, 128))
        c16 = max(c16, 4)
        self.num_classes = num_lanes + 1
        self.encoder = nn.Sequential(
            Downsampler(3, c16), Downsampler(c16, c64),
            *[NonBottleneck1d(c64, dropout / 3, 1) for _ in range(5)],
            Downsampler(c64, c128),
            *[NonBottleneck1d(c128, dropout, d) for _ in range(2) for d in (2, 4, 8, 16)],
        )
        self.decoder = nn.Sequential(
            Upsampler(c128, c64), NonBottleneck1d(c64, 0.0, 1), NonBottleneck1d(c64, 0.0, 1),
            Upsampler(c64, c16), NonBottleneck1d(c16, 0.0, 1), NonBottleneck1d(c16, 0.0, 1),
            nn.ConvTranspose2d(c16, self.num_classes, 2, stride=2),
        )
        hidden = max(8, int(round(32 * width)))
        self.exist_conv = nn.Sequential(
            nn.Conv2d(c128, hidden, 3, padding=4, dilation=4, bias=False), nn.BatchNorm2d(hidden, eps=1e-3),
            nn.ReLU(), nn.Dropout2d(0.1), nn.Conv2d(hidden, self.num_classes, 1),
        )
        fc_in = self.num_classes * (input_height // 16) * (input_width // 16)
        self.exist_fc = nn.Sequential(nn.Linear(fc_in, 128), nn.ReLU(), nn.Linear(128, num_lanes))
        self.input_size = (input_height, input_width)

    def forward(self, x):
        features = self.encoder(x)
        seg = self.decoder(features)
        e = F.softmax(self.exist_conv(features), dim=1)
        e = F.max_pool2d(e, 2, 2).flatten(1)
        return seg, torch.sigmoid(self.exist_fc(e))


@register("erfnet")
def build_erfnet(input_height: int, input_width: int, width: float = 1.0, num_lanes: int = 4, **_: object) -> ERFNet:
    return ERFNet(input_height, input_width, num_lanes=num_lanes, width=width)
