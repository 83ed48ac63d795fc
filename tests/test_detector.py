"""ERFNet detector: shapes, learning, post-processing, checkpoints."""

import json

import cv2
import numpy as np
import pytest
import torch

from hdlane.datasets.culane import format_lines
from hdlane.detector import build_detector, known_detectors
from hdlane.detector.infer import CULANE_ROWS, probabilities_to_lanes
from hdlane.detector.train import load_detector, train_detector
from hdlane.errors import InputError
from hdlane.metrics.culane import match_frame

CFG = dict(name="erfnet", width=0.25, input_width=96, input_height=32, epochs=2, batch_size=4, optimizer="adam",
           lr=0.003, momentum=0.9, weight_decay=1e-4, poly_power=0.9, background_weight=0.4, existence_weight=0.1,
           rotation_deg=1.0, device="cpu")


@pytest.mark.parametrize("h, w, width", [(32, 96, 0.25), (64, 192, 0.5), (256, 768, 0.25), (208, 976, 0.25)])
def test_forward_shapes_and_existence_head_sized_from_input(h, w, width):
    model = build_detector("erfnet", input_height=h, input_width=w, width=width).eval()
    with torch.no_grad():
        seg, exist = model(torch.zeros(2, 3, h, w))
    assert seg.shape == (2, 5, h, w) and exist.shape == (2, 4)
    assert ((exist >= 0) & (exist <= 1)).all()
    assert model.exist_fc[0].in_features == 5 * (h // 16) * (w // 16)


def test_full_width_erfnet_matches_the_reference_size():
    model = build_detector("erfnet", input_height=256, input_width=768, width=1.0)
    assert model.exist_fc[0].in_features == 3840
    assert 2.5e6 < sum(p.numel() for p in model.parameters()) < 2.7e6  # reference: 2.59M at 768x256
    assert known_detectors() == ["erfnet"]
    with pytest.raises(InputError, match="detector.name.*unknown model"):
        build_detector("lanenet", input_height=32, input_width=96)


def _toy_set(tmp_path, n=8):
    """Images with bright lines and their slot masks; a manifest over them."""
    import pandas as pd

    rng = np.random.default_rng(0)
    rows = []
    for i in range(n):
        img = (rng.normal(90, 10, (32, 96, 3))).clip(0, 255).astype(np.uint8)
        mask = np.zeros((32, 96), np.uint8)
        for slot, x0 in enumerate((20 + rng.integers(-3, 3), 70 + rng.integers(-3, 3)), start=2):
            cv2.line(img, (int(x0), 31), (48, 8), (240, 240, 240), 2)
            cv2.line(mask, (int(x0), 31), (48, 8), slot, 2)
        cv2.imwrite(str(tmp_path / f"{i}.png"), img)
        cv2.imwrite(str(tmp_path / f"{i}_m.png"), mask)
        rows.append({"frame_id": str(i), "image": f"{i}.png", "label": f"{i}_m.png", "exists": [0, 1, 1, 0]})
    pd.DataFrame(rows).to_parquet(tmp_path / "train.parquet")
    return tmp_path / "train.parquet"


def test_loss_decreases_on_a_tiny_overfit_set(tmp_path):
    manifest = _toy_set(tmp_path)
    summary = train_detector(manifest, {**CFG, "epochs": 40}, 0, tmp_path / "m.pt", tmp_path / "ck")
    losses = [h["loss"] for h in summary["history"]]
    assert losses[-1] < 0.6 * losses[0]


def test_resume_continues_the_epoch_count_and_checkpoints_load_weights_only(tmp_path):
    manifest = _toy_set(tmp_path)
    first = train_detector(manifest, CFG, 0, tmp_path / "m.pt", tmp_path / "ck", stop_after_epochs=1)
    assert first["interrupted_after_epoch"] == 1 and not (tmp_path / "m.pt").exists()
    (latest,) = (tmp_path / "ck").glob("*/latest.pt")
    state = torch.load(latest, weights_only=True)
    assert state["epoch"] == 1 and "optimizer" in state and json.loads(state["config"])["seed"] == 0
    second = train_detector(manifest, CFG, 0, tmp_path / "m.pt", tmp_path / "ck")
    assert [h["epoch"] for h in second["history"]] == [1, 2]
    assert second["history"][0] == first["history"][0]
    model, cfg = load_detector(tmp_path / "m.pt")
    assert cfg["width"] == 0.25
    # Another config gets its own checkpoint folder and starts afresh instead of resuming.
    other = train_detector(manifest, {**CFG, "lr": 0.01}, 0, tmp_path / "m2.pt", tmp_path / "ck", stop_after_epochs=1)
    assert other["interrupted_after_epoch"] == 1 and len(list((tmp_path / "ck").glob("*/latest.pt"))) == 2


def test_checkpoint_from_an_incompatible_config_is_a_clear_error(tmp_path):
    model = build_detector("erfnet", input_height=32, input_width=96, width=0.5)
    torch.save({"model": model.state_dict(), "config": json.dumps({**CFG, "width": 0.25})}, tmp_path / "bad.pt")
    with pytest.raises(InputError, match="do not fit the configured detector"):
        load_detector(tmp_path / "bad.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a hdlane detector checkpoint"):
        load_detector(tmp_path / "junk.pt")


def test_postprocessing_turns_a_probability_map_into_the_expected_points():
    h, w = 32, 96
    prob = np.zeros((5, h, w), np.float32)
    prob[0] = 1.0
    prob[2, :, 40] = 0.9  # slot 2: a vertical lane at column 40 of the map
    prob[0, :, 40] = 0.1
    prob[3, 20:, 70] = 0.9  # slot 3: only in the lower third
    prob[0, 20:, 70] = 0.1
    exist = np.array([0.1, 0.9, 0.9, 0.9])  # slot 4 "exists" but has no pixels: no lane
    lanes = probabilities_to_lanes(prob, exist, CULANE_ROWS, 1640, 590, blur=1)
    assert [s for s, _ in lanes] == [2, 3]
    xs = [x for x, _ in lanes[0][1]]
    assert xs == [pytest.approx((40 + 0.5) * 1640 / 96 - 0.5)] * len(CULANE_ROWS)
    assert [y for _, y in lanes[0][1]] == CULANE_ROWS
    ys3 = [y for _, y in lanes[1][1]]
    assert min(ys3) >= (20 - 0.5) * 590 / 32 - 20 and len(ys3) >= 2
    # blur spreads a 1-px lane below the point threshold, as the reference 9x9 blur does
    assert probabilities_to_lanes(prob, exist, CULANE_ROWS, 1640, 590, blur=9, point_threshold=0.3) == []


def test_points_from_gt_masks_score_perfectly():
    h, w = 128, 384
    gt = [np.array([[300.0, 589], [700, 300]]), np.array([[1300.0, 589], [900, 300]])]
    prob = np.zeros((5, h, w), np.float32)
    prob[0] = 1
    for slot, lane in zip((2, 3), gt):
        layer = np.zeros((h, w), np.float32)
        pts = np.round((lane + 0.5) * [w / 1640, h / 590] - 0.5).astype(np.int32)
        cv2.line(layer, tuple(pts[0]), tuple(pts[1]), 1.0, 5)
        prob[slot] = layer
        prob[0] -= layer
    lanes = probabilities_to_lanes(prob, np.ones(4), CULANE_ROWS, 1640, 590)
    preds = [np.array(p) for _, p in lanes]
    text = format_lines(preds)
    assert text.count("\n") == 2
    r = match_frame(gt, preds)
    assert int((r.matched_iou > 0.5).sum()) == 2


def test_tracking_follows_one_lane_where_the_row_argmax_jumps():
    h, w = 64, 192
    prob = np.zeros((5, h, w), np.float32)
    prob[0] = 1.0
    for r in range(h):
        a = int(40 + r * 0.3)  # the lane the car is on
        b = 150  # another lane, stronger in the upper rows (a slot mix-up far from the car)
        prob[2, r, a] = 0.6
        prob[2, r, b] = 0.9 if r < h // 2 else 0.4
        prob[0, r, [a, b]] = 0.1
    rows = [589 - 20 * m for m in range(18)]
    row_xs = [x for x, _ in probabilities_to_lanes(prob, np.ones(4), rows, 1640, 590, blur=1)[0][1]]
    tracked = [x for x, _ in probabilities_to_lanes(prob, np.ones(4), rows, 1640, 590, blur=1, point_search="track")[0][1]]
    assert max(row_xs) > 1200  # the per-row arg-max jumps to the other lane
    assert max(tracked) < 700 and len(tracked) == 18  # tracking stays on the lane from the bottom up
