"""The experiment matrix, the model-selection and budget rules, paired bootstrap intervals, and the
error analysis."""

import json
import shutil

import cv2
import numpy as np
import pytest
import yaml

from conftest import ROOT, write_culane_frame, write_culane_lists
from hdlane.config import deep_update, load_config
from hdlane.datasets import culane as culane_ds
from hdlane.detector.sets import build_training_sets
from hdlane.core.errors import InputError
from hdlane.core.io import read_table
from hdlane.experiments import (check_experiments, evaluations, experiment_runs, feature_detector_run,
                                painting_generator_config, painting_painter_seed, painting_parts, paintings,
                                variant_generator_config)
from hdlane.report.comparisons import paired_bootstrap
from hdlane.report.error_analysis import analyse_errors, geometric_slots
from hdlane.world.horizon import cut_fraction, domain_crop, read_crop, write_crop


def _config(**overrides):
    return load_config(ROOT / "config" / "config.yaml", overrides or None)


def test_every_run_validates_on_its_own_training_domain():
    config = _config()
    runs = experiment_runs(config)
    assert {r["experiment"] for r in runs} == set(config["experiments"])
    for r in runs:
        if r["train"] == "target":
            assert r["val_domain"] == r["train_domain"] and r["val_kind"] == config["domains"][r["train_domain"]]["kind"]
        else:
            assert r["val_domain"] == "source" and r["val_kind"] == "source"
    # target-trained runs are scored on their own target only; the others on every target
    pairs = {(e["id"], e["target"]) for e in evaluations(config, runs)}
    assert ("target_only-culane-s0", "tusimple") not in pairs and ("target_only-culane-s0", "culane") in pairs
    assert {("ours-source-s0", "culane"), ("ours-source-s0", "tusimple")} <= pairs


def test_equal_budget_unless_an_experiment_says_otherwise():
    config = _config()
    steps = {r["id"]: r["steps"] for r in experiment_runs(config)}
    assert set(steps.values()) == {config["detector"]["steps"]}  # source (540 photos), target (200), painted (300)
    changed = _config(experiments={"ours": {"steps": 7}})
    steps = {r["experiment"]: r["steps"] for r in experiment_runs(changed)}
    assert steps.pop("ours") == 7 and set(steps.values()) == {config["detector"]["steps"]}


def test_every_experiment_trains_each_of_its_detectors_on_the_same_data_and_budget():
    from hdlane.detector import postprocess_config, training_config

    config = _config(detectors=["erfnet", "ganet_small"], experiments={"target_only": {"detectors": ["erfnet"]}},
                     detector={"ganet": {"lr": 0.002}})
    runs = experiment_runs(config)
    by_id = {r["id"]: r for r in runs}
    # detector.name keeps the short ids (paths of existing runs do not move); the other is named
    assert by_id["ours-source-s0"]["detector"] == "erfnet" and by_id["ours-source-s0"]["label"] == "ours"
    g = by_id["ours-ganet_small-source-s0"]
    assert g["detector"] == "ganet_small" and g["label"] == "ours - ganet_small"
    same = ("experiment", "train_domain", "val_domain", "seed", "train", "scenes", "images", "K_image", "steps")
    assert {k: g[k] for k in same} == {k: by_id["ours-source-s0"][k] for k in same}
    assert not any(r["detector"] == "ganet_small" for r in runs if r["experiment"] == "target_only")
    own_list = {"target_only", "max_squares"}  # experiments that name their detectors (max_squares: slot models only)
    assert {r["experiment"] for r in runs if r["detector"] == "ganet_small"} == set(config["experiments"]) - own_list
    # each detector's own options: ganet's lr and block, erfnet's config untouched by detector.ganet
    cfg_g, cfg_e = training_config(config["detector"], "ganet_small"), training_config(config["detector"], "erfnet")
    assert cfg_g["name"] == "ganet_small" and cfg_g["lr"] == 0.002 and set(cfg_g["ganet"]) == {
        "neck_channels", "lfa_points", "heatmap_radius"}
    assert "ganet" not in cfg_e and cfg_e["lr"] == config["detector"]["lr"]
    assert cfg_e == training_config(_config()["detector"], "erfnet")  # a ganet block changes no erfnet run
    assert set(postprocess_config(config["detector"], "ganet_small")) == {
        "keypoint_threshold", "start_radius", "assign_radius", "min_points"}
    assert "existence_threshold" in postprocess_config(config["detector"], "erfnet")


