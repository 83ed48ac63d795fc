"""All-pairs MS-SSIM between the images of one set, by pytorch_msssim's definition.

``pairwise_ms_ssim(images)`` returns the N x N matrix whose (i, j) entry equals
``pytorch_msssim.ms_ssim(images[i:i+1], images[j:j+1], data_range=1, size_average=False)``:
5 scales with weights 0.0448/0.2856/0.3001/0.2363/0.1333, an 11-tap Gaussian (sigma 1.5) applied
separably with *valid* filtering, K = (0.01, 0.03), statistics per channel, ReLU on every scale's
contrast-structure term and on the final SSIM, product of powers, mean over channels.

Why it is fast: of the five filtered maps a pair needs (mu_x, mu_y, E[x^2], E[y^2], E[xy]), four
belong to one image each. They (and the 2x average-pooled pyramid) are computed once per image, by
the worker threads in parallel; only the cross term E[xy] is filtered per pair. Every filter is
OpenCV's separable filter (about 3x faster on CPU than torch's depthwise convolutions, same values
to ~1e-7) writing into buffers reused by every pair, and the pairs are shared by threads that each
run single-threaded kernels. Per pair and scale that leaves one product, one filter and four
element-wise passes (the SSIM fraction and a row-then-column sum for its mean).

Small images: MS-SSIM needs a shorter side > (win - 1) * 2^(scales - 1) (160 px for 5 scales).
Smaller images use the largest number of scales that fits, with the leading weights renormalized
to sum to 1 (a 384 x 128 image gets 4 scales, weights 0.0448/0.2856/0.3001/0.2363 / 0.8668);
``scales_for`` says which. An axis shorter than the window is left unfiltered, as pytorch_msssim does.
"""

from __future__ import annotations

from typing import Sequence

from ..core.checks import check_number, check_workers
from ..core.errors import InputError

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
    # One pass over the batch: NaN makes both bounds NaN, so any bad value fails this comparison;
    # only then is the batch searched for what is wrong and where.
    lo, hi = (float(v) for v in torch.aminmax(x))
    if 0.0 <= lo and hi <= 1.0:
        return x
    finite = torch.isfinite(x)
    if not bool(finite.all()):
        first = int((~finite).flatten(1).any(1).nonzero()[0])
        raise InputError(f"images[{first}]", "has NaN or infinite values")
    if lo < 0.0 or hi > 1.0:
        bad = int(((x < 0) | (x > 1)).flatten(1).any(1).nonzero()[0])
        raise InputError(f"images[{bad}]", f"values must lie in [0, 1] (the batch spans {lo:g} .. {hi:g}; "
                                           "divide 8-bit images by 255)")
    return x


