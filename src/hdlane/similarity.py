"""All-pairs MS-SSIM between the images of one set, by pytorch_msssim's definition.

``pairwise_ms_ssim(images)`` returns the N x N matrix whose (i, j) entry equals
``pytorch_msssim.ms_ssim(images[i:i+1], images[j:j+1], data_range=1, size_average=False)``:
5 scales with weights 0.0448/0.2856/0.3001/0.2363/0.1333, an 11-tap Gaussian (sigma 1.5) applied
separably with *valid* filtering, K = (0.01, 0.03), statistics per channel, ReLU on every scale's
contrast-structure term and on the final SSIM, product of powers, mean over channels.

Why it is fast: of the five filtered maps a pair needs (mu_x, mu_y, E[x^2], E[y^2], E[xy]), four
belong to one image each. They (and the 2x average-pooled pyramid) are computed once per image;
only the cross term E[xy] is filtered per pair, with OpenCV's separable filter (about 3x faster on
CPU than torch's depthwise convolutions, same values to ~1e-7), into buffers reused by every pair,
and pairs are shared by threads that each run single-threaded kernels.

Small images: MS-SSIM needs a shorter side > (win - 1) * 2^(scales - 1) (160 px for 5 scales).
Smaller images use the largest number of scales that fits, with the leading weights renormalized
to sum to 1 (a 384 x 128 image gets 4 scales, weights 0.0448/0.2856/0.3001/0.2363 / 0.8668);
``scales_for`` says which. An axis shorter than the window is left unfiltered, as pytorch_msssim does.
"""

from __future__ import annotations

from typing import Sequence

from .checks import check_number, check_workers
from .errors import InputError

MS_SSIM_WEIGHTS = (0.0448, 0.2856, 0.3001, 0.2363, 0.1333)


def scales_for(height: int, width: int, win_size: int = 11, max_scales: int = 5) -> int:
    side = min(height, width)
    for n in range(max_scales, 0, -1):
        if side > (win_size - 1) * 2 ** (n - 1):
            return n
    return 1


def scale_weights(height: int, width: int, win_size: int = 11,
                  weights: Sequence[float] = MS_SSIM_WEIGHTS) -> list[float]:
    n = scales_for(height, width, win_size, len(weights))
    if n == len(weights):
        return list(weights)
    total = sum(weights[:n])
    return [w / total for w in weights[:n]]


def _gauss_1d(size: int, sigma: float):
    import torch

    coords = torch.arange(size, dtype=torch.float) - size // 2
    g = torch.exp(-(coords ** 2) / (2 * sigma ** 2))
    return g / g.sum()


class _Filter:
    """Valid separable Gaussian on N x C x H x W, as pytorch_msssim applies it (H pass, then W).

    The depthwise convolutions run on channels-last tensors: on CPU that path is about 5x faster
    than the NCHW grouped convolution and gives the same numbers."""

    def __init__(self, win, channels: int):
        self.channels = channels
        self.size = win.numel()
        self.w_h = win.view(1, 1, -1, 1).repeat(channels, 1, 1, 1)
        self.w_w = win.view(1, 1, 1, -1).repeat(channels, 1, 1, 1)

    def __call__(self, x):
        import torch
        from torch.nn import functional as F

        x = x.contiguous(memory_format=torch.channels_last)
        if x.shape[2] >= self.size:
            x = F.conv2d(x, self.w_h.to(x.dtype), groups=self.channels)
        if x.shape[3] >= self.size:
            x = F.conv2d(x, self.w_w.to(x.dtype), groups=self.channels)
        return x


def _hwc(image):
    """One C x H x W channels-last tensor as an H x W x C numpy view (no copy)."""
    return image.permute(1, 2, 0).numpy()


