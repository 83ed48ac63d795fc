import errno
import re
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from hdlane.camera import Camera
from hdlane.errors import InputError, OutputError
from hdlane.io import read_image
from hdlane.masks import MaskProjector, MaskSpec, render_mask_chunk
from hdlane.poses import Poses

from conftest import straight_road_features

H_M = 1.5


def _setup(offsets=(5.4, 1.8, -1.8, -5.4, -9.0), **spec_kw):
    cam = Camera.from_convention(1000, 500, 90.0, H_M, 0.0, forward_m=0.0)  # fx = fy = 500, cx = 500, cy = 250
    spec = MaskSpec(width=500, height=250, **spec_kw)
    return cam, spec, straight_road_features(offsets)


def _identity_poses(n=1):
    return Poses([f"p{i}" for i in range(n)], np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)), [""] * n)


def test_slots_are_the_two_nearest_on_each_side_left_to_right():
    cam, spec, features = _setup()
    result = MaskProjector(features, cam, spec).frame("p0", np.eye(3), np.zeros(3))
    assert result.slots == [1, 2, 3, 4]
    assert [f[0] for f in result.feature_ids] == ["t:0", "t:1", "t:2", "t:3"]  # the -9 m line is dropped
    bottom = [xs[-1] for xs in result.lane_x]
    assert bottom == sorted(bottom)  # left to right in the image


def test_one_lane_on_the_left_takes_the_ego_left_slot():
    cam, spec, features = _setup(offsets=(1.7, -1.9, -5.6, -9.3, -13.0))
    result = MaskProjector(features, cam, spec).frame("p0", np.eye(3), np.zeros(3))
    assert result.slots == [2, 3, 4]


def test_lane_x_matches_flat_ground_geometry():
    cam, spec, features = _setup()
    result = MaskProjector(features, cam, spec).frame("p0", np.eye(3), np.zeros(3))
    rows = spec.sample_rows()
    for y_lateral, xs in zip((5.4, 1.8, -1.8, -5.4), result.lane_x):
        v = rows / 0.5  # mask rows -> camera rows
        expected = 0.5 * (500 - y_lateral * (v - 250) / H_M)
        distance = 500 * H_M / np.maximum(v - 250, 1e-9)
        visible = (v > 250) & (distance <= spec.max_range_m) & (expected >= 0) & (expected < spec.width)
        np.testing.assert_allclose(xs[visible], expected[visible], atol=1e-6)
        assert np.isnan(xs[~visible]).all()


def test_culane_lines_follow_the_same_geometry():
    cam, spec, features = _setup()
    result = MaskProjector(features, cam, spec).frame("p0", np.eye(3), np.zeros(3))
    for y_lateral, points in zip((5.4, 1.8, -1.8, -5.4), result.culane):
        assert len(points) >= 2
        ys = np.array([p[1] for p in points], float)
        xs = np.array([p[0] for p in points])
        assert (np.diff(ys) == -10).all() and ys[0] % 10 == 0  # from the bottom (y = 500) upward, every 10 px
        if abs(y_lateral) < 2:
            assert ys[0] == 500  # ego lanes reach the bottom edge
        np.testing.assert_allclose(xs, 500 - y_lateral * (ys - 250) / H_M, atol=1e-6)


def test_at_most_the_configured_number_of_lanes():
    cam, spec, features = _setup(max_left=1, max_right=1)
    result = MaskProjector(features, cam, spec).frame("p0", np.eye(3), np.zeros(3))
    assert result.slots == [1, 2]


def test_markings_crossing_the_road_are_not_lanes():
    cam, spec, features = _setup()
    x = np.linspace(-30, 30, 61)
    features.add(np.stack([np.full_like(x, 15.0), x, np.zeros_like(x)], 1), feature_id="t:stop",
                 layer="marking", kind="lane_line")
    result = MaskProjector(features, cam, spec).frame("p0", np.eye(3), np.zeros(3))
    assert all("t:stop" not in f for f in result.feature_ids)


def test_masks_and_tables_agree(tmp_path, synthetic_world):
    features, poses, cam = synthetic_world
    spec = MaskSpec(width=384, height=128, line_width_px=4)
    render_mask_chunk(features, poses, cam, spec, tmp_path / "chunk", progress=False)
    lanes = pq.read_table(tmp_path / "chunk" / "lanes.parquet").to_pandas()
    assert len(lanes) > 2 * len(poses)
    rows = spec.sample_rows()
    hits = total = 0
    for fid, group in lanes.groupby("frame_id"):
        mask = read_image(tmp_path / "chunk" / f"{fid}.png")
        assert set(np.unique(mask)) - {0} == set(group["slot"])
        for slot, xs in zip(group["slot"], group["lane_x"]):
            xs = np.asarray(xs)
            ok = np.isfinite(xs)
            vals = mask[np.round(rows[ok]).astype(int), np.clip(np.round(xs[ok]).astype(int), 0, 383)]
            hits += int((vals == slot).sum())
            total += int(ok.sum())
    assert hits / total > 0.97  # only crowded rows near the horizon may show a neighbour's pixel


def test_rendering_is_deterministic(tmp_path, synthetic_world):
    features, poses, cam = synthetic_world
    spec = MaskSpec()
    render_mask_chunk(features, poses, cam, spec, tmp_path / "a", progress=False)
    render_mask_chunk(features, poses, cam, spec, tmp_path / "b", progress=False)
    for name in ["lanes.parquet", "frames.parquet", f"{poses.frame_ids[3]}.png", f"{poses.frame_ids[3]}.lines.txt"]:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_failed_chunk_leaves_no_output(tmp_path, synthetic_world, monkeypatch):
    """The disk fills up at the fourth frame, after three masks were written: the chunk fails with
    the project's error naming the chunk folder, and neither it nor its temporary folder is left."""
    from hdlane import io

    features, poses, cam = synthetic_world
    written = []
    real_write_png = io.write_png

    def write_png(path, image):
        if len(written) == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_write_png(path, image)
        written.append(Path(path))

    monkeypatch.setattr(io, "write_png", write_png)
    chunk = tmp_path / "chunk"
    with pytest.raises(OutputError, match=re.escape(f"{chunk}: no space left on device while writing it")):
        render_mask_chunk(features, poses, cam, MaskSpec(), chunk, progress=False)
    assert len(written) == 3 and all(p.parent.parent == tmp_path for p in written)  # failed mid-chunk
    assert list(tmp_path.iterdir()) == []


def test_chunk_over_a_file_is_refused_naming_it(tmp_path, synthetic_world):
    features, poses, cam = synthetic_world
    chunk = tmp_path / "chunk"
    chunk.write_text("not a folder")
    with pytest.raises(InputError, match=re.escape(f"{chunk}: exists and is not a folder")):
        render_mask_chunk(features, poses, cam, MaskSpec(), chunk, progress=False)
    assert chunk.read_text() == "not a folder" and list(tmp_path.iterdir()) == [chunk]
