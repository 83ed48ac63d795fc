"""Photo rendering throughput (one process, one core).

    python benchmarks/render_throughput.py [--frames 40]

Renders frames of a seeded synthetic world with styles drawn from a wide distribution (all
lightings, vehicles, shadows, glare, arrows) at the CULane size, the TuSimple size and two
training resolutions, and prints frames/s.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hdlane.world.camera import Camera
from hdlane.maps.lanelet2 import drivable_centerlines
from hdlane.world.poses import sample_poses_along
from hdlane.photos.render import SceneRenderer
from hdlane.photos.style import StyleSpace, sample_style
from hdlane.maps.synthetic import RoadConvention, build_synthetic_map


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=40)
    args = parser.parse_args()
    features = build_synthetic_map(RoadConvention(n_roads=4, road_length_m=1000.0), seed=0)
    lines, ids = drivable_centerlines(features)
    poses = sample_poses_along(lines, ids, args.frames, 10.0, np.random.default_rng(0))
    rotations = poses.rotation
    space = StyleSpace.from_dict({"lighting": {"day": 1, "overcast": 1, "dusk": 1, "night": 1}, "vehicles": [0, 6],
                                  "shadow_probability": 0.5, "glare_probability": 0.2, "arrow_probability": 0.3})
    camera = Camera.from_convention(1640, 590, 70.0, 1.5, 2.0)
    cases = [("1640x590 (CULane)", 1640, 590, 1), ("1280x720 (TuSimple)", 1280, 720, 1),
             ("768x256 (paper training)", 768, 256, 2), ("384x128 (CPU training default)", 384, 128, 2)]
    print(f"{args.frames} frames per resolution, 1 core\n")
    print("| output | supersample | frames/s |")
    print("|---|---|---|")
    for name, w, h, ss in cases:
        renderer = SceneRenderer(features, camera, w, h, supersample=ss, seed=0)
        rng = np.random.default_rng(1)
        styles = [sample_style(space, rng) for _ in range(len(poses))]
        start = time.perf_counter()
        for i in range(len(poses)):
            renderer.render(rotations[i], poses.translation[i], styles[i])
        print(f"| {name} | {ss} | {len(poses) / (time.perf_counter() - start):.1f} |")


if __name__ == "__main__":
    main()
