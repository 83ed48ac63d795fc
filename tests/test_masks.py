import errno
import re
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from hdlane.world.camera import Camera
from hdlane.core.errors import InputError, OutputError
from hdlane.core.io import read_image
from hdlane.masks.from_map import MaskProjector, MaskSpec, render_mask_chunk
from hdlane.world.poses import Poses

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
    from hdlane.core import io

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


def _marked_road():
    """A flat straight road along +x (features start at x = -50 m) with four kinds of marking."""
    from hdlane.maps.tiles import MapFeatures

    features = MapFeatures(frame={"type": "enu", "origin_lat": None, "origin_lon": None, "origin_h": None,
                                  "h_datum": "local"}, source={"format": "test"})
    x = np.arange(-50.0, 200.0 + 1e-9, 2.0)
    lines = {"double": (5.4, dict(pattern="solid_solid", color="white")),
             "dashed": (1.8, dict(pattern="dashed", color="white", dash_length_m=3.0, gap_length_m=6.0,
                                  dash_phase_m=1.0)),
             "yellow": (-1.8, dict(pattern="solid", color="yellow")),
             "blue": (-5.4, dict(pattern="dashed", color="blue"))}
    for name, (y, attrs) in lines.items():
        features.add(np.stack([x, np.full_like(x, y), np.zeros_like(x)], axis=1), feature_id=f"t:{name}",
                     layer="marking", kind="lane_line", **attrs)
    return features


def test_attribute_map_follows_the_tile_attributes_and_the_dash_pattern():
    from hdlane.maps.markings import ATTRIBUTE_NAMES

    cam = Camera.from_convention(1000, 500, 90.0, H_M, 0.0, forward_m=0.0)
    spec = MaskSpec(width=500, height=250, attributes=True)
    result = MaskProjector(_marked_road(), cam, spec).frame("p0", np.eye(3), np.zeros(3))
    assert result.slots == [1, 2, 3, 4]
    attrs, mask = result.attributes, result.mask
    cls = {name: ATTRIBUTE_NAMES.index(name) for name in ATTRIBUTE_NAMES}

    def pixel(x, y):
        u, v = cam.project(cam.vehicle_to_camera(np.array([[x, y, 0.0]])))[0] * 0.5
        return int(round(v)), int(round(u))

    # the dashed line (arc length s = x + 50, dashes over [1 + 9k, 4 + 9k]): painted at a dash's
    # centre, a gap in the attribute map at a gap's centre while the slot mask stays continuous
    for x in (4.0, 6.0, 8.0, 10.0):
        s = x + 50.0
        in_dash = (s - 1.0) % 9.0 < 3.0
        r, c = pixel(x if in_dash else x, 1.8)
        if in_dash and 0.5 < (s - 1.0) % 9.0 < 2.5:
            assert attrs[r, c] == cls["white_dashed"] and mask[r, c] == 2, x
        elif not in_dash and 4.5 < (s - 1.0) % 9.0 < 8.5:
            assert attrs[r, c] == 0 and mask[r, c] == 2, x
    r, c = pixel(6.0, -1.8)
    assert attrs[r, c] == cls["yellow_solid"] and mask[r, c] == 3
    r, c = pixel(6.0, 5.4)
    assert attrs[r, c] == cls["white_double"] and mask[r, c] == 1
    # over the visible stretch, the dashed line is painted about 3 / 9 of its length
    lane2 = mask == 2
    share = (attrs[lane2] == cls["white_dashed"]).mean()
    assert 0.2 < share < 0.5, share
    assert set(np.unique(attrs[mask == 4])) <= {0, cls["other"]} and (attrs[mask == 4] == cls["other"]).any()
    # attribute pixels are lane pixels of the slot mask (same line, same width)
    assert ((attrs > 0) & (mask == 0)).sum() <= 0.02 * (attrs > 0).sum()


def test_attribute_maps_are_written_beside_the_masks_only_when_asked(tmp_path):
    cam = Camera.from_convention(1000, 500, 90.0, H_M, 0.0, forward_m=0.0)
    features = _marked_road()
    render_mask_chunk(features, _identity_poses(2), cam, MaskSpec(width=500, height=250, attributes=False),
                      tmp_path / "plain")
    frames = pq.read_table(tmp_path / "plain" / "frames.parquet").to_pandas()
    assert "attributes" not in frames.columns and not list((tmp_path / "plain").glob("*.attributes.png"))
    render_mask_chunk(features, _identity_poses(2), cam, MaskSpec(width=500, height=250, attributes=True),
                      tmp_path / "attr")
    frames = pq.read_table(tmp_path / "attr" / "frames.parquet").to_pandas()
    assert list(frames["attributes"]) == ["p0.attributes.png", "p1.attributes.png"]
    plain = read_image(tmp_path / "plain" / "p0.png")
    assert np.array_equal(read_image(tmp_path / "attr" / "p0.png"), plain)  # the labels do not change
    assert read_image(tmp_path / "attr" / "p0.attributes.png").max() > 0
    # merged tables point at the chunk's maps, as they do at its masks
    from hdlane.masks.from_map import merge_chunks

    merge_chunks([tmp_path / "attr"], tmp_path / "lanes.parquet", tmp_path / "frames.parquet")
    merged = pq.read_table(tmp_path / "frames.parquet").to_pandas()
    assert all((tmp_path / p).is_file() for p in merged["attributes"])
