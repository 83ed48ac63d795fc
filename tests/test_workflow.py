"""Workflow tests: the DAG, config validation at dry-run time, a smoke run, the Lanelet2 and OpenDRIVE
paths, own photos, reruns."""

import json
import re
import shlex
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from conftest import ROOT, snakemake_command
from hdlane.world.horizon import read_crop
from snakemake_output import jobs_of, parse_jobs, scheduled

# Every test here runs Snakemake: it requests the `snakemake` fixture (conftest.run_snakemake),
# which marks it `workflow`. Assertions on what a dry run schedules read the job blocks
# (snakemake_output), not substrings: rule names also occur in the file paths of the output.


def _smoke_args():
    return ["--configfile", str(ROOT / "config" / "smoke.yaml")]


def test_dry_run_shows_the_dag_so_far(tmp_path, snakemake):
    out = snakemake(tmp_path, "-n", "results/metrics.json", *_smoke_args()).stdout
    jobs = scheduled(out)
    for rule in ("world", "masks_chunk", "masks_merge", "lane_statistics", "photos_chunk", "target_benchmark",
                 "eigenlanes", "select_scenes", "training_set", "train_detector", "predict", "evaluate", "metrics"):
        assert jobs[rule] >= 1, rule
    assert jobs["metrics"] == 1 and jobs["world"] == 3  # one world per domain: source, culane, tusimple
    # the source photos feed the generator (the critical path): they go before the target photos
    chunks = jobs_of(out, "photos_chunk")
    source = [j for j in chunks if j.wildcards["domain"] == "source"]
    targets = [j for j in chunks if j.wildcards["domain"] != "source"]
    assert source and targets
    assert all(j.priority == 1 for j in source) and all(j.priority is None for j in targets)


def test_paper_config_trains_both_detectors_in_every_table_experiment(tmp_path, snakemake):
    out = snakemake(tmp_path, "-n", "results/metrics.json", "--configfile", str(ROOT / "config" / "paper.yaml")).stdout
    trained = {j.wildcards["run"] for j in jobs_of(out, "train_detector")}
    for experiment in ("source_only", "random", "scenes_only", "images_only"):
        for seed in (0, 1, 2):
            assert {f"{experiment}-source-s{seed}", f"{experiment}-ganet_small-source-s{seed}"} <= trained
    # the headline painted rows: three painters, each read by the three detector seeds of both detectors
    for experiment in ("ours", "ours_attributes"):
        for painter in (0, 1, 2):
            for seed in (0, 1, 2):
                assert {f"{experiment}-source-p{painter}-s{seed}",
                        f"{experiment}-ganet_small-source-p{painter}-s{seed}"} <= trained
    painters = {j.wildcards["painting"] for j in jobs_of(out, "train_generator")}
    assert {"source", "source@p1", "source@p2", "source+attributes", "source+attributes@p1",
            "source+attributes@p2"} <= painters
    for target in ("culane", "tusimple"):
        assert {f"target_only-{target}-s0", f"target_only-ganet_small-{target}-s0"} <= trained
    assert not any(r.startswith("fig4_") and "ganet" in r for r in trained)
    for experiment in ("table3_source_only", "table3_pix2pix", "table3_oasis", "table3_oasis_selection"):
        assert {f"{experiment}-tusimple_train-s{seed}" for seed in (0, 1, 2)} <= trained


def test_unknown_config_key_fails_the_dry_run_naming_it(tmp_path, snakemake):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"masks": {"line_widht_px": 3}}))
    proc = snakemake(tmp_path, "-n", "--configfile", str(bad), check=False)
    assert proc.returncode != 0
    assert "line_widht_px" in proc.stdout + proc.stderr


def test_lint_is_clean(tmp_path, snakemake):
    proc = snakemake(tmp_path, "--lint", *_smoke_args(), check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Lints for" not in proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory, snakemake):
    workdir = tmp_path_factory.mktemp("smoke")
    snakemake(workdir, "--cores", "2", "results/metrics.json", *_smoke_args())
    return workdir


def test_smoke_run_writes_masks_tables_plots_and_metrics(smoke_run):
    masks = smoke_run / "results" / "masks" / "source"
    lanes = pq.read_table(masks / "lanes.parquet").to_pandas()
    frames = pq.read_table(masks / "frames.parquet").to_pandas()
    assert len(frames) == 40 and len(lanes) > 60
    assert set(lanes["slot"]) <= {1, 2, 3, 4}
    for rel in frames["mask"]:
        assert (masks / rel).is_file()
    assert (smoke_run / "results" / "report" / "source_lane_statistics.png").stat().st_size > 5000
    metrics = json.loads((smoke_run / "results" / "metrics.json").read_text())
    assert metrics["data"]["source"]["frames"] == 40
    assert metrics["run"]["config_hash"]
    experiments = metrics["experiments"]
    declared = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["experiments"]
    smoke = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())
    declared.update(smoke["experiments"])
    both = [e for e in declared if "detectors" not in smoke["experiments"].get(e, {})]
    assert set(experiments) == set(declared) | {f"{e} - ganet_small" for e in both}
    # both detector families are scored, on every target their experiment is scored on
    for e in both:
        assert set(experiments[f"{e} - ganet_small"]) == set(experiments[e])
        for target, entry in experiments[f"{e} - ganet_small"].items():
            assert all(r["detector"] == "ganet_small" for r in entry["runs"].values())
            assert "total_f1" in entry["summary"] or "accuracy" in entry["summary"]
    tables = (smoke_run / "results" / "report" / "tables.md").read_text()
    assert "| ours - ganet_small | culane |" in tables and "| ours - ganet_small | tusimple |" in tables
    categories = {"normal", "crowd", "hlight", "shadow", "noline", "arrow", "curve", "cross", "night"}
    for name, targets in experiments.items():
        assert set(targets) == {"culane", "tusimple"}, name
        for target, entry in targets.items():
            for run in entry["runs"].values():
                if target == "culane":
                    assert set(run["result"]["categories"]) == categories
                    assert {f"{c}_{'fp' if c == 'cross' else 'f1'}" for c in categories} <= set(entry["summary"])
                else:
                    assert {"accuracy", "fp", "fn"} <= set(entry["summary"])
    # Several seeds are summarised as mean and sd over the seeds.
    assert experiments["ours"]["culane"]["summary"]["total_f1"]["n"] == 2
    assert len(experiments["ours"]["tusimple"]["runs"]) == 2
    tables = (smoke_run / "results" / "report" / "tables.md").read_text()
    for title in ("Table I", "Table II", "Table III", "Fig. 4", "claims hold"):
        assert title in tables
    assert (smoke_run / "results" / "report" / "fig4_selection_size.png").stat().st_size > 5000
    generators = metrics["data"]["source"]["generators"]
    assert set(generators) == {"source", "source+attributes"}
    assert generators["source+attributes"]["quality"]["generator"] == "pix2pixhd (lanes_attributes)"
    assert "| source+attributes | pix2pixhd (lanes_attributes) |" in tables


