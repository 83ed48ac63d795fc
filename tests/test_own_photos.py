"""Photos of the user's own mapping drive as the source: the index, and its errors (a pose without
a photo, a photo of another size than the calibration, an unreadable image, a bad table)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from hdlane.world.camera import Camera
from hdlane.config import check_consistency, load_config
from hdlane.core.errors import InputError
from hdlane.core.io import read_table, write_table
from hdlane.photos.domain import index_own_photos

ROOT = Path(__file__).resolve().parents[1]
FRAMES = ["drive_0001", "drive_0002", "drive_0003"]


@pytest.fixture
def drive(tmp_path):
    """A plan and mask table of three frames, a 320 x 120 calibration and a folder of its photos."""
    work = tmp_path / "results"
    work.mkdir()
    plan = pd.DataFrame({"frame_id": FRAMES, "split": "train", "category": "", "pose_index": [0, 1, 2],
                         "curvature_per_m": np.nan, "gt": "null", "slots": "[]", "style_lighting": "day"})
    write_table(work / "plan.parquet", pa.Table.from_pandas(plan, preserve_index=False))
    (work / "masks").mkdir()
    frames = pd.DataFrame({"frame_id": FRAMES, "mask": [f"masks/{f}.png" for f in FRAMES]})
    write_table(work / "frames.parquet", pa.Table.from_pandas(frames, preserve_index=False))
    Camera.from_convention(320, 120, 80.0, 1.5, 3.0).save(work / "camera.yaml")
    photos = tmp_path / "drive" / "images"
    photos.mkdir(parents=True)
    rng = np.random.default_rng(0)
    for f in FRAMES:
        cv2.imwrite(str(photos / f"{f}.jpg"), rng.integers(0, 255, (120, 320, 3), dtype=np.uint8))
    return work, photos


def _index(work, photos_cfg, calibration="the calibration calib.yaml"):
    return index_own_photos(photos_cfg, work / "plan.parquet", work / "frames.parquet", work / "camera.yaml",
                            work / "photos.parquet", calibration)


def test_a_folder_of_photos_named_by_frame_id_is_indexed(drive):
    work, photos = drive
    assert _index(work, {"kind": "folder", "path": str(photos), "pattern": "{frame_id}.jpg"}) == 3
    index = read_table(work / "photos.parquet").to_pandas()
    assert list(index["frame_id"]) == FRAMES
    assert [(work / p).resolve() for p in index["photo"]] == [(photos / f"{f}.jpg").resolve() for f in FRAMES]
    assert [(work / m).resolve() for m in index["mask"]] == [(work / "masks" / f"{f}.png").resolve() for f in FRAMES]
    assert not [c for c in index.columns if c.startswith("style_")]  # nothing was rendered


def test_a_photo_table_with_relative_paths_is_indexed(drive, tmp_path):
    work, photos = drive
    table = tmp_path / "drive" / "photos.csv"
    pd.DataFrame({"frame_id": FRAMES[::-1], "photo": [f"images/{f}.jpg" for f in FRAMES[::-1]]}).to_csv(table,
                                                                                                     index=False)
    assert _index(work, {"kind": "table", "path": str(table), "pattern": "{frame_id}.jpg"}) == 3
    index = read_table(work / "photos.parquet").to_pandas()
    assert list(index["frame_id"]) == FRAMES  # in pose order, not the table's
    assert (work / index["photo"][2]).resolve() == (photos / f"{FRAMES[2]}.jpg").resolve()


def test_a_pose_without_a_photo_names_the_missing_file(drive):
    work, photos = drive
    (photos / f"{FRAMES[1]}.jpg").unlink()
    with pytest.raises(InputError) as err:
        _index(work, {"kind": "folder", "path": str(photos), "pattern": "{frame_id}.jpg"})
    assert str(photos / f"{FRAMES[1]}.jpg") in str(err.value) and "has a pose but no photo" in str(err.value)
    assert not (work / "photos.parquet").exists()


def test_a_photo_of_another_size_than_the_calibration_is_refused(drive):
    work, photos = drive
    cv2.imwrite(str(photos / f"{FRAMES[2]}.jpg"), np.zeros((240, 640, 3), np.uint8))
    with pytest.raises(InputError) as err:
        _index(work, {"kind": "folder", "path": str(photos), "pattern": "{frame_id}.jpg"})
    message = str(err.value)
    assert str(photos / f"{FRAMES[2]}.jpg") in message and "640 x 240" in message and "320 x 120" in message
    assert "calib.yaml" in message
    assert not (work / "photos.parquet").exists()


def test_an_unreadable_photo_is_named(drive):
    work, photos = drive
    (photos / f"{FRAMES[0]}.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    with pytest.raises(InputError) as err:
        _index(work, {"kind": "folder", "path": str(photos), "pattern": "{frame_id}.jpg"})
    assert str(photos / f"{FRAMES[0]}.jpg") in str(err.value)


@pytest.mark.parametrize("content, problem", [
    ("frame_id,image\ndrive_0001,a.jpg\n", "lacks the column(s) photo"),
    ("frame_id,photo\ndrive_0001,images/drive_0001.jpg\ndrive_0001,images/drive_0002.jpg\n", "more than one photo"),
    ("frame_id,photo\ndrive_0001,images/drive_0001.jpg\n", "frame 'drive_0002' has a pose but no row"),
])
def test_bad_photo_tables_are_named(drive, tmp_path, content, problem):
    work, _ = drive
    table = tmp_path / "drive" / "photos.csv"
    table.write_text(content)
    with pytest.raises(InputError) as err:
        _index(work, {"kind": "table", "path": str(table), "pattern": "{frame_id}.jpg"})
    assert str(table) in str(err.value) and problem in str(err.value)


def test_config_refuses_own_photos_where_they_cannot_be_used(tmp_path):
    config = load_config(ROOT / "config" / "config.yaml")
    config["domains"]["source"]["photos"] = {"kind": "folder", "path": str(tmp_path / "nowhere"),
                                             "pattern": "{frame_id}.jpg"}
    with pytest.raises(InputError, match="nowhere: does not exist"):
        check_consistency(config)
    config["domains"]["source"]["photos"] = {"kind": "folder", "path": str(tmp_path), "pattern": "{frame_id}_{cam}.jpg"}
    with pytest.raises(InputError, match="domains.source.photos.pattern"):
        check_consistency(config)
    config["domains"]["source"]["photos"]["pattern"] = "{frame_id}.jpg"
    config["domains"]["culane"]["photos"] = {"kind": "folder", "path": str(tmp_path), "pattern": "{frame_id}.jpg"}
    with pytest.raises(InputError, match="domains.culane.photos.kind"):
        check_consistency(config)
