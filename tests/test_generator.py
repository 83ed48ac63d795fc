"""The surroundings generator: shapes, learning, determinism of synthesis, resumable training."""

import json

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
import torch
from torch import nn

from hdlane.core.schema import with_section_defaults
from hdlane.core.errors import InputError
from hdlane.generator import build_generator, known_generators, load_generator
from hdlane.generator.inputs import load_label, one_hot
from hdlane.generator.synthesize import candidate_seed, synthesize_chunk, synthesize_images
from hdlane.generator.losses import class_balanced_ce, labelmix_mask
from hdlane.generator.steps import gan_step
from hdlane.generator.train import train_generator, training_batch
from hdlane.core.io import write_png, write_table

TINY = dict(name="oasis", width=64, height=32, channels=2, n_blocks=3, z_dim=8, spade_hidden=8, spatial_noise=False,
            d_channels=[8, 8, 16], device="cpu", lr_g=4e-4, lr_d_factor=4.0, batch_size=2, iterations=4,
            lambda_labelmix=5.0, ema_decay=0.999, bn_refresh_batches=2, log_every=1, sample_every=2,
            checkpoint_every=2, keep_every=2)


def _label(h, w, shift=0):
    label = np.zeros((h, w), np.uint8)
    for slot, x0 in zip((1, 2, 3, 4), (0.15, 0.4, 0.6, 0.85)):
        for row in range(h // 3, h):
            x = int((x0 + (x0 - 0.5) * (row - h / 3) / h) * w) + shift
            label[row, max(0, x - 1):x + 1] = slot
    return label


@pytest.fixture()
def source_pairs(tmp_path):
    """Six photo/mask pairs in the source photo index layout."""
    rng = np.random.default_rng(0)
    rows = []
    for i in range(6):
        label = _label(64, 128, shift=i)
        photo = np.full((64, 128, 3), 90, np.uint8)
        photo[: 20] = (200, 160, 120)
        photo[label > 0] = 230
        photo = np.clip(photo + rng.normal(0, 3, photo.shape), 0, 255).astype(np.uint8)
        write_png(tmp_path / f"p{i}.png", photo)
        write_png(tmp_path / f"m{i}.png", label)
        rows.append({"frame_id": f"src{i:06d}", "photo": f"p{i}.png", "mask": f"m{i}.png"})
    write_table(tmp_path / "photos.parquet", pa.Table.from_pandas(pd.DataFrame(rows)))
    return tmp_path / "photos.parquet"


@pytest.mark.parametrize("size,blocks", [((64, 32), 3), ((192, 64), 4), ((384, 128), 5), ((768, 256), 6)])
def test_generator_and_discriminator_shapes(size, blocks):
    w, h = size
    g, d = build_generator("oasis", n_classes=5, width=w, height=h, channels=1, n_blocks=blocks, z_dim=4,
                           spade_hidden=4, d_channels=[4, 4, 8])
    labels = torch.nn.functional.one_hot(torch.from_numpy(_label(h, w)).long(), 5).permute(2, 0, 1)[None].float()
    with torch.no_grad():
        img = g(labels.expand(2, -1, -1, -1))
        logits = d(img)
    assert img.shape == (2, 3, h, w) and img.abs().max() <= 1
    assert logits.shape == (2, 6, h, w)


def test_registry_and_bad_sizes():
    assert "oasis" in known_generators()
    with pytest.raises(InputError, match="unknown model .nope."):
        build_generator("nope", n_classes=5, width=64, height=32)
    with pytest.raises(ValueError, match="multiples"):
        build_generator("oasis", n_classes=5, width=100, height=32, n_blocks=4)


def test_spatial_noise_has_a_field_per_image():
    g, _ = build_generator("oasis", n_classes=5, width=64, height=32, channels=1, n_blocks=3, z_dim=4,
                           spade_hidden=4, spatial_noise=True)
    assert g.noise_shape() == (4, 8, 16)


def test_class_balanced_ce_weights_rare_lanes_up():
    """A wrong lane pixel costs as much as all wrong background pixels together."""
    labels = torch.zeros(1, 4, 4, dtype=torch.long)
    labels[0, 0, 0] = 1
    logits = torch.zeros(1, 6, 4, 4)
    logits[:, 1] = 5.0  # predicts "background" (class index 1) everywhere
    loss = class_balanced_ce(logits, labels)
    per_pixel = torch.nn.functional.cross_entropy(logits, labels + 1, reduction="none")[0]
    # weights: background 16 / (2 * 15), lane 16 / (2 * 1)
    expected = (per_pixel[labels[0] == 0].sum() * 16 / 30 + per_pixel[0, 0] * 8) / 16
    assert loss.item() == pytest.approx(expected.item(), rel=1e-6)


def test_labelmix_mask_is_constant_per_class():
    labels = torch.from_numpy(np.stack([_label(32, 64), _label(32, 64, 3)])).long()
    mask = labelmix_mask(labels, torch.Generator().manual_seed(0))
    for b in range(2):
        for c in torch.unique(labels[b]):
            values = torch.unique(mask[b, 0][labels[b] == c])
            assert len(values) == 1 and values.item() in (0.0, 1.0)


def test_training_batches_flip_images_with_their_slots_mirrored():
    """A flipped pair is the mirror image of its photo, and its lanes still run 1..4 left to right."""
    source = _label(32, 64, shift=3)  # asymmetric: a flip moves the lanes
    labels = np.stack([source] * 4)
    ramp = np.tile(np.arange(0, 256, 4, dtype=np.uint8), (32, 1))  # x ramp: rises unless flipped
    images = np.stack([np.dstack([ramp, ramp, ramp])] * 4)
    seen = set()
    for it in range(6):
        real, lab, _, _ = training_batch(images, labels, it, 0, 4, (4,), "cpu")
        for img, lab_one in zip(real.numpy(), lab.numpy()):
            flipped = bool(img[0, 0, 0] > img[0, 0, -1])
            seen.add(flipped)
            assert np.array_equal((lab_one[:, ::-1] if flipped else lab_one) > 0, source > 0)
            bottom = lab_one[len(lab_one) // 2]  # every lane is in the image there
            order = [int(v) for v in bottom[bottom > 0]]
            assert order == sorted(order) and set(order) == {1, 2, 3, 4}
    assert seen == {True, False}


def test_training_steps_update_both_networks_and_lower_the_loss():
    """On one fixed tiny batch, the trainer's update step changes G, D and the EMA copy and
    lowers D's real-image loss."""
    torch.manual_seed(0)
    g, d = build_generator("oasis", n_classes=5, width=64, height=32, channels=2, n_blocks=3, z_dim=4,
                           spade_hidden=8, d_channels=[8, 8, 16])
    ema = build_generator("oasis", n_classes=5, width=64, height=32, channels=2, n_blocks=3, z_dim=4,
                          spade_hidden=8, d_channels=[8, 8, 16])[0]
    ema.load_state_dict(g.state_dict())
    labels = torch.from_numpy(np.stack([_label(32, 64), _label(32, 64, 2)])).long()
    real = torch.where(labels[:, None] > 0, 0.9, -0.3).float().expand(-1, 3, -1, -1).contiguous()
    opt_g = torch.optim.Adam(g.parameters(), lr=1e-3, betas=(0.0, 0.999))
    opt_d = torch.optim.Adam(d.parameters(), lr=4e-3, betas=(0.0, 0.999))
    g0 = [p.detach().clone() for p in g.parameters()]
    d0 = [p.detach().clone() for p in d.parameters()]
    e0 = [p.detach().clone() for p in ema.parameters()]
    first = class_balanced_ce(d(real), labels).item()
    for it in range(8):
        gen = torch.Generator().manual_seed(it)
        z = torch.randn(2, *g.noise_shape(), generator=gen)
        losses = gan_step(g, d, ema, opt_g, opt_d, real, labels, z, gen, it, lambda_labelmix=5.0, ema_decay=0.999)
        assert set(losses) == {"loss_g", "loss_d_real", "loss_d_fake"} and all(np.isfinite(list(losses.values())))
    assert any(not torch.equal(a, b) for a, b in zip(g0, g.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(d0, d.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(e0, ema.parameters()))
    assert class_balanced_ce(d(real), labels).item() < first
    assert one_hot(labels).shape == (2, 5, 32, 64)


def _has_spectral_norm(net):
    return any(hasattr(m, "parametrizations") for m in net.modules() if isinstance(m, torch.nn.Conv2d))


@pytest.mark.parametrize("networks", [["generator", "discriminator"], ["generator"], []])
def test_spectral_norm_is_on_the_networks_named_and_a_model_without_it_loads_and_paints(networks, source_pairs,
                                                                                        tmp_path):
    g, d = build_generator("oasis", n_classes=5, width=64, height=32, channels=2, n_blocks=3, z_dim=4,
                           spade_hidden=8, d_channels=[8, 8, 16], spectral_norm=networks)
    assert _has_spectral_norm(g) == ("generator" in networks)
    assert _has_spectral_norm(d) == ("discriminator" in networks)
    # The choice is recorded in the model file, so its state dict (weight vs. parametrized weight) loads.
    train_generator(source_pairs, {**TINY, "spectral_norm": networks}, 0, tmp_path / "g.pt", tmp_path / "ck")
    loaded, cfg = load_generator(tmp_path / "g.pt")
    assert _has_spectral_norm(loaded) == ("generator" in networks) and cfg["spectral_norm"] == networks
    images = synthesize_images(loaded, load_label(source_pairs.parent / "m0.png", 64, 32), [1, 2])
    assert images.shape == (2, 32, 64, 3) and not np.array_equal(images[0], images[1])


def test_train_resume_restores_optimizer_state(source_pairs, tmp_path):
    ck = tmp_path / "ck"
    out = train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck, stop_after_iterations=2)
    assert out["interrupted_after_iteration"] == 2 and not (tmp_path / "a.pt").exists()
    latest = next(ck.glob("*/latest.pt"))
    saved = torch.load(latest, weights_only=True)
    assert saved["iteration"] == 2 and saved["opt_g"]["state"] and saved["opt_d"]["state"]
    # Resuming loads that optimizer state: a resumed run equals an uninterrupted one.
    train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck)
    train_generator(source_pairs, TINY, 0, tmp_path / "b.pt", tmp_path / "ck_b")
    a = torch.load(tmp_path / "a.pt", weights_only=True)["ema"]
    b = torch.load(tmp_path / "b.pt", weights_only=True)["ema"]
    assert all(torch.allclose(a[k].float(), b[k].float(), atol=1e-5) for k in a)
    assert any(p.name.startswith("iter_") for p in latest.parent.iterdir())
    assert list((latest.parent / "samples").glob("iter_*.png"))


def _repaint_photos(photos_index, seed):
    """Other photos at the same paths (same index bytes): the source drive changed, its frames did not."""
    rng = np.random.default_rng(seed)
    base = photos_index.parent
    for path in sorted(base.glob("p*.png")):
        photo = cv2.imread(str(path))
        write_png(path, np.clip(photo.astype(int) + rng.integers(-40, 40, 3), 0, 255).astype(np.uint8))


def test_a_rerun_on_other_photos_trains_afresh_and_equals_a_fresh_run(source_pairs, tmp_path, capsys):
    ck = tmp_path / "ck"
    train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck)
    (old_folder,) = [p.parent for p in ck.glob("*/latest.pt")]
    index = source_pairs.read_bytes()
    _repaint_photos(source_pairs, 1)
    assert source_pairs.read_bytes() == index
    capsys.readouterr()
    second = train_generator(source_pairs, TINY, 0, tmp_path / "b.pt", ck)
    log = capsys.readouterr().out
    assert "resuming from" not in log and f"not resuming {old_folder}: made with other training data" in log
    assert [h["iteration"] for h in second["history"]] == [1, 2, 3, 4] and not old_folder.exists()
    train_generator(source_pairs, TINY, 0, tmp_path / "fresh.pt", tmp_path / "ck_fresh")
    a, b, f = (torch.load(tmp_path / n, weights_only=True)["ema"] for n in ("a.pt", "b.pt", "fresh.pt"))
    assert all(torch.equal(b[k], f[k]) for k in f)  # the new photos' generator, bit for bit
    assert not all(torch.equal(a[k], b[k]) for k in a)
    # An interrupted run on the new photos still resumes on them.
    train_generator(source_pairs, TINY, 0, tmp_path / "c.pt", tmp_path / "ck_c", stop_after_iterations=2)
    train_generator(source_pairs, TINY, 0, tmp_path / "c.pt", tmp_path / "ck_c")
    assert "resuming from" in capsys.readouterr().out
    c = torch.load(tmp_path / "c.pt", weights_only=True)["ema"]
    assert all(torch.allclose(c[k].float(), f[k].float(), atol=1e-5) for k in f)


def test_a_rerun_after_the_masks_changed_trains_afresh(source_pairs, tmp_path, capsys):
    ck = tmp_path / "ck"
    train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck, stop_after_iterations=2)
    write_png(source_pairs.parent / "m0.png", _label(64, 128, shift=9))
    capsys.readouterr()
    out = train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck)
    assert "other training data" in capsys.readouterr().out and out["history"][0]["iteration"] == 1