def test_synthesis_selection_and_training_sets_of_the_experiments(smoke_run):
    import pandas as pd

    res = smoke_run / "results"
    scenes = pd.read_parquet(res / "surroundings" / "source" / "scenes.parquet")
    diverse = pd.read_parquet(res / "structure" / "source" / "selected_scenes.parquet")
    random = pd.read_parquet(res / "structure" / "source" / "random_scenes.parquet")
    assert set(scenes["frame_id"]) == set(diverse["frame_id"]) | set(random["frame_id"])
    assert set(scenes.loc[scenes["diverse"], "frame_id"]) == set(diverse["frame_id"])
    index = pd.concat([pd.read_parquet(res / "surroundings" / "source" / "candidates" / f"chunk{c}" / "index.parquet")
                       for c in (0, 1)])
    assert len(index) == 4 * len(scenes) and index["seed"].nunique() == len(index)
    for k in (2, 3, 4):
        selected = pd.read_parquet(res / "surroundings" / "source" / f"selected_images_K{k}.parquet")
        assert set(selected["K"]) == {k} and set(selected["scene_id"]) == set(scenes["frame_id"])
        for scene, group in selected.groupby("scene_id"):
            assert group["candidate"].nunique() == k
    ours = pd.read_parquet(res / "detector" / "ours-source-s0" / "train.parquet")
    assert len(ours) == 8 * 3  # K_scene x K_image
    assert {f.split("_")[0] for f in ours["frame_id"]} == set(diverse["frame_id"])
    rand = pd.read_parquet(res / "detector" / "random-source-s0" / "train.parquet")
    assert {f.split("_")[0] for f in rand["frame_id"]} == set(random["frame_id"])
    rand1 = pd.read_parquet(res / "detector" / "random-source-s1" / "train.parquet")
    assert list(rand["frame_id"]) != list(rand1["frame_id"])  # the random images follow the run's seed
    assert (res / "report" / "source_generated_samples.png").stat().st_size > 2000
    quality = json.loads((res / "report" / "source_surroundings.json").read_text())
    assert 0 < quality["ms_ssim_within_scene_mean"] <= 1
    # label consistency: the source-only detector reads every painted candidate (4 per scene, fewer
    # than consistency_candidates) and the held-out source photos it was selected on
    consistency = quality["label_consistency"]
    assert consistency["detector_run"] == "source_only-source-s0"
    assert consistency["painted"]["frames"] == len(index)
    val = pd.read_parquet(res / "detector" / "source_only-source-s0" / "val.parquet")
    assert consistency["source_photos"]["frames"] == len(val)
    assert "## Painted surroundings" in (res / "report" / "tables.md").read_text()
    assert (res / "report" / "source_label_consistency.png").stat().st_size > 2000
    # A generator variant paints the same scenes, and its experiment trains on its own candidates only,
    # selected from them as ours' are from the domain's generator's.
    ours = pd.read_parquet(res / "detector" / "ours-source-s0" / "train.parquet")
    attributes = pd.read_parquet(res / "detector" / "ours_attributes-source-s0" / "train.parquet")
    scene_of = lambda t: set(t["frame_id"].str.rsplit("_", n=1).str[0])  # noqa: E731
    assert scene_of(attributes) == scene_of(ours) == set(diverse["frame_id"])
    assert attributes["image"].str.contains("/surroundings/source+attributes/candidates/", regex=False).all()
    assert ours["image"].str.contains("/surroundings/source/candidates/", regex=False).all()
    assert sorted(attributes["label"]) == sorted(ours["label"])  # the same slot labels: only the images differ
    selected = pd.read_parquet(res / "surroundings" / "source+attributes" / "selected_images_K3.parquet")
    assert len(selected[selected["scene_id"].isin(diverse["frame_id"])]) == len(attributes)
    import torch

    for painting, with_attributes in (("source", False), ("source+attributes", True)):
        state = torch.load(res / "generator" / painting / "model.pt", weights_only=True)
        assert (json.loads(state["kwargs"])["n_attributes"] > 0) == with_attributes


def test_controls_contain_what_they_say_and_no_training_set_holds_a_held_out_frame(smoke_run):
    import pandas as pd

    from hdlane.splits import source_val_frames

    res = smoke_run / "results"
    read = lambda run: pd.read_parquet(res / "detector" / run / "train.parquet")  # noqa: E731
    photos = pd.read_parquet(res / "photos" / "source" / "photos.parquet")
    held = source_val_frames(photos["frame_id"], 0.1, 10, 0)  # the smoke config's held-out split
    val = pd.read_parquet(res / "detector" / "source_only-source-s0" / "val.parquet")
    assert set(val["frame_id"]) == held
    diverse = pd.read_parquet(res / "structure" / "source" / "selected_scenes.parquet")
    random = pd.read_parquet(res / "structure" / "source" / "random_scenes.parquet")
    # The scene pools, the generators' photos and every training set leave the held-out frames out,
    # so painting -> photo transfer is measured on frames no run (nor its painter) learned from.
    assert held.isdisjoint(diverse["frame_id"]) and held.isdisjoint(random["frame_id"])
    for painting in ("source", "source+attributes"):
        summary = json.loads((res / "generator" / painting / "train.json").read_text())
        assert summary["n_training_pairs"] == len(photos) - len(held) and summary["holdout"]["fraction"] == 0.1
    metrics = json.loads((res / "metrics.json").read_text())
    runs = {rid for targets in metrics["experiments"].values() for e in targets.values() for rid in e["runs"]}
    for run in (r for r in runs if not r.startswith("target_only")):
        assert held.isdisjoint(read(run)["source_frame"]), run
    # Painted sets hold K_scene x K_image images of K_scene masks; the photos of those masks are
    # photos_of_scenes; ours_plus_photos is ours' painted set plus the source training photos.
    ours, source = read("ours-source-s0"), read("source_only-source-s0")
    assert len(ours) == 8 * 3 and ours["label"].nunique() == 8
    scene_photos = read("photos_of_scenes-source-s0")
    assert set(scene_photos["frame_id"]) == set(diverse["frame_id"]) and len(scene_photos) == 8
    assert scene_photos["image"].str.contains("/photos/source/").all()
    mixed = read("ours_plus_photos-source-s0")
    assert sorted(mixed["image"]) == sorted(list(ours["image"]) + list(source["image"]))
    assert sorted(read("source_augmented-source-s0")["image"]) == sorted(source["image"])
    sessions = json.loads((res / "report" / "source_sessions.json").read_text())
    assert len(sessions) == 5 and sum(s["frames"] for s in sessions.values()) == 40
    assert (res / "report" / "source_sessions.png").stat().st_size > 5000
    logged = {rid: r for targets in metrics["experiments"].values() for e in targets.values()
              for rid, r in e["runs"].items()}
    assert logged["ours-source-s0"]["distinct_masks"] == 8 and logged["source_augmented-source-s0"]["augment"] == [
        "photometric", "randconv"]
    assert 1 <= logged["ours_plus_photos-source-s0"]["distinct_sessions"] <= 5
    # Maximum Squares: one run per target, scored there only, marked as seeing target images.
    for target in ("culane", "tusimple"):
        run = f"max_squares-source-{target}-s0"
        assert list(metrics["experiments"]["max_squares"]) == ["culane", "tusimple"]
        assert list(metrics["experiments"]["max_squares"][target]["runs"]) == [run]
        assert logged[run]["adapt"]["method"] == "max_squares" and logged[run]["uses_target_images"]
        adapt = pd.read_parquet(res / "detector" / run / "adapt.parquet")
        assert len(adapt) == {"culane": 6, "tusimple": 4}[target] and set(adapt.columns) == {"frame_id", "image"}
        # the target images are read with the target camera's cut, the source photos with the source's
        summary = json.loads((res / "detector" / run / "train.json").read_text())
        assert summary["cut_top"] == read_crop(res / "world" / "source" / "crop.json")
        assert json.loads((res / "world" / target / "crop.json").read_text())["from"] == "camera horizon"
    tables = (res / "report" / "tables.md").read_text()
    assert "| max_squares ‡ |" in tables and "## Painting → photo transfer" in tables
    assert set(metrics["transfer"]) >= {"ours", "random", "photos_of_scenes", "source_augmented", "source_only"}
    ref = logged["source_only-source-s0"]["selected_val_f1"]
    assert metrics["transfer"]["ours"]["reference_val_f1"] == ref  # ratios are to source_only's held-out F1
    assert metrics["transfer"]["ours"]["val_f1"]["mean"] == logged["ours-source-s0"]["selected_val_f1"]


def test_runs_validate_on_their_own_domain_with_equal_budgets_and_error_analysis(smoke_run):
    import pandas as pd

    res = smoke_run / "results"
    source_train = pd.read_parquet(res / "detector" / "source_only-source-s0" / "train.parquet")
    source_val = pd.read_parquet(res / "detector" / "source_only-source-s0" / "val.parquet")
    # 10 % of the 40-frame smoke drive, in one block (a drive under 100 frames holds out smaller blocks)
    assert set(source_train["frame_id"]).isdisjoint(source_val["frame_id"]) and len(source_val) == 4
    assert len(source_train) + len(source_val) == 40
    ours_val = pd.read_parquet(res / "detector" / "ours-source-s0" / "val.parquet")
    assert list(ours_val["frame_id"]) == list(source_val["frame_id"])  # painted runs validate on source frames
    target_val = pd.read_parquet(res / "detector" / "target_only-culane-s0" / "val.parquet")
    val_list = (res / "targets" / "culane" / "list" / "val_gt.txt").read_text()
    assert len(target_val) == 4 and all(Path(p).name in val_list for p in target_val["image"])
    metrics = json.loads((res / "metrics.json").read_text())
    steps = set()
    for name, targets in metrics["experiments"].items():
        for entry in targets.values():
            for rid, run in entry["runs"].items():
                steps.add(run["steps"])
                assert run["images_seen"] == run["steps"] * run["batch_size"] and run["train_seconds"] > 0
                # the row is "<experiment> - <detector>" for the second detector: ask the run
                assert run["validated_on"] == (run["trained_on"] if run["experiment"] == "target_only" else "source")
                assert run["precision"] in ("bf16", "fp32") and 1 <= run["selected_step"] <= run["steps"]
    assert steps == {4}  # the smoke budget, the same for every experiment
    comparisons = {(c["a"], c["b"], c["target"]) for c in metrics["comparisons"]}
    assert {("ours", "source_only", "culane"), ("ours", "random", "tusimple"),
            ("ours_attributes", "ours", "culane")} <= comparisons
    for c in metrics["comparisons"]:
        assert c["low"] <= c["diff"] <= c["high"] and c["n_boot"] == 2000
    errors = json.loads((res / "report" / "errors" / "ours-source-s0" / "culane.json").read_text())
    assert errors["frames"] == 18 and set(errors["recall_per_slot"]) == {"1", "2", "3", "4", "outer"}
    assert (res / "report" / "errors" / "ours-source-s0" / "culane_frames.png").stat().st_size > 5000
    assert "95 % CI" in (res / "report" / "tables.md").read_text()


