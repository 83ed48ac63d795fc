"""Breaking a painting's lane strokes where the map has no paint (the dash-gap diagnostic of
benchmarks/dash_gap.py): paint goes where the map's gaps are and nowhere else, the random control
erases the same share of each lane, and a set is written with its labels untouched."""

import cv2
import numpy as np
import pandas as pd
import pytest

from hdlane.core.errors import InputError
from hdlane.report.dash_gap import erase_paint, gap_set, random_keep


def _painting():
    """A grey road with one white lane stroke 6 px wide, its label 2 px wide, and an attribute map
    painting the label on alternate 20-row stretches (a dashed marking)."""
    image = np.full((64, 96, 3), 90, np.uint8)
    image[:, 45:51] = 235
    label = np.zeros((64, 96), np.uint8)
    label[:, 47:49] = 3
    attributes = np.where((np.arange(64) // 20) % 2 == 0, 1, 0)[:, None] * (label > 0)
    return image, label, attributes.astype(np.uint8)


def test_paint_is_erased_in_the_maps_gaps_and_kept_on_its_dashes():
    image, label, attributes = _painting()
    out = erase_paint(image, label, attributes > 0)
    gap_rows = list(range(25, 35))  # well inside the gap (rows 20-39)
    dash_rows = list(range(5, 15)) + list(range(45, 55))
    assert out[gap_rows, 46:50].mean() < 110  # road again, stroke and rim
    assert np.array_equal(out[dash_rows], image[dash_rows])  # the dashes untouched
    assert np.array_equal(out[:, :40], image[:, :40]) and np.array_equal(out[:, 56:], image[:, 56:])
    assert np.array_equal(erase_paint(image, label, label > 0), image)  # nothing to erase


def test_the_random_control_erases_each_lanes_share_elsewhere():
    image, label, attributes = _painting()
    label[:, 10:12] = 1  # a solid lane: kept whole by the map, so by the control too
    attributes[:, 10:12] = 1
    keep = random_keep(label, attributes > 0, np.random.default_rng(0))
    rows3 = keep[:, 47:49].any(axis=1)
    assert abs(rows3.mean() - 40 / 64) < 0.2 and keep[:, 10:12].all()
    assert not np.array_equal(rows3, (attributes[:, 47] > 0))  # not the map's stretches


def test_a_gap_set_keeps_labels_and_rows_and_refuses_labels_without_attribute_maps(tmp_path):
    image, label, attributes = _painting()
    src = tmp_path / "run"
    (src / "masks").mkdir(parents=True)
    for k in range(2):
        cv2.imwrite(str(src / f"paint{k}.png"), image)
        cv2.imwrite(str(src / "masks" / f"f{k}.png"), label)
        cv2.imwrite(str(src / "masks" / f"f{k}.attributes.png"), attributes)
    pd.DataFrame({"frame_id": ["a", "b"], "image": ["paint0.png", "paint1.png"],
                  "label": ["masks/f0.png", "masks/f1.png"], "exists": [[0, 0, 1, 0]] * 2}).to_parquet(src / "train.parquet")
    assert gap_set(src / "train.parquet", "map_gaps", tmp_path / "gaps") == 2
    out = pd.read_parquet(tmp_path / "gaps" / "train.parquet")
    assert list(out["frame_id"]) == ["a", "b"] and [list(e) for e in out["exists"]] == [[0, 0, 1, 0]] * 2
    for row in out.itertuples():
        assert np.array_equal(cv2.imread(str(tmp_path / "gaps" / row.label), cv2.IMREAD_UNCHANGED), label)
        painted = cv2.imread(str(tmp_path / "gaps" / row.image))
        assert painted[30, 46:50].mean() < 110 and painted[5, 47].mean() > 200
    (src / "masks" / "f1.attributes.png").unlink()
    with pytest.raises(InputError, match="f1.attributes.png: no attribute map"):
        gap_set(src / "train.parquet", "random_gaps", tmp_path / "gaps2")
    assert not (tmp_path / "gaps2").exists()