def test_checkpoint_from_another_config_is_refused(source_pairs, tmp_path):
    ck = tmp_path / "ck"
    train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck, stop_after_iterations=1)
    latest = next(ck.glob("*/latest.pt"))
    state = torch.load(latest, weights_only=True)
    state["config"] = json.dumps({"other": 1})
    torch.save(state, latest)
    with pytest.raises(InputError, match="another generator training config"):
        train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck)


def test_synthesis_same_seed_same_image(source_pairs, tmp_path):
    train_generator(source_pairs, TINY, 0, tmp_path / "g.pt", tmp_path / "ck")
    g, cfg = load_generator(tmp_path / "g.pt")  # weights_only=True inside
    label = load_label(source_pairs.parent / "m0.png", cfg["width"], cfg["height"])
    a = synthesize_images(g, label, [1, 2, 3])
    b = synthesize_images(g, label, [3, 1])
    assert np.array_equal(a[0], b[1]) and np.array_equal(a[2], b[0])
    assert np.abs(a[0].astype(int) - a[1].astype(int)).mean() > 0.5
    assert candidate_seed(0, "src000001", 3) == candidate_seed(0, "src000001", 3)
    assert len({candidate_seed(0, "src000001", i) for i in range(50)} | {candidate_seed(1, "src000001", 0)}) == 51


