"""hdlane's OpenDRIVE reader against pyxodr, the peer on the package index, on the shipped roads.

    pip install pyxodr   # not a dependency of hdlane; this script only runs where it is installed
    python benchmarks/opendrive_peer.py [--resolution 0.5] [--repeat 3]

For every lane of every lane section, pyxodr's ``boundary_line`` (the lane's outer border, sampled
every ``--resolution`` m, its documented use) is compared with hdlane's outer border of the same lane
(``hdlane.maps.opendrive.lane_borders``): the distance from each pyxodr point to hdlane's polyline.
Times are the best of ``--repeat`` full reads: pyxodr ``RoadNetwork(...).get_roads()`` plus every
lane's boundary line; hdlane ``read_opendrive`` (which also builds road marks, surfaces, centre lines
and links). pyxodr reads no road marks, so only geometry is compared.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import shapely

from hdlane.maps.opendrive import lane_borders, read_opendrive, read_roads

MAPS = Path(__file__).resolve().parents[1] / "data" / "maps" / "opendrive"


def _pyxodr_borders(path: Path, resolution: float) -> dict[tuple[str, int, int], np.ndarray]:
    from pyxodr.road_objects.network import RoadNetwork

    out = {}
    for road in RoadNetwork(str(path), resolution=resolution).get_roads():
        for k, section in enumerate(road.lane_sections):
            for lane in section.lanes:
                out[(str(road.id), k, int(lane.id))] = np.asarray(lane.boundary_line)
    return out


def _best_time(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=float, default=0.5)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print("| file | lanes compared | pyxodr points | median distance (mm) | max distance (mm) | "
          "pyxodr read (s) | hdlane read (s) |")
    print("|---|---|---|---|---|---|---|")
    for path in sorted(MAPS.glob("*.xodr")):
        peer = _pyxodr_borders(path, args.resolution)
        ours = {(road_id, k, lane_id): line for road_id, road in read_roads(path).items()
                for k in range(len(road.sections)) for lane_id, line in lane_borders(road, k).items() if lane_id}
        distances = []
        for key, points in peer.items():
            if key not in ours or len(points) == 0:
                continue
            line = shapely.LineString(ours[key][:, :2])
            distances.append(shapely.distance(shapely.points(points[:, :2]), line))
        d = np.concatenate(distances) * 1000
        t_peer = _best_time(lambda: _pyxodr_borders(path, args.resolution), args.repeat)
        t_ours = _best_time(lambda: read_opendrive(path), args.repeat)
        print(f"| {path.name} | {len(distances)} | {len(d)} | {np.median(d):.2f} | {d.max():.2f} | "
              f"{t_peer:.3f} | {t_ours:.3f} |")


if __name__ == "__main__":
    main()
