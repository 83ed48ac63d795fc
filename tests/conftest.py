from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
# The real example maps travel with the project (data/maps/, licences beside them).
LANELET2_MAP = ROOT / "data" / "maps" / "lanelet2" / "mapping_example.osm"


@pytest.fixture(scope="session")
def lanelet2_map() -> Path:
    assert LANELET2_MAP.is_file(), f"the example map is part of the repository: {LANELET2_MAP}"
    return LANELET2_MAP


def straight_road_features(offsets=(5.4, 1.8, -1.8, -5.4, -9.0), length=200.0, kinds=None):
    """A flat straight road along +x with lane-line markings at the given lateral offsets."""
    from hdlane.tiles import MapFeatures

    features = MapFeatures(frame={"type": "enu", "origin_lat": None, "origin_lon": None, "origin_h": None,
                                  "h_datum": "local"}, source={"format": "test"})
    x = np.arange(-50.0, length + 1e-9, 2.0)
    for i, y in enumerate(offsets):
        kind = kinds[i] if kinds else "lane_line"
        features.add(np.stack([x, np.full_like(x, y), np.zeros_like(x)], axis=1), feature_id=f"t:{i}",
                     layer="marking", kind=kind, pattern="dashed", color="white")
    features.add(np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1), feature_id="t:centre",
                 layer="lane_centerline", kind="lane", pattern="none", lane_id="t:lane")
    return features


def run_snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "--directory", str(workdir), *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=workdir)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "config").mkdir()
    shutil.copy(ROOT / "config" / "config.yaml", tmp_path / "config" / "config.yaml")
    return tmp_path


@pytest.fixture(scope="session")
def synthetic_world():
    """A small seeded synthetic world: (features, 40 poses, camera)."""
    from hdlane.camera import Camera
    from hdlane.lanelet2 import drivable_centerlines
    from hdlane.poses import sample_poses_along
    from hdlane.synthetic import RoadConvention, build_synthetic_map

    features = build_synthetic_map(RoadConvention(n_roads=2, road_length_m=600.0), seed=3)
    lines, ids = drivable_centerlines(features)
    poses = sample_poses_along(lines, ids, 40, 10.0, np.random.default_rng(0))
    camera = Camera.from_convention(1920, 640, 80.0, 1.6, 3.0)
    return features, poses, camera