def test_ganet_needs_input_sizes_divisible_by_32():
    with pytest.raises(InputError, match=r"detector.input_height.*80 is not a multiple of 32.*ganet_small.*ours"):
        _config(detector={"input_height": 80}, experiments={"ours": {"detectors": ["ganet_small"]}})
    assert _config(detector={"input_height": 80})["detector"]["input_height"] == 80  # erfnet alone: fine
    # ganet_small's own input size is the one checked, and the one its runs train at
    with pytest.raises(InputError, match=r"detector.ganet.input_height.*100 is not a multiple of 32"):
        _config(detector={"ganet": {"input_height": 100}}, experiments={"ours": {"detectors": ["ganet_small"]}})
    from hdlane.detector import training_config

    config = _config(detector={"input_height": 80, "ganet": {"input_height": 128}},
                     experiments={"ours": {"detectors": ["ganet_small"]}})
    assert training_config(config["detector"], "ganet_small")["input_height"] == 128
    assert training_config(config["detector"], "erfnet")["input_height"] == 80


def test_a_generator_variant_paints_the_same_scenes_with_its_own_generator():
    """ours_attributes: the scenes, image rule, seeds and budget of ours; only the painting (the
    generator that paints the candidates the images are selected from) differs."""
    config = _config()
    by_id = {r["id"]: r for r in experiment_runs(config)}
    ours, attrs = by_id["ours-source-s0"], by_id["ours_attributes-source-s0"]
    assert ours["painting"] == "source" and attrs["painting"] == "source+attributes"
    same = ("train_domain", "val_domain", "seed", "train", "scenes", "images", "K_image", "steps", "detector")
    assert {k: attrs[k] for k in same} == {k: ours[k] for k in same}
    assert by_id["source_only-source-s0"]["painting"] is None
    assert paintings(config) == ["source", "source+attributes"]
    assert painting_parts("source+attributes") == ("source", "attributes") and painting_parts("source") == ("source", None)
    # the variant is the generator config with its own keys changed, and nothing else
    gen, variant = config["generator"], variant_generator_config(config, "attributes")
    assert variant == {**gen, "condition": "lanes_attributes"} and gen["condition"] == "lanes"
    assert variant_generator_config(config, None) == gen
    # no synthetic experiment, no painting; one that names no variant, the domain's own
    assert paintings(_config(experiments={"ours": {"train": "source"}, "ours_attributes": {"train": "source",
                                                                                          "generator": None},
                                          "random": {"train": "source"}, "scenes_only": {"train": "source"},
                                          "images_only": {"train": "source"},
                                          "ours_plus_photos": {"train": "source", "with_source_photos": False}})) == []


def test_painter_seeds_retrain_the_painter_and_every_painter_is_read_by_every_detector_seed():
    """experiments.<name>.painter_seeds: one painter per generator seed, the same generator config
    otherwise, each read by every detector seed; the config's own seed is its painting, not a copy."""
    config = _config(experiments={"ours": {"painter_seeds": [0, 2], "seeds": [0, 1]},
                                  "ours_attributes": {"painter_seeds": [1]}})
    # ours_attributes' one painter is a retrain: its config's own painter is not trained
    assert paintings(config) == ["source", "source@p2", "source+attributes@p1"]
    by_id = {r["id"]: r for r in experiment_runs(config)}
    ours = {rid: r for rid, r in by_id.items() if r["experiment"] == "ours"}
    assert sorted(ours) == ["ours-source-p0-s0", "ours-source-p0-s1", "ours-source-p2-s0", "ours-source-p2-s1"]
    assert {r["painting"] for rid, r in ours.items() if "-p0-" in rid} == {"source"}
    assert {r["painting"] for rid, r in ours.items() if "-p2-" in rid} == {"source@p2"}
    assert by_id["ours_attributes-source-p1-s0"]["painting"] == "source+attributes@p1"
    # runs without painter_seeds keep their ids and their one painter
    assert by_id["random-source-s0"]["painting"] == "source" and by_id["random-source-s0"]["painter_seed"] is None
    assert painting_parts("source+attributes@p1") == ("source", "attributes") and painting_parts("source@p2") == \
        ("source", None)
    assert painting_painter_seed("source@p12") == 12 and painting_painter_seed("source+attributes") is None
    # a retrain is its painting's generator config with the seed changed, nothing else
    retrain = painting_generator_config(config, "source+attributes@p1")
    assert retrain == {**variant_generator_config(config, "attributes"), "seed": 1}
    assert painting_generator_config(config, "source") == config["generator"]
    # the painters of a variant that sets its own seed: that seed is the variant's painting
    own = _config(generator_variants={"attributes": {"condition": "lanes_attributes", "seed": 5}},
                  experiments={"ours_attributes": {"painter_seeds": [5, 0]}})
    assert [r["painting"] for r in experiment_runs(own) if r["experiment"] == "ours_attributes"] == \
        ["source+attributes", "source+attributes@p0"]
    with pytest.raises(InputError, match=r"experiments.source_only.painter_seeds.*train: synthetic"):
        _config(experiments={"source_only": {"painter_seeds": [0, 1]}})
    with pytest.raises(InputError, match=r"painter_seeds"):
        _config(experiments={"ours": {"painter_seeds": [1, 1]}})  # the same painter twice


