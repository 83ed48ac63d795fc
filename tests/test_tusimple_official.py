"""TuSimple as distributed (label_data_*.json, clips/, test_label.json) converted into the lists and
seg labels the detector and the benchmark source read; and a real root checked before any job."""

import json
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
from real_layouts import write_culane_root, write_tusimple_root

from hdlane.config import deep_update, load_config
from hdlane.core.errors import InputError
from hdlane.datasets.culane import read_train_list
from hdlane.datasets.tusimple import lane_points, read_labels
from hdlane.datasets.tusimple_official import assign_slots, bottom_x, convert_official_root
from hdlane.detector.data import manifest_from_culane_list, val_from_tusimple

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def official(tmp_path_factory):
    return write_tusimple_root(tmp_path_factory.mktemp("tusimple") / "TuSimple")


def _tree(path: Path) -> dict[str, float]:
    return {str(p.relative_to(path)): p.stat().st_mtime_ns for p in path.rglob("*")}


def test_lanes_get_slots_by_where_they_meet_the_bottom_row_in_any_listed_order():
    h_samples = list(range(160, 720, 10))
    rows = np.array(h_samples, float)

    def lane(bottom):  # straight lanes converging on (640, 250)
        return np.column_stack([640 + (bottom - 640) * (rows - 250) / (719 - 250), rows])[rows > 260]

    lanes = [lane(1500), lane(-700), lane(300), lane(950), lane(-2200), lane(2400)]
    assert assign_slots(lanes, 1280, 720) == [4, 1, 2, 3, 0, 0]  # a third lane on a side has no slot
    assert assign_slots(lanes[::-1], 1280, 720) == [0, 0, 3, 2, 1, 4]
    assert assign_slots([lane(300)[:1], lane(950)], 1280, 720) == [0, 3]  # one point is no lane
    # a lane labelled only far away is placed by its extension to the bottom row, not by its top
    far = lane(300)[:6]
    assert far[:, 0].min() > 560 and bottom_x(far, 720) == pytest.approx(300, abs=1)


def test_an_official_root_converts_to_lists_and_seg_labels_on_its_markings(official, tmp_path):
    before = _tree(official)
    out = tmp_path / "converted"
    assert convert_official_root(official, out) == {"train": 12, "val": 3, "test": 6}
    assert _tree(official) == before  # the user's root is only read
    assert (out / "clips").is_symlink() and os.path.realpath(out / "clips") == str((official / "clips").resolve())
    train = read_train_list(out / "train_gt.txt")
    labelled = {json.loads(line)["raw_file"]: json.loads(line) for name in ("0313", "0601")
                for line in (official / f"label_data_{name}.json").read_text().splitlines()}
    assert [e.image.lstrip("/") for e in train] == list(labelled)  # 0313 then 0601, in file order
    assert [f.raw_file for f in read_labels(out / "label_data_val.json")] == \
        [json.loads(line)["raw_file"] for line in (official / "label_data_0531.json").read_text().splitlines()]
    assert (out / "test_label.json").read_bytes() == (official / "test_label.json").read_bytes()
    for entry in train:
        image = cv2.imread(str(out / entry.image.lstrip("/")))
        label = cv2.imread(str(out / entry.label.lstrip("/")), cv2.IMREAD_UNCHANGED)
        assert label.shape == image.shape[:2] == (720, 1280)
        frame = labelled[entry.image.lstrip("/")]
        lanes = [lane_points(x, frame["h_samples"]) for x in frame["lanes"]]
        bottoms = sorted(bottom_x(p, 720) for p in lanes)
        left = [b for b in bottoms if b < 639.5]
        expected = {2 - i for i in range(min(2, len(left)))} | {3 + i for i in range(min(2, len(bottoms) - len(left)))}
        assert {s for s, e in zip((1, 2, 3, 4), entry.exists) if e} == expected == set(np.unique(label)) - {0}
        for pts in lanes:  # each labelled point lies on its lane's stroke, and on a painted marking
            x, y = np.round(pts[len(pts) // 2]).astype(int)
            assert label[y, x] > 0 and image[y, x].mean() > 180
    # the workflow's readers take it as they take a rendered TuSimple root
    assert manifest_from_culane_list(out, out / "train_gt.txt", tmp_path / "m" / "train.parquet") == 12
    assert val_from_tusimple(out, out / "label_data_val.json", tmp_path / "m" / "val.parquet") == 3


def _first_image(root: Path, date: str) -> str:
    return json.loads((root / f"label_data_{date}.json").read_text().splitlines()[0])["raw_file"]


@pytest.mark.parametrize("damage, message", [
    (lambda r: (r / "label_data_0601.json").unlink(), "label_data_0601.json: train label file does not exist"),
    (lambda r: (r / "test_label.json").unlink(), "test_label.json: test label file does not exist"),
    (lambda r: (r / _first_image(r, "0601")).unlink(), "label_data_0601.json: line 1: image clips/0601/"),
    (lambda r: (r / "label_data_0531.json").write_text((r / "label_data_0313.json").read_text()),
     "is in both the train and the validation split"),
    (lambda r: (r / "label_data_0313.json").write_text('{"raw_file": "x.jpg"}\n'),
     "label_data_0313.json: line 1: needs raw_file, lanes and h_samples"),
    (lambda r: cv2.imwrite(str(r / _first_image(r, "0601")), np.zeros((590, 1640, 3), np.uint8)),
     "is 1640 x 590 px but the split's first is 1280 x 720"),
])
def test_a_damaged_official_root_is_refused_naming_the_file_and_nothing_is_written(tmp_path, damage, message):
    root = write_tusimple_root(tmp_path / "TuSimple", counts={"0313": 3, "0531": 1, "0601": 2}, n_test=2)
    damage(root)
    with pytest.raises(InputError) as err:
        convert_official_root(root, tmp_path / "converted")
    assert message in str(err.value)
    assert not (tmp_path / "converted").exists() and not list(tmp_path.glob(".converted*"))


def test_a_real_root_without_the_files_the_workflow_reads_fails_the_config_check(tmp_path):
    culane = write_culane_root(tmp_path / "CULane", n_train=2, n_val=1, n_test=9)
    tusimple = write_tusimple_root(tmp_path / "TuSimple", counts={"0313": 2, "0531": 1, "0601": 1}, n_test=1)
    roots = {"domains": {"culane": {"benchmark": {"root": str(culane)}},
                         "tusimple": {"benchmark": {"root": str(tusimple)}}}}
    load_config(ROOT / "config" / "config.yaml", roots)  # passes
    (tusimple / "test_label.json").unlink()
    with pytest.raises(InputError, match="test_label.json: does not exist, and the tusimple root of domains.tusimple"):
        load_config(ROOT / "config" / "config.yaml", roots)
    converted = {"domains": {"tusimple": {"benchmark": {"layout": "converted"}}}}
    with pytest.raises(InputError, match="train_gt.txt: does not exist"):
        load_config(ROOT / "config" / "config.yaml", deep_update(roots, converted))
    (culane / "list" / "val_gt.txt").unlink()
    with pytest.raises(InputError, match="list/val_gt.txt: does not exist, and the culane root"):
        load_config(ROOT / "config" / "config.yaml", roots)