def test_time_table_and_snakemake_report_of_the_smoke_run(smoke_run, tmp_path, snakemake):
    """Runs before any test that reruns jobs in the smoke folder (the table times the latest run)."""

    snakemake(smoke_run, "--cores", "1", "results/report/time_table.md", *_smoke_args())
    summary = json.loads((smoke_run / "results/report/time_table.json").read_text())
    rules = {r["rule"]: r for r in summary["rules"]}
    # Every rule of the run that does work is timed from its benchmark file, the critical path
    # ends at the metrics, and no job lies outside the run's makespan.
    for rule in ("world", "masks_chunk", "train_generator", "train_detector", "evaluate", "metrics"):
        assert rules[rule]["jobs"] >= 1 and rules[rule]["wall_s"] > 0, rule
    # CPU time only where jobs run for seconds: Snakemake samples a job's processes, and one that is
    # over in 0.3 s (an evaluation on a quiet machine) may end before the first sample.
    for rule in ("train_generator", "train_detector"):
        assert rules[rule]["cpu_s"] > 0, rule
    assert summary["critical_path"][-1]["rule"] == "metrics"
    assert summary["critical_path"][0]["rule"] == "world"
    assert 0 < summary["critical_path_s"] <= summary["makespan_s"] + 1
    assert rules["train_detector"]["peak_rss_mb"] > 100
    report = tmp_path / "report.zip"
    snakemake(smoke_run, "--report", str(report), *_smoke_args())
    names = zipfile.ZipFile(report).namelist()
    for item in ("time_table.md", "timeline.png", "tables.md", "fig4_selection_size.png",
                 "source_selected_masks.png", "domain_gap.png", "source_label_consistency.png"):
        assert any(n.endswith(item) for n in names), item
    sheets = sorted((smoke_run / "results/report/contact_sheets").glob("*.png"))  # a folder's files come one by one
    assert sheets and all(any(n.endswith("/" + sheet.name) for n in names) for sheet in sheets)


def test_the_readme_report_command_works_right_after_the_quick_start(smoke_run, snakemake, tmp_path):
    """The quick start's report command, as the README writes it, on a run made by its pipeline
    command (results/metrics.json; no time table, which only rule `all` builds)."""

    readme = (ROOT / "README.md").read_text()
    (command,) = {c for c in re.findall(r"`(\.venv/bin/snakemake --report [^`]+)`", readme)}
    args = shlex.split(command)[1:]
    run = tmp_path / "run"
    shutil.copytree(smoke_run, run, symlinks=True)
    for made_by_all in (run / "results/report").glob("time_table.*"):
        made_by_all.unlink()
    report = run / args[args.index("--report") + 1]
    snakemake(run, *args, *_smoke_args())
    names = zipfile.ZipFile(report).namelist()
    assert any(n.endswith("tables.md") for n in names) and any(n.endswith("domain_gap.png") for n in names)


def test_rerun_with_nothing_changed_does_nothing(smoke_run, snakemake):
    proc = snakemake(smoke_run, "-n", "results/metrics.json", *_smoke_args())
    assert "Nothing to be done" in proc.stdout + proc.stderr
    assert parse_jobs(proc.stdout + proc.stderr) == []


def test_changing_a_mask_parameter_reruns_masks_but_not_the_world(smoke_run, tmp_path, snakemake):
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump({"masks": {"line_width_px": 3}}))
    proc = snakemake(smoke_run, "-n", "results/metrics.json", *_smoke_args(), str(changed))
    jobs = scheduled(proc.stdout)
    assert jobs["masks_chunk"] >= 1 and jobs["masks_merge"] == 1 and jobs["lane_statistics"] == 1
    assert jobs["world"] == 0
    assert jobs["photos_chunk"] == 0  # target photos and labels do not depend on mask drawing
    assert jobs["target_benchmark"] == 0


def test_changing_a_targets_cut_reruns_its_crop_and_only_what_reads_that_target(smoke_run, tmp_path, snakemake):
    changed = tmp_path / "cut.yaml"
    changed.write_text(yaml.safe_dump({"domains": {"culane": {"cut_top": 0.4}}}))
    out = snakemake(smoke_run, "-n", "results/metrics.json", *_smoke_args(), str(changed)).stdout
    jobs = scheduled(out)
    assert [j.wildcards["domain"] for j in jobs_of(out, "crop")] == ["culane"]
    assert {j.wildcards["target"] for j in jobs_of(out, "predict")} == {"culane"}
    # retrained: the runs that read CULane-like images (its own train split, its unlabelled images)
    assert {j.wildcards["run"] for j in jobs_of(out, "train_detector")} == {
        "target_only-culane-s0", "target_only-ganet_small-culane-s0", "max_squares-source-culane-s0"}
    for upstream in ("world", "photos_chunk", "target_benchmark", "training_set", "train_generator",
                     "label_consistency"):
        assert jobs[upstream] == 0, upstream


def test_lanelet2_map_gives_plausible_masks(tmp_path, lanelet2_map, snakemake):
    config = yaml.safe_load((ROOT / "config" / "lanelet2_example.yaml").read_text())
    config["domains"]["source"]["map"]["path"] = str(lanelet2_map)
    config["domains"]["source"]["poses"]["n_frames"] = 60
    config["structure"] = {"K_scene": 20}  # the default's 110 scenes would not fit in 60 frames
    path = tmp_path / "ll2.yaml"
    path.write_text(yaml.safe_dump(config))
    snakemake(tmp_path, "--cores", "2", "masks", "--configfile", str(path))
    frames = pq.read_table(tmp_path / "results" / "masks" / "source" / "frames.parquet").to_pandas()
    lanes = pq.read_table(tmp_path / "results" / "masks" / "source" / "lanes.parquet").to_pandas()
    assert len(frames) == 60
    assert (frames["n_lanes"] > 0).mean() > 0.6
    # Plausible: lanes reach the lower half of the image and ego lanes straddle the image centre.
    rows_visible = np.array([np.isfinite(np.asarray(x)).sum() for x in lanes["lane_x"]])
    assert np.median(rows_visible) >= 10
    width = pq.read_schema(tmp_path / "results" / "masks" / "source" / "lanes.parquet").metadata[b"hdlane:mask_width"]
    bottom = {s: [] for s in (2, 3)}
    for slot, xs in zip(lanes["slot"], lanes["lane_x"]):
        xs = np.asarray(xs)
        if slot in bottom and np.isfinite(xs[-1]):
            bottom[slot].append(xs[-1])
    centre = int(width) / 2
    assert np.median(bottom[2]) < centre < np.median(bottom[3])


@pytest.mark.parametrize("example", ["lanelet2_example", "opendrive_example"])
def test_the_example_configs_plan_the_whole_chain_from_a_clone(tmp_path, example, snakemake):
    """Run from a clone's root (data/ beside the configs), each example plans every stage to the metrics."""
    (tmp_path / "data").symlink_to(ROOT / "data")
    proc = snakemake(tmp_path, "-n", "results/metrics.json", "--configfile", str(ROOT / "config" / f"{example}.yaml"))
    jobs = scheduled(proc.stdout)
    for rule in ("world", "masks_merge", "source_photos", "select_scenes", "train_generator", "train_detector",
                 "evaluate", "metrics"):
        assert jobs[rule] >= 1, rule


def test_target_benchmarks_are_real_layouts_that_score_perfectly_against_themselves(smoke_run):
    import cv2

    from hdlane.datasets.culane import CATEGORY_FILES, lines_name, read_lines_file, read_list, read_train_list
    from hdlane.datasets.tusimple import TuSimpleFrame, read_labels, write_predictions
    from hdlane.metrics.culane import evaluate_culane
    from hdlane.metrics.tusimple import evaluate_tusimple

    root = smoke_run / "results" / "targets" / "culane"
    test = read_list(root / "list" / "test.txt")
    assert len(test) == 18
    split = {f: read_list(root / "list" / "test_split" / f) for f in CATEGORY_FILES}
    assert sum(len(v) for v in split.values()) == 18 and all(split.values())  # every category present
    for entry in split["test7_cross.txt"]:
        assert read_lines_file(str(root) + lines_name(entry), strict=True) == []  # crossroad: no GT lanes
    image = cv2.imread(str(root) + test[0])
    assert image.shape == (590, 1640, 3)
    result = evaluate_culane(root / "list" / "test.txt", root, root, workers=1)
    assert result["fp"] == 0 and result["fn"] == 0 and result["tp"] > 30
    train = read_train_list(root / "list" / "train_gt.txt")
    assert len(train) == 6
    seg = cv2.imread(str(root) + train[0].label, cv2.IMREAD_UNCHANGED)
    assert seg.shape == (590, 1640) and set(np.unique(seg)) - {0} == {i + 1 for i, e in enumerate(train[0].exists) if e}

    ts = smoke_run / "results" / "targets" / "tusimple"
    labels = read_labels(ts / "test_label.json")
    assert len(labels) == 6 and labels[0].h_samples == list(range(160, 720, 10))
    assert cv2.imread(str(ts / labels[0].raw_file)).shape == (720, 1280, 3)
    write_predictions(smoke_run / "ts_pred.json", [TuSimpleFrame(l.raw_file, l.lanes, run_time=1.0) for l in labels])
    assert evaluate_tusimple(smoke_run / "ts_pred.json", ts / "test_label.json")["accuracy"] == 1.0