def test_a_painter_judged_by_a_detector_names_that_detector_run_and_refuses_an_unfit_one():
    assert feature_detector_run(_config(), "source") is None  # the term is off by default
    config = _config(generator_variants={"attributes": {"lambda_detector_features": 1.0}})
    assert feature_detector_run(config, "source") is None
    assert feature_detector_run(config, "source+attributes") == "source_only-source-s0"
    config = _config(generator={"lambda_detector_features": 1.0, "detector_features_from": "source_augmented"},
                     experiments={"source_augmented": {"seeds": [3]}})
    assert feature_detector_run(config, "source") == "source_augmented-source-s3"
    with pytest.raises(InputError, match=r"generator.detector_features_from.*'nope' is not an experiment"):
        _config(generator={"lambda_detector_features": 1.0, "detector_features_from": "nope"})
    for judge in ("target_only", "ours", "max_squares"):  # not the source's own photos alone
        with pytest.raises(InputError, match=rf"generator.detector_features_from.*'{judge}' is not"):
            _config(generator={"lambda_detector_features": 1.0, "detector_features_from": judge})
    with pytest.raises(InputError, match=r"generator_variants.attributes.detector_features_from.*'random'"):
        _config(generator_variants={"attributes": {"lambda_detector_features": 1.0,
                                                   "detector_features_from": "random"}})


def test_a_generator_variant_is_checked_before_any_job_naming_its_key():
    with pytest.raises(InputError, match=r"experiments.ours.generator.*'nope' is not in generator_variants "
                                         r"\(known: attributes\)"):
        _config(experiments={"ours": {"generator": "nope"}})
    with pytest.raises(InputError, match=r"experiments.source_only.generator.*train: synthetic"):
        _config(experiments={"source_only": {"generator": "attributes"}})
    # the generator checks run on the variant's config and name the variant's key
    with pytest.raises(InputError, match=r"generator_variants.attributes.condition.*masks.attributes"):
        _config(masks={"attributes": False})
    with pytest.raises(InputError, match=r"generator.width \(as generator_variants.p2p uses it\).*n_downsample"):
        _config(generator={"name": "oasis", "width": 200, "n_blocks": 4, "n_downsample": 4},
                generator_variants={"p2p": {"name": "pix2pixhd"}})
    # a variant may paint at its own size; the size is checked against its own depth and named as its key
    with pytest.raises(InputError, match=r"generator_variants.small.width: 100 is not a multiple of 2\^\("
                                         r"generator.n_downsample \(as generator_variants.small uses it\)\) = 8"):
        _config(generator={"name": "pix2pixhd"}, generator_variants={"small": {"width": 100}})
    small = variant_generator_config(_config(generator_variants={"small": {"width": 192, "height": 64,
                                                                           "batch_size": 4, "upsample": None}}),
                                     "small")
    assert (small["width"], small["height"], small["batch_size"]) == (192, 64, 4)
    with pytest.raises(InputError, match=r"key 'generator_variants': 'a\+b' does not match"):
        _config(generator_variants={"a+b": {}})  # '+' joins a domain to a variant in paths


def test_k_image_above_the_candidates_fails_before_any_job_naming_the_key():
    config = _config()
    config["experiments"]["big"] = {**config["experiments"]["ours"], "K_image": 50}
    with pytest.raises(InputError, match=r"experiments.big.K_image.*n_candidates is 20"):
        check_experiments(config)
    with pytest.raises(InputError, match=r"config.yaml: experiments.big.K_image.*n_candidates is 20"):
        _config(experiments={"big": {"train": "synthetic", "K_image": 50}})  # loading the config refuses it


def test_cut_comes_from_the_camera_or_the_benchmark_reference(tmp_path):
    assert cut_fraction("auto", "culane", None, None, 0.06) == pytest.approx(240 / 590)
    assert cut_fraction("auto", "tusimple", None, None, 0.06) == pytest.approx(160 / 720)
    assert cut_fraction(0.25, "culane", 300.0, 590, 0.06) == 0.25
    camera = tmp_path / "camera.yaml"
    camera.write_text("image_width: 1640\nimage_height: 590\nfx: 1171.08\nfy: 1171.08\ncx: 820\ncy: 295\n"
                      "camera_to_vehicle:\n  translation_m: [1.5, 0, 1.45]\n  rotation_deg: {roll: 0, pitch: 2.0, yaw: 0}\n")
    # pitch 2 deg down: the horizon is f * tan(2 deg) = 40.9 px above the principal row
    flat = domain_crop("auto", "culane", camera, 0.0)
    assert flat["cut_top"] == pytest.approx((295 - 1171.08 * np.tan(np.radians(2))) / 590, abs=1e-3)
    assert flat["from"] == "camera horizon" and flat["image_height"] == 590
    assert domain_crop("auto", "culane", camera, 0.06)["cut_top"] == pytest.approx(flat["cut_top"] - 0.06)
    assert domain_crop("auto", "tusimple", None, 0.06) == {"cut_top": pytest.approx(160 / 720),
                                                            "from": "tusimple reference"}
    assert domain_crop(0.3, "culane", camera, 0.06) == {"cut_top": 0.3, "from": "given"}


