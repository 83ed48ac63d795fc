"""GPU training paths on the CPU: fp16 with a gradient scaler (the CUDA fallback where a GPU lacks
bf16) — the precision auto picks, the scaler's skip-and-back-off on overflow, both trainers taking
fp16 steps — data-loader workers building the detector's batches, and a set too large to hold decoded per batch."""

import numpy as np
import pytest
import torch

from hdlane.core.registry import autocast, grad_scaler, resolve_precision, scaled_step


def test_auto_is_fp16_on_a_cuda_gpu_without_bf16_and_bf16_with_it(monkeypatch):
    cuda = torch.device("cuda")  # a device object needs no GPU
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda *a, **k: False)
    assert resolve_precision("auto", cuda) == "fp16"
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda *a, **k: True)
    assert resolve_precision("auto", cuda) == "bf16"
    assert resolve_precision("fp16", torch.device("cpu")) == "fp16"  # given: taken as is


def test_the_scaler_is_on_for_fp16_only_and_skips_a_step_whose_gradients_overflow():
    cpu = torch.device("cpu")
    assert not grad_scaler(cpu, "bf16").is_enabled() and not grad_scaler(cpu, "fp32").is_enabled()
    scaler = grad_scaler(cpu, "fp16")
    assert scaler.is_enabled()
    w = torch.nn.Parameter(torch.ones(3))
    opt = torch.optim.SGD([w], lr=0.1)
    start = scaler.get_scale()
    scaled_step((w * float("inf")).sum(), opt, scaler)  # an overflowing step: skipped, scale backs off
    scaler.update()
    assert torch.equal(w.detach(), torch.ones(3)) and scaler.get_scale() < start
    opt.zero_grad()
    scaled_step((w * 2.0).sum(), opt, scaler)  # a finite one: taken, gradients unscaled first
    scaler.update()
    assert torch.allclose(w.detach(), torch.full((3,), 0.8))
    off = grad_scaler(cpu, "fp32")  # disabled: a plain backward and step
    opt.zero_grad()
    scaled_step((w * 1.0).sum(), opt, off)
    assert torch.allclose(w.detach(), torch.full((3,), 0.7))


def test_fp16_autocast_computes_convolutions_in_fp16():
    conv = torch.nn.Conv2d(3, 4, 3)
    with autocast(torch.device("cpu"), "fp16"):
        out = conv(torch.rand(1, 3, 8, 8))
    assert out.dtype == torch.float16


def test_a_detector_trains_and_resumes_in_fp16_with_its_loss_scale(tmp_path, capsys):
    from test_ganet import _road_set

    from hdlane.detector.train import train_detector

    manifest, val = _road_set(tmp_path / "set", n=6, h=32, w=96)
    cfg = dict(name="erfnet", width=0.25, input_width=96, input_height=32, steps=4, batch_size=2, optimizer="adam",
               lr=0.002, momentum=0.9, weight_decay=1e-4, poly_power=0.9, warmup_steps=1, background_weight=0.4,
               existence_weight=0.1, rotation_deg=0.0, flip_probability=0.0, device="cpu", precision="fp16",
               channels_last=False, val_every=2)
    post = {"existence_threshold": 0.5, "point_threshold": 0.3}
    stopped = train_detector(manifest, cfg, 0, tmp_path / "m.pt", tmp_path / "ck", val, post, 0.0, stop_after_steps=2)
    assert stopped["interrupted_after_step"] == 2
    (latest,) = (tmp_path / "ck").glob("*/latest.pt")
    saved = torch.load(latest, weights_only=True)
    assert saved["scaler"]["scale"] > 0  # the loss scale travels with the run
    summary = train_detector(manifest, cfg, 0, tmp_path / "m.pt", tmp_path / "ck", val, post, 0.0)
    assert "resuming from" in capsys.readouterr().out
    assert summary["precision"] == "fp16" and all(np.isfinite(h["loss"]) for h in summary["history"] if h["loss"])