def test_synthesize_chunk_writes_index(source_pairs, tmp_path):
    train_generator(source_pairs, TINY, 0, tmp_path / "g.pt", tmp_path / "ck")
    scenes = pd.DataFrame({"frame_id": ["src000000", "src000001", "src000002"],
                           "mask": ["m0.png", "m1.png", "m2.png"], "chunk": [0, 1, 0]})
    write_table(source_pairs.parent / "scenes.parquet", pa.Table.from_pandas(scenes))
    n = synthesize_chunk(tmp_path / "g.pt", source_pairs.parent / "scenes.parquet", 0, 3, 7, tmp_path / "out")
    index = pd.read_parquet(tmp_path / "out" / "index.parquet")
    assert n == 6 and sorted(set(index["scene_id"])) == ["src000000", "src000002"]
    assert all((tmp_path / "out" / p).is_file() for p in index["path"])
    assert list(index["seed"]) == [candidate_seed(7, s, c) for s, c in zip(index["scene_id"], index["candidate"])]


def test_generator_checkpoint_that_does_not_fit_is_refused(source_pairs, tmp_path):
    train_generator(source_pairs, TINY, 0, tmp_path / "g.pt", tmp_path / "ck")
    state = torch.load(tmp_path / "g.pt", weights_only=True)
    state["kwargs"] = json.dumps({**json.loads(state["kwargs"]), "channels": 4})
    torch.save(state, tmp_path / "bad.pt")
    with pytest.raises(InputError, match="does not fit"):
        load_generator(tmp_path / "bad.pt")
    torch.save({"weights": 1}, tmp_path / "none.pt")
    with pytest.raises(InputError, match="not a hdlane generator checkpoint"):
        load_generator(tmp_path / "none.pt")


def test_synthesis_killed_mid_chunk_leaves_no_output(source_pairs, tmp_path, monkeypatch):
    """A chunk is written to a temporary sibling and renamed: a crash after some images leaves
    neither the chunk folder nor a stray temporary folder for a later rule to read."""
    import hdlane.generator.synthesize as synth

    train_generator(source_pairs, TINY, 0, tmp_path / "g.pt", tmp_path / "ck")
    scenes = pd.DataFrame({"frame_id": ["src000000", "src000001"], "mask": ["m0.png", "m1.png"], "chunk": [0, 0]})
    write_table(source_pairs.parent / "scenes.parquet", pa.Table.from_pandas(scenes))
    calls = {"n": 0}
    real_write = synth.write_png

    def dying_write(path, image):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt("killed")
        real_write(path, image)

    monkeypatch.setattr(synth, "write_png", dying_write)
    out = tmp_path / "synth" / "chunk0"
    with pytest.raises(KeyboardInterrupt):
        synthesize_chunk(tmp_path / "g.pt", source_pairs.parent / "scenes.parquet", 0, 3, 0, out)
    assert not out.exists()
    assert list((tmp_path / "synth").iterdir()) == []


# --- pix2pixHD ---------------------------------------------------------------------------------

TINY_P2P = {**TINY, "name": "pix2pixhd", "n_blocks": 2, "n_downsample": 2, "n_discriminators": 2,
            "lambda_feat": 10.0, "d_channels": [8, 16]}


def _assert_paints_by_seed(g, label):
    """Each seed its own painting, the same on every call; a seed painted alone gives its image to
    within one grey level (oneDNN may sum a convolution in another order for another batch size; the
    workflow paints each scene's seeds in fixed batches, so its candidates are reproduced exactly)."""
    x, y = synthesize_images(g, label, [5, 6]), synthesize_images(g, label, [6])
    assert np.array_equal(x, synthesize_images(g, label, [5, 6])) and not np.array_equal(x[0], x[1])
    assert np.abs(x[1].astype(int) - y[0]).max() <= 1