def test_a_domain_crop_file_round_trips_and_a_bad_one_names_the_file(tmp_path):
    written = write_crop(tmp_path / "crop.json", "auto", "culane", None, 0.06)
    assert read_crop(tmp_path / "crop.json") == pytest.approx(written["cut_top"]) == pytest.approx(240 / 590)
    for bad in ('{"cut_top": 1.5}', '{"cut": 0.3}', '[0.3]', '{"cut_top": true}'):
        (tmp_path / "bad.json").write_text(bad)
        with pytest.raises(InputError, match=r"bad.json: crop file needs 'cut_top'"):
            read_crop(tmp_path / "bad.json")


def _culane_root(root, n=(6, 3, 4), size=(328, 118)):
    """A CULane-layout root with train / val / test frames; lanes as .lines.txt, labels as PNG."""
    rng = np.random.default_rng(0)
    w, h = size
    splits = {}
    for split, count in zip(("train", "val", "test"), n):
        entries = []
        for i in range(count):
            entry = f"/driver_{split}/clip/{i:05d}.jpg"
            img = rng.normal(90, 10, (h, w, 3)).clip(0, 255).astype(np.uint8)
            label = np.zeros((h, w), np.uint8)
            lanes = []
            for slot, x0 in enumerate((0.2 * w, 0.4 * w, 0.6 * w, 0.8 * w), start=1):
                pts = np.array([[x0 + rng.uniform(-3, 3), h - 1], [w / 2, h * 0.45]])
                cv2.line(img, tuple(pts[0].astype(int)), tuple(pts[1].astype(int)), (230, 230, 230), 2)
                cv2.line(label, tuple(pts[0].astype(int)), tuple(pts[1].astype(int)), slot, 3)
                lanes.append(np.stack([np.linspace(pts[0, 0], pts[1, 0], 6), np.linspace(pts[0, 1], pts[1, 1], 6)], 1))
            write_culane_frame(root, entry, img, label)
            culane_ds.write_lines_file(root / culane_ds.lines_name(entry).lstrip("/"), lanes)
            entries.append(entry)
        splits[split] = entries
    write_culane_lists(root, splits)
    return splits


def test_a_target_run_reads_its_train_and_val_splits_and_never_the_test_split(tmp_path):
    root = tmp_path / "CULane"
    _culane_root(root)
    # Take the test split away entirely: building the sets must not notice.
    shutil.rmtree(root / "driver_test")
    (root / "list" / "test.txt").unlink()
    spec = {"train": "target", "kind": "culane", "val_fraction": 0.1, "val_block": 10, "val_seed": 0}
    counts = build_training_sets(spec, {"root": str(root)}, tmp_path / "run" / "train.parquet",
                                 tmp_path / "run" / "val.parquet")
    assert counts == {"train": 6, "val": 3}
    train = read_table(tmp_path / "run" / "train.parquet").to_pandas()
    val = read_table(tmp_path / "run" / "val.parquet").to_pandas()
    assert all("driver_train" in p for p in train["image"]) and all("driver_val" in p for p in val["image"])
    assert set(val["gt_width"]) == {328} and set(val["gt_height"]) == {118}
    first = json.loads(val["lanes"].iloc[0])
    assert len(first) == 4 and len(first[0]) == 6