def _checked_options(h: int, w: int, win_size: int, win_sigma: float, k: Sequence[float],
                     weights: Sequence[float] | None) -> list[float]:
    """Both paths' window and constants checked; the scale weights (default: :func:`scale_weights`)."""
    check_number("win_size", win_size, 1, integer=True)
    if win_size % 2 == 0:
        raise InputError("win_size", f"must be odd (a centred window), got {win_size}")
    check_number("win_sigma", win_sigma, 0.0, lo_open=True)
    if len(k) != 2:
        raise InputError("k", f"must be two constants (K1, K2), got {k!r}")
    for name, value in zip(("k[0]", "k[1]"), k):
        check_number(name, value, 0.0, lo_open=True)
    if weights is None:
        return scale_weights(h, w, win_size)
    weights = [float(check_number(f"weights[{i}]", v, 0.0)) for i, v in enumerate(weights)]
    if not weights or sum(weights) <= 0:
        raise InputError("weights", f"needs at least one positive scale weight, got {weights!r}")
    return weights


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
    weights = _checked_options(h, w, win_size, win_sigma, k, weights)
    check_number("batch_size", batch_size, 1, integer=True)
    check_workers("workers", workers)
    levels = len(weights)
    c1, c2 = k[0] ** 2, k[1] ** 2
    g = _gauss_1d(win_size, win_sigma).numpy().astype(np.float32)

    # Level sizes (2x average pooling, odd sides padded as pytorch_msssim pads them), the separable
    # kernels per level (an axis shorter than the window is left unfiltered) and the valid region
    # of OpenCV's full-size filter output: the part that never reads the border.
    shapes = [(h, w)]
    for _ in range(levels - 1):
        hh, ww = shapes[-1]
        shapes.append(((hh + hh % 2) // 2, (ww + ww % 2) // 2))
    kernels, valid = [], []
    one = np.array([1.0], np.float32)
    for hh, ww in shapes:
        kernels.append((g if ww >= win_size else one, g if hh >= win_size else one))
        valid.append((slice(win_size // 2, hh - win_size // 2) if hh >= win_size else slice(None),
                      slice(win_size // 2, ww - win_size // 2) if ww >= win_size else slice(None)))
    valid_shapes = [(len(range(hh)[vy]), len(range(ww)[vx])) for (hh, ww), (vy, vx) in zip(shapes, valid)]

    # Per-image work, once: the pyramid (H x W x C per image, as OpenCV reads it), the filtered
    # mean and the parts of the SSIM fractions that belong to one image (sigma^2 + C2/2, and
    # mu^2 + C1/2 at the last level), so a pair costs one filtered product and a few fused
    # element-wise passes.
    pyramid = [np.empty((n, hh, ww, c), np.float32) for hh, ww in shapes]
    mus = [np.empty((n, hv, wv, c), np.float32) for hv, wv in valid_shapes]
    cs_den = [np.empty((n, hv, wv, c), np.float32) for hv, wv in valid_shapes]
    lum_den = np.empty((n, *valid_shapes[-1], c), np.float32)

    def image_statistics(images_: Sequence[int]) -> None:
        filtered = [np.empty((hh, ww, c), np.float32) for hh, ww in shapes]
        squares = [np.empty((hh, ww, c), np.float32) for hh, ww in shapes]
        for j in images_:
            level = x[j:j + 1]
            for i in range(levels):
                if i:
                    level = F.avg_pool2d(level, kernel_size=2, padding=[s % 2 for s in level.shape[2:]])
                image = pyramid[i][j]
                np.copyto(image, level[0].permute(1, 2, 0).numpy())
                kx, ky = kernels[i]
                mu = mus[i][j]
                cv2.sepFilter2D(image, -1, kx, ky, dst=filtered[i], borderType=cv2.BORDER_REFLECT)
                np.copyto(mu, filtered[i][valid[i]])
                cv2.multiply(image, image, dst=squares[i])
                cv2.sepFilter2D(squares[i], -1, kx, ky, dst=filtered[i], borderType=cv2.BORDER_REFLECT)
                mu_sq = mu * mu
                # sigma^2 + C2/2 = E[x^2] - mu^2 + C2/2
                np.add(np.subtract(filtered[i][valid[i]], mu_sq, out=cs_den[i][j]), c2 / 2, out=cs_den[i][j])
                if i == levels - 1:
                    np.add(mu_sq, c1 / 2, out=lum_den[j])

    w_t = torch.tensor(weights, dtype=torch.float32).view(-1, 1, 1)
    result = torch.ones(n, n, dtype=torch.float32)
    as_torch = [[torch.from_numpy(t[i]) for i in range(levels)] for t in (mus, cs_den)]
    mus_t, cs_den_t = ([[level[j] for j in range(n)] for level in t] for t in as_torch)
    lum_den_t = torch.from_numpy(lum_den)
    pair_kernels = [(kx, 2.0 * ky) for kx, ky in kernels]  # 2 E[xy]: doubling is exact

    def rows(first_images: Sequence[int]) -> None:
        # Per-level work buffers, reused by every pair: on CPU a fresh multi-MB array per
        # element-wise step costs page faults that take longer than the arithmetic.
        prods = [np.empty((hh, ww, c), np.float32) for hh, ww in shapes]
        filts = [np.empty((hh, ww, c), np.float32) for hh, ww in shapes]
        cs_maps = [torch.from_numpy(f)[v] for f, v in zip(filts, valid)]
        dens = [torch.empty_like(m) for m in cs_maps]
        lum = torch.empty_like(cs_maps[-1])
        # The mean over a map is a sum over its rows (one vectorized pass of row additions, ~3x
        # faster than a reduction over both axes of a strided H x W x C view), then over columns.
        row_sums = [torch.empty(m.shape[1], c) for m in cs_maps]
        pixels = [m.shape[0] * m.shape[1] for m in cs_maps]
        terms = torch.empty(levels, batch_size, c)
        for a in first_images:
            for start in range(a + 1, n, batch_size):
                stop = min(n, start + batch_size)
                for k, b in enumerate(range(start, stop)):
                    for i in range(levels):
                        cv2.multiply(pyramid[i][a], pyramid[i][b], dst=prods[i])
                        kx, ky = pair_kernels[i]
                        # 2 E[xy] + C2 (the filter adds C2: one pass fewer) ...
                        cv2.sepFilter2D(prods[i], -1, kx, ky, dst=filts[i], delta=c2,
                                        borderType=cv2.BORDER_REFLECT)
                        # ... - 2 mu_x mu_y = 2 sigma_xy + C2
                        cs_map = cs_maps[i].addcmul_(mus_t[i][a], mus_t[i][b], value=-2)
                        torch.add(cs_den_t[i][a], cs_den_t[i][b], out=dens[i])
                        cs_map.div_(dens[i])
                        if i == levels - 1:
                            torch.mul(mus_t[i][a], mus_t[i][b], out=lum)
                            lum.mul_(2).add_(c1)
                            torch.add(lum_den_t[a], lum_den_t[b], out=dens[i])
                            cs_map.mul_(lum.div_(dens[i]))
                        torch.sum(torch.sum(cs_map, 0, out=row_sums[i]), 0, out=terms[i, k])
                        terms[i, k].div_(pixels[i])
                bs = stop - start
                values = torch.prod(torch.relu(terms[:, :bs]) ** w_t, dim=0).mean(1)
                result[a, start:stop] = values
                result[start:stop, a] = values

    workers = max(1, min(int(workers or torch.get_num_threads()), n))
    previous_cv, previous_torch = cv2.getNumThreads(), torch.get_num_threads()
    cv2.setNumThreads(1)  # every worker thread runs single-threaded kernels
    torch.set_num_threads(1)
    def in_inference_mode(work):
        # Inference and grad modes are thread-local: a worker thread does not inherit its caller's,
        # and writing in place, outside inference mode, to a tensor made inside it is refused.
        # Every thread of this function therefore runs in inference mode, whatever the caller's.
        def run(share):
            with torch.inference_mode():
                return work(share)
        return run

    try:
        if workers == 1:
            in_inference_mode(image_statistics)(range(n))
            in_inference_mode(rows)(range(n - 1))
        else:
            # One thread per share of the images, then of the pairs (OpenCV and ATen release
            # the GIL): on CPU this beats intra-op threading of these small filters.
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(in_inference_mode(image_statistics), [range(w_, n, workers) for w_ in range(workers)]))
                shares = [list(range(w_, n - 1, workers)) for w_ in range(workers)]  # interleaved: balanced
                list(pool.map(in_inference_mode(rows), shares))
    finally:
        cv2.setNumThreads(previous_cv)
        torch.set_num_threads(previous_torch)
    return result  # made in the caller's mode: an ordinary tensor unless the caller is in inference mode


def pairwise_ms_ssim_torch(images, device="cpu", win_size: int = 11, win_sigma: float = 1.5,
                           k: tuple[float, float] = (0.01, 0.03), weights: Sequence[float] | None = None,
                           memory_mb: int | None = None):
    """:func:`pairwise_ms_ssim` in torch, on any device: the same definition, batched for a GPU.

    The same split as the OpenCV path: the pyramid, the filtered means and the per-image parts of
    the SSIM fractions once per image; per pair only the product, its filtered mean and the
    fraction. Pairs go through in batches sized so one batch's maps stay within about ``memory_mb``
    (default 1024 on a GPU, 32 on a CPU, where maps that stay in cache are 3x faster; each filter
    is two depthwise 1-D convolutions, valid, like pytorch_msssim's). Returns the N x N matrix on
    the CPU, float32. On a CPU the OpenCV path is faster; this one is for CUDA.
    """
    import torch
    from torch.nn import functional as F

    # One memory layout whatever the caller's (an NHWC-strided view picks other convolution kernels
    # and so other float roundings): the same images give the same bits.
    x = _image_batch(images).contiguous()
    n, c, h, w = x.shape
    weights = _checked_options(h, w, win_size, win_sigma, k, weights)
    device = torch.device(device)
    if memory_mb is None:
        memory_mb = 1024 if device.type == "cuda" else 32
    check_number("memory_mb", memory_mb, 1, integer=True)
    levels = len(weights)
    c1, c2 = k[0] ** 2, k[1] ** 2
    g = _gauss_1d(win_size, win_sigma).to(device)
    taps_h = g.view(1, 1, -1, 1).expand(c, 1, -1, 1).contiguous()
    taps_w = g.view(1, 1, 1, -1).expand(c, 1, 1, -1).contiguous()

    def blur(t):
        # Valid filtering along H, then W; an axis shorter than the window is left unfiltered.
        if t.shape[2] >= win_size:
            t = F.conv2d(t, taps_h, groups=c)
        if t.shape[3] >= win_size:
            t = F.conv2d(t, taps_w, groups=c)
        return t

    result = torch.ones(n, n, dtype=torch.float32)
    if n == 1:
        return result
    with torch.inference_mode():
        level = x.to(device)
        pyramid, mus, cs_den = [], [], []
        for i in range(levels):
            if i:
                level = F.avg_pool2d(level, kernel_size=2, padding=[s % 2 for s in level.shape[2:]])
            mu = blur(level)
            pyramid.append(level)
            mus.append(mu)
            cs_den.append(blur(level * level) - mu * mu + c2 / 2)  # sigma^2 + C2/2, per image
        lum_den = mus[-1] * mus[-1] + c1 / 2
        w_t = torch.tensor(weights, dtype=torch.float32, device=device).view(-1, 1, 1)
        # A pair's maps at the first level: the product, its filtered copies and the fraction,
        # about five full-size float32 maps; the coarser levels add a third.
        per_pair = 5 * 4 * c * h * w * 4 / 3
        batch = max(1, int(memory_mb * 2 ** 20 // per_pair))
        ia, ib = torch.triu_indices(n, n, 1, device=device)
        for start in range(0, len(ia), batch):
            a, b = ia[start:start + batch], ib[start:start + batch]
            terms = []
            for i in range(levels):
                cross = blur(pyramid[i][a] * pyramid[i][b])
                mu_ab = mus[i][a] * mus[i][b]
                cs_map = (2 * (cross - mu_ab) + c2) / (cs_den[i][a] + cs_den[i][b])
                if i == levels - 1:
                    cs_map = cs_map * (2 * mu_ab + c1) / (lum_den[a] + lum_den[b])
                terms.append(cs_map.flatten(2).mean(-1))
            values = torch.prod(torch.relu(torch.stack(terms)) ** w_t, dim=0).mean(1).float().cpu()
            a, b = a.cpu(), b.cpu()
            result[a, b] = values
            result[b, a] = values
    return result  # made outside inference mode: an ordinary tensor


def ms_ssim_device(name: str) -> str:
    """Which path computes all-pairs MS-SSIM: 'auto' = the torch path on CUDA when available, else
    the OpenCV path ('cpu'); 'cpu' = the OpenCV path; any other torch device string = the torch
    path there (so 'cuda:1', or a CPU-side check of the torch path with 'torch-cpu')."""
    import torch

    if name == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if name in ("cpu", "torch-cpu"):
        return name
    try:
        torch.device(name)
    except (RuntimeError, TypeError) as e:
        raise InputError("surroundings.device", f"is not a torch device string: {name!r} ({e})") from None
    return name


def all_pairs_ms_ssim(images, device: str = "cpu", **kwargs):
    """All-pairs MS-SSIM on the path ``device`` names (:func:`ms_ssim_device`): the OpenCV path
    for 'cpu', the torch path for any other device. The values agree to ~1e-6."""
    where = ms_ssim_device(device)
    if where == "cpu":
        return pairwise_ms_ssim(images, **kwargs)
    return pairwise_ms_ssim_torch(images, device="cpu" if where == "torch-cpu" else where, **kwargs)