def _image_batch(images):
    """``images`` as one float N x C x H x W tensor, checked: a tensor or a sequence of C x H x W
    tensors / arrays of one size, at least one image, finite values in [0, 1]."""
    import numpy as np
    import torch

    if isinstance(images, (list, tuple)):
        if not images:
            raise InputError("images", "no images given (an empty list)")
        items = [torch.as_tensor(np.asarray(im)) if not torch.is_tensor(im) else im for im in images]
        for i, im in enumerate(items):
            if im.dim() != 3:
                raise InputError(f"images[{i}]", f"must be C x H x W, got shape {tuple(im.shape)}")
            if im.shape != items[0].shape:
                raise InputError(f"images[{i}]", f"is {tuple(im.shape)} but images[0] is {tuple(items[0].shape)}; "
                                                 "all images must have one size")
        images = torch.stack(items)
    elif isinstance(images, np.ndarray):
        images = torch.from_numpy(images)
    if not torch.is_tensor(images):
        raise InputError("images", f"must be a tensor N x C x H x W or a list of C x H x W images, "
                                   f"got {type(images).__name__}")
    if images.dim() != 4:
        raise InputError("images", f"must be N x C x H x W, got shape {tuple(images.shape)}")
    if images.shape[0] == 0:
        raise InputError("images", "no images given (N = 0)")
    if images.dtype.is_complex or images.dtype == torch.bool:
        raise InputError("images", f"must be real-valued, got dtype {images.dtype}")
    x = images.float()
    finite = torch.isfinite(x)
    if not bool(finite.all()):
        first = int((~finite).flatten(1).any(1).nonzero()[0])
        raise InputError(f"images[{first}]", "has NaN or infinite values")
    lo, hi = float(x.min()), float(x.max())
    if lo < 0.0 or hi > 1.0:
        bad = int(((x < 0) | (x > 1)).flatten(1).any(1).nonzero()[0])
        raise InputError(f"images[{bad}]", f"values must lie in [0, 1] (the batch spans {lo:g} .. {hi:g}; "
                                           "divide 8-bit images by 255)")
    return x