@pytest.mark.parametrize("size,down", [((64, 32), 2), ((192, 64), 3), ((384, 96), 3)])
def test_pix2pixhd_shapes_and_multiscale_feature_maps(size, down):
    w, h = size
    g, d = build_generator("pix2pixhd", n_classes=5, width=w, height=h, channels=2, n_blocks=2, z_dim=3,
                           n_downsample=down, d_channels=[4, 8, 8], n_discriminators=3)
    labels = one_hot(torch.from_numpy(np.stack([_label(h, w)] * 2)).long())
    with torch.no_grad():
        img = g(labels, torch.randn(2, *g.noise_shape()))
        maps = d(labels, img)
    assert img.shape == (2, 3, h, w) and img.abs().max() <= 1
    assert len(maps) == 3 and all(len(m) == 4 for m in maps)  # 3 convs + the patch map, per scale
    assert maps[0][-1].shape[1] == 1
    # each scale sees the pair at half the resolution of the one before (4 x 4 convs, padding 2)
    assert [m[0].shape[-1] for m in maps] == [w // 2 + 1, w // 4 + 1, w // 8 + 1]
    with pytest.raises(ValueError, match="multiples of 2\\^n_downsample"):
        build_generator("pix2pixhd", n_classes=5, width=100, height=32, n_downsample=3)
    assert "pix2pixhd" in known_generators()


def test_pix2pixhd_resize_upsampling_paints_no_checkerboard():
    """A smooth (constant) feature map comes out of a 3 x 3 stride-2 transposed conv with a period-2
    pattern (its taps overlap unevenly: even and odd output pixels sum different weights), out of the
    resize + conv upsampler as a constant; the generator is built with the one the config names."""
    from hdlane.generator.pix2pixhd import UPSAMPLERS

    torch.manual_seed(0)
    x = torch.ones(1, 4, 8, 8)
    with torch.no_grad():
        transposed = nn.Sequential(*UPSAMPLERS["transposed"](4, 2))(x)[..., 2:-2, 2:-2]
        resized = nn.Sequential(*UPSAMPLERS["resize"](4, 2))(x)
    assert transposed.shape[-1] == resized.shape[-1] - 4 == 12
    even_odd = transposed[..., ::2, ::2] - transposed[..., 1::2, 1::2]
    assert even_odd.abs().min() > 1e-4  # the checkerboard
    assert torch.allclose(resized, resized[..., :1, :1].expand_as(resized), atol=1e-6)
    kinds = {up: {type(m) for m in build_generator("pix2pixhd", n_classes=5, width=64, height=32, channels=2,
                                                   n_blocks=1, n_downsample=2, upsample=up)[0].modules()}
             for up in ("transposed", "resize")}
    assert nn.ConvTranspose2d in kinds["transposed"] and nn.ConvTranspose2d not in kinds["resize"]
    with pytest.raises(ValueError, match="upsample must be one of"):
        build_generator("pix2pixhd", n_classes=5, width=64, height=32, n_downsample=2, upsample="bilinear")


def test_pix2pixhd_noise_makes_candidates_differ_and_z_dim_0_is_deterministic():
    labels = one_hot(torch.from_numpy(_label(32, 64)[None]).long())
    g, _ = build_generator("pix2pixhd", n_classes=5, width=64, height=32, channels=2, n_blocks=1, z_dim=4,
                           n_downsample=2, d_channels=[4, 8])
    assert g.noise_shape() == (4, 8, 16)  # a field on the bottleneck grid: it survives the instance norms
    a, b = g(labels, torch.randn(1, *g.noise_shape())), g(labels, torch.randn(1, *g.noise_shape()))
    assert (a - b).abs().mean() > 1e-3
    g0, _ = build_generator("pix2pixhd", n_classes=5, width=64, height=32, channels=2, n_blocks=1, z_dim=0,
                            n_downsample=2, d_channels=[4, 8])
    assert torch.equal(g0(labels, torch.randn(1, *g0.noise_shape())), g0(labels, torch.randn(1, *g0.noise_shape())))


def test_pix2pixhd_update_steps_lower_its_discriminator_loss_on_a_fixed_batch():
    """On one fixed batch, pix2pixHD's step (LSGAN + feature matching) changes G, D and the EMA and
    its discriminator separates real pairs from fake ones better than at the start."""
    from hdlane.generator.losses import lsgan

    torch.manual_seed(0)
    kw = dict(n_classes=5, width=64, height=32, channels=4, n_blocks=2, z_dim=4, n_downsample=2,
              d_channels=[8, 16], n_discriminators=2)
    g, d = build_generator("pix2pixhd", **kw)
    ema = build_generator("pix2pixhd", **kw)[0]
    ema.load_state_dict(g.state_dict())
    labels = torch.from_numpy(np.stack([_label(32, 64), _label(32, 64, 2)])).long()
    onehot = one_hot(labels)
    real = torch.where(labels[:, None] > 0, 0.9, -0.3).float().expand(-1, 3, -1, -1).contiguous()
    opt_g = torch.optim.Adam(g.parameters(), lr=2e-4, betas=(0.5, 0.999))
    opt_d = torch.optim.Adam(d.parameters(), lr=2e-4, betas=(0.5, 0.999))
    z = torch.randn(2, *g.noise_shape(), generator=torch.Generator().manual_seed(1))

    def d_loss():
        with torch.no_grad():
            return (lsgan(d(onehot, g(onehot, z)), 0.0) + lsgan(d(onehot, real), 1.0)).item()

    g0, e0 = [p.detach().clone() for p in g.parameters()], [p.detach().clone() for p in ema.parameters()]
    first = d_loss()
    for it in range(10):
        losses = gan_step(g, d, ema, opt_g, opt_d, real, labels, z, torch.Generator().manual_seed(it), it,
                          lambda_labelmix=5.0, ema_decay=0.999, lambda_feat=10.0)
        assert {"loss_g", "loss_d_real", "loss_d_fake", "loss_g_feat"} == set(losses)
        assert all(np.isfinite(list(losses.values())))
    assert d_loss() < first
    assert any(not torch.equal(a, b) for a, b in zip(g0, g.parameters()))
    assert any(not torch.equal(a, b) for a, b in zip(e0, ema.parameters()))


@pytest.mark.parametrize("name", ["oasis", "pix2pixhd"])
def test_a_bf16_step_runs_the_networks_in_bf16_and_keeps_weights_and_losses_fp32(name, monkeypatch):
    """generator.precision bf16: the convolutions run in bf16 (autocast), the update still lands on
    fp32 weights and the losses are finite fp32 numbers; fp32 runs no bf16 convolution."""
    kw = dict(n_classes=5, width=64, height=32, channels=2, n_blocks=2, z_dim=4, spade_hidden=4, d_channels=[8, 8],
              n_downsample=2, n_discriminators=1)
    labels = torch.from_numpy(np.stack([_label(32, 64), _label(32, 64, 2)])).long()
    real = torch.where(labels[:, None] > 0, 0.9, -0.3).float().expand(-1, 3, -1, -1).contiguous()
    seen = []
    conv = torch.nn.Conv2d._conv_forward
    monkeypatch.setattr(torch.nn.Conv2d, "_conv_forward",
                        lambda self, x, w, b: seen.append(torch.get_autocast_dtype("cpu")
                                                          if torch.is_autocast_enabled("cpu") else x.dtype)
                        or conv(self, x, w, b))
    for precision in ("fp32", "bf16"):
        torch.manual_seed(0)
        g, d = build_generator(name, **kw)
        ema = build_generator(name, **kw)[0]
        opt_g, opt_d = torch.optim.Adam(g.parameters(), 1e-3), torch.optim.Adam(d.parameters(), 1e-3)
        before = [p.detach().clone() for p in g.parameters()]
        seen.clear()
        gen = torch.Generator().manual_seed(0)
        z = torch.randn(2, *g.noise_shape(), generator=gen)
        losses = gan_step(g, d, ema, opt_g, opt_d, real, labels, z, gen, 0, lambda_labelmix=5.0, ema_decay=0.999,
                          precision=precision)
        assert all(np.isfinite(list(losses.values())))
        assert all(p.dtype == torch.float32 for p in [*g.parameters(), *d.parameters()])
        assert any(not torch.equal(a, b) for a, b in zip(before, g.parameters()))
        assert (torch.bfloat16 in seen) == (precision == "bf16") and seen


def test_pix2pixhd_trains_resumes_to_the_same_weights_and_synthesizes_by_seed(source_pairs, tmp_path):
    ck = tmp_path / "ck"
    out = train_generator(source_pairs, TINY_P2P, 0, tmp_path / "a.pt", ck, stop_after_iterations=2)
    assert out["interrupted_after_iteration"] == 2
    train_generator(source_pairs, TINY_P2P, 0, tmp_path / "a.pt", ck)
    train_generator(source_pairs, TINY_P2P, 0, tmp_path / "b.pt", tmp_path / "ck_b")
    a = torch.load(tmp_path / "a.pt", weights_only=True)
    b = torch.load(tmp_path / "b.pt", weights_only=True)
    assert a["name"] == "pix2pixhd"
    assert all(torch.allclose(a["ema"][k].float(), b["ema"][k].float(), atol=1e-5) for k in a["ema"])
    g, cfg = load_generator(tmp_path / "a.pt")
    label = load_label(source_pairs.parent / "m0.png", cfg["width"], cfg["height"])
    _assert_paints_by_seed(g, label)


def test_a_model_of_one_generator_is_refused_by_the_other(source_pairs, tmp_path):
    ck = tmp_path / "ck"
    train_generator(source_pairs, TINY, 0, tmp_path / "a.pt", ck)
    (oasis_folder,) = [p.parent for p in ck.glob("*/latest.pt")]
    # another generator in the same checkpoint folder trains in its own run folder, never from
    # OASIS's, which is removed as another config's
    train_generator(source_pairs, TINY_P2P, 0, tmp_path / "b.pt", ck, stop_after_iterations=1)
    assert [p.parent for p in ck.glob("*/latest.pt")] != [oasis_folder] and not oasis_folder.exists()
    state = torch.load(tmp_path / "a.pt", weights_only=True)
    state["name"] = "pix2pixhd"
    torch.save(state, tmp_path / "swapped.pt")
    with pytest.raises(InputError, match="does not fit its recorded generator config") as err:
        load_generator(tmp_path / "swapped.pt")
    assert "swapped.pt" in str(err.value)


# --- conditioning on marking attributes ----------------------------------------------------------

def _attributes_of(label, dashed_slot=2):
    """Attribute classes on a label's lanes: the dashed slot white_dashed with gaps, the rest white_solid."""
    from hdlane.maps.markings import ATTRIBUTE_NAMES

    attrs = np.where(label > 0, ATTRIBUTE_NAMES.index("white_solid"), 0).astype(np.uint8)
    rows = np.arange(label.shape[0])[:, None]
    dashed = (label == dashed_slot) & ((rows // 4) % 2 == 0)
    attrs[label == dashed_slot] = 0
    attrs[dashed] = ATTRIBUTE_NAMES.index("white_dashed")
    return attrs


@pytest.fixture()
def source_pairs_with_attributes(source_pairs):
    table = pd.read_parquet(source_pairs)
    base = source_pairs.parent
    paths = []
    for r in table.itertuples():
        label = np.asarray(__import__("cv2").imread(str(base / r.mask), -1))
        write_png(base / f"a_{r.mask}", _attributes_of(label))
        paths.append(f"a_{r.mask}")
    table["attributes"] = paths
    write_table(base / "photos_attr.parquet", pa.Table.from_pandas(table, preserve_index=False))
    return base / "photos_attr.parquet"


@pytest.mark.parametrize("name", ["oasis", "pix2pixhd"])
def test_generators_conditioned_on_attributes_paint_differently_for_other_attributes(name):
    from hdlane.generator.inputs import condition_planes
    from hdlane.maps.markings import N_ATTRIBUTES

    torch.manual_seed(0)
    kw = dict(n_classes=5, width=64, height=32, channels=2, n_blocks=2, z_dim=4, spade_hidden=4, d_channels=[4, 8],
              n_downsample=2)
    g, d = build_generator(name, n_attributes=N_ATTRIBUTES, **kw)
    label = _label(32, 64)
    dashed, solid = _attributes_of(label), _attributes_of(label, dashed_slot=0)
    stacked = torch.from_numpy(np.stack([np.stack([label, dashed]), np.stack([label, solid])])).long()
    planes = condition_planes(stacked)
    assert planes.shape == (2, 5 + N_ATTRIBUTES, 32, 64)
    z = torch.randn(1, *g.noise_shape()).expand(2, *g.noise_shape())
    with torch.no_grad():
        img = g(planes, z)
    # same lanes, same noise: only the attributes differ, and so does the image
    assert (img[0] - img[1]).abs().max() > 1e-4
    lanes_only, _ = build_generator(name, **kw)
    with pytest.raises(RuntimeError):
        lanes_only(planes, z)  # a lanes-only generator cannot take the attribute planes


def test_training_batches_flip_stacked_attributes_without_mirroring_them():
    label = _label(32, 64, shift=3)
    attrs = _attributes_of(label)
    labels = np.stack([np.stack([label, attrs])] * 4)
    images = np.zeros((4, 32, 64, 3), np.uint8)
    images[:, :, :32] = 255  # bright left half: dark on the left after a flip
    flips = set()
    for it in range(6):
        real, lab, _, _ = training_batch(images, labels, it, 0, 4, (4,), "cpu")
        for img, one in zip(real.numpy(), lab.numpy()):
            flipped = bool(img[0, 0, 0] < 0)
            flips.add(flipped)
            expect_attrs = attrs[:, ::-1] if flipped else attrs
            assert np.array_equal(one[1], expect_attrs)
            assert np.array_equal(one[0] > 0, (label[:, ::-1] if flipped else label) > 0)
    assert flips == {True, False}


def test_an_attribute_conditioned_generator_trains_and_paints_scenes_with_their_attributes(
        source_pairs_with_attributes, tmp_path):
    cfg = {**TINY, "condition": "lanes_attributes"}
    train_generator(source_pairs_with_attributes, cfg, 0, tmp_path / "g.pt", tmp_path / "ck")
    g, loaded = load_generator(tmp_path / "g.pt")
    assert g.n_attributes > 0 and loaded["condition"] == "lanes_attributes"
    base = source_pairs_with_attributes.parent
    scenes = pd.DataFrame({"frame_id": ["src000000", "src000001"], "mask": ["m0.png", "m1.png"], "chunk": [0, 0]})
    write_table(base / "scenes.parquet", pa.Table.from_pandas(scenes))
    with pytest.raises(InputError, match="missing column 'attributes'"):
        synthesize_chunk(tmp_path / "g.pt", base / "scenes.parquet", 0, 2, 0, tmp_path / "out")
    scenes["attributes"] = ["a_m0.png", "a_m1.png"]
    write_table(base / "scenes.parquet", pa.Table.from_pandas(scenes))
    assert synthesize_chunk(tmp_path / "g.pt", base / "scenes.parquet", 0, 2, 0, tmp_path / "out") == 4
    # a photo index without attribute maps cannot train it
    with pytest.raises(InputError, match="missing column 'attributes'"):
        train_generator(base / "photos.parquet", cfg, 0, tmp_path / "h.pt", tmp_path / "ck2")


def test_scene_tables_carry_the_attribute_maps_of_their_photos(source_pairs_with_attributes, tmp_path):
    from hdlane.photos.domain import _with_attributes
    from hdlane.surroundings.diversity import scene_table

    base = source_pairs_with_attributes.parent
    for name, ids in (("diverse", ["src000001", "src000003"]), ("random", ["src000002"])):
        write_table(tmp_path / f"{name}.parquet", pa.Table.from_pandas(pd.DataFrame({"frame_id": ids})))
    out = tmp_path / "sub" / "scenes.parquet"
    out.parent.mkdir()
    assert scene_table(tmp_path / "diverse.parquet", tmp_path / "random.parquet", source_pairs_with_attributes, 2,
                       out) == 3
    scenes = pd.read_parquet(out)
    assert all((out.parent / p).is_file() for p in scenes["attributes"])
    assert [p.split("/")[-1] for p in scenes["attributes"]] == ["a_m1.png", "a_m2.png", "a_m3.png"]
    # the photo index takes the maps from the masks' frames table when it has them
    frames = pd.DataFrame({"frame_id": ["src000000"], "mask": ["m0.png"], "attributes": ["a_m0.png"]})
    write_table(base / "frames.parquet", pa.Table.from_pandas(frames))
    masks = frames.set_index("frame_id")
    index = _with_attributes(pd.DataFrame({"frame_id": ["src000000"]}), masks, base / "frames.parquet", tmp_path)
    assert (tmp_path / index["attributes"][0]).resolve() == (base / "a_m0.png").resolve()
    assert "attributes" not in _with_attributes(pd.DataFrame({"frame_id": ["src000000"]}),
                                                masks.drop(columns=["attributes"]), base / "frames.parquet",
                                                tmp_path).columns


# --- photo reconstruction and diversity terms (beyond both reference recipes) ----------------------

def test_paired_terms_score_the_mean_painting_against_the_photo_and_the_spread_against_the_noise():
    from hdlane.generator.losses import PairedTerms

    real = torch.zeros(2, 3, 4, 8)
    z1, z2 = torch.zeros(2, 4), torch.full((2, 4), 2.0)  # mean |z1 - z2| = 2
    # two paintings at -0.5 and +0.5 average to the photo exactly: no reconstruction loss, spread 1 / 2
    fakes = torch.cat([torch.full_like(real, -0.5), torch.full_like(real, 0.5)])
    total, parts = PairedTerms(reconstruction=3.0, diversity=2.0, cap=1.0).loss(fakes, real, z1, z2)
    assert parts["loss_g_reconstruction"] == pytest.approx(0.0)
    assert parts["noise_sensitivity"] == pytest.approx(0.5)
    assert float(total) == pytest.approx(-2.0 * 0.5)
    # identical paintings off the photo: L1 of their mean, and no spread
    same = torch.full((4, 3, 4, 8), 0.25)
    total, parts = PairedTerms(reconstruction=3.0, diversity=2.0).loss(same, real, z1, z2)
    assert parts == pytest.approx({"loss_g_reconstruction": 0.25, "noise_sensitivity": 0.0})
    assert float(total) == pytest.approx(0.75)
    # the cap bounds what saturated pixels could buy
    wide = torch.cat([torch.full_like(real, -1.0), torch.full_like(real, 1.0)])
    _, parts = PairedTerms(diversity=1.0, cap=0.3).loss(wide, real, z1 * 0, z2 * 0.5)
    assert parts["noise_sensitivity"] == pytest.approx(0.3)
    assert not PairedTerms().active and PairedTerms(diversity=0.1).active


def test_the_photo_term_with_a_lane_margin_leaves_out_the_lane_strokes_and_only_them():
    from hdlane.generator.inputs import condition_planes
    from hdlane.generator.losses import PairedTerms

    labels = torch.zeros(1, 8, 12, dtype=torch.long)
    labels[0, :, 5] = 2  # one vertical lane stroke, column 5
    onehot = condition_planes(labels)
    real = torch.zeros(1, 3, 8, 12)
    z1, z2 = torch.zeros(1, 4), torch.ones(1, 4)
    # both paintings wrong by 1 on the stroke and its neighbours, by 0.5 everywhere else
    fake = torch.full((1, 3, 8, 12), 0.5)
    fake[..., 4:7] = 1.0
    fakes = torch.cat([fake, fake])
    _, every_pixel = PairedTerms(reconstruction=1.0).loss(fakes, real, z1, z2, onehot)
    _, off_stroke = PairedTerms(reconstruction=1.0, lane_margin=0).loss(fakes, real, z1, z2, onehot)
    _, off_band = PairedTerms(reconstruction=1.0, lane_margin=1).loss(fakes, real, z1, z2, onehot)
    assert every_pixel["loss_g_reconstruction"] == pytest.approx((9 * 0.5 + 3 * 1.0) / 12)
    assert off_stroke["loss_g_reconstruction"] == pytest.approx((9 * 0.5 + 2 * 1.0) / 11)  # column 5 left out
    assert off_band["loss_g_reconstruction"] == pytest.approx(0.5)  # columns 4-6 left out
    keep = PairedTerms(lane_margin=1).off_lanes(onehot)
    assert keep.shape == (1, 1, 8, 12) and keep[0, 0, :, 4:7].sum() == 0 and keep.sum() == 8 * 9
    with pytest.raises(ValueError, match="lane margin"):
        PairedTerms(lane_margin=-1)
    filled = with_section_defaults({"lambda_reconstruction": 1.0, "reconstruction_lane_margin": 2}, "generator")
    assert PairedTerms.from_config(filled).lane_margin == 2


@pytest.mark.parametrize("name", ["oasis", "pix2pixhd"])
def test_the_diversity_term_makes_the_noise_change_the_painting_and_reconstruction_pulls_it_to_the_photo(name):
    """Same fixed batch, same seeds, 12 steps: with lambda_diversity the two paintings of one label
    differ more than without it; with lambda_reconstruction alone their mean lies nearer the photo
    than with neither."""
    from hdlane.generator.losses import PairedTerms

    kw = dict(n_classes=5, width=64, height=32, channels=4, n_blocks=2, z_dim=4, spade_hidden=4, d_channels=[8, 8],
              n_downsample=2, n_discriminators=1)
    labels = torch.from_numpy(np.stack([_label(32, 64), _label(32, 64, 2)])).long()
    real = torch.where(labels[:, None] > 0, 0.9, -0.3).float().expand(-1, 3, -1, -1).contiguous()
    onehot = one_hot(labels)

    def train(paired):
        torch.manual_seed(0)
        g, d = build_generator(name, **kw)
        ema = build_generator(name, **kw)[0]
        opt_g = torch.optim.Adam(g.parameters(), lr=1e-3, betas=(0.5, 0.999))
        opt_d = torch.optim.Adam(d.parameters(), lr=1e-3, betas=(0.5, 0.999))
        for it in range(12):
            gen = torch.Generator().manual_seed(it)
            z = torch.randn(2, *g.noise_shape(), generator=gen)
            losses = gan_step(g, d, ema, opt_g, opt_d, real, labels, z, gen, it, lambda_labelmix=0.0,
                              ema_decay=0.999, lambda_feat=10.0, paired=paired)
        if paired.active:
            assert {"loss_g_reconstruction", "noise_sensitivity"} <= set(losses)
        g.eval()
        with torch.no_grad():
            gen = torch.Generator().manual_seed(99)
            a = g(onehot, torch.randn(2, *g.noise_shape(), generator=gen))
            b = g(onehot, torch.randn(2, *g.noise_shape(), generator=gen))
        return float((a - b).abs().mean()), float((0.5 * (a + b) - real).abs().mean())

    plain_spread, plain_error = train(PairedTerms())
    diverse_spread, _ = train(PairedTerms(diversity=5.0))
    _, rec_error = train(PairedTerms(reconstruction=10.0))
    assert diverse_spread > 1.5 * plain_spread
    assert rec_error < plain_error


def test_the_coarse_diversity_term_rewards_a_change_of_look_and_not_of_texture():
    from hdlane.generator.losses import PairedTerms

    real = torch.zeros(1, 3, 16, 32)
    z1, z2 = torch.zeros(1, 4), torch.ones(1, 4)  # mean |z1 - z2| = 1
    rows, cols = torch.meshgrid(torch.arange(16), torch.arange(32), indexing="ij")
    checker = (((rows + cols) % 2) * 2 - 1).float().expand(1, 3, -1, -1) * 0.2
    texture = torch.cat([checker, -checker])  # same look, other texture
    look = torch.cat([torch.full_like(real, -0.2), torch.full_like(real, 0.2)])  # a darker and a lighter image
    fine, coarse = PairedTerms(diversity=1.0), PairedTerms(diversity=1.0, scale=4)
    assert fine.loss(texture, real, z1, z2)[1]["noise_sensitivity"] == pytest.approx(0.4)
    assert coarse.loss(texture, real, z1, z2)[1]["noise_sensitivity"] == pytest.approx(0.0, abs=1e-7)
    assert coarse.loss(look, real, z1, z2)[1]["noise_sensitivity"] == pytest.approx(0.4)
    odd = torch.zeros(2, 3, 15, 30)  # a pool that does not divide the image still covers all of it
    assert PairedTerms(diversity=1.0, scale=4).loss(odd, odd[:1], z1, z2)[1]["noise_sensitivity"] == 0.0
    with pytest.raises(ValueError, match="at least 1"):
        PairedTerms(scale=0)


def test_pix2pixhd_style_vector_starts_as_the_style_free_painter_and_can_learn_a_global_look():
    kw = dict(n_classes=5, width=64, height=32, channels=4, n_blocks=1, z_dim=2, n_downsample=2, d_channels=[4, 8])
    plain, _ = build_generator("pix2pixhd", **kw)
    styled, _ = build_generator("pix2pixhd", **kw, style_dim=3)
    assert styled.noise_shape() == (2 * 8 * 16 + 3,)  # one flat vector: the field's cells, then the style
    missing = styled.load_state_dict(plain.state_dict(), strict=False).missing_keys
    assert missing and all(k.startswith("style.") for k in missing)
    labels = one_hot(torch.from_numpy(_label(32, 64)[None]).long())
    field = torch.randn(1, *plain.noise_shape())
    with torch.no_grad():  # zero-initialised heads: the same painting whatever the style
        assert torch.equal(plain(labels, field), styled(labels, torch.cat([field.flatten(1), torch.randn(1, 3)], 1)))
    with torch.no_grad():  # the instance norms cancel a global offset of the field: it paints the same image
        assert torch.allclose(plain(labels, field - 1.0), plain(labels, field + 1.0), atol=1e-4)
    # the style sets it back: training its heads alone teaches two styles to paint one label and
    # field darker and lighter
    dark, light = (torch.cat([field.flatten(1), torch.full((1, 3), v)], 1) for v in (-1.0, 1.0))
    opt = torch.optim.Adam(styled.style.parameters(), lr=0.05)
    for _ in range(100):
        opt.zero_grad()
        loss = (styled(labels, dark).mean() + 0.5) ** 2 + (styled(labels, light).mean() - 0.5) ** 2
        loss.backward()
        opt.step()
    with torch.no_grad():
        assert float(styled(labels, light).mean() - styled(labels, dark).mean()) > 0.6
    with pytest.raises(ValueError, match="pix2pixhd option"):
        build_generator("oasis", n_classes=5, width=64, height=32, n_blocks=3, style_dim=2)


def test_pix2pixhd_with_a_style_vector_and_coarse_diversity_trains_and_paints_by_seed(source_pairs, tmp_path):
    cfg = {**TINY_P2P, "style_dim": 2, "diversity_scale": 4, "lambda_diversity": 1.0, "lambda_reconstruction": 1.0}
    out = train_generator(source_pairs, cfg, 0, tmp_path / "a.pt", tmp_path / "ck")
    assert "noise_sensitivity" in out["history"][-1]
    g, saved = load_generator(tmp_path / "a.pt")
    assert g.style_dim == 2 and saved["diversity_scale"] == 4
    label = load_label(source_pairs.parent / "m0.png", saved["width"], saved["height"])
    _assert_paints_by_seed(g, label)


# --- DiffAugment -----------------------------------------------------------------------------------

def test_diffaugment_moves_the_label_with_the_image_and_is_differentiable():
    from hdlane.generator.diffaugment import DiffAugment

    aug = DiffAugment(["translation"])
    image = torch.zeros(2, 3, 32, 64)
    image[:, :, 10:14, 20:24] = 1.0
    cond = torch.zeros(2, 5, 32, 64)
    cond[:, 2, 10:14, 20:24] = 1.0  # the label of that patch
    params = aug.draw(image, torch.Generator().manual_seed(3))
    c2, x2 = aug(cond, image, params)
    assert torch.equal(c2[:, 2] > 0.5, x2[:, 0] > 0.5)  # the pair stays aligned
    assert not torch.equal(x2, image)
    colour = DiffAugment(["color", "cutout"])
    x = torch.rand(2, 3, 32, 64, requires_grad=True)
    c3, x3 = colour(cond, x, colour.draw(x, torch.Generator().manual_seed(4)))
    assert torch.equal(c3, cond)  # colour and cutout leave the label alone
    x3.sum().backward()
    assert x.grad is not None and x.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="unknown DiffAugment policies"):
        DiffAugment(["mixup"])


def test_pix2pixhd_trains_with_diffaugment_seeded_and_oasis_refuses_it(source_pairs, tmp_path):
    cfg = {**TINY_P2P, "diffaugment": ["color", "translation", "cutout"]}
    train_generator(source_pairs, cfg, 0, tmp_path / "a.pt", tmp_path / "ck_a")
    train_generator(source_pairs, cfg, 0, tmp_path / "b.pt", tmp_path / "ck_b")
    train_generator(source_pairs, TINY_P2P, 0, tmp_path / "c.pt", tmp_path / "ck_c")
    a, b, c = (torch.load(tmp_path / n, weights_only=True)["ema"] for n in ("a.pt", "b.pt", "c.pt"))
    assert all(torch.equal(a[k], b[k]) for k in a) and not all(torch.equal(a[k], c[k]) for k in a)
    with pytest.raises(InputError, match="generator.diffaugment.*pix2pixhd"):
        train_generator(source_pairs, {**TINY, "diffaugment": ["color"]}, 0, tmp_path / "o.pt", tmp_path / "ck_o")


# --- conditioning on other vehicles (occluders) ---------------------------------------------------

@pytest.fixture()
def source_pairs_with_occluders(source_pairs):
    """The six pairs with an occluder mask each: a vehicle-sized block over slot 2 on even frames,
    none on odd ones."""
    table = pd.read_parquet(source_pairs)
    base = source_pairs.parent
    paths = []
    for i, r in enumerate(table.itertuples()):
        mask = np.zeros((64, 128), np.uint8)
        if i % 2 == 0:
            mask[36:52, 36 + 4 * i:60 + 4 * i] = 255
        write_png(base / f"o{i}.png", mask)
        paths.append(f"o{i}.png")
    table["occluders"] = paths
    write_table(base / "photos_occ.parquet", pa.Table.from_pandas(table, preserve_index=False))
    return base / "photos_occ.parquet"


def test_occluders_take_the_label_and_the_attributes_where_they_stand():
    from hdlane.generator.inputs import OCCLUDER, with_occluders

    label = _label(32, 64)
    hidden = np.zeros_like(label, bool)
    hidden[20:28, 10:30] = True
    drawn = with_occluders(label, hidden)
    assert (drawn[hidden] == OCCLUDER).all() and np.array_equal(drawn[~hidden], label[~hidden])
    assert (label[hidden] > 0).any() and OCCLUDER not in label  # the input is not changed
    stacked = with_occluders(np.stack([label, (label > 0).astype(np.uint8) * 3]), hidden)
    assert (stacked[0][hidden] == OCCLUDER).all() and (stacked[1][hidden] == 0).all()
    assert (stacked[1][~hidden] == 3 * (label[~hidden] > 0)).all()


def test_an_occluder_conditioned_painter_keeps_its_training_traffic_and_lends_it_to_each_painting(
        source_pairs_with_occluders, tmp_path):
    from hdlane.generator.inputs import OCCLUDER, load_occluders
    from hdlane.generator.synthesize import borrowed_occluders
    from hdlane.generator.train import load_training_pairs
    from hdlane.labels import SLOTS

    base = source_pairs_with_occluders.parent
    _, labels, ids, masks = load_training_pairs(source_pairs_with_occluders, 128, 64, occluders=True)
    assert masks[0].sum() == 16 * 24 and masks[1].sum() == 0
    assert (labels[0][masks[0]] == OCCLUDER).all() and OCCLUDER not in labels[1]
    cfg = {**TINY_P2P, "width": 128, "height": 64, "occluders": True}
    train_generator(source_pairs_with_occluders, cfg, 0, tmp_path / "g.pt", tmp_path / "ck")
    g, loaded = load_generator(tmp_path / "g.pt")
    assert g.n_classes == SLOTS.n_classes + 1 and loaded["occluders"] is True
    bank_ids, bank = g.occluder_bank
    assert bank_ids == ids and np.array_equal(bank, masks)
    # each painting borrows one training photo's vehicles, by its seed alone
    seeds = [candidate_seed(0, "src000000", i) for i in range(12)]
    picks = borrowed_occluders(g, seeds)
    assert picks == borrowed_occluders(g, seeds[::-1])[::-1] and len(set(picks)) > 2
    scenes = pd.DataFrame({"frame_id": ["src000000"], "mask": ["m0.png"], "chunk": [0]})
    write_table(base / "scenes.parquet", pa.Table.from_pandas(scenes))
    synthesize_chunk(tmp_path / "g.pt", base / "scenes.parquet", 0, 12, 0, tmp_path / "out")
    index = pd.read_parquet(tmp_path / "out" / "index.parquet")
    assert list(index["occluders_from"]) == [ids[k] for k in picks]
    # the vehicles are part of the condition: the same noise paints otherwise without them
    label = load_label(base / "m0.png", 128, 64)
    busy = [s for s, k in zip(seeds, picks) if masks[k].any()][:1]  # a painting that borrowed a vehicle
    with_traffic = synthesize_images(g, label, busy)
    g.occluder_bank = (bank_ids, np.zeros_like(bank))
    assert len(busy) == 1 and np.abs(with_traffic.astype(int) - synthesize_images(g, label, busy).astype(int)).max() > 0
    assert load_occluders(base / "o0.png", 64, 32).sum() == 8 * 12
    # a photo index without occluder masks cannot train it; a checkpoint without its bank is refused
    with pytest.raises(InputError, match="missing column 'occluders'"):
        train_generator(base / "photos.parquet", cfg, 0, tmp_path / "h.pt", tmp_path / "ck2")
    state = torch.load(tmp_path / "g.pt", weights_only=True)
    del state["occluder_bank"]
    torch.save(state, tmp_path / "no_bank.pt")
    with pytest.raises(InputError, match="holds no occluder masks") as err:
        load_generator(tmp_path / "no_bank.pt")
    assert "no_bank.pt" in str(err.value)


def test_borrowed_vehicles_slide_sideways_into_the_nearest_lane_of_the_painted_mask():
    from hdlane.generator.synthesize import on_the_lanes

    slots = np.zeros((40, 100), np.uint8)
    for slot, x in zip((1, 2, 3, 4), (20, 40, 60, 80)):
        slots[20:, x:x + 2] = slot  # four lines 2 px wide below row 20: lanes centred at x 30.5, 50.5, 70.5
    occluders = np.zeros_like(slots, bool)
    occluders[28:36, 2:12] = True  # on the roadside, bottom row 35: moves into the lane centred at 30.5
    occluders[5:10, 44:50] = True  # above the lines (no lane on its bottom row): stays
    placed = on_the_lanes(occluders, slots)
    assert placed.sum() == occluders.sum()
    ys, xs = np.nonzero(placed[20:])
    assert ys.min() + 20 == 28 and ys.max() + 20 == 35 and 0.5 * (xs.min() + xs.max()) == 30.5
    assert np.array_equal(placed[:20], occluders[:20])
    # a vehicle pushed past the edge keeps what stays in the image
    edge = np.zeros_like(occluders)
    edge[30:34, 90:100] = True
    moved = on_the_lanes(edge, slots)
    assert moved[30:34].any(axis=0).nonzero()[0].tolist() == list(range(66, 76))
