"""ERFNet detector: shapes, slot learning, budget, selection, precision, cache, post-processing."""

import json

import cv2
import numpy as np
import pandas as pd
import pytest
import torch

from hdlane.datasets.culane import format_lines
from hdlane.detector import build_detector, known_detectors
from hdlane.detector.checkpoint import load_detector
from hdlane.detector.data import augment, load_cached
from hdlane.splits import source_val_frames
from hdlane.detector.infer import CULANE_ROWS, LanePredictor, probabilities_to_lanes, sample_rows
from hdlane.detector.train import batch_indices, learning_rate, train_detector
from hdlane.core.errors import InputError
from hdlane.metrics.culane import match_frame

CFG = dict(name="erfnet", width=0.25, input_width=96, input_height=32, steps=4, batch_size=4, optimizer="adam",
           lr=0.006, momentum=0.9, weight_decay=1e-4, poly_power=0.9, warmup_steps=2, background_weight=0.4,
           existence_weight=0.1, rotation_deg=1.0, flip_probability=0.0, device="cpu", precision="fp32",
           channels_last=False, val_every=2)
POST = dict(existence_threshold=0.5, point_threshold=0.3, blur=1, lane_probability="slot", point_search="row",
            track_window=0.06)
LANE_X = (10, 34, 62, 86)  # slots 1..4 at the bottom row, left to right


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
    assert known_detectors() == ["erfnet", "ganet_small"]
    with pytest.raises(InputError, match="detector.name.*unknown model"):
        build_detector("lanenet", input_height=32, input_width=96)