def pairwise_ms_ssim(images, win_size: int = 11, win_sigma: float = 1.5, k: tuple[float, float] = (0.01, 0.03),
                     weights: Sequence[float] | None = None, batch_size: int = 4, workers: int | None = None):
    """N x N MS-SSIM of every pair of ``images`` (float tensor N x C x H x W in [0, 1], or a list of
    C x H x W images of one size).

    Symmetric with ones on the diagonal. ``weights`` default to the standard five, cut and
    renormalized for small images (module docstring). Work in float32, like the reference.
    ``workers`` threads share the pairs (default: torch's intra-op thread count); the values do
    not depend on it.
    """
    import cv2
    import numpy as np
    import torch
    from torch.nn import functional as F

    x = _image_batch(images)
    n, c, h, w = x.shape
    check_number("win_size", win_size, 1, integer=True)
    if win_size % 2 == 0:
        raise InputError("win_size", f"must be odd (a centred window), got {win_size}")
    check_number("win_sigma", win_sigma, 0.0, lo_open=True)
    if len(k) != 2:
        raise InputError("k", f"must be two constants (K1, K2), got {k!r}")
    for name, value in zip(("k[0]", "k[1]"), k):
        check_number(name, value, 0.0, lo_open=True)
    check_number("batch_size", batch_size, 1, integer=True)
    check_workers("workers", workers)
    if weights is None:
        weights = scale_weights(h, w, win_size)
    else:
        weights = [float(check_number(f"weights[{i}]", v, 0.0)) for i, v in enumerate(weights)]
        if not weights or sum(weights) <= 0:
            raise InputError("weights", f"needs at least one positive scale weight, got {weights!r}")
    levels = len(weights)
    c1, c2 = k[0] ** 2, k[1] ** 2
    filt = _Filter(_gauss_1d(win_size, win_sigma), c)

    # Per-image work, once: pyramid, filtered means, and the parts of the SSIM fractions that
    # belong to one image (2 mu, mu^2 + C1/2, sigma^2 + C2/2), so a pair costs one filtered
    # product and a few fused element-wise passes.
    pyramid, mus, mus2, lum_den, cs_den = [], [], [], [], []
    with torch.no_grad():
        level = x
        for i in range(levels):
            mu = filt(level)
            mu_sq = mu.pow(2)
            sigma_sq = filt(level * level) - mu_sq
            pyramid.append(level.contiguous(memory_format=torch.channels_last))
            mus.append(mu)
            mus2.append(2 * mu)
            lum_den.append(mu_sq + c1 / 2)
            cs_den.append(sigma_sq + c2 / 2)
            if i < levels - 1:
                level = F.avg_pool2d(level, kernel_size=2, padding=[s % 2 for s in level.shape[2:]])

        w_t = torch.tensor(weights, dtype=torch.float32).view(-1, 1, 1)
        result = torch.ones(n, n, dtype=torch.float32)
        # Per pair only the cross term is filtered, with OpenCV's separable filter: ~3x faster on
        # CPU than torch's depthwise convolutions (same valid-region values to ~1e-7). Its output
        # is full size; the valid region is the part that never reads the border.
        shapes = [tuple(level.shape[2:]) for level in pyramid]
        hwc = [[_hwc(level[j]) for j in range(n)] for level in pyramid]  # numpy views for OpenCV
        mus_t, mus2_t, cs_den_t, lum_den_t = ([[t[j].permute(1, 2, 0) for j in range(n)] for t in terms_]
                                              for terms_ in (mus, mus2, cs_den, lum_den))
        g = _gauss_1d(win_size, win_sigma).numpy().astype(np.float32)
        kernels, valid = [], []
        for hh, ww in shapes:
            ky = 2.0 * g if hh >= win_size else np.array([2.0], np.float32)  # 2 E[xy]: doubling is exact
            kx = g if ww >= win_size else np.array([1.0], np.float32)
            kernels.append((kx, ky))
            valid.append((slice(win_size // 2, hh - win_size // 2) if hh >= win_size else slice(None),
                          slice(win_size // 2, ww - win_size // 2) if ww >= win_size else slice(None)))

        def rows(first_images: Sequence[int]) -> None:
            # Per-level work buffers, reused by every pair: on CPU a fresh multi-MB array per
            # element-wise step costs page faults that take longer than the arithmetic.
            prods = [np.empty((hh, ww, c), np.float32) for hh, ww in shapes]
            filts = [np.empty((hh, ww, c), np.float32) for hh, ww in shapes]
            cs_maps = [torch.from_numpy(f)[v] for f, v in zip(filts, valid)]
            dens = [torch.empty_like(m) for m in cs_maps]
            lums = [torch.empty_like(m) for m in cs_maps]
            terms = torch.empty(levels, batch_size, c)
            for a in first_images:
                for start in range(a + 1, n, batch_size):
                    stop = min(n, start + batch_size)
                    for k, b in enumerate(range(start, stop)):
                        for i in range(levels):
                            cv2.multiply(hwc[i][a], hwc[i][b], dst=prods[i])
                            kx, ky = kernels[i]
                            # 2 E[xy] + C2 (the filter adds C2: one pass fewer) ...
                            cv2.sepFilter2D(prods[i], -1, kx, ky, dst=filts[i], delta=c2,
                                            borderType=cv2.BORDER_REFLECT)
                            # ... - 2 mu_x mu_y = 2 sigma_xy + C2
                            cs_map = cs_maps[i].addcmul_(mus2_t[i][a], mus_t[i][b], value=-1)
                            torch.add(cs_den_t[i][a], cs_den_t[i][b], out=dens[i])
                            cs_map.div_(dens[i])
                            if i == levels - 1:
                                lum = lums[i]
                                torch.mul(mus2_t[i][a], mus_t[i][b], out=lum)
                                lum.add_(c1)
                                torch.add(lum_den_t[i][a], lum_den_t[i][b], out=dens[i])
                                cs_map.mul_(lum.div_(dens[i]))
                            torch.mean(cs_map, (0, 1), out=terms[i, k])
                    bs = stop - start
                    values = torch.prod(torch.relu(terms[:, :bs]) ** w_t, dim=0).mean(1)
                    result[a, start:stop] = values
                    result[start:stop, a] = values

        workers = max(1, min(int(workers or torch.get_num_threads()), n - 1))
        previous_cv, previous_torch = cv2.getNumThreads(), torch.get_num_threads()
        cv2.setNumThreads(1)  # every worker thread runs single-threaded kernels
        torch.set_num_threads(1)
        try:
            if workers == 1:
                rows(range(n - 1))
            else:
                # One thread per share of the pairs (OpenCV and ATen release the GIL): on CPU this
                # beats intra-op threading of these small filters.
                from concurrent.futures import ThreadPoolExecutor

                shares = [list(range(w_, n - 1, workers)) for w_ in range(workers)]  # interleaved: balanced
                with ThreadPoolExecutor(max_workers=workers) as pool:
                    list(pool.map(rows, shares))
        finally:
            cv2.setNumThreads(previous_cv)
            torch.set_num_threads(previous_torch)
    return result
