"""hdlane's Lanelet2 reader against the field's own library (the `lanelet2` wheel) on the example map."""

import json

import numpy as np
import pytest

from hdlane.maps.lanelet2 import read_lanelet2

lanelet2 = pytest.importorskip("lanelet2", reason="the official lanelet2 package has no wheel for this platform")


@pytest.fixture(scope="module")
def both(lanelet2_map):
    from lanelet2.io import Origin
    from lanelet2.projection import LocalCartesianProjector

    features = read_lanelet2(lanelet2_map)
    frame = features.frame
    # The same origin: LocalCartesian (GeographicLib) is exact ENU, like hdlane's pyproj pipeline.
    projector = LocalCartesianProjector(Origin(frame["origin_lat"], frame["origin_lon"], frame["origin_h"]))
    return features, lanelet2.io.load(str(lanelet2_map), projector)


def test_same_lanelets_line_string_types_and_points_within_1_cm(both):
    features, official = both
    ours = {r["lane_id"] for r in features.records if r["layer"] == "lane_centerline"}
    assert ours == {f"ll2:lanelet/{ll.id}" for ll in official.laneletLayer}
    assert len(ours) == 371
    strings = {ls.id: ls for ls in official.lineStringLayer}
    assert 44218 not in strings  # the way JOSM marked action='delete': skipped by both
    compared = 0
    for record, coords in zip(features.records, features.coords):
        if not record["feature_id"].startswith("ll2:way/"):
            continue
        ls = strings[int(record["feature_id"].split("/")[1])]
        tags = json.loads(record["source_tags"])
        assert ls.attributes["type"] == tags["type"]
        assert (ls.attributes["subtype"] if "subtype" in ls.attributes else None) == tags.get("subtype")
        points = np.array([[p.x, p.y, p.z] for p in ls])
        assert points.shape == coords.shape
        assert np.abs(points - coords).max() <= 0.01
        compared += 1
    assert compared > 700  # every marking, curb and border way hdlane keeps


def test_centre_lines_differ_only_where_the_construction_does(both):
    """hdlane's arc-length midline vs the official proximity pairing (lanelet2.py docstring)."""
    from shapely.geometry import LineString

    features, official = both
    ours = {r["lane_id"]: c for r, c in zip(features.records, features.coords) if r["layer"] == "lane_centerline"}
    gaps = []
    for ll in official.laneletLayer:
        theirs = LineString([(p.x, p.y) for p in ll.centerline])
        gaps.append(theirs.hausdorff_distance(LineString(ours[f"ll2:lanelet/{ll.id}"][:, :2])))
        # Same ends: both start and end at the midpoints of the lanelet's end segments.
        mid_start = (np.array([ll.leftBound[0].x, ll.leftBound[0].y]) + [ll.rightBound[0].x, ll.rightBound[0].y]) / 2
        assert np.linalg.norm(ours[f"ll2:lanelet/{ll.id}"][0, :2] - mid_start) < 0.01
    assert np.median(gaps) < 0.15 and max(gaps) < 2.0