def test_paired_bootstrap_interval_excludes_zero_only_for_a_real_difference():
    rng = np.random.default_rng(0)
    n = 200

    def culane(tp_rate, seed):
        r = np.random.default_rng(seed)
        frames = [[f"f{i}", "normal", 4, 4, int(r.binomial(4, tp_rate))] for i in range(n)]
        tp = sum(f[4] for f in frames)
        return {"kind": "culane", "frames": frames, "total": {"f1": tp / (4 * n)}}

    better = [culane(0.8, s) for s in (1, 2)]
    worse = [culane(0.6, s) for s in (3, 4)]
    same = [culane(0.6, s) for s in (5, 6)]
    real = paired_bootstrap(better, worse, n_boot=500)
    assert real["excludes_zero"] and real["low"] > 0 and 0.15 < real["diff"] < 0.25
    assert real["runs"] == [2, 2] and real["frames"] == n
    noise = paired_bootstrap(same, worse, n_boot=500)
    assert not noise["excludes_zero"] and noise["low"] < 0 < noise["high"]
    # frames are paired by name, whatever their order
    shuffled = [{**worse[0], "frames": [worse[0]["frames"][i] for i in rng.permutation(n)]}]
    assert paired_bootstrap(better[:1], shuffled, n_boot=200)["diff"] == pytest.approx(
        paired_bootstrap(better[:1], worse[:1], n_boot=200)["diff"])
    # seeds that disagree widen the interval: runs are resampled as well as frames
    spread = paired_bootstrap([culane(0.9, 7), culane(0.5, 8)], [culane(0.7, 9), culane(0.7, 10)], n_boot=500)
    tight = paired_bootstrap([culane(0.7, 7), culane(0.7, 8)], [culane(0.7, 9), culane(0.7, 10)], n_boot=500)
    assert spread["runs_resampled"] and not spread["excludes_zero"]
    assert spread["high"] - spread["low"] > 2 * (tight["high"] - tight["low"])
    tus = lambda acc: {"kind": "tusimple", "frames": [[f"c/{i}/20.jpg", acc + 0.01 * (i % 3), 0.0, 0.0] for i in range(50)]}  # noqa: E731
    assert paired_bootstrap([tus(0.9)], [tus(0.9)])["diff"] == 0.0
    with pytest.raises(ValueError, match="same test frames"):
        paired_bootstrap(better[:1], [{**worse[0], "frames": worse[0]["frames"][:10]}])


def test_a_side_with_several_painters_resamples_painters_then_their_detector_seeds():
    """Runs of one painter are not independent draws of the method: with painters that disagree, the
    two-stage interval is wider than one that resamples the runs as if they were independent, and
    the side is the mean of its painters' means."""
    n = 200

    def culane(tp_rate, seed):
        r = np.random.default_rng(seed)
        frames = [[f"f{i}", "normal", 4, 4, int(r.binomial(4, tp_rate))] for i in range(n)]
        return {"kind": "culane", "frames": frames}

    # three painters, two detector seeds each: the painters disagree, the seeds of one painter agree
    painted = [culane(rate, 10 * k + s) for k, rate in enumerate((0.5, 0.7, 0.9)) for s in (0, 1)]
    painters = ["source", "source", "source@p1", "source@p1", "source@p2", "source@p2"]
    photos = [culane(0.6, 100), culane(0.6, 101)]
    flat = paired_bootstrap(painted, photos, n_boot=1000)
    nested = paired_bootstrap(painted, photos, n_boot=1000, groups_a=painters, groups_b=[None, None])
    assert nested["painters"] == [3, 1] and flat["painters"] == [1, 1]
    assert nested["diff"] == pytest.approx(flat["diff"])  # equal seeds per painter: the same mean
    assert nested["high"] - nested["low"] > 1.2 * (flat["high"] - flat["low"])
    # one painter (or no names) is the flat bootstrap, to the digit
    same = paired_bootstrap(painted, photos, n_boot=300, seed=3, groups_a=["source"] * 6)
    assert same == {**paired_bootstrap(painted, photos, n_boot=300, seed=3), "painters": [1, 1]}
    # unequal seeds per painter: each painter weighs the same
    uneven = paired_bootstrap(painted[:3], photos, n_boot=200, groups_a=painters[:3])
    heads = [sum(f[4] for f in r["frames"]) / (4 * n) for r in painted[:3]]
    photo = np.mean([sum(f[4] for f in r["frames"]) / (4 * n) for r in photos])
    assert uneven["diff"] == pytest.approx((np.mean(heads[:2]) + heads[2]) / 2 - photo)
    with pytest.raises(ValueError, match="one group name per run"):
        paired_bootstrap(painted, photos, groups_a=painters[:2])


