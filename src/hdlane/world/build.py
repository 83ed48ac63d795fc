"""The world stage: one domain's HD-map tiles, vehicle poses and camera calibration.

Each input is either made here (``synthetic``) or read from the user's files:

* map:    ``synthetic`` (seeded procedural roads), ``lanelet2`` (an OSM file), ``opendrive`` (an
          .xodr file) or ``tiles`` (a tile folder in the canonical format, re-validated and re-tiled);
* poses:  ``synthetic`` (sampled along the map's drivable lane centre lines) or ``table``
          (Parquet/CSV, see :mod:`hdlane.world.poses`);
* camera: ``synthetic`` (from the domain's camera convention) or ``file`` (YAML/JSON calibration).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import InputError
from ..maps.lanelet2 import drivable_centerlines, read_lanelet2
from ..maps.opendrive import read_opendrive
from ..maps.synthetic import RoadConvention, build_synthetic_map
from ..maps.tiles import MapFeatures, read_tiles, write_tiles
from .camera import Camera
from .poses import load_poses, sample_poses_along


def load_map(map_cfg: dict[str, Any], road: dict[str, Any], seed: int) -> MapFeatures:
    kind = map_cfg["kind"]
    if kind == "synthetic":
        return build_synthetic_map(RoadConvention.from_dict(road), seed)
    path = map_cfg.get("path")
    if not path:
        raise InputError("map.path", f"is required when map.kind is '{kind}'")
    if kind == "lanelet2":
        return read_lanelet2(path, map_cfg.get("origin"))
    if kind == "opendrive":
        return read_opendrive(path)
    if kind == "tiles":
        return read_tiles(path)
    raise InputError("map.kind", f"unknown map kind '{kind}'")


def make_poses(poses_cfg: dict[str, Any], features: MapFeatures, seed: int, frame_prefix: str):
    if poses_cfg["kind"] == "table":
        if not poses_cfg.get("path"):
            raise InputError("poses.path", "is required when poses.kind is 'table'")
        return load_poses(poses_cfg["path"])
    lines, ids = drivable_centerlines(features)
    rng = np.random.default_rng([seed, 1])
    return sample_poses_along(lines, ids, poses_cfg["n_frames"], poses_cfg["spacing_m"], rng,
                              lateral_jitter_m=poses_cfg["lateral_jitter_m"],
                              yaw_jitter_deg=poses_cfg["yaw_jitter_deg"],
                              pitch_jitter_deg=poses_cfg["pitch_jitter_deg"],
                              roll_jitter_deg=poses_cfg["roll_jitter_deg"],
                              min_length_m=poses_cfg["min_lane_length_m"], frame_prefix=frame_prefix)


def make_camera(camera_cfg: dict[str, Any]) -> Camera:
    if camera_cfg["kind"] == "file":
        if not camera_cfg.get("path"):
            raise InputError("camera.path", "is required when camera.kind is 'file'")
        return Camera.load(camera_cfg["path"])
    c = camera_cfg["synthetic"]
    return Camera.from_convention(c["width"], c["height"], c["hfov_deg"], c["height_m"], c["pitch_deg"],
                                  forward_m=c["forward_m"], k1=c["k1"], principal_row=c["principal_row"])


def build_world(domain: dict[str, Any], tile_size_m: float, tiles_out: str | Path, poses_out: str | Path,
                camera_out: str | Path, frame_prefix: str = "f") -> dict[str, int]:
    """Write a domain's tiles, poses and calibration; returns a few counts for the log."""
    seed = int(domain["seed"])
    features = load_map(domain["map"], domain.get("road", {}), seed)
    poses = make_poses(domain["poses"], features, seed, frame_prefix)
    camera = make_camera(domain["camera"])
    manifest = write_tiles(tiles_out, features, tile_size_m)
    poses.save(poses_out, {"hdlane:frame": features.frame, "hdlane:seed": seed})
    camera.save(camera_out)
    return {"features": len(features), "tiles": len(manifest["tiles"]), "poses": len(poses)}
