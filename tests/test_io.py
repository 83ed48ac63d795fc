import os
import stat

import pytest

from hdlane.core.io import atomic_dir, atomic_path, write_json


def test_atomic_outputs_get_normal_permissions(tmp_path):
    mask = os.umask(0o022)
    try:
        write_json(tmp_path / "a.json", {"x": 1})
        with atomic_dir(tmp_path / "d") as d:
            (d / "f.txt").write_text("x")
    finally:
        os.umask(mask)
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "d").stat().st_mode) == 0o755


def test_failed_write_leaves_neither_file_nor_temporary(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_path(tmp_path / "out.txt") as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "keep.txt").write_text("previous")
    with pytest.raises(RuntimeError):
        with atomic_dir(tmp_path / "old") as d:
            (d / "new.txt").write_text("half")
            raise RuntimeError("interrupted")
    assert [p.name for p in tmp_path.iterdir()] == ["old"]
    assert (tmp_path / "old" / "keep.txt").read_text() == "previous"


def test_a_write_removes_what_a_killed_write_of_the_same_output_left(tmp_path):
    """SIGKILL runs no cleanup, so a killed write leaves its temporary sibling; the next write of
    that output removes it (and only it: another output's, or a user's file, stay)."""
    from hdlane.core.io import write_text

    (tmp_path / ".a.txt.k3x9_q2z.tmp").write_text("half")
    (tmp_path / ".chunk0.ab12cd34.tmp").mkdir()
    (tmp_path / ".chunk0.ab12cd34.tmp" / "x.png").write_bytes(b"half")
    kept = [tmp_path / ".b.txt.k3x9_q2z.tmp", tmp_path / ".a.txt.notes.tmp"]
    for path in kept:
        path.write_text("not this write's")
    write_text(tmp_path / "a.txt", "whole")
    with atomic_dir(tmp_path / "chunk0") as tmp:
        (tmp / "y.png").write_bytes(b"whole")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["a.txt", "chunk0", *[p.name for p in kept]])
    assert (tmp_path / "a.txt").read_text() == "whole" and [p.name for p in (tmp_path / "chunk0").iterdir()] == ["y.png"]


def test_a_saved_figure_is_a_whole_png_of_its_size_and_is_closed(tmp_path):
    import cv2

    from hdlane.report.figures import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4, 2))
    ax.plot([0, 1], [0, 1])
    out = tmp_path / "plot.png"
    save_figure(fig, out, dpi=50)
    image = cv2.imread(str(out))
    assert image.shape[:2] == (100, 200)  # 2 x 4 inches at 50 dpi
    assert not plt.fignum_exists(fig.number)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png"]


def test_a_figure_that_fails_to_save_leaves_no_file(tmp_path):
    from hdlane.report.figures import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots()
    ax.text(0.5, 0.5, "$\\unknowncommand$")  # mathtext fails while the PNG is drawn
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "broken.png", tight=False)
    plt.close(fig)
    assert list(tmp_path.iterdir()) == []
