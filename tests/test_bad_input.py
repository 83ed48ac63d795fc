"""Bad input: one clear error naming the file (or key) and the problem, and nothing half-written."""

import pandas as pd
import pytest

from hdlane.config import validate_config
from hdlane.core.errors import InputError
from hdlane.core.io import read_image, read_table
from hdlane.world.poses import load_poses
from hdlane.world.build import build_world


def test_corrupt_png_and_jpeg_name_the_file(tmp_path):
    for name in ("mask.png", "photo.jpg"):
        path = tmp_path / name
        path.write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 10)
        with pytest.raises(InputError, match="not a decodable image") as info:
            read_image(path)
        assert str(path) in str(info.value)
    with pytest.raises(InputError, match="image file does not exist"):
        read_image(tmp_path / "nope.png")


def test_truncated_parquet_names_the_file(tmp_path):
    df = pd.DataFrame({"frame_id": ["a", "b"], "x": [0.0, 1.0], "y": 0.0, "z": 0.0, "qw": 1.0, "qx": 0.0,
                       "qy": 0.0, "qz": 0.0})
    df.to_parquet(tmp_path / "poses.parquet")
    data = (tmp_path / "poses.parquet").read_bytes()
    (tmp_path / "poses.parquet").write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="not a readable Parquet file") as info:
        load_poses(tmp_path / "poses.parquet")
    assert "poses.parquet" in str(info.value)
    with pytest.raises(InputError, match="file does not exist"):
        read_table(tmp_path / "missing.parquet")


def test_missing_data_paths_are_named(tmp_path):
    config = validate_config({"domains": {"source": {"map": {"kind": "lanelet2", "path": str(tmp_path / "none.osm")}}}})
    with pytest.raises(InputError, match="none.osm: Lanelet2 map file does not exist"):
        build_world(config["domains"]["source"], 200.0, tmp_path / "t", tmp_path / "p.parquet", tmp_path / "c.yaml")
    config = validate_config({"domains": {"source": {"map": {"kind": "tiles", "path": None}}}})
    with pytest.raises(InputError, match="map.path"):
        build_world(config["domains"]["source"], 200.0, tmp_path / "t", tmp_path / "p.parquet", tmp_path / "c.yaml")
    config = validate_config({"domains": {"source": {"camera": {"kind": "file", "path": str(tmp_path / "cam.yaml")}}}})
    with pytest.raises(InputError, match="calibration file does not exist"):
        build_world(config["domains"]["source"], 200.0, tmp_path / "t", tmp_path / "p.parquet", tmp_path / "c.yaml")
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("config, key", [
    ({"structure": {"K_scene": 0}}, "structure/K_scene"),
    ({"masks": {"line_width_px": -1}}, "masks/line_width_px"),
    ({"detector": {"optimizer": "rmsprop"}}, "detector/optimizer"),
    ({"experiments": {"x": {"train": "moon"}}}, "experiments/x/train"),
    ({"tile_size_m": "big"}, "tile_size_m"),
])
def test_wrong_values_name_the_key(config, key):
    with pytest.raises(InputError, match=f"config key '{key}'"):
        validate_config(config)


def test_culane_list_naming_a_missing_image_is_an_error_at_prediction(tmp_path):
    import torch

    from hdlane.detector import build_detector
    from hdlane.detector.infer import predict_culane

    model = build_detector("erfnet", input_height=32, input_width=96, width=0.25)
    cfg = {"name": "erfnet", "input_height": 32, "input_width": 96, "width": 0.25}
    import json

    torch.save({"model": model.state_dict(), "config": json.dumps(cfg)}, tmp_path / "m.pt")
    (tmp_path / "list.txt").write_text("/driver/0001.jpg\n")
    with pytest.raises(InputError, match="0001.jpg: image file does not exist"):
        predict_culane(tmp_path / "m.pt", tmp_path, tmp_path / "list.txt", tmp_path / "pred",
                       {"existence_threshold": 0.5, "point_threshold": 0.3, "blur": 3}, cut_top=0.4)
    assert not (tmp_path / "pred").exists()


def test_a_benchmark_layout_of_an_unknown_kind_is_refused(tmp_path):
    from hdlane.photos.domain import assemble_target

    with pytest.raises(InputError, match="plan.parquet: no benchmark layout for domain kind 'kitti'"):
        assemble_target("kitti", tmp_path / "plan.parquet", [], None, None, None, {}, tmp_path / "out")
    assert not (tmp_path / "out").exists()