def test_contact_sheets_and_domain_gap_report(smoke_run):
    sheets = smoke_run / "results" / "report" / "contact_sheets"
    names = {p.name for p in sheets.iterdir()}
    assert {"source.png", "source_labels.png", "culane_night.png", "culane_cross.png", "tusimple.png"} <= names
    gap = json.loads((smoke_run / "results" / "report" / "domain_gap.json").read_text())
    assert set(gap) == {"source", "culane", "tusimple"}
    assert gap["culane"]["pca_distance_to_source"] > 0
    photos = pq.read_table(smoke_run / "results" / "photos" / "source" / "photos.parquet").to_pandas()
    assert len(photos) == 40 and {"photo", "mask", "style_lighting", "style_seed"} <= set(photos.columns)
    assert set(photos["style_lighting"]) <= {"day", "overcast"}  # the source's narrow range


def test_changing_k_scene_reruns_only_the_selection_and_what_depends_on_it(smoke_run, tmp_path, snakemake):
    changed = tmp_path / "k.yaml"
    changed.write_text(yaml.safe_dump({"structure": {"K_scene": 5}}))
    jobs = scheduled(snakemake(smoke_run, "-n", "results/metrics.json", *_smoke_args(), str(changed)).stdout)
    assert jobs["select_scenes"] == 1 and jobs["structure_report"] == 1
    for upstream in ("world", "masks_chunk", "eigenlanes", "scene_distance_block", "photos_chunk"):
        assert jobs[upstream] == 0, upstream


def test_changing_k_image_reruns_image_selection_and_downstream_only(smoke_run, tmp_path, snakemake):
    changed = tmp_path / "k.yaml"
    changed.write_text(yaml.safe_dump({"surroundings": {"K_image": 1}}))
    out = snakemake(smoke_run, "-n", "results/metrics.json", *_smoke_args(), str(changed)).stdout
    jobs = scheduled(out)
    for rule in ("select_images_chunk", "select_images_merge", "training_set", "train_detector", "predict", "evaluate",
                 "metrics"):
        assert jobs[rule] >= 1, rule
    for upstream in ("masks_chunk", "photos_chunk", "train_generator", "synthesize", "image_similarity",
                     "select_scenes", "surroundings_scenes"):
        assert jobs[upstream] == 0, upstream
    # Only K = 1 is newly selected, and only the experiments using the default K_image retrain
    # (random images too: their count is K_image); those with their own K_image do not.
    assert {j.wildcards["k"] for j in jobs_of(out, "select_images_chunk")} == {"1"}
    trained = {j.wildcards["run"] for j in jobs_of(out, "train_detector")}
    assert {"ours-source-s0", "random-source-s0"} <= trained
    assert not {"fig4_diverse2-source-s0", "fig4_random10-source-s0", "fig4_diverse10-source-s0"} & trained


def test_keeping_only_the_selected_candidates_selects_the_same_images_byte_for_byte(smoke_run, tmp_path, snakemake):
    """keep_candidates: selected on the finished smoke run: one paint_and_select job per painting and
    chunk replaces the three rules, writes the same similarity and selection tables and training
    sets as the three-rule run, keeps exactly the images something reads, and label consistency
    and the Fig. 5 grid still find their whole scenes."""
    import hashlib

    import pandas as pd

    run = tmp_path / "run"
    shutil.copytree(smoke_run, run, symlinks=True)
    selected = tmp_path / "selected.yaml"
    # K_image 4 of the smoke's 4 candidates would keep every image: the two runs that ask for it
    # take fewer here (and leave the byte comparison, which needs the same runs on both sides).
    selected.write_text(yaml.safe_dump({"surroundings": {"keep_candidates": "selected", "keep_all_scenes": 2},
                                        "experiments": {"fig4_diverse10": {"K_image": 3},
                                                        "fig4_random10": {"K_image": 2}}}))
    synthetic = ["random-source-s0", "random-source-s1", "ours-source-s0", "ours_attributes-source-s0",
                 "fig4_diverse2-source-s0"]
    targets = [f"results/detector/{r}/train.parquet" for r in synthetic + ["fig4_diverse10-source-s0",
                                                                            "fig4_random10-source-s0"]] + [
        "results/report/source_surroundings.json", "results/surroundings/source/label_consistency.json"]
    # The stage and what reads it, as a fresh selected-mode run makes them (an existing all-mode
    # chunk holds the same images and tables, so Snakemake may rightly reuse it).
    for painting in ("source", "source+attributes"):
        for made in ("candidates", "similarity", "selected"):
            shutil.rmtree(run / "results/surroundings" / painting / made)
    for target in targets:
        (run / target).unlink()
    out = snakemake(run, "-n", *targets, *_smoke_args(), str(selected)).stdout
    jobs = scheduled(out)
    assert jobs["paint_and_select"] == 4  # two paintings x two chunks
    assert jobs["synthesize"] == jobs["image_similarity"] == jobs["select_images_chunk"] == 0
    assert jobs["train_generator"] == jobs["surroundings_scenes"] == 0
    snakemake(run, "--cores", "2", *targets, *_smoke_args(), str(selected))

    def digest(path):
        return hashlib.sha256(path.read_bytes()).hexdigest()

    before, after = smoke_run / "results", run / "results"
    tables = [p.relative_to(before) for pattern in ("surroundings/*/similarity/*.parquet",
                                                    "surroundings/*/selected/K*/*.parquet",
                                                    "surroundings/*/selected_images_K*.parquet")
              for p in before.glob(pattern) if (after / p.relative_to(before)).exists()]
    tables += [Path(f"detector/{r}/train.parquet") for r in synthetic]
    assert len(tables) >= 15  # similarity and selections of both paintings, merged selections, training sets
    assert [t for t in tables if digest(before / t) != digest(after / t)] == []
    kept = total = 0
    whole = {}  # painting: scenes whose every candidate is on disk
    for chunk in sorted(after.glob("surroundings/*/candidates/chunk*")):
        index = pd.read_parquet(chunk / "index.parquet")
        reference = pd.read_parquet(before / chunk.relative_to(after) / "index.parquet")
        assert list(index["seed"]) == list(reference["seed"])
        on_disk = {str(p.relative_to(chunk)) for p in chunk.rglob("*.png")}
        assert on_disk == set(index.loc[index["kept"], "path"])
        assert all(digest(chunk / p) == digest(before / chunk.relative_to(after) / p) for p in on_disk)
        kept, total = kept + len(on_disk), total + len(index)
        painting = chunk.parent.parent.name
        whole[painting] = whole.get(painting, 0) + int(index.groupby("scene_id")["kept"].all().sum())
    assert 0 < kept < total
    # Label consistency and the Fig. 5 grid read the scenes kept whole (keep_all_scenes of them, and
    # those whose every candidate some run reads), all of their candidates and nothing else.
    consistency = json.loads((after / "surroundings/source/label_consistency.json").read_text())
    assert consistency["painted"]["frames"] == 4 * whole["source"]
    report = json.loads((after / "report/source_surroundings.json").read_text())
    assert 2 <= report["n_scenes_drawn"] == whole["source"] < report["n_scenes"] == report["n_images"] / 4


def test_a_lost_synthesis_chunk_is_redone_alone(smoke_run, snakemake):
    """As after a synthesis job killed before it finished (its atomic output never appeared, nor
    anything downstream of it): only that chunk and what reads it are redone."""

    res = smoke_run / "results" / "surroundings" / "source"
    moved = {res / "candidates" / "chunk1": smoke_run / "chunk1.bak",
             res / "similarity" / "chunk1.parquet": smoke_run / "similarity1.bak"}
    for src, dst in moved.items():
        shutil.move(src, dst)
    try:
        out = snakemake(smoke_run, "-n", "results/surroundings/source/similarity/chunk1.parquet",
                        *_smoke_args()).stdout
        jobs = scheduled(out)
        assert [j.wildcards for j in jobs_of(out, "synthesize")] == [{"painting": "source", "chunk": "1"}]
        assert [j.wildcards for j in jobs_of(out, "image_similarity")] == [{"painting": "source", "chunk": "1"}]
        assert set(jobs) == {"synthesize", "image_similarity"}  # no generator, masks or other chunk
    finally:
        for src, dst in moved.items():
            shutil.move(dst, src)


