"""The painter's detector-feature term: paintings become the detector's input exactly as photos
do at inference, the term pulls paintings towards their photos' features through a frozen
encoder, and the trainer refuses a missing or unfit judge and restarts when the judge changes."""

import json

import cv2
import numpy as np
import pytest
import torch

from hdlane.detector.data import prepare_image
from hdlane.detector.erfnet import ERFNet
from hdlane.detector.inputs import to_input
from hdlane.core.errors import InputError
from hdlane.generator.detector_features import DetectorFeatureTerm
from hdlane.generator.inputs import to_tensor_images
from hdlane.generator.train import train_generator
from hdlane.core.model_files import save_model_file

from test_generator import TINY, source_pairs  # noqa: F401 (the fixture)

DETECTOR_CFG = {"name": "erfnet", "input_height": 16, "input_width": 64, "width": 0.25}


def _detector_file(path, seed=0, name="erfnet", cut_top=0.5):
    torch.manual_seed(seed)
    model = ERFNet(DETECTOR_CFG["input_height"], DETECTOR_CFG["input_width"], width=DETECTOR_CFG["width"])
    save_model_file(path, {"model": model.state_dict(), "config": json.dumps({**DETECTOR_CFG, "name": name}),
                           "cut_top": cut_top})
    return path


def test_a_painting_becomes_the_detector_input_a_photo_becomes_at_inference():
    rgb = np.random.default_rng(0).integers(0, 256, (2, 64, 128, 3), dtype=np.uint8)
    term = DetectorFeatureTerm(ERFNet(32, 64, width=0.25).encoder, 0.25, (24, 64), 1.0)
    seen = term.inputs(to_tensor_images(rgb)).numpy()
    expected = np.stack([to_input(prepare_image(cv2.cvtColor(im, cv2.COLOR_RGB2BGR), (64, 24), 0.25)) for im in rgb])
    assert seen.shape == expected.shape == (2, 3, 24, 64)
    np.testing.assert_allclose(seen, expected, atol=0.51 / 255)  # inference resizes in uint8: half a level


def test_the_term_is_zero_on_the_photo_and_trains_the_paintings_not_the_encoder():
    torch.manual_seed(0)
    model = ERFNet(32, 64, width=0.25)
    for m in model.modules():  # running statistics of a trained detector, not the initial 0 / 1
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.1, 0.1)
            m.running_var.uniform_(0.5, 1.5)
    term = DetectorFeatureTerm(model.encoder, 0.0, (32, 64), 2.0)
    photo = torch.rand(1, 3, 32, 64) * 2 - 1
    same, parts = term.loss(torch.cat([photo, photo]), photo, copies=2)
    assert float(same) == pytest.approx(0.0, abs=1e-6) and parts["loss_g_detector_features"] == pytest.approx(0.0,
                                                                                                              abs=1e-6)
    fakes = (photo + 0.3 * torch.randn(2, 3, 32, 64)).requires_grad_(True)
    loss, parts = term.loss(fakes, photo, copies=2)
    assert float(loss.detach()) == pytest.approx(2.0 * parts["loss_g_detector_features"]) and float(loss.detach()) > 0
    loss.backward()
    assert fakes.grad is not None and fakes.grad.abs().sum() > 0
    assert all(p.grad is None and not p.requires_grad for p in model.encoder.parameters())
    assert not model.encoder.training  # batch-norm statistics stay the source photos'
    # Gradient descent on the paintings brings their features towards the photo's.
    with torch.no_grad():
        moved = fakes - 0.05 * fakes.grad / fakes.grad.abs().mean()
    assert float(term.loss(moved, photo, copies=2)[0]) < float(loss.detach())


def test_the_trainer_needs_an_erfnet_judge(source_pairs, tmp_path):  # noqa: F811
    cfg = {**TINY, "lambda_detector_features": 1.0}
    with pytest.raises(InputError, match="generator.lambda_detector_features.*no detector checkpoint"):
        train_generator(source_pairs, cfg, 0, tmp_path / "g.pt", tmp_path / "ck")
    ganet = _detector_file(tmp_path / "ganet.pt", name="ganet_small")
    with pytest.raises(InputError, match=r"ganet\.pt.*needs an ERFNet checkpoint.*'ganet_small'"):
        train_generator(source_pairs, cfg, 0, tmp_path / "g.pt", tmp_path / "ck", feature_detector=ganet)
    assert not (tmp_path / "g.pt").exists()


def test_training_with_the_term_logs_it_and_restarts_when_the_judge_is_retrained(source_pairs, tmp_path,  # noqa: F811
                                                                                 capsys):
    cfg = {**TINY, "lambda_detector_features": 1.0, "lambda_reconstruction": 1.0, "lambda_diversity": 1.0}
    judge = _detector_file(tmp_path / "judge.pt")
    ck = tmp_path / "ck"
    train_generator(source_pairs, cfg, 0, tmp_path / "a.pt", ck, feature_detector=judge, stop_after_iterations=2)
    capsys.readouterr()
    _detector_file(judge, seed=1)  # the judge retrained: the painter's resumed state is stale
    summary = train_generator(source_pairs, cfg, 0, tmp_path / "a.pt", ck, feature_detector=judge)
    out = capsys.readouterr().out
    assert "made with other training data" in out and "resuming from" not in out
    assert all(h["loss_g_detector_features"] > 0 for h in summary["history"])
    fresh = train_generator(source_pairs, cfg, 0, tmp_path / "b.pt", tmp_path / "ck_b", feature_detector=judge)
    assert [h["loss_g"] for h in summary["history"]] == pytest.approx([h["loss_g"] for h in fresh["history"]])
