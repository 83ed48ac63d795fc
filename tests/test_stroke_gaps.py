"""Breaking painted strokes as a detector augmentation (``augment: [stroke_gaps]``, issue 40): a
broken lane loses its paint in stretches and nowhere else, its label stays whole, the draws are the
run's own stream (a run without it trains on the batches it always did), and the ranges are part of
only the runs that use them."""

import cv2
import numpy as np
import pytest
import torch

from conftest import ROOT
from hdlane.config import load_config
from hdlane.core.errors import InputError
from hdlane.detector.augment import stroke_gaps
from hdlane.detector.train import StepBatches, train_detector
from hdlane.experiments import experiment_runs, run_training_config
from test_detector import CFG, POST, _lane_set

SPEC = {"p": 1.0, "keep": [0.5, 0.5], "run_rows": [4, 4]}


def _road():
    """A grey road with two white strokes (slots 2 and 3) along 96 rows, their labels 2 px wide."""
    image = np.full((96, 128, 3), 90, np.uint8)
    image[:, 40:46] = 235
    image[:, 80:86] = 235
    label = np.zeros((96, 128), np.uint8)
    label[:, 42:44] = 2
    label[:, 82:84] = 3
    return image, label


def _painted_rows(image, columns):
    return (image[:, columns, 0].astype(int).max(axis=1) > 160)


def test_a_broken_lane_loses_its_paint_in_stretches_and_nothing_else_changes():
    image, label = _road()
    out = stroke_gaps(image, label, np.random.default_rng(0), SPEC)
    for columns in (slice(40, 46), slice(80, 86)):
        painted = _painted_rows(out, columns)
        assert 0.2 < painted.mean() < 0.8  # about half the stretches keep their paint
        # stretches, not scattered rows: far fewer changes along the lane than rows erased
        assert np.count_nonzero(np.diff(painted.astype(int))) < 0.5 * (~painted).sum()
        erased = ~painted
        assert out[erased][:, columns].mean() < 110  # asphalt, not a dark or bright streak
    assert np.array_equal(out[:, :30], image[:, :30]) and np.array_equal(out[:, 96:], image[:, 96:])
    assert np.array_equal(out[:, 56:70], image[:, 56:70])  # the road between the lanes untouched
    assert np.array_equal(label, _road()[1])  # the label stays continuous


def test_stroke_gaps_are_seeded_and_p_zero_or_keep_one_changes_nothing():
    image, label = _road()
    a = stroke_gaps(image, label, np.random.default_rng([3, 7]), SPEC)
    assert np.array_equal(a, stroke_gaps(image, label, np.random.default_rng([3, 7]), SPEC))
    assert not np.array_equal(a, stroke_gaps(image, label, np.random.default_rng([4, 7]), SPEC))
    assert np.array_equal(stroke_gaps(image, label, np.random.default_rng(0), {**SPEC, "p": 0.0}), image)
    assert np.array_equal(stroke_gaps(image, label, np.random.default_rng(0), {**SPEC, "keep": [1.0, 1.0]}), image)
    gone = stroke_gaps(image, label, np.random.default_rng(0), {**SPEC, "keep": [0.0, 0.0]})
    assert not _painted_rows(gone, slice(40, 46)).any() and not _painted_rows(gone, slice(80, 86)).any()


