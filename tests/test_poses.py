import numpy as np
import pandas as pd
import pytest

from hdlane.core.errors import InputError
from hdlane.world.geometry import quat_to_matrix
from hdlane.world.poses import load_poses, sample_poses_along


def _table(n=4):
    return pd.DataFrame({"frame_id": [f"f{i}" for i in range(n)], "x": np.arange(n, dtype=float), "y": 0.0,
                         "z": 0.0, "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0})


@pytest.mark.parametrize("mutate, message", [
    (lambda df: df.__setitem__("y", [0.0, np.nan, 0.0, 0.0]), r"row 1 \(frame 'f1'\): y is not finite"),
    (lambda df: df.__setitem__("qw", [1.0, 1.0, 0.9, 1.0]), r"row 2 .*quaternion norm 0.9"),
    (lambda df: df.__setitem__("frame_id", ["f0", "../etc", "f2", "f3"]), "not safe as a file name"),
    (lambda df: df.__setitem__("frame_id", ["f0", "a/b", "f2", "f3"]), "not safe as a file name"),
    (lambda df: df.__setitem__("frame_id", ["f0", "f0", "f2", "f3"]), "occurs more than once"),
    (lambda df: df.pop("qz"), "missing pose column"),
])
def test_bad_pose_rows_are_rejected_naming_file_and_row(tmp_path, mutate, message):
    df = _table()
    mutate(df)
    path = tmp_path / "poses.csv"
    df.to_csv(path, index=False)
    with pytest.raises(InputError, match=message) as info:
        load_poses(path)
    assert str(path) in str(info.value)


def test_parquet_and_csv_poses_load_the_same(tmp_path):
    df = _table()
    df.to_csv(tmp_path / "p.csv", index=False)
    df.to_parquet(tmp_path / "p.parquet")
    a, b = load_poses(tmp_path / "p.csv"), load_poses(tmp_path / "p.parquet")
    assert a.frame_ids == b.frame_ids
    np.testing.assert_array_equal(a.translation, b.translation)


def test_sampled_poses_follow_the_lane_and_its_slope():
    s = np.arange(0, 300.0, 1.0)
    line = np.stack([s, 0.5 * s, 0.05 * s], axis=1)  # heading atan(0.5), climbing
    poses = sample_poses_along([line], ["lane"], 20, 10.0, np.random.default_rng(0), lateral_jitter_m=0.0,
                               yaw_jitter_deg=0.0, pitch_jitter_deg=0.0, roll_jitter_deg=0.0)
    assert len(poses) == 20
    forward = quat_to_matrix(poses.quaternion)[:, :, 0]
    expected = line[1] - line[0]
    np.testing.assert_allclose(forward, np.tile(expected / np.linalg.norm(expected), (20, 1)), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(poses.quaternion, axis=1), 1.0)
