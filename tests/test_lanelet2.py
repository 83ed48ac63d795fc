import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pyproj import Transformer

from hdlane.core.errors import InputError
from hdlane.maps.lanelet2 import drivable_centerlines, read_lanelet2


@pytest.fixture(scope="module")
def example(lanelet2_map):
    return read_lanelet2(lanelet2_map)


def _tags(element):
    return {t.get("k"): t.get("v") for t in element.findall("tag")}


def test_marking_ways_and_lanelets_are_all_converted(example, lanelet2_map):
    root = ET.parse(lanelet2_map).getroot()
    lines = [w for w in root.findall("way") if _tags(w).get("type") in ("line_thin", "line_thick")]
    lanelets = [r for r in root.findall("relation") if _tags(r).get("type") == "lanelet"]
    kinds = example.column("kind")
    assert kinds.count("lane_line") == len(lines)
    assert example.column("layer").count("lane_centerline") == len(lanelets) == 371
    assert kinds.count("stop_line") == sum(_tags(w).get("type") == "stop_line" for w in root.findall("way"))
    dashed = sum(_tags(w).get("subtype") == "dashed" for w in lines)
    patterns = [r["pattern"] for r in example.records if r["kind"] == "lane_line"]
    assert patterns.count("dashed") == dashed
    assert set(example.column("color")) <= {"white", "other"}  # the map has no colour tags


def test_coordinates_are_exact_enu_about_an_origin_inside_the_map(example, lanelet2_map):
    frame = example.frame
    root = ET.parse(lanelet2_map).getroot()
    lats = [float(n.get("lat")) for n in root.findall("node")]
    lons = [float(n.get("lon")) for n in root.findall("node")]
    assert min(lats) < frame["origin_lat"] < max(lats) and min(lons) < frame["origin_lon"] < max(lons)
    # Independent check: geodetic -> ECEF -> rotate into ENU by hand.
    way = next(w for w in root.findall("way") if w.get("id") == example.records[
        example.column("feature_id").index(next(f for f in example.column("feature_id") if f.startswith("ll2:way/")))
    ]["feature_id"].split("/")[1])
    node = next(n for n in root.findall("node") if n.get("id") == way.find("nd").get("ref"))
    to_ecef = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    p = np.array(to_ecef.transform(float(node.get("lon")), float(node.get("lat")), 0.0))
    o = np.array(to_ecef.transform(frame["origin_lon"], frame["origin_lat"], 0.0))
    la, lo = np.radians(frame["origin_lat"]), np.radians(frame["origin_lon"])
    enu_rot = np.array([[-np.sin(lo), np.cos(lo), 0],
                        [-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)],
                        [np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)]])
    expected = enu_rot @ (p - o)
    fid = f"ll2:way/{way.get('id')}"
    got = example.coords[example.column("feature_id").index(fid)][0]
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_lanelet_centerlines_run_between_their_bounds_with_topology(example):
    lines, ids = drivable_centerlines(example)
    assert 300 <= len(lines) <= 371  # bicycle lanes, crosswalks, rails and walkways are left out
    records = [r for r in example.records if r["layer"] == "lane_centerline"]
    with_successor = sum(bool(r["successor_ids"]) for r in records)
    assert with_successor > 0.8 * len(records)
    # A marking that bounds a lanelet knows which side of it the lanelet is on.
    sided = [(r, c) for r, c in zip(example.records, example.coords)
             if r["kind"] == "lane_line" and (r["left_lane_id"] or r["right_lane_id"])]
    assert len(sided) > 0.6 * example.column("kind").count("lane_line")
    centre = {r["lane_id"]: c for r, c in zip(example.records, example.coords) if r["layer"] == "lane_centerline"}
    checked = 0
    for record, coords in sided:
        for key, sign in (("left_lane_id", 1), ("right_lane_id", -1)):
            if record[key]:
                mid = centre[record[key]][len(centre[record[key]]) // 2, :2]
                a, b = coords[:-1, :2], coords[1:, :2]
                t = np.clip(np.einsum("ij,ij->i", mid - a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0, 1)
                j = int(np.argmin(np.linalg.norm(a + t[:, None] * (b - a) - mid, axis=1)))
                d = b[j] - a[j]
                v = mid - a[j]
                assert sign * (d[0] * v[1] - d[1] * v[0]) > 0, (record["feature_id"], key)
                checked += 1
    assert checked > 150


def test_billion_laughs_is_rejected(tmp_path):
    """Refused for its DTD, before any entity is expanded (an expansion would not finish here: 10^9
    copies). How fast: benchmarks/lanelet2_reader.py (a timing assert fails on a busy machine)."""
    entities = "".join(f'<!ENTITY l{i} "{"&l%d;" % (i - 1) * 10 if i else "lol"}">' for i in range(10))
    path = tmp_path / "bomb.osm"
    path.write_text(f'<?xml version="1.0"?><!DOCTYPE osm [{entities}]><osm><node id="1" lat="&l9;" lon="0"/></osm>')
    with pytest.raises(InputError, match="declares a DTD; DTDs and entities are refused") as info:
        read_lanelet2(path)
    assert info.value.where == str(path)


def test_external_entity_is_rejected(tmp_path):
    path = tmp_path / "xxe.osm"
    path.write_text('<?xml version="1.0"?><!DOCTYPE osm [<!ENTITY x SYSTEM "file:///etc/passwd">]><osm>&x;</osm>')
    with pytest.raises(InputError, match="refused"):
        read_lanelet2(path)


@pytest.mark.parametrize("body, message", [
    ("<osm><node id='1' lat='49' lon='8'/><way id='2'><nd ref='1'/><nd ref='7'/></way></osm>", "references node 7"),
    ("<osm><node id='1' lat='north' lon='8'/></osm>", "numeric id, lat or lon"),
    ("<osm><node id='1' lat='49' lon='8'/>", "not well-formed"),
    ("<map/>", "expected <osm>"),
    ("<osm><node id='1' lat='49' lon='8'/><relation id='3'><tag k='type' v='lanelet'/></relation></osm>",
     "lanelet 3 lacks a left or right bound"),
])
def test_malformed_osm_gives_one_clear_error(tmp_path, body, message):
    path = tmp_path / "bad.osm"
    path.write_text(body)
    with pytest.raises(InputError, match=message) as info:
        read_lanelet2(path)
    assert str(path) in str(info.value)


def test_elements_josm_marks_deleted_are_skipped(tmp_path):
    """JOSM keeps deleted elements in the file with action='delete' until upload; a deleted way
    referencing a deleted node must neither become a feature nor fail the read."""
    nodes = "".join(f"<node id='{i}' lat='49.0' lon='{8.4 + i * 1e-4}'/>" for i in range(1, 4))
    path = tmp_path / "edited.osm"
    path.write_text("<osm>" + nodes + "<node id='9' action='delete' lat='49.1' lon='8.5'/>"
                    "<way id='20'><nd ref='1'/><nd ref='2'/><tag k='type' v='line_thin'/>"
                    "<tag k='subtype' v='solid'/></way>"
                    "<way id='21' action='delete'><nd ref='2'/><nd ref='9'/><tag k='type' v='line_thin'/></way>"
                    "<way id='22' action='modify'><nd ref='2'/><nd ref='3'/><tag k='type' v='curbstone'/></way>"
                    "</osm>")
    features = read_lanelet2(path)
    assert sorted(r["feature_id"] for r in features.records) == ["ll2:way/20", "ll2:way/22"]