def test_a_run_with_stroke_gaps_changes_only_the_images_near_its_lanes(tmp_path):
    manifest, _ = _lane_set(tmp_path, n=6)
    from hdlane.detector.data import load_cached

    data = load_cached(manifest, (CFG["input_width"], CFG["input_height"]), with_labels=True, cut_top=0.0)
    cfg = {**CFG, "rotation_deg": 0.0}
    plain = StepBatches(data, 2, 0, cfg)
    broken = StepBatches(data, 2, 0, cfg, stroke_gaps_spec={**SPEC, "keep": [0.0, 0.0]})
    changed = 0
    for step in range(3):
        _, x0, y0, e0 = plain[step]
        _, x1, y1, e1 = broken[step]
        assert np.array_equal(y0, y1) and np.array_equal(e0, e1)  # the same images, labels, existence
        # erased: a lane's label pixels widened by WIDEN_PX in both directions
        near = np.stack([cv2.dilate(((y > 0) & (y != 255)).astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
                         for y in y0])
        differs = (x0 != x1).any(axis=1)
        assert not (differs & ~near).any()
        changed += int(differs.any())
    assert changed == 3
    # A photometric run draws the same photometric changes with stroke gaps as without.
    photo = {"p": 1.0, "brightness": 0.25, "contrast": 0.35, "gamma": 0.35, "hue_deg": 18.0, "blur_sigma": 1.2,
             "noise": 8.0}
    a = StepBatches(data, 2, 0, cfg, photometric_spec=photo)[1][1]
    b = StepBatches(data, 2, 0, cfg, photometric_spec=photo, stroke_gaps_spec={**SPEC, "p": 0.0})[1][1]
    assert np.array_equal(a, b)


def test_a_stroke_gaps_run_trains_and_records_it(tmp_path):
    manifest, val = _lane_set(tmp_path, n=8)
    cfg = {**CFG, "augment": ["stroke_gaps"], "stroke_gaps": SPEC}
    out = train_detector(manifest, cfg, 0, tmp_path / "m.pt", tmp_path / "ck", val, POST, 0.0)
    plain = train_detector(manifest, CFG, 0, tmp_path / "p.pt", tmp_path / "ck_p", val, POST, 0.0)
    assert out["augment"] == ["stroke_gaps"]
    assert out["history"][0]["loss"] != plain["history"][0]["loss"]


def _runs(**overrides):
    # ours breaks its strokes whatever the default config says, so both kinds of run are there
    overrides = {"experiments": {"ours": {"augment": ["stroke_gaps"]}}, **overrides}
    config = load_config(ROOT / "config" / "config.yaml", overrides)
    return {r["id"]: run_training_config(config, r) for r in experiment_runs(config)}


def test_the_stroke_gaps_ranges_are_part_only_of_the_runs_that_use_them():
    before = _runs()
    users = {i for i, cfg in before.items() if "stroke_gaps" in cfg["augment"]}
    others = set(before) - users
    assert "ours-source-s0" in users and "source_only-source-s0" in others
    assert all("stroke_gaps" not in before[i] for i in others)
    assert "photometric" in before["source_augmented-source-s0"]
    assert "photometric" not in before["source_only-source-s0"]
    after = _runs(detector={"stroke_gaps": {"p": 0.25}})
    assert all(after[i] == before[i] for i in others)  # editing the ranges retrains no other run
    assert all(after[i]["stroke_gaps"]["p"] == 0.25 and after[i] != before[i] for i in users)


def test_an_unknown_augmentation_is_refused_naming_the_key():
    with pytest.raises(InputError, match="augment"):
        load_config(ROOT / "config" / "config.yaml",
                    {"experiments": {"ours": {"train": "synthetic", "augment": ["dashes"]}}})


def _with_paint_maps(folder, manifest):
    """Beside each label of ``manifest`` an attribute map that paints its lanes on alternate 8-row
    stretches (a dashed marking of every lane), as masks.attributes writes them."""
    import pandas as pd

    for label in pd.read_parquet(manifest)["label"]:
        mask = cv2.imread(str(folder / label), cv2.IMREAD_UNCHANGED)
        dashes = ((np.arange(mask.shape[0]) // 8) % 2 == 0)[:, None] & (mask > 0)
        cv2.imwrite(str(folder / label.replace(".png", ".attributes.png")), (dashes * 3).astype(np.uint8))


def test_map_gaps_erase_the_paint_where_the_map_has_none_and_need_the_maps(tmp_path):
    from hdlane.detector.data import PaintMaps, load_cached, training_data_digest

    manifest, val = _lane_set(tmp_path, n=6)
    with pytest.raises(InputError, match="train0_m.attributes.png: no attribute map"):
        PaintMaps(manifest, (CFG["input_width"], CFG["input_height"]), 0.0)
    _with_paint_maps(tmp_path, manifest)
    size = (CFG["input_width"], CFG["input_height"])
    data = load_cached(manifest, size, with_labels=True, cut_top=0.0)
    paint = PaintMaps(manifest, size, 0.0)
    cfg = {**CFG, "rotation_deg": 0.0}
    plain, gaps = StepBatches(data, 2, 0, cfg), StepBatches(data, 2, 0, cfg, paint=paint)
    _, x0, y0, _ = plain[0]
    _, x1, y1, _ = gaps[0]
    assert np.array_equal(y0, y1)
    lanes = (y0 > 0) & (y0 != 255)
    gap_rows = ((np.arange(y0.shape[1]) // 8) % 2 == 1)[None, :, None]
    deep_in_gaps = lanes & gap_rows & np.roll(gap_rows, 3, axis=1) & np.roll(gap_rows, -3, axis=1)
    deep_on_dashes = lanes & ~gap_rows & np.roll(~gap_rows, 3, axis=1) & np.roll(~gap_rows, -3, axis=1)
    bright0, bright1 = x0.mean(axis=1), x1.mean(axis=1)  # normalized input, brighter = paint
    assert bright1[deep_in_gaps].mean() < bright0[deep_in_gaps].mean() - 0.5  # paint gone in the gaps
    assert np.array_equal(bright1[deep_on_dashes], bright0[deep_on_dashes])  # kept on the dashes
    # The maps are part of what a run reads: another map, another run (never a resumed stale one).
    before = training_data_digest(manifest, val, 0.0, paint_maps=paint.paths)
    assert before != training_data_digest(manifest, val, 0.0)
    path = tmp_path / "train0_m.attributes.png"
    cv2.imwrite(str(path), np.zeros_like(cv2.imread(str(path), cv2.IMREAD_UNCHANGED)))
    assert training_data_digest(manifest, val, 0.0, paint_maps=paint.paths) != before
    out = train_detector(manifest, {**CFG, "augment": ["map_gaps"]}, 0, tmp_path / "m.pt", tmp_path / "ck", val,
                         POST, 0.0)
    assert out["augment"] == ["map_gaps"]
    # A set held in memory is erased once; one decoded per batch, at every step: the same weights.
    train_detector(manifest, {**CFG, "augment": ["map_gaps"]}, 0, tmp_path / "lazy.pt", tmp_path / "ck_lazy", val,
                   POST, 0.0, image_cache_gb=0)
    held = torch.load(tmp_path / "m.pt", weights_only=True)["model"]
    lazy = torch.load(tmp_path / "lazy.pt", weights_only=True)["model"]
    assert all(torch.equal(held[k], lazy[k]) for k in held)


def test_map_gaps_without_the_maps_paint_fails_the_dry_run_naming_the_key():
    from hdlane.experiments import check_map_gaps

    config = load_config(ROOT / "config" / "config.yaml")
    config["experiments"]["ours"]["augment"] = ["map_gaps"]
    check_map_gaps(config)  # the default masks carry the map's paint
    without = {**config, "masks": {**config["masks"], "attributes": False}}
    with pytest.raises(InputError, match=r"detector.painted_augment \(used by experiments.random\): map_gaps .*"
                                         r"masks.attributes"):
        check_map_gaps(without)
    without["detector"] = {**config["detector"], "painted_augment": []}
    with pytest.raises(InputError, match=r"experiments.ours.augment: map_gaps .*masks.attributes"):
        check_map_gaps(without)
    config["experiments"]["target_only"]["augment"] = ["map_gaps"]
    with pytest.raises(InputError, match=r"experiments.target_only.augment: .*benchmark's labels"):
        check_map_gaps(config)


def test_painted_runs_of_the_map_break_their_strokes_by_default_and_no_other_run_does():
    config = load_config(ROOT / "config" / "config.yaml")
    runs = {r["id"]: run_training_config(config, r) for r in experiment_runs(config)}
    for run in experiment_runs(config):
        painted = run["train"] == "synthetic"
        assert ("map_gaps" in runs[run["id"]]["augment"]) == painted, run["id"]
    assert runs["source_augmented-source-s0"]["augment"] == ["photometric", "randconv"]  # its own list
    # Table III's paintings are of a benchmark's labels: no map, no map gaps.
    overlay = {"experiments": {"t3": {"train": "synthetic", "source": "tusimple_train", "scenes": "random",
                                      "images": "random", "seeds": [0]}},
               "domains": {"tusimple_train": {"kind": "source", "from_benchmark": "tusimple"}}}
    table3 = load_config(ROOT / "config" / "config.yaml", overlay)
    run = next(r for r in experiment_runs(table3) if r["experiment"] == "t3")
    assert run_training_config(table3, run)["augment"] == []
    off = load_config(ROOT / "config" / "config.yaml", {"detector": {"painted_augment": []}})
    assert all(run_training_config(off, r)["augment"] == (r["augment"] or []) for r in experiment_runs(off))
