import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from hdlane.core.errors import InputError
from hdlane.maps.tiles import MapFeatures, read_tiles, write_tiles

from conftest import straight_road_features


def _curvy_features():
    features = straight_road_features()
    t = np.linspace(0, 2 * np.pi, 400)
    spiral = np.stack([300 * np.cos(t) * (1 + t / 10), 300 * np.sin(t) * (1 + t / 10), 2 * np.sin(3 * t)], 1)
    features.add(spiral, feature_id="t:spiral", layer="marking", kind="center_line", pattern="solid_solid",
                 color="yellow", width_m=0.3, left_lane_id="a", right_lane_id="b")
    return features


def test_round_trip_reassembles_features_split_across_tiles(tmp_path):
    features = _curvy_features()
    manifest = write_tiles(tmp_path / "tiles", features, tile_size_m=100.0)
    assert len(manifest["tiles"]) > 10  # the spiral crosses many cells
    back = read_tiles(tmp_path / "tiles")
    assert sorted(back.column("feature_id")) == sorted(features.column("feature_id"))
    by_id = {r["feature_id"]: (r, c) for r, c in zip(back.records, back.coords)}
    for record, coords in zip(features.records, features.coords):
        got_record, got_coords = by_id[record["feature_id"]]
        np.testing.assert_array_equal(got_coords, coords)
        for key in ("kind", "pattern", "color", "layer", "left_lane_id", "right_lane_id"):
            assert got_record[key] == record[key]
        assert got_record["width_m"] == pytest.approx(record["width_m"])
    assert back.frame == features.frame


def test_tiles_are_geoparquet_with_undefined_crs(tmp_path):
    manifest = write_tiles(tmp_path / "tiles", _curvy_features(), tile_size_m=100.0)
    meta = pq.read_schema(tmp_path / "tiles" / f"{manifest['tiles'][0]['tile_id']}.parquet").metadata
    geo = json.loads(meta[b"geo"])
    assert geo["columns"]["geometry"]["encoding"] == "WKB"
    assert geo["columns"]["geometry"]["crs"] is None
    assert b"hdlane:frame" in meta


def test_bbox_read_never_bridges_a_gap(tmp_path):
    features = MapFeatures(frame={"type": "enu"}, source={})
    # A U-shaped line: leaves the bbox and comes back.
    x = np.concatenate([np.arange(0, 500, 5.0), np.full(40, 500.0), np.arange(500, -1, -5.0)])
    y = np.concatenate([np.zeros(100), np.arange(0, 400, 10.0), np.full(101, 400.0)])
    features.add(np.stack([x, y, np.zeros_like(x)], 1), feature_id="u", layer="marking", kind="lane_line")
    write_tiles(tmp_path / "t", features, 100.0)
    part = read_tiles(tmp_path / "t", bbox=(0, 0, 150, 450))
    assert len(part) == 2  # the two arms, not one line jumping across the gap
    for coords in part.coords:
        assert np.max(np.linalg.norm(np.diff(coords[:, :2], axis=0), axis=1)) <= 10.0 + 1e-9


@pytest.mark.parametrize("field, value, message", [
    ("kind", "lane_paint", "kind 'lane_paint' is not one of"),
    ("pattern", "zigzag", "pattern"),
    ("width_m", -0.1, "width_m"),
])
def test_invalid_feature_is_rejected_and_nothing_is_written(tmp_path, field, value, message):
    features = straight_road_features()
    features.records[1][field] = value
    with pytest.raises(InputError, match=message):
        write_tiles(tmp_path / "tiles", features, 100.0)
    assert not (tmp_path / "tiles").exists()
    assert list(tmp_path.iterdir()) == []


def test_nan_geometry_is_rejected(tmp_path):
    features = straight_road_features()
    features.coords[0][3, 1] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        write_tiles(tmp_path / "tiles", features, 100.0)


def test_malformed_tile_file_names_the_file(tmp_path):
    manifest = write_tiles(tmp_path / "tiles", straight_road_features(), 100.0)
    tile = tmp_path / "tiles" / f"{manifest['tiles'][0]['tile_id']}.parquet"
    data = tile.read_bytes()
    tile.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError) as info:
        read_tiles(tmp_path / "tiles")
    assert str(tile) in str(info.value) and "checksum" in str(info.value)
    with pytest.raises(InputError, match="not a readable Parquet tile"):
        read_tiles(tmp_path / "tiles", verify_checksums=False)


def test_tile_with_bad_enum_written_by_someone_else_is_rejected(tmp_path):
    manifest = write_tiles(tmp_path / "tiles", straight_road_features(), 100.0)
    entry = manifest["tiles"][0]
    tile = tmp_path / "tiles" / f"{entry['tile_id']}.parquet"
    table = pq.read_table(tile)
    kinds = table.column("kind").to_pylist()
    kinds[0] = "banana"
    import pyarrow as pa

    table = table.set_column(table.column_names.index("kind"), "kind", pa.array(kinds))
    pq.write_table(table, tile)
    with pytest.raises(InputError, match=r"row 0: feature .* kind 'banana'"):
        read_tiles(tmp_path / "tiles", verify_checksums=False)


def test_missing_manifest_is_a_clear_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="manifest.json missing"):
        read_tiles(tmp_path / "empty")
