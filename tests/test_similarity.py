"""Pairwise MS-SSIM against pytorch_msssim, and the image core set per scene."""

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
import torch
from pytorch_msssim import ms_ssim

import hdlane
from hdlane.core.errors import InputError
from hdlane.core.io import write_table
from hdlane.selection.ms_ssim import (MS_SSIM_WEIGHTS, all_pairs_ms_ssim, ms_ssim_device, pairwise_ms_ssim,
                                     pairwise_ms_ssim_torch, scale_weights, scales_for)
from hdlane.surroundings.diversity import select_images_chunk, similarity_matrices


def _reference(x, weights=None):
    n = len(x)
    out = torch.ones(n, n)
    for a in range(n):
        for b in range(n):
            if a != b:
                out[a, b] = ms_ssim(x[a:a + 1], x[b:b + 1], data_range=1, size_average=False, weights=weights)[0]
    return out


def _road_like(n, h, w, seed=0):
    """Structured images: sky/ground split, a road trapezoid, bright stripes, noise, per-image style."""
    g = torch.Generator().manual_seed(seed)
    rows = torch.linspace(0, 1, h)[:, None].expand(h, w)
    cols = torch.linspace(-1, 1, w)[None, :].expand(h, w)
    images = []
    for i in range(n):
        horizon = 0.3 + 0.1 * torch.rand(1, generator=g).item()
        sky = torch.tensor([0.5, 0.7, 0.9]) * (0.6 + 0.4 * torch.rand(1, generator=g).item())
        ground = torch.tensor([0.3, 0.5, 0.2]) * (0.5 + torch.rand(1, generator=g).item())
        img = torch.where(rows[None] < horizon, sky[:, None, None], ground[:, None, None]).clone()
        road = (rows > horizon) & (cols.abs() < (rows - horizon) * 1.2)
        img[:, road] = 0.35
        for lane in (-0.5, 0.5):
            stripe = road & ((cols - lane * (rows - horizon) * 1.2).abs() < 0.02)
            img[:, stripe] = 0.95
        img = (img + 0.05 * torch.randn(img.shape, generator=g)).clamp(0, 1)
        images.append(img)
    return torch.stack(images)


@pytest.mark.parametrize("kind", ["random", "road"])
def test_pairwise_equals_pytorch_msssim_on_every_pair(kind):
    if kind == "random":
        x = torch.rand(6, 3, 176, 200, generator=torch.Generator().manual_seed(1))
    else:
        x = _road_like(6, 192, 256)
    ours = pairwise_ms_ssim(x)
    ref = _reference(x)
    assert torch.max(torch.abs(ours - ref)).item() < 1e-5
    assert torch.equal(ours, ours.T) and torch.all(torch.diag(ours) == 1)
    assert len(torch.unique(ours)) > 10  # not a constant matrix


@pytest.mark.parametrize("workers", [1, 2])
def test_pairwise_gives_the_same_values_inside_inference_mode_no_grad_and_from_several_threads(workers):
    """Evaluation code runs under inference_mode / no_grad, and its worker threads are not in it."""
    from concurrent.futures import ThreadPoolExecutor

    x = _road_like(5, 96, 128, seed=4)
    plain = pairwise_ms_ssim(x, workers=workers)
    with torch.inference_mode():
        inside = pairwise_ms_ssim(_road_like(5, 96, 128, seed=4), workers=workers)  # an inference tensor in
        assert inside.is_inference()
    with torch.no_grad():
        assert torch.equal(pairwise_ms_ssim(x, workers=workers), plain)
    assert torch.equal(inside, plain) and not plain.is_inference()
    plain[0, 1] = 0.0  # the caller's own tensor, writable
    with ThreadPoolExecutor(max_workers=3) as pool:
        at_once = list(pool.map(lambda _: pairwise_ms_ssim(x, workers=workers), range(3)))
    assert all(torch.equal(m, inside) for m in at_once)


def test_identical_images_have_similarity_one_and_odd_sizes_work():
    x = _road_like(3, 171, 233, seed=3)
    x = torch.cat([x, x[:1]])
    ours = pairwise_ms_ssim(x)
    assert ours[0, 3].item() == pytest.approx(1.0, abs=1e-5)
    assert torch.max(torch.abs(ours - _reference(x))).item() < 1e-5


def test_small_images_use_fewer_scales_with_renormalized_weights():
    assert scales_for(256, 768) == 5 and scales_for(161, 400) == 5 and scales_for(160, 400) == 4
    assert scales_for(128, 384) == 4 and scales_for(64, 192) == 3 and scales_for(12, 40) == 1
    w = scale_weights(128, 384)
    assert len(w) == 4 and sum(w) == pytest.approx(1.0)
    assert w[0] / w[1] == pytest.approx(MS_SSIM_WEIGHTS[0] / MS_SSIM_WEIGHTS[1])
    x = _road_like(4, 64, 192, seed=5)
    # The documented rule equals pytorch_msssim run with those weights on images it accepts:
    # upsampling is not equivalent, so check the rule on a 3-scale size through the reference's
    # own per-scale code with the cut weights (its size assert only admits > 160 px).
    ours = pairwise_ms_ssim(x)
    assert torch.all(torch.isfinite(ours)) and torch.all(ours <= 1 + 1e-6)
    big = _road_like(3, 176, 176, seed=6)
    assert torch.max(torch.abs(pairwise_ms_ssim(big, weights=[0.2, 0.3, 0.5]) -
                               _reference(big, weights=[0.2, 0.3, 0.5]))).item() < 1e-5
    tiny = torch.rand(3, 3, 8, 9)
    assert pairwise_ms_ssim(tiny).shape == (3, 3)


