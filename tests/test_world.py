import hashlib

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from hdlane.config import validate_config
from hdlane.core.errors import InputError
from hdlane.maps.synthetic import RoadConvention, build_synthetic_map
from hdlane.world.build import build_world


def _domain(**over):
    config = validate_config({"domains": {"source": {"poses": {"n_frames": 50}}}})
    domain = config["domains"]["source"]
    for key, value in over.items():
        domain[key].update(value)
    return domain


def _digest(folder):
    h = hashlib.sha256()
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def test_same_config_gives_byte_identical_world(tmp_path):
    for run in ("a", "b"):
        build_world(_domain(), 200.0, tmp_path / run / "tiles", tmp_path / run / "poses.parquet",
                    tmp_path / run / "camera.yaml")
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")
    domain = _domain()
    domain["seed"] = 2
    build_world(domain, 200.0, tmp_path / "c" / "tiles", tmp_path / "c" / "poses.parquet", tmp_path / "c" / "camera.yaml")
    assert _digest(tmp_path / "a" / "tiles") != _digest(tmp_path / "c" / "tiles")


def test_synthetic_lanes_have_the_conventions_widths_and_counts():
    conv = RoadConvention(n_roads=4, road_length_m=800.0, lane_width_m=(3.0, 3.6), lanes_per_direction=(2, 3))
    features = build_synthetic_map(conv, seed=5)
    boundaries = np.concatenate([c for r, c in zip(features.records, features.coords)
                                 if r["layer"] == "marking" and r["kind"] in ("lane_line", "center_line", "edge_line")])
    tree = cKDTree(boundaries[:, :2])
    half_widths = []
    for record, coords in zip(features.records, features.coords):
        if record["layer"] == "lane_centerline":
            half_widths.append(tree.query(coords[::5, :2])[0])
    half = np.concatenate(half_widths)
    # Marking vertices are 1 m apart along s, so the nearest vertex is within ~0.5 m of the foot point.
    assert half.min() >= 1.5 - 0.05 and np.percentile(half, 99) <= 1.8 + 0.1
    lanes_per_road = {}
    for record in features.records:
        if record["layer"] == "lane_centerline":
            road, lane = record["lane_id"].rsplit("/", 1)
            lanes_per_road.setdefault(road, set()).add(lane)
    for lanes in lanes_per_road.values():
        for side in ("right", "left"):
            n = sum(lane.startswith(side) for lane in lanes)
            assert n == 0 or 2 <= n <= 3


def test_synthetic_world_has_the_marking_variety_the_paper_needs():
    features = build_synthetic_map(RoadConvention(n_roads=12, missing_marking_probability=0.5), seed=0)
    marks = [r for r in features.records if r["layer"] == "marking"]
    assert {"dashed", "solid", "none"} <= {r["pattern"] for r in marks}
    assert "yellow" in {r["color"] for r in marks}
    assert {"lane_line", "center_line", "edge_line"} <= {r["kind"] for r in marks}
    dashed = [r for r in marks if r["pattern"] == "dashed"]
    assert all(r["dash_length_m"] > 0 and r["gap_length_m"] > 0 for r in dashed)
    z = np.concatenate(features.coords)[:, 2]
    assert np.ptp(z) > 1.0  # hills


def test_bad_road_convention_names_the_key():
    with pytest.raises(InputError, match="lanes_per_direction"):
        RoadConvention.from_dict({"lanes_per_direction": [3, 7]})
    with pytest.raises(InputError, match="unknown key"):
        RoadConvention.from_dict({"lane_widht_m": [3, 4]})


def test_world_from_user_poses_and_calibration(tmp_path, lanelet2_map):
    poses = pd.DataFrame({"frame_id": ["a", "b"], "x": [0.0, 5.0], "y": 0.0, "z": 0.0, "qw": 1.0, "qx": 0.0,
                          "qy": 0.0, "qz": 0.0})
    poses.to_csv(tmp_path / "poses.csv", index=False)
    domain = _domain(map={"kind": "lanelet2", "path": str(lanelet2_map)},
                     poses={"kind": "table", "path": str(tmp_path / "poses.csv")})
    counts = build_world(domain, 200.0, tmp_path / "w" / "tiles", tmp_path / "w" / "poses.parquet",
                         tmp_path / "w" / "camera.yaml")
    assert counts["poses"] == 2 and counts["features"] > 1000


def test_bad_pose_table_leaves_no_world(tmp_path):
    pd.DataFrame({"frame_id": ["a"], "x": [np.nan], "y": 0.0, "z": 0.0, "qw": 1.0, "qx": 0.0, "qy": 0.0,
                  "qz": 0.0}).to_csv(tmp_path / "poses.csv", index=False)
    domain = _domain(poses={"kind": "table", "path": str(tmp_path / "poses.csv")})
    with pytest.raises(InputError, match="x is not finite"):
        build_world(domain, 200.0, tmp_path / "w" / "tiles", tmp_path / "w" / "poses.parquet", tmp_path / "w" / "cam.yaml")
    assert not (tmp_path / "w").exists()


@pytest.mark.parametrize("broken", ["osm", "calibration", "poses"])
def test_each_bad_input_stops_with_one_error_and_no_output(tmp_path, broken):
    import yaml

    domain = _domain()
    if broken == "osm":
        (tmp_path / "m.osm").write_text("<osm><node id='1' lat='49' lon='8'/><way id='2'><nd ref='9'/></way></osm>")
        domain["map"] = {"kind": "lanelet2", "path": str(tmp_path / "m.osm"), "origin": None}
        bad = tmp_path / "m.osm"
    elif broken == "calibration":
        data = {"image_width": 100, "image_height": 50, "fx": 0.0, "fy": 10.0, "cx": 50.0, "cy": 25.0,
                "camera_to_vehicle": {"translation_m": [0, 0, 1.5], "rotation_deg": {"roll": 0, "pitch": 0, "yaw": 0}}}
        (tmp_path / "cam.yaml").write_text(yaml.safe_dump(data))
        domain["camera"] = {"kind": "file", "path": str(tmp_path / "cam.yaml"), "synthetic": {}}
        bad = tmp_path / "cam.yaml"
    else:
        pd.DataFrame({"frame_id": ["a"], "x": [0.0], "y": 0.0, "z": 0.0, "qw": 2.0, "qx": 0.0, "qy": 0.0,
                      "qz": 0.0}).to_parquet(tmp_path / "p.parquet")
        domain["poses"] = {"kind": "table", "path": str(tmp_path / "p.parquet")}
        bad = tmp_path / "p.parquet"
    out = tmp_path / "out"
    with pytest.raises(InputError) as info:
        build_world(domain, 200.0, out / "tiles", out / "poses.parquet", out / "camera.yaml")
    assert str(bad) in str(info.value)
    assert not out.exists()
