"""A benchmark's train split as a source domain (Table III as the paper ran it): the conversion of
its images and seg labels into the masks, lanes table, .lines.txt and photo index of a source."""

import json
import shutil

import cv2
import numpy as np
import pytest

from conftest import label_entry, write_culane_frame, write_culane_lists
from hdlane.masks.from_benchmark import convert_train_split, frame_id_of, slot_centrelines
from hdlane.datasets import culane as culane_ds
from hdlane.detector.sets import build_training_sets
from hdlane.core.errors import InputError
from hdlane.core.io import read_table, table_metadata
from hdlane.masks.from_map import MaskSpec

W, H = 400, 200
# Straight lanes per benchmark slot: x at the bottom row and at the top of the label (row 80).
LANES = {1: (40.0, 170.0), 2: (140.0, 190.0), 3: (260.0, 210.0), 4: (360.0, 230.0)}
TOP = 80


def _x(slot, y):
    bottom, top = LANES[slot]
    return bottom + (top - bottom) * (H - 1 - y) / (H - 1 - TOP)


def _root(root, n_train=12, skip=()):
    """A CULane-layout root: train / val / test lists, images with painted lines, 18 px seg labels."""
    rng = np.random.default_rng(0)
    splits = {}
    for split, count in (("train", n_train), ("val", 2), ("test", 3)):
        entries = []
        for i in range(count):
            entry = f"/driver_{split}/clip{i % 3}/{i:05d}.jpg"
            img = rng.normal(90, 8, (H, W, 3)).clip(0, 255).astype(np.uint8)
            label = np.zeros((H, W), np.uint8)
            for slot in LANES:
                if slot in skip:
                    continue
                p0, p1 = (round(_x(slot, H - 1)), H - 1), (round(_x(slot, TOP)), TOP)
                cv2.line(img, p0, p1, (235, 235, 235), 3)
                cv2.line(label, p0, p1, slot, 18)  # a seg label's own wide stroke
            write_culane_frame(root, entry, img, label)
            entries.append(entry)
        splits[split] = entries
    write_culane_lists(root, splits)
    return splits


MASKS = {"width": 200, "height": 100, "line_width_px": 3, "n_rows": 20, "row_top": 0.4}