def _lane_image(rng, n_slots=4, h=32, w=96):
    """A road-like image with up to four bright lines converging to a vanishing point, and its
    slot mask (1..4 left to right)."""
    img = rng.normal(90, 12, (h, w, 3)).clip(0, 255).astype(np.uint8)
    mask = np.zeros((h, w), np.uint8)
    shift = int(rng.integers(-3, 4))
    slots = sorted(rng.choice(4, size=n_slots, replace=False) + 1)
    for slot in slots:
        x0 = LANE_X[slot - 1] + shift
        cv2.line(img, (x0, h - 1), (w // 2 + shift, 2), (235, 235, 235), 2)
        cv2.line(mask, (x0, h - 1), (w // 2 + shift, 2), int(slot), 2)
    return img, mask, [int(s in slots) for s in range(1, 5)]


def _lane_set(folder, n=16, seed=0, name="train", n_slots=4):
    """A training manifest and a validation manifest (lanes as points) over synthetic lane images."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows, val = [], []
    for i in range(n):
        img, mask, exists = _lane_image(rng, n_slots)
        cv2.imwrite(str(folder / f"{name}{i}.png"), img)
        cv2.imwrite(str(folder / f"{name}{i}_m.png"), mask)
        rows.append({"frame_id": f"{name}{i}", "image": f"{name}{i}.png", "label": f"{name}{i}_m.png",
                     "exists": exists})
        lanes = []
        for slot in range(1, 5):
            ys, xs = np.nonzero(mask == slot)
            if len(ys):
                lanes.append([[float(xs[ys == y].mean()), float(y)] for y in sorted(set(ys.tolist()))[::3]])
        val.append({"frame_id": f"{name}{i}", "image": f"{name}{i}.png", "lanes": json.dumps(lanes),
                    "gt_width": 96, "gt_height": 32})
    pd.DataFrame(rows).to_parquet(folder / f"{name}.parquet")
    pd.DataFrame(val).to_parquet(folder / f"{name}_val.parquet")
    return folder / f"{name}.parquet", folder / f"{name}_val.parquet"


def test_slot_identity_is_learned_left_to_right(tmp_path):
    """400 steps on a tiny set: the network tells the four slots apart, in order."""
    manifest, val = _lane_set(tmp_path, n=24)
    cfg = {**CFG, "width": 0.5, "steps": 400, "batch_size": 4, "warmup_steps": 30, "val_every": 100, "precision": "auto",
           "channels_last": True, "rotation_deg": 0.0}
    summary = train_detector(manifest, cfg, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    model, saved = load_detector(tmp_path / "m.pt")
    predictor = LanePredictor(model, saved, device=torch.device("cpu"))
    rng = np.random.default_rng(99)
    images = np.stack([_lane_image(rng)[0] for _ in range(4)])
    prob, _ = predictor.probabilities(images)
    classes = prob.argmax(axis=1)
    centres = {s: float(np.nonzero(classes == s)[2].mean()) for s in range(1, 5) if (classes == s).sum() > 10}
    assert len(centres) >= 3, centres
    assert list(centres) == sorted(centres, key=centres.get)  # left-to-right order of the slots
    assert summary["selected_val"]["f1"] > 0.5


def test_budget_is_steps_whatever_the_training_set_size(tmp_path):
    small, val = _lane_set(tmp_path / "a", n=6)
    large, _ = _lane_set(tmp_path / "b", n=20)
    a = train_detector(small, CFG, 0, tmp_path / "a.pt", tmp_path / "cka", val, POST, 0.0)
    b = train_detector(large, CFG, 0, tmp_path / "b.pt", tmp_path / "ckb", val, POST, 0.0)
    assert a["steps"] == b["steps"] == CFG["steps"]
    assert a["images_seen"] == b["images_seen"] == CFG["steps"] * CFG["batch_size"]
    assert a["images"] == 6 and b["images"] == 20
    # every image is visited before any repeats, and a step's batch can be recomputed
    first = np.concatenate([batch_indices(6, 4, s, 0) for s in range(3)])
    assert sorted(first[:6]) == list(range(6))
    assert (batch_indices(6, 4, 2, 0) == first[8:]).all()


def test_learning_rate_warms_up_then_decays_to_zero():
    cfg = {"lr": 0.01, "steps": 100, "warmup_steps": 10, "poly_power": 0.9}
    lrs = [learning_rate(s, cfg) for s in range(100)]
    assert lrs[0] == pytest.approx(0.001) and lrs[9] == pytest.approx(0.01)
    assert all(a >= b for a, b in zip(lrs[9:], lrs[10:])) and lrs[-1] < 0.001


def test_checkpoint_selection_uses_validation_and_is_recorded(tmp_path):
    manifest, val = _lane_set(tmp_path, n=8)
    summary = train_detector(manifest, {**CFG, "steps": 6}, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    scores = {h["step"]: h["val"]["f1"] for h in summary["history"]}
    assert sorted(scores) == [2, 4, 6]
    best = max(scores.values())
    assert summary["selected_val"]["f1"] == best
    assert summary["selected_step"] == min(s for s, f in scores.items() if f == best)  # ties keep the earlier
    assert torch.load(tmp_path / "m.pt", weights_only=True)["step"] == summary["selected_step"]


def test_resume_gives_the_same_model_as_an_uninterrupted_run(tmp_path):
    manifest, val = _lane_set(tmp_path, n=8)
    whole = train_detector(manifest, CFG, 0, tmp_path / "whole.pt", tmp_path / "ck1", val, POST, 0.0)
    first = train_detector(manifest, CFG, 0, tmp_path / "m.pt", tmp_path / "ck2", val, POST, 0.0, stop_after_steps=2)
    assert first["interrupted_after_step"] == 2 and not (tmp_path / "m.pt").exists()
    (latest,) = (tmp_path / "ck2").glob("*/latest.pt")
    state = torch.load(latest, weights_only=True)
    assert state["step"] == 2 and "optimizer" in state and json.loads(state["config"])["seed"] == 0
    second = train_detector(manifest, CFG, 0, tmp_path / "m.pt", tmp_path / "ck2", val, POST, 0.0)
    assert [h["step"] for h in second["history"]] == [2, 4]
    a = torch.load(tmp_path / "whole.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "m.pt", weights_only=True)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert whole["history"][-1]["val"] == second["history"][-1]["val"]
    # Another config gets its own checkpoint folder and starts afresh instead of resuming; the
    # folder of the finished run it replaces is removed, not left to grow.
    other = train_detector(manifest, {**CFG, "lr": 0.01}, 0, tmp_path / "m2.pt", tmp_path / "ck2", val, POST, 0.0,
                           stop_after_steps=2)
    assert other["interrupted_after_step"] == 2 and list((tmp_path / "ck2").glob("*/latest.pt")) != [latest]
    assert len(list((tmp_path / "ck2").glob("*/latest.pt"))) == 1


def test_a_rerun_on_other_data_trains_afresh_and_equals_a_fresh_run(tmp_path, capsys):
    """The stale-resume bug: the same config in the same checkpoint folder after the training data
    changed (same paths, same manifest bytes, other images: a rerun in one results folder) must
    not take the finished checkpoint of the old data as an interrupted run of the new."""
    folder, ck = tmp_path / "set", tmp_path / "ck"
    manifest, val = _lane_set(folder, n=8, seed=0)
    train_detector(manifest, CFG, 0, tmp_path / "a.pt", ck, val, POST, 0.0)
    old_manifest = manifest.read_bytes()
    (old_folder,) = [p for p in ck.iterdir() if p.is_dir()]
    capsys.readouterr()
    manifest, val = _lane_set(folder, n=8, seed=1)  # data B written over data A
    assert manifest.read_bytes() == old_manifest  # only the images and the validation lanes differ
    second = train_detector(manifest, CFG, 0, tmp_path / "b.pt", ck, val, POST, 0.0)
    log = capsys.readouterr().out
    assert "resuming from" not in log and f"not resuming {old_folder}: made with other training data" in log
    assert [h["step"] for h in second["history"]] == [2, 4] and not old_folder.exists()
    fresh = train_detector(manifest, CFG, 0, tmp_path / "fresh.pt", tmp_path / "ck_fresh", val, POST, 0.0)
    a, b, f = (torch.load(tmp_path / n, weights_only=True)["model"] for n in ("a.pt", "b.pt", "fresh.pt"))
    assert all(torch.equal(b[k], f[k]) for k in f)  # B's weights, bit for bit
    assert not all(torch.equal(a[k], b[k]) for k in a)
    assert second["history"] == fresh["history"]
    # An interrupted run on B resumes on B (same data, same folder) and still ends at the same weights.
    train_detector(manifest, CFG, 0, tmp_path / "c.pt", tmp_path / "ck_c", val, POST, 0.0, stop_after_steps=2)
    resumed = train_detector(manifest, CFG, 0, tmp_path / "c.pt", tmp_path / "ck_c", val, POST, 0.0)
    assert "resuming from" in capsys.readouterr().out and [h["step"] for h in resumed["history"]] == [2, 4]
    c = torch.load(tmp_path / "c.pt", weights_only=True)["model"]
    assert all(torch.equal(c[k], f[k]) for k in f)


def test_a_rerun_after_the_trainer_code_changed_trains_afresh(tmp_path, capsys, monkeypatch):
    """Snakemake reruns training when the trainer's code changes (its lib_hash param); the finished
    checkpoint of the old code must not be taken up as if the run had been interrupted."""
    import hdlane.detector.train as trainer

    manifest, val = _lane_set(tmp_path, n=8)
    train_detector(manifest, {**CFG, "steps": 2}, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    (old,) = (tmp_path / "ck").glob("*/latest.pt")
    monkeypatch.setattr(trainer, "source_hash", lambda *m: "an edited trainer")
    capsys.readouterr()
    again = train_detector(manifest, {**CFG, "steps": 2}, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    log = capsys.readouterr().out
    assert "made with other detector training code" in log and "resuming from" not in log
    assert f"not resuming {old.parent}" in log and list((tmp_path / "ck").glob("*/latest.pt")) != [old]
    assert [h["step"] for h in again["history"]] == [2]


def test_training_data_digest_follows_every_file_the_trainer_reads(tmp_path):
    from hdlane.detector.data import training_data_digest

    manifest, val = _lane_set(tmp_path / "set", n=3)
    before = training_data_digest(manifest, val, 0.0)
    assert training_data_digest(manifest, val, 0.0) == before
    # another cut is other images: a changed crop.json must not resume the old run's weights
    assert training_data_digest(manifest, val, 0.25) != before
    for name in ("train1_m.png", "train2.png"):  # one label, one image: each changes the digest
        path = tmp_path / "set" / name
        data = path.read_bytes()
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        image[0, 0] = image[0, 0] + 1
        cv2.imwrite(str(path), image)
        assert training_data_digest(manifest, val, 0.0) != before
        path.write_bytes(data)
        assert training_data_digest(manifest, val, 0.0) == before  # content, not modification time
    (tmp_path / "set" / "train0.png").unlink()
    with pytest.raises(InputError, match="train0.png.*image file does not exist"):
        training_data_digest(manifest, val, 0.0)


def test_bf16_path_gives_a_finite_loss_and_the_same_prediction_format(tmp_path):
    manifest, val = _lane_set(tmp_path, n=8)
    out = {}
    for precision, layout in (("fp32", False), ("bf16", True)):
        cfg = {**CFG, "precision": precision, "channels_last": layout}
        s = train_detector(manifest, cfg, 0, tmp_path / f"{precision}.pt", tmp_path / f"ck{precision}", val, POST, 0.0)
        assert s["precision"] == precision and all(np.isfinite(h["loss"]) for h in s["history"])
        model, saved = load_detector(tmp_path / f"{precision}.pt")
        predictor = LanePredictor(model, saved, device=torch.device("cpu"))
        assert predictor.precision == precision
        image = cv2.imread(str(tmp_path / "train0.png"))
        prob, exist = predictor.probabilities(image[None])
        assert prob.dtype == np.float32 and prob.shape == (1, 5, 32, 96) and exist.shape == (1, 4)
        assert np.allclose(prob.sum(axis=1), 1.0, atol=1e-4)
        lanes = predictor.lanes([image], [sample_rows(32, 0.0, 3)], 0.0, {**POST, "existence_threshold": 0.0,
                                                                           "point_threshold": 0.0})
        out[precision] = lanes
        assert all(isinstance(slot, int) and all(len(p) == 2 for p in pts) for slot, pts in lanes[0])
    assert [s for s, _ in out["fp32"][0]] == [s for s, _ in out["bf16"][0]]


def test_cache_is_reused_and_rebuilt_when_the_manifest_or_an_image_changes(tmp_path):
    manifest, _ = _lane_set(tmp_path, n=5)
    first = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    (cached,) = (tmp_path / "cache").glob("*.npz")
    assert first["images"].shape == (5, 32, 96, 3) and first["labels"].shape == (5, 32, 96)
    again = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    assert list((tmp_path / "cache").glob("*.npz")) == [cached] and (again["labels"] == first["labels"]).all()
    table = pd.read_parquet(manifest).iloc[:3]
    table.to_parquet(manifest)
    smaller = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    assert smaller["images"].shape[0] == 3
    (rebuilt,) = (tmp_path / "cache").glob("*.npz")  # the stale cache is gone
    assert rebuilt != cached
    cv2.imwrite(str(tmp_path / "train0.png"), np.zeros((32, 96, 3), np.uint8))
    changed = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    assert changed["images"][0].max() == 0 and list((tmp_path / "cache").glob("*.npz")) != [rebuilt]


def test_cache_is_rebuilt_when_the_code_that_prepares_images_changes(tmp_path, monkeypatch):
    import hdlane

    manifest, _ = _lane_set(tmp_path, n=2)
    load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    (cached,) = (tmp_path / "cache").glob("*.npz")
    real = hdlane.source_hash
    monkeypatch.setattr(hdlane, "source_hash", lambda *m: real(*m) + "-edited")  # as after an edit of the cut/resize
    load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    (rebuilt,) = (tmp_path / "cache").glob("*.npz")
    assert rebuilt != cached


def test_a_damaged_cache_is_rebuilt(tmp_path):
    manifest, _ = _lane_set(tmp_path, n=3)
    first = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    (cached,) = (tmp_path / "cache").glob("*.npz")
    cached.write_bytes(cached.read_bytes()[:100])  # as after a disk fault
    again = load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)
    assert (again["images"] == first["images"]).all() and (again["labels"] == first["labels"]).all()
    with np.load(cached) as data:
        assert set(data.files) == {"images", "labels"}


def test_cut_and_resize_follow_the_given_cut_and_a_new_cut_rebuilds_the_cache(tmp_path):
    manifest, _ = _lane_set(tmp_path, n=2)
    data = load_cached(manifest, (96, 16), with_labels=True, cut_top=0.5)
    label = cv2.imread(str(tmp_path / "train0_m.png"), cv2.IMREAD_UNCHANGED)
    assert (data["labels"][0] == cv2.resize(label[16:], (96, 16), interpolation=cv2.INTER_NEAREST)).all()
    (cached,) = (tmp_path / "cache").glob("*.npz")
    uncut = load_cached(manifest, (96, 16), with_labels=True, cut_top=0.0)  # another camera's cut: not the old arrays
    assert (uncut["labels"][0] == cv2.resize(label, (96, 16), interpolation=cv2.INTER_NEAREST)).all()
    assert list((tmp_path / "cache").glob("*.npz")) != [cached]


def test_label_values_above_the_slots_are_an_error_naming_the_file(tmp_path):
    manifest, _ = _lane_set(tmp_path, n=2)
    mask = cv2.imread(str(tmp_path / "train1_m.png"), cv2.IMREAD_UNCHANGED)
    mask[5, 5] = 7
    cv2.imwrite(str(tmp_path / "train1_m.png"), mask)
    with pytest.raises(InputError, match=r"train1_m.png: lane label has value 7; values are 0..4"):
        load_cached(manifest, (96, 32), with_labels=True, cut_top=0.0)


def test_flip_mirrors_the_slots_so_their_order_stays_left_to_right():
    rng = np.random.default_rng(0)
    img, mask, exists = _lane_image(rng)
    flipped_img, flipped, flipped_exists = augment(img, mask, np.array(exists, np.float32), rng, 0.0, 1.0)
    assert np.array_equal(flipped > 0, mask[:, ::-1] > 0)  # the same lanes, mirrored
    cols = {s: np.nonzero(flipped == s)[1].mean() for s in range(1, 5)}
    assert sorted(cols, key=cols.get) == [1, 2, 3, 4]


def test_source_validation_frames_are_whole_blocks_and_never_everything():
    ids = [f"f{i:04d}" for i in range(100)]
    held = source_val_frames(ids, 0.1, 10, 0)
    assert len(held) == 10 and held == set(ids[min(int(i[1:]) for i in held):][:10])
    assert source_val_frames(ids, 0.1, 10, 0) == held  # deterministic
    # a drive shorter than block / fraction holds out blocks of its fraction's size, not a whole block:
    # 12 frames keep 10 or 11 to train on, not 2
    assert len(source_val_frames(ids[:30], 0.1, 10, 0)) == 3
    assert len(source_val_frames(ids[:12], 0.1, 10, 0)) == 1
    with pytest.raises(InputError, match="source_val_fraction"):
        source_val_frames(ids[:1], 0.1, 10, 0)


def test_checkpoint_from_an_incompatible_config_is_a_clear_error(tmp_path):
    model = build_detector("erfnet", input_height=32, input_width=96, width=0.5)
    torch.save({"model": model.state_dict(), "config": json.dumps({**CFG, "width": 0.25})}, tmp_path / "bad.pt")
    with pytest.raises(InputError, match="do not fit the configured detector"):
        load_detector(tmp_path / "bad.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="junk.pt: detector checkpoint is truncated or not a PyTorch file"):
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


def test_rows_map_below_the_cut():
    """With the top 40 % cut, map row r covers native rows 236 + r * 354 / h; rows above the cut
    get no points."""
    h, w = 32, 96
    prob = np.zeros((5, h, w), np.float32)
    prob[0] = 1.0
    prob[2, 10:, 40] = 0.9  # only from map row 10 down
    prob[0, 10:, 40] = 0.1
    rows = sample_rows(590, 0.4)
    assert rows[0] == 589 and min(rows) >= 236 and 236 - min(rows) > -20
    lanes = probabilities_to_lanes(prob, np.ones(4), rows + [100], 1640, 590, blur=1, cut_top=0.4)
    ys = [y for _, y in lanes[0][1]]
    assert 100 not in ys
    assert min(ys) >= 236 + (10 - 0.5) * 354 / 32 - 0.5 - 1e-6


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


def test_auto_precision_asks_the_cpu_for_bf16_instructions_not_onednn(monkeypatch):
    """oneDNN says 'bf16 supported' on any AVX512 core and then emulates it (~7x slower than fp32):
    auto must pick bf16 only where the CPU has AVX512-BF16 or AMX."""
    import torch

    from hdlane.core.registry import resolve_precision

    cpu = torch.device("cpu")
    # The pinned torch has both probes: patching them must not silently add a name torch renamed.
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: False)
    assert resolve_precision("auto", cpu) == "fp32"
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: True)
    assert resolve_precision("auto", cpu) == "bf16"
    assert resolve_precision("fp32", cpu) == "fp32" and resolve_precision("bf16", cpu) == "bf16"


def test_auto_precision_without_the_instruction_probes_asks_onednn(monkeypatch):
    """A torch without the probes (another build, another architecture) falls back to oneDNN."""
    import torch

    from hdlane.core.registry import cpu_has_native_bf16

    monkeypatch.delattr(torch.cpu, "_is_avx512_bf16_supported")
    monkeypatch.delattr(torch.cpu, "_is_amx_tile_supported")
    for answer in (True, False):
        monkeypatch.setattr(torch.ops.mkldnn, "_is_mkldnn_bf16_supported", lambda answer=answer: answer)
        assert cpu_has_native_bf16() is answer