@pytest.mark.parametrize("name", ["oasis", "pix2pixhd"])
def test_a_gan_step_in_fp16_updates_both_networks_through_one_scaler(name):
    from hdlane.generator import build_generator
    from hdlane.generator.steps import gan_step

    torch.manual_seed(0)
    kwargs = dict(n_classes=5, width=64, height=32, channels=8, z_dim=4)
    kwargs.update(dict(n_blocks=3, spade_hidden=8, d_channels=[8, 8, 16]) if name == "oasis" else
                  dict(n_blocks=1, n_downsample=2, d_channels=[8, 16], n_discriminators=1))
    g, d = build_generator(name, **kwargs)
    ema = build_generator(name, **kwargs)[0]
    opt_g, opt_d = torch.optim.Adam(g.parameters(), 1e-3), torch.optim.Adam(d.parameters(), 1e-3)
    before_g = [p.detach().clone() for p in g.parameters()]
    before_d = [p.detach().clone() for p in d.parameters()]
    labels = torch.zeros(2, 32, 64, dtype=torch.long)
    labels[:, 16:, 20:22] = 1
    real = torch.rand(2, 3, 32, 64) * 2 - 1
    z = torch.randn(2, *g.noise_shape())
    scaler = grad_scaler(torch.device("cpu"), "fp16")
    start = scaler.get_scale()
    # The first steps at the initial scale (65536) may overflow in fp16: those are skipped and the
    # scale backs off, as on a GPU; within a few iterations both networks take steps.
    for it in range(8):
        losses = gan_step(g, d, ema, opt_g, opt_d, real, labels, z, torch.Generator().manual_seed(it), it, 1.0,
                          0.999, precision="fp16", scaler=scaler)
        assert all(np.isfinite(v) for v in losses.values())
    assert 0 < scaler.get_scale() <= start
    assert any(not torch.equal(a, b) for a, b in zip(before_g, g.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(before_d, d.parameters()))


def test_loader_workers_build_the_batches_the_training_process_would(tmp_path):
    """Two worker processes give the same weights as batches built in the training process, and
    a run stopped and resumed with workers the same weights as one uninterrupted run."""
    from test_ganet import _road_set

    from hdlane.detector.train import train_detector

    manifest, val = _road_set(tmp_path / "set", n=6, h=32, w=96)
    cfg = dict(name="erfnet", width=0.25, input_width=96, input_height=32, steps=4, batch_size=2, optimizer="adam",
               lr=0.002, momentum=0.9, weight_decay=1e-4, poly_power=0.9, warmup_steps=1, background_weight=0.4,
               existence_weight=0.1, rotation_deg=3.0, flip_probability=0.5, device="cpu", precision="fp32",
               channels_last=False, val_every=2, augment=["photometric"])
    post = {"existence_threshold": 0.5, "point_threshold": 0.3}
    train_detector(manifest, cfg, 0, tmp_path / "here.pt", tmp_path / "ck0", val, post, 0.0)
    train_detector(manifest, cfg, 0, tmp_path / "workers.pt", tmp_path / "ck2", val, post, 0.0, loader_workers=2)
    train_detector(manifest, cfg, 0, tmp_path / "r.pt", tmp_path / "ckr", val, post, 0.0, loader_workers=2,
                   stop_after_steps=1)
    train_detector(manifest, cfg, 0, tmp_path / "resumed.pt", tmp_path / "ckr", val, post, 0.0, loader_workers=2)
    here = torch.load(tmp_path / "here.pt", weights_only=True)["model"]
    for other in ("workers.pt", "resumed.pt"):
        weights = torch.load(tmp_path / other, weights_only=True)["model"]
        assert all(torch.equal(here[k], weights[k]) for k in here), other


def test_a_set_over_the_cache_limit_is_decoded_per_batch_into_the_same_weights(tmp_path, capsys):
    """A training set larger than image_cache_gb is not held in memory (nor cached on disk): its
    images are decoded as each batch is built, here in two workers, into the batches, and so the
    weights, of the in-memory run."""
    from test_ganet import _road_set

    from hdlane.detector.data import DecodedImages, load_cached
    from hdlane.detector.train import train_detector

    manifest, val = _road_set(tmp_path / "set", n=6, h=32, w=96)
    held = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.1)
    lazy = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.1, max_bytes=held["images"].nbytes)
    assert isinstance(lazy["images"], DecodedImages) and lazy["images"].shape == held["images"].shape
    for key in ("images", "labels"):
        assert np.array_equal(lazy[key][np.array([4, 1])], held[key][[4, 1]])
        assert np.array_equal(lazy[key][1:3], held[key][1:3]) and np.array_equal(lazy[key][5], held[key][5])
    cfg = dict(name="erfnet", width=0.25, input_width=96, input_height=32, steps=3, batch_size=2, optimizer="adam",
               lr=0.002, momentum=0.9, weight_decay=1e-4, poly_power=0.9, warmup_steps=1, background_weight=0.4,
               existence_weight=0.1, rotation_deg=3.0, flip_probability=0.5, device="cpu", precision="fp32",
               channels_last=False, val_every=2)
    post = {"existence_threshold": 0.5, "point_threshold": 0.3}
    train_detector(manifest, cfg, 0, tmp_path / "held.pt", tmp_path / "ck0", val, post, 0.0)
    for cache in (manifest.parent / "cache").glob("*.npz"):
        cache.unlink()
    capsys.readouterr()
    train_detector(manifest, cfg, 0, tmp_path / "decoded.pt", tmp_path / "ck1", val, post, 0.0, loader_workers=2,
                   image_cache_gb=0)
    assert "decoding each batch's images as it is built" in capsys.readouterr().out
    assert not list((manifest.parent / "cache").glob(f"{manifest.stem}-*.npz"))
    held_w = torch.load(tmp_path / "held.pt", weights_only=True)["model"]
    decoded_w = torch.load(tmp_path / "decoded.pt", weights_only=True)["model"]
    assert all(torch.equal(held_w[k], decoded_w[k]) for k in held_w)