def test_a_benchmark_train_split_becomes_the_masks_lanes_and_photos_of_a_source(tmp_path):
    root = tmp_path / "CULane"
    splits = _root(root)
    # only the train list may be read: the val and test splits are taken away entirely
    for split in ("val", "test"):
        shutil.rmtree(root / f"driver_{split}")
    (root / "list" / "test.txt").unlink()
    (root / "list" / "val_gt.txt").unlink()
    masks_dir, photos_dir = tmp_path / "masks" / "bench", tmp_path / "photos" / "bench"
    assert convert_train_split("culane", root, MASKS, masks_dir, photos_dir) == (12, 48)

    frames = read_table(masks_dir / "frames.parquet").to_pandas()
    photos = read_table(photos_dir / "photos.parquet").to_pandas()
    assert list(photos["benchmark_image"]) == splits["train"]  # the train split, every frame, in order
    assert photos["frame_id"].is_unique and list(frames["frame_id"]) == list(photos["frame_id"])
    assert all(list(s) == [1, 2, 3, 4] for s in frames["slots"])
    spec = MaskSpec.from_dict(MASKS)
    sx, sy = MASKS["width"] / W, MASKS["height"] / H
    lanes_table = read_table(masks_dir / "lanes.parquet")
    assert table_metadata(lanes_table, "hdlane:camera_width") == W
    lanes = lanes_table.to_pandas()
    rows = spec.sample_rows()
    for r in lanes.itertuples():
        x = np.asarray(r.lane_x, float)
        known = np.isfinite(x)
        # above the label's top the lane is not visible; below it, on the centreline of the stroke
        assert not known[rows < TOP * sy - 1].any() and known[rows > TOP * sy + 1].all()
        err = np.abs(x[known] - _x(r.slot, rows[known] / sy) * sx)
        # the stroke's ends (its cap, the image border) bias a row's mean pixel by a pixel or two
        assert err[1:-1].max() < 0.5 and err.max() < 2.0

    first = frames.iloc[0]
    mask = cv2.imread(str(masks_dir / first["mask"]), cv2.IMREAD_UNCHANGED)
    assert mask.shape == (MASKS["height"], MASKS["width"])
    label = cv2.imread(str(root / label_entry(splits["train"][0]).lstrip("/")), cv2.IMREAD_UNCHANGED)
    resized = cv2.resize(label, (MASKS["width"], MASKS["height"]), interpolation=cv2.INTER_NEAREST)
    for slot in LANES:
        # redrawn at masks.line_width_px (3), not the label's 18 px stroke resized (9)
        assert 0 < (mask == slot).sum() < 0.6 * (resized == slot).sum()
        for y in (60, 80, 95):
            xs = np.nonzero(mask[y] == slot)[0]
            assert abs(xs.mean() - _x(slot, y / sy) * sx) < 1.0
    lines = culane_ds.read_lines_file(masks_dir / first["lines"])
    assert len(lines) == 4
    for slot, lane in zip(sorted(LANES), sorted(lines, key=lambda l: l[0, 0])):
        err = np.abs(lane[:, 0] - _x(slot, lane[:, 1]))  # the benchmark image's own pixels
        assert err[1:-1].max() < 1.0 and err.max() < 4.0
    photo = cv2.imread(str(photos_dir / photos["photo"].iloc[0]))
    assert photo.shape == (MASKS["height"], MASKS["width"], 3)
    assert (photos_dir / photos["mask"].iloc[0]).resolve() == (masks_dir / first["mask"]).resolve()

    # the detector's sets: held-out frames of the split validate, scored in the image's pixels
    # (a real dataset root has no camera: the size comes from the frames table)
    spec_run = {"train": "source", "kind": "culane", "val_fraction": 0.25, "val_block": 3, "val_seed": 0}
    counts = build_training_sets(spec_run, {"photos": str(photos_dir / "photos.parquet"),
                                            "frames": str(masks_dir / "frames.parquet")},
                                 tmp_path / "run" / "train.parquet", tmp_path / "run" / "val.parquet")
    assert counts["train"] + counts["val"] == 12 and counts["val"] >= 3
    val = read_table(tmp_path / "run" / "val.parquet").to_pandas()
    assert set(val["gt_width"]) == {W} and len(json.loads(val["lanes"].iloc[0])) == 4


def test_frame_ids_are_unique_where_image_names_repeat():
    assert frame_id_of("/clips/0313-1/60/20.jpg") != frame_id_of("/clips/0313-1/120/20.jpg")
    assert frame_id_of("/driver_23/05151640_0419.MP4/00000.jpg") == "driver_23_05151640_0419_MP4_00000"
    label = np.zeros((5, 9), np.uint8)
    label[1:4, 2:5] = 2
    label[4, 6] = 3  # one row only: not a lane
    assert list(slot_centrelines(label)) == [2]
    assert np.allclose(slot_centrelines(label)[2][1], 3.0)


def test_a_broken_benchmark_names_the_file_and_leaves_no_output(tmp_path):
    root = tmp_path / "CULane"
    splits = _root(root, n_train=3)
    label = root / label_entry(splits["train"][1]).lstrip("/")
    cv2.imwrite(str(label), np.zeros((H // 2, W), np.uint8))
    with pytest.raises(InputError, match=rf"{label}.*seg label is {W} x {H // 2} px but its image"):
        convert_train_split("culane", root, MASKS, tmp_path / "m", tmp_path / "p")
    assert not (tmp_path / "m").exists() or not any((tmp_path / "m").iterdir())
    assert not (tmp_path / "p").exists() or not any((tmp_path / "p").iterdir())
    with pytest.raises(InputError, match=r"train_gt.txt.*has no train list"):
        convert_train_split("tusimple", root, MASKS, tmp_path / "m", tmp_path / "p")