def test_painter_spread_splits_a_rows_sd_into_the_detector_seeds_and_the_painters():
    from hdlane.report.comparisons import painter_spread
    from hdlane.report.tables import painters_markdown

    # two painters, two detector seeds each: painter means 0.50 and 0.70, seed spread +-0.02
    values = {("source", 0): [0.48, 0.52], ("source@p1", 1): [0.68, 0.72]}
    runs = {f"ours-source-p{seed}-s{i}": {"painting": painting, "painter_seed": seed, "selected_val_f1": 0.9 * v,
                                          "result": {"kind": "culane", "total": {"f1": v}}}
            for (painting, seed), vs in values.items() for i, v in enumerate(vs)}
    one = {"ours_attributes-source-s0": {"painting": "source+attributes", "painter_seed": None,
                                         "selected_val_f1": 0.8, "result": {"kind": "culane", "total": {"f1": 0.6}}}}
    culane = {"total_f1": {}}  # the summary key that makes an entry a CULane target's (collect_metrics)
    experiments = {"ours": {"culane": {"runs": runs, "summary": culane}},
                   "ours_attributes": {"culane": {"runs": one, "summary": culane}}}
    spread = painter_spread(experiments, {"ours": {"reference_val_f1": 0.9}})
    assert list(spread) == ["ours"]  # one painter: nothing to split
    row = spread["ours"]
    assert [(p["painting"], p["painter_seed"], p["runs"]) for p in row["painters"]] == \
        [("source", 0, 2), ("source@p1", 1, 2)]
    assert [p["culane_total_f1"] for p in row["painters"]] == pytest.approx([0.5, 0.7])
    assert [p["transfer"] for p in row["painters"]] == pytest.approx([0.5, 0.7])
    split = row["split"]["culane_total_f1"]
    within = np.var([0.48, 0.52], ddof=1)  # the same in both painters
    assert split["detector_seed_sd"] == pytest.approx(np.sqrt(within))
    assert split["painter_sd"] == pytest.approx(np.sqrt(np.var([0.5, 0.7], ddof=1) - within / 2))
    assert "tusimple_accuracy" not in row["split"]  # no such target
    text = painters_markdown(spread)
    assert "| ours | source@p1 (seed 1) | 2 | 0.70 | 70.0 | – |" in text
    assert painters_markdown({}) == ""
    # painters that differ by less than their seeds' noise: the painter's share is 0, not negative
    noisy = {f"r{p}{i}": {"painting": f"source@p{p}", "painter_seed": p, "selected_val_f1": 0.5,
                          "result": {"kind": "culane", "total": {"f1": v}}}
             for p, vs in enumerate(([0.4, 0.6], [0.6, 0.4])) for i, v in enumerate(vs)}
    split = painter_spread({"ours": {"culane": {"runs": noisy, "summary": culane}}}, {})["ours"]["split"]
    assert split["culane_total_f1"]["painter_sd"] == 0.0 and "transfer" not in split


def test_geometric_slots_number_lanes_left_to_right_from_the_centre():
    lanes = [np.array([[x, 580.0], [800, 300]]) for x in (100, 600, 1000, 1500, 1630)]
    assert geometric_slots(lanes, 1640) == ["1", "2", "3", "4", "outer"]
    assert geometric_slots(lanes[1:3], 1640) == ["2", "3"]


def test_error_analysis_counts_missed_and_false_lanes_and_draws_the_worst_frames(tmp_path):
    root = tmp_path / "CULane"
    splits = _culane_root(root, n=(0, 0, 3), size=(1640, 590))
    pred = tmp_path / "pred"
    for k, entry in enumerate(splits["test"]):
        gt = culane_ds.read_lines_file(root / culane_ds.lines_name(entry).lstrip("/"))
        keep = gt[1:3] if k == 0 else gt  # frame 0: only the ego lanes found
        extra = [np.array([[50.0, 589], [60, 400]])] if k == 1 else []  # frame 1: one false lane
        culane_ds.write_lines_file(pred / culane_ds.lines_name(entry).lstrip("/"), keep + extra)
    summary = analyse_errors("culane", root, pred, tmp_path / "e.json", tmp_path / "e.png", tmp_path / "sheet.png",
                             title="test", per_group=1)
    assert summary["gt_lanes"] == 12 and summary["predicted_lanes"] == 11 and summary["false_lanes"] == 1
    assert summary["recall_per_slot"]["1"] == pytest.approx(2 / 3) and summary["recall_per_slot"]["2"] == 1.0
    assert summary["lane_counts"]["rows_gt_columns_pred"][4][2] == 1
    assert summary["worst"][0]["frame"] == splits["test"][0] and summary["worst"][0]["tp"] == 2
    assert sum(summary["matched_iou_histogram"]["counts"]) == 10
    sheet = cv2.imread(str(tmp_path / "sheet.png"))
    assert sheet is not None and sheet.shape[1] >= 400
    assert (tmp_path / "e.png").stat().st_size > 5000


def _table3_config(**extra):
    import yaml

    from hdlane.config import deep_update

    overlay = yaml.safe_load((ROOT / "config" / "table3.yaml").read_text())
    return load_config(ROOT / "config" / "config.yaml", deep_update(overlay, extra) if extra else overlay)


