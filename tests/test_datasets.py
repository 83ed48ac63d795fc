import numpy as np
import pytest

from hdlane.datasets.culane import (CATEGORY_FILES, TrainEntry, category_lists, join_root, lines_name,
                                    read_lines_file, read_list, read_train_list, write_lines_file, write_list,
                                    write_train_list)
from hdlane.core.errors import InputError


def test_official_path_mapping():
    assert lines_name("/driver_100_30frame/05251517_0433.MP4/00000.jpg") == \
        "/driver_100_30frame/05251517_0433.MP4/00000.lines.txt"  # only the last '.' counts
    assert lines_name("noext") == "noext.lines.txt"
    assert join_root("root/", "/a.txt") == "root//a.txt"  # glued, as the official tool
    assert join_root("root", "/a.txt") == "root/a.txt"
    assert join_root("root", "a.txt") == "root/a.txt"


def test_lines_round_trip_keeps_float32_values(tmp_path):
    lanes = [np.array([[-3.25, 590], [12.5, 580], [1650.75, 300]]), np.array([[800.125, 590], [801, 580]])]
    write_lines_file(tmp_path / "x.lines.txt", lanes)
    text = (tmp_path / "x.lines.txt").read_text()
    assert all(line.endswith(" ") for line in text.splitlines())
    back = read_lines_file(tmp_path / "x.lines.txt", strict=True)
    for a, b in zip(lanes, back):
        np.testing.assert_allclose(b, a.astype(np.float32), atol=1e-3)


def test_lists_and_train_lists(tmp_path):
    write_list(tmp_path / "test.txt", ["/a/1.jpg", "/a/2.jpg"])
    assert read_list(tmp_path / "test.txt") == ["/a/1.jpg", "/a/2.jpg"]
    entries = [TrainEntry("/a/1.jpg", "/laneseg_label_w16/a/1.png", (0, 1, 1, 0))]
    write_train_list(tmp_path / "train_gt.txt", entries)
    assert read_train_list(tmp_path / "train_gt.txt") == entries
    (tmp_path / "bad.txt").write_text("/a/1.jpg /l/1.png 0 1 1 0\n/a/2.jpg /l/2.png 0 1 2\n")
    with pytest.raises(InputError, match=r"bad.txt: line 2: expected 'image label e1 e2 e3 e4'"):
        read_train_list(tmp_path / "bad.txt")
    with pytest.raises(InputError, match="list file does not exist"):
        read_list(tmp_path / "none.txt")


def test_category_lists_are_named_by_category(tmp_path):
    for name in CATEGORY_FILES:
        (tmp_path / name).write_text("")
    found = category_lists(tmp_path)
    assert list(found) == ["normal", "crowd", "hlight", "shadow", "noline", "arrow", "curve", "cross", "night"]