def test_a_real_benchmark_root_replaces_the_rendered_target(smoke_run, tmp_path, snakemake):
    """Point a target at a dataset root (here a copy of the rendered CULane-layout set, standing in
    for a real CULane download): nothing of that domain is rendered and the scores are read from
    the root, equal to those of the rendered original."""

    root = tmp_path / "CULane"
    shutil.copytree(smoke_run / "results" / "targets" / "culane", root)
    cfg = tmp_path / "real.yaml"
    cfg.write_text(yaml.safe_dump({"domains": {"culane": {"benchmark": {"root": str(root)}}}}))
    work = tmp_path / "work"
    shutil.copytree(smoke_run / "results", work / "results", ignore=shutil.ignore_patterns("evaluation", "predictions"))
    target = "results/evaluation/source_only-source-s0/culane.json"
    proc = snakemake(work, "-n", target, "results/detector/target_only-culane-s0/train.parquet",
                     *_smoke_args(), str(cfg))
    out = proc.stdout + proc.stderr
    jobs = scheduled(proc.stdout)
    predict = jobs_of(proc.stdout, "predict")
    assert predict and all(str(root) in j.files("input") for j in predict)  # predict reads the given root
    assert "results/targets/culane" not in out  # neither rendered nor read
    assert jobs["photos_chunk"] == 0 and jobs["target_benchmark"] == 0
    snakemake(work, "--cores", "2", target, *_smoke_args(), str(cfg))
    ours = json.loads((work / target).read_text())
    original = json.loads((smoke_run / target).read_text())
    assert ours["total"] == original["total"] and ours["categories"] == original["categories"]
    # a TuSimple root that already has the seg labels and lists (layout: converted) is read as it is
    converted = tmp_path / "TuSimple"
    shutil.copytree(smoke_run / "results" / "targets" / "tusimple", converted)
    as_is = tmp_path / "converted.yaml"
    as_is.write_text(yaml.safe_dump({"domains": {"tusimple": {"benchmark": {"root": str(converted),
                                                                         "layout": "converted"}}}}))
    proc = snakemake(work, "-n", "results/evaluation/target_only-tusimple-s0/tusimple.json", *_smoke_args(), str(as_is))
    assert scheduled(proc.stdout)["tusimple_conversion"] == 0
    predict = jobs_of(proc.stdout, "predict")
    assert predict and all(str(converted) in j.files("input") for j in predict)
    missing = tmp_path / "missing.yaml"
    missing.write_text(yaml.safe_dump({"domains": {"culane": {"benchmark": {"root": str(tmp_path / "nope")}}}}))
    proc = snakemake(work, "-n", "results/metrics.json", *_smoke_args(), str(missing), check=False)
    assert proc.returncode != 0 and "nope" in proc.stdout + proc.stderr


def test_the_real_data_config_runs_end_to_end_on_miniature_downloads(tmp_path, snakemake):
    """config/real.yaml on a miniature CULane and TuSimple written in the layouts the datasets are
    downloaded in (real image sizes, paths, list and label files; tests/real_layouts.py), at the
    smoke sizes: TuSimple's JSON labels are converted, Table III learns from its train split alone,
    nothing of either target is rendered, every run is scored on the given test lists, and the
    sets over detector.image_cache_gb (here all) are decoded per batch."""
    import pandas as pd

    from hdlane.datasets.culane import read_list
    from real_layouts import write_culane_root, write_tusimple_root

    culane = write_culane_root(tmp_path / "data" / "CULane")
    tusimple = write_tusimple_root(tmp_path / "data" / "TuSimple")
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "data").rglob("*")}
    overlay = tmp_path / "miniature.yaml"  # the roots, and real.yaml's sizes of the real data back to the smoke's
    overlay.write_text(yaml.safe_dump({
        "domains": {"culane": {"benchmark": {"root": str(culane)}}, "tusimple": {"benchmark": {"root": str(tusimple)}},
                    "source": {"poses": {"n_frames": 40}}},
        "structure": {"K_scene": 8},
        "detector": {"steps": 4, "batch_size": 2, "warmup_steps": 1, "val_every": 2, "loader_workers": 0,
                     "image_cache_gb": 0}}))
    work = tmp_path / "work"
    work.mkdir()
    args = ["results/metrics.json", "--configfile", str(ROOT / "config" / "smoke.yaml"),
            str(ROOT / "config" / "real.yaml"), str(overlay)]
    jobs = scheduled(snakemake(work, "-n", *args).stdout)
    assert jobs["tusimple_conversion"] == 1 and jobs["benchmark_source"] == 1
    assert jobs["target_benchmark"] == 0 and jobs["world"] == 1  # the source's world alone
    snakemake(work, "--cores", "2", *args)
    res = work / "results"
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "data").rglob("*")} == before  # the roots are only read
    assert not (res / "targets").exists()
    converted = res / "datasets" / "tusimple"
    official_train = [json.loads(line)["raw_file"] for name in ("0313", "0601")
                      for line in (tusimple / f"label_data_{name}.json").read_text().splitlines()]
    assert [line.split()[0].lstrip("/") for line in (converted / "train_gt.txt").read_text().splitlines()] == \
        official_train
    # Table III's source is TuSimple's train split: no validation or test frame
    photos = pd.read_parquet(res / "photos" / "tusimple_train" / "photos.parquet")
    assert sorted(p.lstrip("/") for p in photos["benchmark_image"]) == sorted(official_train)
    # target_only trains on the roots' train lists, the images read from the download itself
    for run, root, n in (("target_only-culane-s0", culane, 8), ("target_only-tusimple-s0", tusimple, 12)):
        manifest = pd.read_parquet(res / "detector" / run / "train.parquet")
        images = [(res / "detector" / run / p).resolve() for p in manifest["image"]]
        assert len(images) == n and all(i.is_relative_to(root.resolve()) for i in images), run
        assert "decoding each batch's images" in (res / "logs" / "train_detector" / f"{run}.log").read_text()
        assert not list((res / "detector" / run / "cache").glob("train-*.npz"))
        # what the detector is given: the image below the horizon cut, each label on its painted marking
        from hdlane.detector.data import load_cached
        from hdlane.world.horizon import read_crop

        cut = read_crop(res / "world" / run.split("-")[1] / "crop.json")
        data = load_cached(res / "detector" / run / "train.parquet", (192, 64), True, cut, max_bytes=0)
        images, labels = data["images"][:], data["labels"][:]
        assert images[labels > 0].mean() > 1.25 * images[labels == 0].mean(), run  # 1.35-1.7 here; ~1 if off
    # every run is scored on the whole test lists: each category's frames, every ground-truth lane
    test_entries = read_list(culane / "list" / "test.txt")
    gt_lanes = sum(len((culane / (e.lstrip("/")[:-4] + ".lines.txt")).read_text().splitlines()) for e in test_entries)
    metrics = json.loads((res / "metrics.json").read_text())
    for row in ("table3_source_only", "table3_pix2pix", "table3_oasis", "table3_oasis_selection"):
        assert set(metrics["experiments"][row]) == {"culane"}, row  # never scored on the benchmark it learned from
    for evaluation in (res / "evaluation").glob("*/culane.json"):
        scores = json.loads(evaluation.read_text())
        assert {c: v["frames"] for c, v in scores["categories"].items()} == {
            c: len(read_list(culane / "list" / "test_split" / f"test{i}_{c}.txt"))
            for i, c in enumerate(("normal", "crowd", "hlight", "shadow", "noline", "arrow", "curve", "cross", "night"))}
        assert scores["total"]["tp"] + scores["total"]["fn"] == gt_lanes, evaluation
    tusimple_scored = {p.parent.name for p in (res / "evaluation").glob("*/tusimple.json")}
    assert {"source_only-source-s0", "source_only-ganet_small-source-s0", "target_only-tusimple-s0"} <= tusimple_scored
    assert not {r for r in tusimple_scored if r.startswith("table3_")}
    predicted = [json.loads(line)["raw_file"] for line in
                 (res / "predictions" / "target_only-tusimple-s0" / "tusimple" / "predictions.json").read_text().splitlines()]
    assert predicted == [json.loads(line)["raw_file"] for line in (tusimple / "test_label.json").read_text().splitlines()]


def test_slurm_profile_gives_gpus_to_training_and_scales_memory_with_attempts(tmp_path, snakemake):
    proc = snakemake(tmp_path, "--profile", str(ROOT / "profiles" / "slurm"), "-n", "results/metrics.json",
                     *_smoke_args())
    jobs = parse_jobs(proc.stdout)
    train = [j.resources for j in jobs if j.rule == "train_detector"]
    assert train and all(r["gpu"] == "1" and r["slurm_partition"] == "gpu" and r["mem_mb"] == "16000"  # 16000 * attempt 1
                         for r in train)
    gpu_rules = {"train_generator", "synthesize", "train_detector", "predict"}
    assert {j.rule for j in jobs if j.resources.get("slurm_partition") == "gpu"} == gpu_rules
    others = [j.resources for j in jobs if j.rule not in gpu_rules]
    assert others and all(r["slurm_partition"] == "cpu" and "gpu" not in r for r in others)  # everything else


