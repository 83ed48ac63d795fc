"""Single-source augmentation (photometric, RandConv) and the domain-adaptation rows (Maximum
Squares, entropy minimisation): the losses on fixed batches, and that an adaptation run reads the
target's images but never a target label."""

import shutil

import cv2
import numpy as np
import pandas as pd
import pytest
import torch

from hdlane.datasets import culane as culane_ds
from hdlane.detector import build_detector
from hdlane.detector.adapt import entropy_loss, max_squares_loss
from hdlane.detector.augment import photometric, randconv
from hdlane.detector.data import load_cached, manifest_of_target_images
from hdlane.detector.inputs import to_input
from hdlane.detector.sets import build_adaptation_set
from hdlane.detector.train import train_detector
from hdlane.core.io import read_table
from test_detector import CFG, POST, _lane_set
from test_experiments import _culane_root

PHOTOMETRIC = dict(p=1.0, brightness=0.25, contrast=0.35, gamma=0.35, hue_deg=18.0, blur_sigma=1.2, noise=8.0)


def test_max_squares_equals_its_formula_on_a_fixed_batch():
    logits = torch.randn(2, 5, 3, 4, generator=torch.Generator().manual_seed(0))
    p = np.exp(logits.numpy()) / np.exp(logits.numpy()).sum(axis=1, keepdims=True)
    expected = -0.5 * (p ** 2).sum(axis=1).mean()  # Chen et al. 2019, eq. 6: -1/(2N) sum_n sum_c p^2
    assert float(max_squares_loss(logits)) == pytest.approx(expected, rel=1e-6)
    # Confident pixels give the most negative loss: one-hot -> -1/2, uniform over 5 classes -> -1/10.
    assert float(max_squares_loss(torch.tensor([[[[50.0]], [[0.0]], [[0.0]], [[0.0]], [[0.0]]]]))) == pytest.approx(-0.5)
    assert float(max_squares_loss(torch.zeros(1, 5, 2, 2))) == pytest.approx(-0.1)
    assert float(entropy_loss(torch.zeros(1, 5, 2, 2))) == pytest.approx(1.0)  # uniform: log C / log C


def test_entropy_decreases_under_a_few_steps_on_target_images(tmp_path):
    manifest, _ = _lane_set(tmp_path, n=6, seed=3)
    images = load_cached(manifest, (96, 32), with_labels=False, cut_top=0.0)["images"]
    torch.manual_seed(0)
    model = build_detector("erfnet", input_height=32, input_width=96, width=0.25)
    model.train()
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    x = torch.from_numpy(to_input(images))
    losses = []
    for _ in range(8):
        loss = entropy_loss(model(x)[0])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0] - 0.05, losses


def test_photometric_changes_the_image_deterministically_and_keeps_its_shape():
    image = np.random.default_rng(0).integers(0, 255, (32, 96, 3), dtype=np.uint8)
    a = photometric(image, np.random.default_rng([5, 1]), PHOTOMETRIC)
    b = photometric(image, np.random.default_rng([5, 1]), PHOTOMETRIC)
    c = photometric(image, np.random.default_rng([6, 1]), PHOTOMETRIC)
    assert a.shape == image.shape and a.dtype == np.uint8
    assert np.array_equal(a, b) and not np.array_equal(a, c) and not np.array_equal(a, image)
    assert np.array_equal(photometric(image, np.random.default_rng(0), {**PHOTOMETRIC, "p": 0.0}), image)


def test_randconv_is_a_random_convolution_of_the_batch_or_the_batch_itself():
    x = torch.randn(2, 3, 16, 24)
    spec = {"p": 1.0, "kernel_sizes": [3], "mix": False}
    out = randconv(x, torch.Generator().manual_seed(1), spec)
    assert out.shape == x.shape and not torch.allclose(out, x)
    assert torch.equal(out, randconv(x, torch.Generator().manual_seed(1), spec))  # seeded
    # A convolution: a constant image stays constant away from the borders, whatever the weights.
    flat = randconv(torch.ones(1, 3, 16, 24), torch.Generator().manual_seed(2), spec)[0, :, 1:-1, 1:-1]
    assert torch.allclose(flat, flat[:, :1, :1].expand_as(flat), atol=1e-6)
    assert torch.equal(randconv(x, torch.Generator().manual_seed(1), {**spec, "p": 0.0}), x)
    mixed = randconv(x, torch.Generator().manual_seed(1), {**spec, "mix": True})
    assert not torch.allclose(mixed, out) and not torch.allclose(mixed, x)