def test_table3_runs_learn_from_the_benchmark_source_and_are_scored_on_the_other_targets_only():
    config = _table3_config()
    runs = {r["id"]: r for r in experiment_runs(config)}
    table3 = {i: r for i, r in runs.items() if r["experiment"].startswith("table3_")}
    assert sorted(table3) == ["table3_oasis-tusimple_train-s0", "table3_oasis_selection-tusimple_train-s0",
                              "table3_pix2pix-tusimple_train-s0", "table3_source_only-tusimple_train-s0"]
    for r in table3.values():  # validated on the benchmark source's own held-out frames
        assert r["train_domain"] == r["val_domain"] == "tusimple_train" and r["val_kind"] == "source"
    assert table3["table3_pix2pix-tusimple_train-s0"]["painting"] == "tusimple_train+pix2pixhd"
    assert table3["table3_oasis_selection-tusimple_train-s0"]["painting"] == "tusimple_train+oasis"
    # the HD-map experiments still train on the HD-map source only
    assert all(r["train_domain"] in ("source", "culane", "tusimple") for i, r in runs.items() if i not in table3)
    assert paintings(config) == ["source", "source+attributes", "tusimple_train+oasis", "tusimple_train+pix2pixhd"]
    # the paper's two SIS models as the paper trains them, beside the CPU default painter of the HD-map source
    for variant in ("oasis", "pix2pixhd"):
        gen = variant_generator_config(config, variant)
        assert gen["name"] == variant and gen["lambda_reconstruction"] == gen["lambda_diversity"] == 0
    assert config["generator"]["lambda_reconstruction"] > 0 and config["generator"]["lambda_diversity"] > 0
    pairs = {(e["id"], e["target"]) for e in evaluations(config)}
    for rid in table3:  # never scored on the benchmark it learned from
        assert (rid, "culane") in pairs and (rid, "tusimple") not in pairs
    assert ("ours-source-s0", "tusimple") in pairs
    # the same detector budget for every row
    assert {r["steps"] for r in table3.values()} == {config["detector"]["steps"]}


def test_a_benchmark_source_is_checked_before_any_job_naming_its_key():
    with pytest.raises(InputError, match=r"domains.tusimple_train.from_benchmark.*'nope' is not a target domain "
                                         r"\(targets: culane, tusimple\)"):
        _table3_config(domains={"tusimple_train": {"from_benchmark": "nope"}})
    with pytest.raises(InputError, match=r"domains.culane.from_benchmark.*kind 'source'"):
        _table3_config(domains={"culane": {"from_benchmark": "tusimple"}})
    with pytest.raises(InputError, match=r"experiments.table3_oasis.source.*'culane' is not a source domain"):
        _table3_config(experiments={"table3_oasis": {"source": "culane"}})
    with pytest.raises(InputError, match=r"experiments.target_only.source.*target experiment"):
        _table3_config(experiments={"target_only": {"source": "tusimple_train"}})
    with pytest.raises(InputError, match=r"experiments.table3_oasis.generator.*lanes_attributes.*tusimple_train"):
        _table3_config(experiments={"table3_oasis": {"generator": "attributes"}})
    # the benchmark's train split is all a benchmark source has: K_scene must fit in it
    with pytest.raises(InputError, match=r"structure.K_scene.*300 scenes.*at most 200 frames of tusimple_train "
                                         r"\(domains.tusimple.benchmark.n_train\)"):
        _table3_config(structure={"K_scene": 300})
    # a second HD-map source is still refused: "null" source would be ambiguous
    with pytest.raises(InputError, match=r"exactly one HD-map domain"):
        experiment_runs(_table3_config(domains={"tusimple_train": {"from_benchmark": None}}))


def _summary(kind, **values):
    keys = ("total_f1", "normal_f1", "curve_f1") if kind == "culane" else ("accuracy", "fp", "fn")
    return {k: {"mean": values.get(k, 0.5), "sd": 0.0, "n": 1} for k in keys}