SLOW_TARGET = "results/detector/source_only-source-s0/model.pt"


def _training_run_at_step_4(tmp_path, **popen):
    """Start the smoke workflow towards a 400-step source_only model; return (Snakemake process,
    the config file, the job's log) once the job's log shows step 4."""
    import subprocess
    import time

    slow = tmp_path / "slow.yaml"
    slow.write_text(yaml.safe_dump({"experiments": {"source_only": {"steps": 400}}}))
    args = snakemake_command(tmp_path, "--cores", "2", SLOW_TARGET, "--configfile", str(ROOT / "config" / "smoke.yaml"),
                             str(slow))
    proc = subprocess.Popen(args, start_new_session=True, **popen)
    log = tmp_path / "results" / "logs" / "train_detector" / "source_only-source-s0.log"
    deadline = time.time() + 300
    while time.time() < deadline and not (log.is_file() and "step 4/400" in log.read_text()):
        time.sleep(0.2)
    return proc, slow, log


def test_an_upstream_change_retrains_the_detector_and_equals_a_fresh_run(smoke_run, tmp_path, snakemake):
    """Change a parameter upstream of a detector that is not in the detector's own config
    (``surroundings.K_image``: other image selections, a new training manifest) and rerun in the
    same results folder: the detector trains again on the new set, not "resumes" the finished
    checkpoint of the old one, and gives what a run with no checkpoint gives.

    At 4 steps the smoke detectors find no lane at the default thresholds, so every score would
    be 0 before and after; with both thresholds at 0 each slot's arg-max is drawn and the scores
    follow the weights."""

    import torch

    from hdlane.core.digest import compare_digests, output_digests

    run = "results/detector/ours-source-s0"
    scores = ["results/evaluation/ours-source-s0/culane.json", "results/evaluation/ours-source-s0/tusimple.json"]
    thresholds = {"detector": {"existence_threshold": 0.0, "point_threshold": 0.0}}
    configs = {}
    for name, cfg in (("before", thresholds), ("after", {**thresholds, "surroundings": {"K_image": 2}})):
        configs[name] = tmp_path / f"{name}.yaml"
        configs[name].write_text(yaml.safe_dump(cfg))

    def run_to_scores(workdir, config):
        snakemake(workdir, "--cores", "2", *scores, "--configfile", str(ROOT / "config" / "smoke.yaml"), str(config))
        model = torch.load(workdir / run / "model.pt", weights_only=True)["model"]
        return model, [json.loads((workdir / s).read_text()) for s in scores]

    in_place = tmp_path / "in_place"
    shutil.copytree(smoke_run, in_place, symlinks=True)
    before_model, before_scores = run_to_scores(in_place, configs["before"])
    fresh = tmp_path / "fresh"
    shutil.copytree(in_place, fresh, symlinks=True)
    after_model, after_scores = run_to_scores(in_place, configs["after"])
    log = (in_place / "results/logs/train_detector/ours-source-s0.log").read_text()
    assert "resuming from" not in log and "made with other training data" in log
    assert not all(torch.equal(before_model[k], after_model[k]) for k in after_model)
    assert before_scores[1]["accuracy"] != after_scores[1]["accuracy"]

    # The same change where no checkpoint is left: every detector trains from nothing.
    checkpoints = sorted((fresh / "results" / "detector").glob("*/checkpoints"))
    assert checkpoints
    for folder in checkpoints:
        shutil.rmtree(folder)
    fresh_model, fresh_scores = run_to_scores(fresh, configs["after"])
    assert all(torch.equal(fresh_model[k], after_model[k]) for k in after_model)
    assert fresh_scores == after_scores
    # Every output equal, the retrained run's checkpoint folder too (the others' were only removed).
    kept = lambda digests: {p: d for p, d in digests.items()  # noqa: E731
                            if "/checkpoints/" not in p or p.startswith("detector/ours-source-s0/")}
    differ = compare_digests(kept(output_digests(fresh / "results")), kept(output_digests(in_place / "results")))
    assert not any(differ.values()), differ


def test_killed_training_resumes_and_leaves_no_partial_model(tmp_path, snakemake):
    import os
    import signal
    import subprocess

    proc, slow, log = _training_run_at_step_4(tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    target = SLOW_TARGET
    os.killpg(proc.pid, signal.SIGKILL)  # as a killed cluster job: no chance to clean up
    proc.wait()
    assert "step 4/400" in log.read_text()
    assert not (tmp_path / target).exists()
    # A hard kill leaves Snakemake's lock behind (as after a power loss): unlock, then rerun the same
    # config; only the incomplete job is redone, resuming from its last validated step.
    snakemake(tmp_path, "--unlock", target, "--configfile", str(ROOT / "config" / "smoke.yaml"), str(slow))
    snakemake(tmp_path, "--cores", "2", target, "--rerun-incomplete", "--configfile",
              str(ROOT / "config" / "smoke.yaml"), str(slow))
    text = log.read_text()
    assert "resuming from" in text
    assert (tmp_path / target).exists()


def test_source_preselection_puts_a_stage_before_masks_and_photos(tmp_path, snakemake):
    cfg = tmp_path / "pre.yaml"
    cfg.write_text(yaml.safe_dump({"source_preselection": {"n_frames": 50}}))
    out = snakemake(tmp_path, "-n", "results/masks/source/lanes.parquet", "results/photos/source/plan.parquet",
                    *_smoke_args(), "--configfile", str(ROOT / "config" / "smoke.yaml"), str(cfg)).stdout
    assert scheduled(out)["preselect_poses"] == 1
    jobs = parse_jobs(out)
    readers = [j for j in jobs if j.rule in ("masks_chunk", "photos_plan") and j.wildcards.get("domain") == "source"]
    assert {j.rule for j in readers} == {"masks_chunk", "photos_plan"}
    assert all("results/world/source/preselected_poses.parquet" in j.files("input") for j in readers)
    # Targets are never thinned.
    assert not any(j.wildcards.get("domain") != "source" and "preselected" in j.fields.get("input", "") for j in jobs)


def test_on_demand_distances_need_no_table(tmp_path, snakemake):
    cfg = tmp_path / "od.yaml"
    cfg.write_text(yaml.safe_dump({"structure": {"distances": "on_demand"}}))
    out = snakemake(tmp_path, "-n", "results/structure/source/selected_scenes.parquet",
                    "results/structure/source/random_scenes.parquet", *_smoke_args(),
                    "--configfile", str(ROOT / "config" / "smoke.yaml"), str(cfg)).stdout
    jobs = scheduled(out)
    assert jobs["select_scenes"] == 1 and jobs["eigenlanes"] == 1 and jobs["scene_distance_block"] == 0
    [select] = jobs_of(out, "select_scenes")
    assert "results/structure/source/eigenlanes.parquet" in select.files("input")
    assert not any("distance/block" in f for f in select.files("input"))


def test_a_cross_key_config_error_fails_the_dry_run_naming_the_keys(tmp_path, snakemake):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"surroundings": {"n_candidates": 3, "K_image": 2}}))
    proc = snakemake(tmp_path, "-n", "results/metrics.json", *_smoke_args(), str(bad), check=False)
    assert proc.returncode != 0
    assert "experiments.fig4_random10.K_image: 4 images per scene but surroundings.n_candidates is 3" in \
        proc.stdout + proc.stderr
    assert not (tmp_path / "results").exists()


def test_the_reason_a_job_failed_reaches_the_console(tmp_path, snakemake):
    import pandas as pd

    pd.DataFrame({"frame_id": ["a", "b"], "x": [0.0, float("nan")], "y": 0.0, "z": 0.0, "qw": 1.0, "qx": 0.0,
                  "qy": 0.0, "qz": 0.0}).to_parquet(tmp_path / "poses.parquet")
    cfg = tmp_path / "nan.yaml"
    cfg.write_text(yaml.safe_dump({"domains": {"source": {"poses": {"kind": "table", "path": "poses.parquet"}}}}))
    proc = snakemake(tmp_path, "--cores", "1", "results/world/source/poses.parquet", *_smoke_args(), str(cfg),
                     check=False)
    console = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "hdlane: error: poses.parquet: row 1 (frame 'b'): x is not finite" in console
    assert not (tmp_path / "results" / "world" / "source").exists()