def test_an_augmented_run_trains_and_records_its_augmentation(tmp_path):
    manifest, val = _lane_set(tmp_path, n=8)
    cfg = {**CFG, "augment": ["photometric", "randconv"]}
    out = train_detector(manifest, cfg, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    plain = train_detector(manifest, CFG, 0, tmp_path / "p.pt", tmp_path / "ck_p", val, POST, 0.0)
    assert out["augment"] == ["photometric", "randconv"] and plain["augment"] == []
    assert out["history"][0]["loss"] != plain["history"][0]["loss"]  # the augmented images are other images


def _labels_deleted(root):
    """A CULane root with its train split's images kept and every label gone (seg PNGs, .lines.txt,
    the labelled lists)."""
    splits = _culane_root(root)
    culane_ds.write_list(root / "list" / "train.txt", splits["train"])
    shutil.rmtree(root / "laneseg_label_w16")
    for path in root.rglob("*.lines.txt"):
        path.unlink()
    for name in ("train_gt.txt", "val_gt.txt"):
        (root / "list" / name).unlink()
    return splits


def test_adaptation_reads_target_images_and_never_a_target_label(tmp_path):
    root = tmp_path / "CULane"
    splits = _labels_deleted(root)
    n = build_adaptation_set("culane", str(root), tmp_path / "run" / "adapt.parquet")
    table = read_table(tmp_path / "run" / "adapt.parquet").to_pandas()
    assert n == len(splits["train"]) == len(table) and set(table.columns) == {"frame_id", "image"}
    assert all("driver_train" in p for p in table["image"])
    manifest, val = _lane_set(tmp_path / "source", n=8)
    out = {}
    for method in ("max_squares", "entropy"):
        out[method] = train_detector(manifest, {**CFG, "adapt": method}, 0, tmp_path / f"{method}.pt",
                                     tmp_path / f"ck_{method}", val, POST, 0.0,
                                     adapt_manifest=tmp_path / "run" / "adapt.parquet", adapt_cut_top=240 / 590)
        assert out[method]["adapt"]["method"] == method and out[method]["adapt"]["target_images"] == n
    train_detector(manifest, CFG, 0, tmp_path / "plain.pt", tmp_path / "ck_plain", val, POST, 0.0)
    a = torch.load(tmp_path / "max_squares.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "plain.pt", weights_only=True)["model"]
    assert not all(torch.equal(a[k], b[k]) for k in a)  # the target images changed the weights
    with pytest.raises(Exception, match="needs the target images"):
        train_detector(manifest, {**CFG, "adapt": "entropy"}, 0, tmp_path / "x.pt", tmp_path / "ck_x", val, POST, 0.0)


def test_a_tusimple_adaptation_set_reads_the_image_column_only(tmp_path):
    root = tmp_path / "TuSimple"
    (root / "clips" / "train" / "a").mkdir(parents=True)
    cv2.imwrite(str(root / "clips" / "train" / "a" / "20.jpg"), np.zeros((72, 128, 3), np.uint8))
    # The labelled list names a seg label that is not on disk: only its image column is read.
    (root / "train_gt.txt").write_text("/clips/train/a/20.jpg /seg_label/train/a.png 1 1 0 0\n")
    n = manifest_of_target_images("tusimple", root, tmp_path / "adapt.parquet")
    table = pd.read_parquet(tmp_path / "adapt.parquet")
    assert n == 1 and table["image"].iloc[0].endswith("clips/train/a/20.jpg")