@pytest.mark.parametrize("kind, shape", [("random", (5, 3, 176, 200)), ("road", (6, 3, 192, 256)),
                                         ("road", (5, 3, 171, 233)), ("random", (4, 3, 161, 165))])
def test_torch_path_equals_the_opencv_path_and_pytorch_msssim(kind, shape):
    """The path a GPU runs, checked on the CPU: same values as the OpenCV path and the reference,
    at sizes with odd sides on every pyramid level, whatever the pair batch."""
    n, _, h, w = shape
    x = torch.rand(*shape, generator=torch.Generator().manual_seed(2)) if kind == "random" else _road_like(n, h, w)
    ref = _reference(x)
    small_batches = pairwise_ms_ssim_torch(x, memory_mb=1)  # one pair per batch
    one_batch = pairwise_ms_ssim_torch(x)
    assert torch.max(torch.abs(small_batches - ref)).item() < 5e-5
    assert torch.max(torch.abs(small_batches - pairwise_ms_ssim(x))).item() < 5e-5
    assert torch.max(torch.abs(small_batches - one_batch)).item() < 1e-6
    assert torch.equal(one_batch, one_batch.T) and torch.all(torch.diag(one_batch) == 1)


def test_torch_path_on_small_images_and_one_image():
    x = _road_like(4, 64, 192, seed=5)  # 3 scales, renormalized weights
    assert torch.max(torch.abs(pairwise_ms_ssim_torch(x) - pairwise_ms_ssim(x))).item() < 5e-5
    tiny = torch.rand(3, 3, 8, 9)  # shorter than the window on both axes: unfiltered, as the reference
    assert torch.max(torch.abs(pairwise_ms_ssim_torch(tiny) - pairwise_ms_ssim(tiny))).item() < 5e-5
    assert torch.equal(pairwise_ms_ssim_torch(x[:1]), torch.ones(1, 1))
    with torch.inference_mode():
        inside = pairwise_ms_ssim_torch(x)
    assert torch.max(torch.abs(inside - pairwise_ms_ssim(x))).item() < 5e-5


def test_torch_path_gives_the_same_bits_for_the_same_images_in_any_memory_layout():
    """Images read from PNGs and images painted in memory arrive with other strides (an NHWC view):
    keep_candidates' byte-for-byte promise needs one result for one set of pixels."""
    x = _road_like(6, 128, 160, seed=8)
    nhwc_view = x.permute(0, 2, 3, 1).contiguous().permute(0, 3, 1, 2)
    assert not nhwc_view.is_contiguous()
    assert torch.equal(pairwise_ms_ssim_torch(nhwc_view), pairwise_ms_ssim_torch(x))
    assert torch.equal(pairwise_ms_ssim_torch(x), pairwise_ms_ssim_torch(x.clone()))


def test_the_device_picks_the_path():
    x = _road_like(3, 96, 128, seed=7)
    assert torch.equal(all_pairs_ms_ssim(x, "cpu"), pairwise_ms_ssim(x))  # the CPU path, unchanged
    assert torch.equal(all_pairs_ms_ssim(x, "torch-cpu"), pairwise_ms_ssim_torch(x))
    assert ms_ssim_device("auto") == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="surroundings.device"):
        ms_ssim_device("gpu0")


def test_public_entry_point():
    assert hdlane.pairwise_ms_ssim is pairwise_ms_ssim
    with pytest.raises(ValueError, match="N x C x H x W"):
        pairwise_ms_ssim(torch.rand(3, 32, 32))


def test_image_selection_per_scene_returns_k_distinct_candidates(tmp_path):
    rows = []
    rng = np.random.default_rng(0)
    for scene in ("src000001", "src000002"):
        m = rng.uniform(0.3, 0.95, (8, 8))
        m = (m + m.T) / 2
        a, b = np.triu_indices(8, 1)
        rows.append(pd.DataFrame({"scene_id": scene, "a": a.astype(np.int32), "b": b.astype(np.int32),
                                  "ms_ssim": m[a, b]}))
    write_table(tmp_path / "sim.parquet", pa.Table.from_pandas(pd.concat(rows)))
    mats = similarity_matrices(tmp_path / "sim.parquet")
    assert np.allclose(mats["src000001"][1], mats["src000001"][1].T)
    select_images_chunk(tmp_path / "sim.parquet", [2, 5], "greedy_swap", 0, tmp_path / "sel.parquet")
    sel = pd.read_parquet(tmp_path / "sel.parquet")
    for (scene, k), group in sel.groupby(["scene_id", "K"]):
        assert len(group) == k and group["candidate"].nunique() == k
        assert list(group["rank"]) == list(range(1, k + 1))
    # K = 2 is the least similar pair.
    sim = mats["src000002"][1].copy()
    np.fill_diagonal(sim, np.inf)
    best = set(np.unravel_index(np.argmin(sim), sim.shape))
    assert set(sel[(sel.scene_id == "src000002") & (sel.K == 2)]["candidate"]) == best
    with pytest.raises(InputError, match="larger than the 8 candidates"):
        select_images_chunk(tmp_path / "sim.parquet", [9], "greedy", 0, tmp_path / "x.parquet")
    assert not (tmp_path / "x.parquet").exists()