def test_an_unreadable_intermediate_file_names_the_rule_that_redoes_it(tmp_path, snakemake):
    snakemake(tmp_path, "--cores", "1", "results/world/source/poses.parquet", *_smoke_args())
    poses = tmp_path / "results" / "world" / "source" / "poses.parquet"
    poses.write_bytes(poses.read_bytes()[:200])  # a damaged cache file (disk error, copy cut short)
    proc = snakemake(tmp_path, "--cores", "1", "results/masks/source/frames.parquet", *_smoke_args(),
                     check=False)
    console = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "hdlane: error: results/world/source/poses.parquet: not a readable Parquet file" in console
    assert "made by rule 'world'; if it is damaged, redo it with `snakemake --forcerun world`" in console
    assert not (tmp_path / "results" / "masks" / "source").exists()
    snakemake(tmp_path, "--cores", "1", "results/masks/source/frames.parquet", "--forcerun", "world",
              *_smoke_args())
    assert (tmp_path / "results" / "masks" / "source" / "frames.parquet").is_file()


def test_sigterm_to_a_training_job_checkpoints_and_the_rerun_resumes(tmp_path, snakemake):
    """As SLURM preempts a job: SIGTERM to the job's own process, not to Snakemake."""
    import os
    import signal
    import subprocess

    proc, slow, log = _training_run_at_step_4(tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    target = SLOW_TARGET
    def is_this_job(pid: str) -> bool:  # this run's job: its script, running in this workdir
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
            cwd = os.readlink(f"/proc/{pid}/cwd")
        except OSError:
            return False
        return b"train_detector.py" in cmdline and Path(cwd).resolve() == tmp_path.resolve()

    job = [int(p) for p in os.listdir("/proc") if p.isdigit() and is_this_job(p)]
    assert len(job) == 1, job
    os.kill(job[0], signal.SIGTERM)
    console, _ = proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert "hdlane: stopped on SIGTERM; checkpoint" in console and "run the job again to resume" in console
    assert not (tmp_path / target).exists()
    snakemake(tmp_path, "--cores", "2", target, "--configfile", str(ROOT / "config" / "smoke.yaml"), str(slow))
    text = log.read_text()
    assert "resuming from" in text and "step 400/400" in text
    assert (tmp_path / target).exists()


def test_own_photos_give_the_rendered_routes_masks_index_and_generator(smoke_run, tmp_path, snakemake):
    """A user's mapping drive: the smoke run's source photos written to a folder as a user has them,
    its poses as a table and its camera as a calibration file (at the photos' size). The masks, the
    photo index and the generator trained on them equal the rendered route's; nothing is rendered."""

    import cv2
    import torch

    from hdlane.world.camera import Camera

    res = smoke_run / "results"
    drive = tmp_path / "drive"
    (drive / "images").mkdir(parents=True)
    shutil.copy(res / "world/source/poses.parquet", drive / "poses.parquet")
    rendered = pq.read_table(res / "photos/source/photos.parquet").to_pandas()
    first = cv2.imread(str(res / "photos/source" / rendered["photo"][0]))
    Camera.load(res / "world/source/camera.yaml").scaled(first.shape[1], first.shape[0]).save(drive / "calib.yaml")
    for row in rendered.itertuples():
        shutil.copy(res / "photos/source" / row.photo, drive / "images" / f"{row.frame_id}.png")
    cfg = tmp_path / "drive.yaml"
    cfg.write_text(yaml.safe_dump({"domains": {"source": {
        "poses": {"kind": "table", "path": str(drive / "poses.parquet")},
        "camera": {"kind": "file", "path": str(drive / "calib.yaml")},
        "photos": {"kind": "folder", "path": str(drive / "images"), "pattern": "{frame_id}.png"}}}}))
    work = tmp_path / "work"
    work.mkdir()
    snakemake(work, "--cores", "2", "results/photos/source/photos.parquet", "results/generator/source/model.pt",
              *_smoke_args(), str(cfg))
    own = work / "results"
    assert not list((own / "photos/source").glob("chunk*"))  # nothing rendered for the source
    frames_a = pq.read_table(res / "masks/source/frames.parquet").to_pandas()
    frames_b = pq.read_table(own / "masks/source/frames.parquet").to_pandas()
    assert list(frames_a["frame_id"]) == list(frames_b["frame_id"])
    assert [list(s) for s in frames_a["slots"]] == [list(s) for s in frames_b["slots"]]
    for mask_a, mask_b in zip(frames_a["mask"], frames_b["mask"]):
        a = cv2.imread(str(res / "masks/source" / mask_a), cv2.IMREAD_UNCHANGED)
        b = cv2.imread(str(own / "masks/source" / mask_b), cv2.IMREAD_UNCHANGED)
        assert np.array_equal(a, b)
    lanes_a = pq.read_table(res / "masks/source/lanes.parquet").to_pandas()
    lanes_b = pq.read_table(own / "masks/source/lanes.parquet").to_pandas()
    assert np.allclose(np.stack(lanes_a["lane_x"]), np.stack(lanes_b["lane_x"]), equal_nan=True, atol=1e-6)
    index = pq.read_table(own / "photos/source/photos.parquet").to_pandas()
    assert list(index["frame_id"]) == list(rendered["frame_id"])
    assert all((own / "photos/source" / p).resolve().parent == (drive / "images").resolve() for p in index["photo"])
    model_a = torch.load(res / "generator/source/model.pt", weights_only=True)["ema"]
    model_b = torch.load(own / "generator/source/model.pt", weights_only=True)["ema"]
    assert model_a.keys() == model_b.keys()
    assert all(torch.equal(model_a[k], model_b[k]) for k in model_a)


def test_an_opendrive_source_runs_the_whole_chain(tmp_path, snakemake):
    """config/opendrive_example.yaml's map (esmini e6mini.xodr) as the source at the smoke size:
    world, masks, photos, selection, generator, detectors, metrics."""
    example = yaml.safe_load((ROOT / "config" / "opendrive_example.yaml").read_text())["domains"]["source"]
    example["map"]["path"] = str(ROOT / example["map"]["path"])
    cfg = tmp_path / "xodr.yaml"
    cfg.write_text(yaml.safe_dump({"domains": {"source": {"map": example["map"],
                                                          "frame_prefix": example["frame_prefix"]}}}))
    # Two rows stand for the whole table (results/metrics.json trains every experiment of the smoke
    # config, which the smoke_run fixture already does on the embedded world): the source photos, and
    # painted images of the diverse scenes (structure, generator, synthesis, image selection).
    runs = ["source_only-source-s0", "ours-source-s0"]
    snakemake(tmp_path, "--cores", "2", *[f"results/evaluation/{run}/culane.json" for run in runs], *_smoke_args(),
              str(cfg))
    res = tmp_path / "results"
    manifest = json.loads((res / "world/source/tiles/manifest.json").read_text())
    assert manifest["source"]["format"] == "opendrive"
    frames = pq.read_table(res / "masks/source/frames.parquet").to_pandas()
    assert frames["frame_id"].str.startswith("xodr").all()
    assert (frames["n_lanes"] >= 3).mean() > 0.8  # 3 + 3 lanes: the ego lane's two lines and a neighbour
    scenes = pq.read_table(res / "structure/source/selected_scenes.parquet").to_pandas()
    assert len(scenes) and scenes["frame_id"].str.startswith("xodr").all()
    for run in runs:
        scored = json.loads((res / "evaluation" / run / "culane.json").read_text())
        assert scored["kind"] == "culane" and scored["total"]["frames"] == len(scored["frames"]) > 0, run


def test_an_attribute_conditioned_generator_paints_through_the_workflow(tmp_path, snakemake):
    """masks.attributes + generator.condition lanes_attributes: the maps are written beside the
    masks, travel with the photo index and the scene table, and condition the generator that paints."""
    import pandas as pd
    import torch

    overlay = tmp_path / "attributes.yaml"
    overlay.write_text(yaml.safe_dump({"masks": {"attributes": True}, "generator": {"condition": "lanes_attributes"}}))
    # one --configfile with both files: a second flag would replace the first list
    snakemake(tmp_path, "--cores", "2", "results/surroundings/source/candidates/chunk0", "--configfile",
              str(ROOT / "config" / "smoke.yaml"), str(overlay))
    res = tmp_path / "results"
    frames = pd.read_parquet(res / "masks" / "source" / "frames.parquet")
    assert all((res / "masks" / "source" / p).is_file() for p in frames["attributes"])
    photos = pd.read_parquet(res / "photos" / "source" / "photos.parquet")
    assert all((res / "photos" / "source" / p).is_file() for p in photos["attributes"])
    scenes = pd.read_parquet(res / "surroundings" / "source" / "scenes.parquet")
    assert all((res / "surroundings" / "source" / p).is_file() for p in scenes["attributes"])
    state = torch.load(res / "generator" / "source" / "model.pt", weights_only=True)
    assert json.loads(state["kwargs"])["n_attributes"] > 0
    index = pd.read_parquet(res / "surroundings" / "source" / "candidates" / "chunk0" / "index.parquet")
    assert len(index) and all((res / "surroundings" / "source" / "candidates" / "chunk0" / p).is_file()
                              for p in index["path"])


def test_a_benchmark_sourced_run_learns_from_the_benchmark_train_split_only(tmp_path, snakemake):
    """Table III (config/table3.yaml): the TuSimple-like train split is the source. The generator's
    photos, the scenes, the detector's training and validation manifests all come from that split's
    train_gt.txt frames: none from its test or validation split, none from another domain."""
    import pandas as pd

    # a train split big enough for K_scene once its validation frames (1 of 12) are held out
    overlay = tmp_path / "table3_smoke.yaml"
    # ... and table3.yaml's two generators at the smoke size (it trains them at 192 x 64 for 600 steps)
    small = {"iterations": 3, "sample_every": 2, "width": 96, "height": 32, "batch_size": 2}
    overlay.write_text(yaml.safe_dump({"domains": {"tusimple": {"benchmark": {"n_train": 12}}},
                                       "generator_variants": {"pix2pixhd": small, "oasis": small}}))
    runs = ["table3_source_only-tusimple_train-s0", "table3_oasis_selection-tusimple_train-s0",
            "table3_pix2pix-tusimple_train-s0"]
    snakemake(tmp_path, "--cores", "2", *[f"results/detector/{r}/train.json" for r in runs], "--configfile",
              str(ROOT / "config" / "smoke.yaml"), str(ROOT / "config" / "table3.yaml"), str(overlay))
    res = tmp_path / "results"
    bench = res / "targets" / "tusimple"
    train_split = {line.split()[0] for line in (bench / "train_gt.txt").read_text().splitlines()}
    held_out = {json.loads(line)["raw_file"] for name in ("test_tasks.json", "label_data_val.json")
                for line in (bench / name).read_text().splitlines()}
    photos = pd.read_parquet(res / "photos" / "tusimple_train" / "photos.parquet")
    assert set(photos["benchmark_image"]) == train_split and len(photos) == 12
    assert not {p.lstrip("/") for p in photos["benchmark_image"]} & {p.lstrip("/") for p in held_out}
    # both generators learned from those photos, every one but the split's held-out validation frame
    held = set(pd.read_parquet(res / "detector" / "table3_source_only-tusimple_train-s0" / "val.parquet")["frame_id"])
    assert len(held) == 1 and held <= set(photos["frame_id"])
    for painting in ("tusimple_train+oasis", "tusimple_train+pix2pixhd"):
        assert json.loads((res / "generator" / painting / "train.json").read_text())["n_training_pairs"] == 11
    scenes = pd.read_parquet(res / "surroundings" / "tusimple_train" / "scenes.parquet")
    assert set(scenes["frame_id"]) <= set(photos["frame_id"])
    allowed = [(res / "photos" / "tusimple_train").resolve(), (res / "surroundings" / "tusimple_train+oasis").resolve(),
               (res / "surroundings" / "tusimple_train+pix2pixhd").resolve()]
    for run in runs:
        for name in ("train", "val"):
            manifest = pd.read_parquet(res / "detector" / run / f"{name}.parquet")
            images = [(res / "detector" / run / p).resolve() for p in manifest["image"]]
            assert images and all(any(i.is_relative_to(a) for a in allowed) for i in images), (run, name)
            if name == "val":  # the held-out frames of the split itself
                assert all(i.is_relative_to(allowed[0]) for i in images)
    pix2pix = pd.read_parquet(res / "detector" / runs[2] / "train.parquet")
    assert all("tusimple_train+pix2pixhd" in p for p in pix2pix["image"])


def test_two_pipelines_at_once_in_two_folders_give_what_one_gives(tmp_path, snakemake):
    """Two runs of the same config started together in two folders (one user, two checkouts of an
    experiment; shared caches would show here) end with the files one run alone makes."""
    import subprocess

    from hdlane.core.digest import compare_digests, output_digests

    # source photos to a trained and scored detector: world, masks, rendering, training, predict
    target = "results/evaluation/source_only-source-s0/culane.json"
    alone, first, second = (tmp_path / name for name in ("alone", "first", "second"))
    for folder in (alone, first, second):
        folder.mkdir()
    snakemake(alone, "--cores", "2", target, *_smoke_args())
    procs = [subprocess.Popen(snakemake_command(folder, "--cores", "2", target, *_smoke_args()), cwd=folder,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for folder in (first, second)]
    for proc in procs:
        _, err = proc.communicate(timeout=900)
        assert proc.returncode == 0, err.decode()[-3000:]
    want = output_digests(alone / "results")
    assert (tmp_path / "alone" / target).is_file() and len(want) > 50
    for folder in (first, second):
        differ = compare_digests(want, output_digests(folder / "results"))
        assert not any(differ.values()), (folder.name, differ)


def test_a_painter_judged_by_a_detector_waits_for_that_detector_alone(tmp_path, snakemake):
    cfg = tmp_path / "judged.yaml"
    cfg.write_text(yaml.safe_dump({"generator_variants": {"attributes": {"lambda_detector_features": 2.0}}}))
    out = snakemake(tmp_path, "-n", "results/generator/source/model.pt", "results/generator/source+attributes/model.pt",
                    *_smoke_args(), "--configfile", str(ROOT / "config" / "smoke.yaml"), str(cfg)).stdout
    painters = {j.wildcards["painting"]: j for j in jobs_of(out, "train_generator")}
    judge = "results/detector/source_only-source-s0/model.pt"
    assert judge in painters["source+attributes"].files("input")
    assert judge not in painters["source"].files("input")  # the term is off for the lanes-only painter
    assert [j.wildcards["run"] for j in jobs_of(out, "train_detector")] == ["source_only-source-s0"]


def test_painter_seeds_schedule_one_painter_per_seed_and_train_it_from_that_seed(tmp_path, snakemake):
    """experiments.<name>.painter_seeds: a retrained painter per generator seed, each painting the
    scenes for every detector seed; the config's own seed trains no second copy."""
    cfg = tmp_path / "painters.yaml"
    cfg.write_text(yaml.safe_dump({"experiments": {
        "ours": {"train": "synthetic", "scenes": "diverse", "images": "diverse", "seeds": [0, 1],
                 "painter_seeds": [0, 1], "detectors": ["erfnet"]}}}))
    args = [*_smoke_args(), str(cfg)]
    out = snakemake(tmp_path, "-n", "--cores", "2", "results/metrics.json", *args).stdout
    painters = sorted(j.wildcards["painting"] for j in jobs_of(out, "train_generator"))
    assert painters == ["source", "source+attributes", "source@p1"]
    ours = sorted(j.wildcards["run"] for j in jobs_of(out, "train_detector") if j.wildcards["run"].startswith("ours-"))
    assert ours == ["ours-source-p0-s0", "ours-source-p0-s1", "ours-source-p1-s0", "ours-source-p1-s1"]
    synthesized = {j.wildcards["painting"] for j in jobs_of(out, "paint_and_select") + jobs_of(out, "synthesize")}
    assert "source@p1" in synthesized
    target = "results/generator/source@p1/train.json"
    snakemake(tmp_path, "--cores", "2", target, *args)
    summary = json.loads((tmp_path / target).read_text())
    default_seed = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text()).get("generator", {}).get("seed", 0)
    assert summary["seed"] == 1 != default_seed


def test_a_variant_that_changes_only_the_seed_retrains_the_same_painter(tmp_path, snakemake):
    """generator_variants.<name>.seed (and .threads) reach the training job: a painter-seed
    replicate is the default painter drawn again, not a second copy of it."""
    import torch

    from hdlane.generator import load_generator

    cfg = tmp_path / "retrain.yaml"
    cfg.write_text(yaml.safe_dump({
        "generator_variants": {"retrain": {"seed": 1, "threads": 2}},
        "experiments": {"ours_retrain": {"train": "synthetic", "scenes": "diverse", "images": "diverse",
                                         "generator": "retrain", "seeds": [0], "detectors": ["erfnet"]}}}))
    targets = ["results/generator/source/model.pt", "results/generator/source+retrain/model.pt"]
    args = [*_smoke_args(), str(cfg)]
    out = snakemake(tmp_path, "-n", "--cores", "2", *targets, *args).stdout
    painters = {j.wildcards["painting"]: j for j in jobs_of(out, "train_generator")}
    assert painters["source+retrain"].fields.get("threads") == "2" and "threads" not in painters["source"].fields
    snakemake(tmp_path, "--cores", "2", *targets, *args)
    runs = {p: json.loads((tmp_path / "results" / "generator" / p / "train.json").read_text())
            for p in ("source", "source+retrain")}
    assert runs["source"]["seed"] == 0 and runs["source+retrain"]["seed"] == 1
    assert {k: v for k, v in runs["source"]["config"].items() if k != "seed"} == \
        {k: v for k, v in runs["source+retrain"]["config"].items() if k != "seed"}
    default, retrain = (load_generator(tmp_path / t)[0].state_dict() for t in targets)
    assert default.keys() == retrain.keys()
    assert not all(torch.equal(default[k], retrain[k]) for k in default)
