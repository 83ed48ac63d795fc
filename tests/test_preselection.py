"""Source pre-selection: the least similar frames of a large pose set, before rendering."""

import numpy as np
import pytest

from hdlane.config import validate_config
from hdlane.core.errors import InputError
from hdlane.world.poses import load_poses
from hdlane.world.preselection import farthest_first, frame_lane_vectors, preselect_poses, scene_lanes_of
from hdlane.structure.distance import SceneDistance, auto_kappa
from hdlane.world.build import build_world


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("preselect")
    config = validate_config({"domains": {"source": {"poses": {"n_frames": 160}}}})
    build_world(config["domains"]["source"], 200.0, root / "tiles", root / "poses.parquet", root / "camera.yaml")
    spec = {k: v for k, v in config["masks"].items() if k != "n_chunks"}
    return root, spec, config["structure"]


def _run(world, n, **kw):
    root, spec, s = world
    args = dict(method="kcenter", duplicate_distance=0.05, rank=s["rank"], center=s["center"],
                min_visible_fraction=s["min_visible_fraction"], kappa="auto", seed=0, workers=2)
    args.update(kw)
    out = root / f"pre_{n}_{args['method']}_{args['duplicate_distance']}.parquet"
    summary = preselect_poses(root / "tiles", root / "poses.parquet", root / "camera.yaml", spec, n, args["method"],
                              args["duplicate_distance"], args["rank"], args["center"], args["min_visible_fraction"],
                              args["kappa"], args["seed"], args["workers"], out, out.with_suffix(".json"))
    return load_poses(out), summary


def test_preselection_keeps_a_subset_in_order_without_duplicates(world):
    root, spec, s = world
    full = load_poses(root / "poses.parquet")
    picked, summary = _run(world, 40)
    assert len(picked) == summary["selected"] <= 40
    position = {f: i for i, f in enumerate(full.frame_ids)}
    index = [position[f] for f in picked.frame_ids]
    assert index == sorted(index) and len(set(index)) == len(index)  # a subset, original order kept
    np.testing.assert_array_equal(picked.translation, full.translation[index])
    # No two kept frames are duplicates by the scene distance the selection used.
    frames, poses, mspec = frame_lane_vectors(root / "tiles", root / "poses.parquet", root / "camera.yaml", spec)
    scenes, keep = scene_lanes_of(frames, poses.frame_ids, mspec.sample_rows(), mspec.width, s["rank"], s["center"],
                                  s["min_visible_fraction"])
    source = SceneDistance(scenes, auto_kappa(scenes, 0))
    rows = [scenes.frame_ids.index(f) for f in picked.frame_ids]
    d = np.stack([source.row(r)[rows] for r in rows]) + np.eye(len(rows)) * 1e9
    assert d.min() > 0.05


def test_farthest_first_covers_better_than_consecutive_frames(world):
    """The point of the stage: kept frames are spread over the lane structures, where taking
    every k-th frame of the drive keeps neighbours that look alike."""
    root, spec, s = world
    frames, poses, mspec = frame_lane_vectors(root / "tiles", root / "poses.parquet", root / "camera.yaml", spec)
    scenes, _ = scene_lanes_of(frames, poses.frame_ids, mspec.sample_rows(), mspec.width, s["rank"], s["center"],
                               s["min_visible_fraction"])
    source = SceneDistance(scenes, auto_kappa(scenes, 0))
    picked, last = farthest_first(source, 20, 0.0)
    strided = list(range(0, source.n, source.n // 20))[:20]

    def coverage(chosen):  # the largest distance from any frame to its nearest kept frame
        return max(min(source.row(c)[i] for c in chosen) for i in range(source.n))

    assert coverage(picked) < coverage(strided)
    # Farthest-first: each pick was the worst-covered frame, so coverage ends below the last pick distance.
    assert coverage(picked) <= last + 1e-6 <= source.row(picked[0])[picked[1]] + 1e-6


def test_large_duplicate_distance_stops_early_and_says_so(world):
    picked, summary = _run(world, 100, duplicate_distance=1e6)
    assert len(picked) <= 2 and summary["stopped_at_duplicates"]
    with pytest.raises(InputError, match="n_frames"):
        _run(world, 0)
