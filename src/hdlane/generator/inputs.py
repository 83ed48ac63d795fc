"""What a generator is fed and what it paints: label maps at its resolution, one-hot planes,
seeded noise, and conversions between image arrays and tensors. Shared by training, synthesis
and the surroundings report, so none of them imports another."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..core.io import read_image
from ..labels import SLOTS, label_colours

# Background of a label drawn beside painted images (dark grey, so black paint stays visible).
LABEL_TILE_BACKGROUND = (40, 40, 40)
# The class an occluder-conditioned painter's label gives a vehicle's pixels (``generator.occluders``):
# one past the lane slots, drawn over them, since the photo shows the vehicle there and not the paint.
OCCLUDER = SLOTS.n_classes


def load_label(path: str | Path, width: int, height: int) -> np.ndarray:
    """A lane mask (0 background, 1..n slots) resized to ``width`` x ``height``."""
    label = SLOTS.check_label(read_image(path, cv2.IMREAD_UNCHANGED), path)
    return _resize_classes(label, SLOTS.n_classes, width, height)


def _resize_classes(classes: np.ndarray, n_classes: int, width: int, height: int) -> np.ndarray:
    """A class map (0 = background) at ``width`` x ``height``: the one-hot planes area-resized and
    argmaxed, so thin lines survive downscaling."""
    if classes.shape == (height, width):
        return classes
    planes = np.stack([(classes == c).astype(np.float32) for c in range(n_classes)], -1)
    planes = cv2.resize(planes, (width, height), interpolation=cv2.INTER_AREA)
    planes[..., 1:] *= 4.0  # a line covering a quarter of a pixel still claims it
    return planes.argmax(-1).astype(np.uint8)


def load_attributes(path: str | Path, width: int, height: int) -> np.ndarray:
    """A marking-attribute map (0 none, 1.. :data:`hdlane.maps.markings.ATTRIBUTE_NAMES`) resized to
    ``width`` x ``height`` the way :func:`load_label` resizes a mask, so both keep the same lines."""
    from ..core.errors import InputError
    from ..maps.markings import N_ATTRIBUTES

    attributes = read_image(path, cv2.IMREAD_UNCHANGED)
    if attributes.ndim != 2 or attributes.max(initial=0) >= N_ATTRIBUTES:
        raise InputError(path, f"not an attribute map (one channel of classes 0..{N_ATTRIBUTES - 1})")
    return _resize_classes(attributes, N_ATTRIBUTES, width, height)


def load_occluders(path: str | Path, width: int, height: int) -> np.ndarray:
    """An occluder mask (a source photo's ``.occluders.png``: > 127 where a vehicle hides the road)
    as a boolean map at ``width`` x ``height``; a pixel is occluded when most of it is."""
    from ..core.errors import InputError

    mask = read_image(path, cv2.IMREAD_UNCHANGED)
    if mask.ndim != 2:
        raise InputError(path, "not an occluder mask (one channel, 255 where a vehicle hides the road)")
    planes = (mask > 127).astype(np.float32)
    if planes.shape != (height, width):
        planes = cv2.resize(planes, (width, height), interpolation=cv2.INTER_AREA)
    return planes >= 0.5


def with_occluders(label: np.ndarray, occluders: np.ndarray) -> np.ndarray:
    """A painter's label (H x W slots, or 2 x H x W slots and attributes) with the occluded pixels
    taken by :data:`OCCLUDER` (and no marking attribute): what an occluder-conditioned painter paints."""
    out = label.copy()
    if out.ndim == 2:
        out[occluders] = OCCLUDER
    else:
        out[0][occluders] = OCCLUDER
        out[1][occluders] = 0
    return out


def condition_planes(labels, n_classes: int = SLOTS.n_classes):
    """What a generator is conditioned on, from its labels: (N, H, W) lane slots -> their one-hot
    planes; (N, 2, H, W) slots stacked with marking attributes (``generator.condition:
    lanes_attributes``) -> the slot planes followed by the attribute planes. ``n_classes`` is the
    generator's (``SLOTS.n_classes`` + 1 with the :data:`OCCLUDER` class)."""
    import torch

    from ..maps.markings import N_ATTRIBUTES

    if labels.dim() == 3:
        return one_hot(labels, n_classes)
    return torch.cat([one_hot(labels[:, 0], n_classes), one_hot(labels[:, 1], N_ATTRIBUTES)], dim=1)


def slot_labels(labels):
    """The lane slots of (N, H, W) or stacked (N, 2, H, W) labels (arrays or tensors)."""
    return labels[:, 0] if labels.ndim == 4 else labels


def label_tile(label: np.ndarray) -> np.ndarray:
    """A label map drawn in the slot palette (BGR), to sit beside painted images."""
    return label_colours(LABEL_TILE_BACKGROUND)[label]


def one_hot(labels, n_classes: int = SLOTS.n_classes):
    import torch

    return torch.nn.functional.one_hot(labels.long(), n_classes).permute(0, 3, 1, 2).float()


def noise_for_seed(seed: int, shape: tuple[int, ...]):
    import torch

    return torch.randn(*shape, generator=torch.Generator().manual_seed(int(seed)))


def to_tensor_images(images: np.ndarray):
    """N x H x W x 3 uint8 -> N x 3 x H x W float in [-1, 1]."""
    import torch

    return torch.from_numpy(images).permute(0, 3, 1, 2).float() / 127.5 - 1.0


def to_uint8(images) -> np.ndarray:
    """N x 3 x H x W in [-1, 1] -> N x H x W x 3 uint8 RGB."""
    return ((images.clamp(-1, 1) + 1) * 127.5).round().byte().permute(0, 2, 3, 1).cpu().numpy()