def test_table3_is_its_own_table_and_a_tusimple_gain_with_more_false_lanes_says_so():
    from hdlane.report.tables import ablation_markdown, claims_paragraph

    def entry(domain, kind, **values):
        return {"runs": {f"x-{domain}": {"trained_on": domain}}, "summary": _summary(kind, **values)}

    experiments = {
        "ours": {"culane": entry("source", "culane", total_f1=0.3), "tusimple": entry("source", "tusimple")},
        "source_only": {"culane": entry("source", "culane", total_f1=0.2)},
        "table3_source_only": {"culane": entry("tusimple_train", "culane", total_f1=0.241)},
        "table3_oasis_selection": {"culane": entry("tusimple_train", "culane", total_f1=0.312, normal_f1=0.479)},
    }
    text = ablation_markdown(experiments, ["source_only", "ours"], {},
                             ["table3_source_only", "table3_pix2pix", "table3_oasis", "table3_oasis_selection"])
    ablation, table3 = text.split("## Table III")
    assert "Selection ablation — HD-map source" in ablation and "table3_" not in ablation
    rows = [line for line in table3.splitlines() if line.startswith("| table3_")]
    assert rows == ["| table3_source_only | tusimple_train | 24.1 | 50.0 | 50.0 | – | – | – |",
                    "| table3_oasis_selection | tusimple_train | 31.2 | 47.9 | 50.0 | – | – | – |"]
    assert "Not run by this config" in ablation_markdown(experiments, [], {}, ["nothing_here"])
    # TuSimple accuracy up, FP up: the claim says the gain came with more false lanes
    experiments["ours"]["tusimple"] = entry("source", "tusimple", accuracy=0.65, fp=0.60)
    experiments["source_only"]["tusimple"] = entry("source", "tusimple", accuracy=0.55, fp=0.40)
    claim = {"a": "ours", "b": "source_only", "target": "tusimple", "kind": "tusimple", "claim": "c",
             "diff": 0.10, "low": 0.02, "high": 0.18, "excludes_zero": True, "frames": 120, "runs": [1, 1]}
    assert "FP rate rose too (40.0 → 60.0 %)" in claims_paragraph(experiments, [claim])
    experiments["ours"]["tusimple"] = entry("source", "tusimple", accuracy=0.65, fp=0.30)
    assert "FP rate rose" not in claims_paragraph(experiments, [claim])


def test_a_claim_says_how_many_painters_its_painted_side_drew_and_when_it_drew_one():
    from hdlane.report.tables import claims_paragraph

    def entry(painting):
        return {"runs": {"x": {"trained_on": "source", "painting": painting}}, "summary": _summary("culane")}

    experiments = {"ours": {"culane": entry("source")}, "source_only": {"culane": entry(None)}}
    claim = {"a": "ours", "b": "source_only", "target": "culane", "kind": "culane", "claim": "c", "diff": -0.3,
             "low": -0.4, "high": -0.2, "excludes_zero": True, "frames": 180, "runs": [6, 3], "painters": [3, 1]}
    text = claims_paragraph(experiments, [claim])
    assert "(180 frames, 6 + 3 runs; 3 painters of ours)" in text and "leaves out the painter's draw" not in text
    text = claims_paragraph(experiments, [{**claim, "runs": [3, 3], "painters": [1, 1]}])
    assert "painters of" not in text and "leaves out the painter's draw" in text
    # no painted side, no word on painters
    experiments["ours"]["culane"] = entry(None)
    text = claims_paragraph(experiments, [{**claim, "painters": [1, 1]}])
    assert "painters of" not in text and "leaves out the painter's draw" not in text


def test_default_paints_at_the_detectors_input_and_the_gpu_config_at_the_papers_size():
    """The default config paints every painting at the masks' resolution, the detector's input width
    (not half of it); config/gpu.yaml on top of config/paper.yaml paints every painting — Table III's
    variants included, which paper.yaml pins to their CPU size — at the paper's 768 x 256."""
    config = _config()
    for painting in paintings(config):
        gen = variant_generator_config(config, painting_parts(painting)[1])
        assert (gen["width"], gen["height"]) == (config["masks"]["width"], config["masks"]["height"])
        assert gen["width"] == config["detector"]["input_width"]
    paper = yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())
    gpu = yaml.safe_load((ROOT / "config" / "gpu.yaml").read_text())
    big = _config(**deep_update(paper, gpu))
    assert {p.split("+")[-1] for p in paintings(big)} >= {"oasis", "pix2pixhd", "attributes"}
    for painting in paintings(big):
        gen = variant_generator_config(big, painting_parts(painting)[1])
        assert (gen["width"], gen["height"]) == (768, 256) == (big["masks"]["width"], big["masks"]["height"])
    assert big["generator"]["name"] == "oasis" and big["detector"]["input_width"] == 768


def test_an_occluder_conditioned_painter_needs_rendered_source_photos_naming_the_key(tmp_path):
    variants = {"generator_variants": {"occluders": {"occluders": True}},
                "experiments": {"ours_occluders": {"train": "synthetic", "scenes": "diverse", "images": "diverse",
                                                   "generator": "occluders", "seeds": [0]}}}
    assert _config(**variants)["generator_variants"]["occluders"] == {"occluders": True}  # rendered photos: fine
    (tmp_path / "photos").mkdir()
    own = {"domains": {"source": {"photos": {"kind": "folder", "path": str(tmp_path / "photos")}}}}
    with pytest.raises(InputError, match=r"experiments.ours_occluders.generator.*occluder masks.*"
                                         r"domains.source.photos is a folder"):
        _config(**deep_update(variants, own))
    with pytest.raises(InputError, match=r"experiments.table3_oasis.generator.*occluder masks.*tusimple_train"):
        _table3_config(generator_variants={"occluders": {"occluders": True}},
                       experiments={"table3_oasis": {"generator": "occluders"}})
