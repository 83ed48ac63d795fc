"""Projection + rasterization throughput of the masks stage.

    python benchmarks/masks_throughput.py [--poses 10000]

Builds a seeded synthetic world, samples poses along its lanes, and times MaskProjector.frame
(lane selection, clipping, projection with distortion, rasterization, row sampling, .lines.txt
points) per frame at two mask resolutions; PNG encoding is timed separately. One process, one core.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from hdlane.world.camera import Camera
from hdlane.maps.lanelet2 import drivable_centerlines
from hdlane.masks.from_map import MaskProjector, MaskSpec
from hdlane.world.poses import sample_poses_along
from hdlane.maps.synthetic import RoadConvention, build_synthetic_map


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--poses", type=int, default=10000)
    args = parser.parse_args()
    features = build_synthetic_map(RoadConvention(n_roads=12, road_length_m=2000.0), seed=0)
    lines, ids = drivable_centerlines(features)
    poses = sample_poses_along(lines, ids, args.poses, 2.0, np.random.default_rng(0))
    rotations = poses.rotation
    cases = [
        ("768x256 (camera 1920x640)", Camera.from_convention(1920, 640, 80.0, 1.6, 3.0, k1=-0.05), MaskSpec(width=768, height=256, line_width_px=5, attributes=False)),
        ("1640x590 (camera 1640x590)", Camera.from_convention(1640, 590, 80.0, 1.6, 3.0, k1=-0.05), MaskSpec(width=1640, height=590, line_width_px=10, attributes=False)),
    ]
    print(f"{len(poses)} poses, {len(features)} map features, 1 core\n")
    print("| mask resolution | frames/s (project + rasterize) | frames/s (+ PNG encode) | lanes/frame |")
    print("|---|---|---|---|")
    for name, camera, spec in cases:
        projector = MaskProjector(features, camera, spec)
        project_s = encode_s = 0.0
        n_lanes = 0
        for i, fid in enumerate(poses.frame_ids):
            t0 = time.perf_counter()
            result = projector.frame(fid, rotations[i], poses.translation[i])
            t1 = time.perf_counter()
            cv2.imencode(".png", result.mask)
            encode_s += time.perf_counter() - t1
            project_s += t1 - t0
            n_lanes += len(result.slots)
        lanes = n_lanes / len(poses)
        print(f"| {name} | {len(poses) / project_s:,.0f} | {len(poses) / (project_s + encode_s):,.0f} | {lanes:.2f} |")


if __name__ == "__main__":
    main()
