"""OpenDRIVE reader: analytic geometry (arc, spiral, polynomials, widths, elevation, roll), the
shipped esmini roads (continuity, road-mark types, colours and dash patterns), lane directions and
links, bad files."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.special import fresnel

from hdlane.core.errors import InputError
from hdlane.maps.opendrive import DEFAULT_DASH_M, read_opendrive, read_roads
from hdlane.world.build import build_world

MAPS = Path(__file__).resolve().parents[1] / "data" / "maps" / "opendrive"
CM = 0.01


def _lane(lane_id: int, width: str = 'a="3.5" b="0" c="0" d="0"', mark: str = "broken", kind: str = "driving",
          extra: str = "") -> str:
    width_el = f'<width sOffset="0" {width}/>' if lane_id else ""
    mark_el = f'<roadMark sOffset="0" type="{mark}" color="standard" width="0.15"/>' if mark else ""
    return f'<lane id="{lane_id}" type="{kind}">{extra}{width_el}{mark_el}</lane>'


def _road(geometry: str, road_id: str = "1", length: float = 100.0, left: str = "", right: str | None = None,
          profile: str = "", lanes_extra: str = "", link: str = "", rule: str = "") -> str:
    right = _lane(-1) if right is None else right
    return (f'<road id="{road_id}" length="{length}" junction="-1" {rule}>{link}<planView>{geometry}</planView>{profile}'
            f'<lanes>{lanes_extra}<laneSection s="0"><left>{left}</left><center>{_lane(0, mark="solid")}</center>'
            f'<right>{right}</right></laneSection></lanes></road>')


def _write(tmp_path: Path, *roads: str, name: str = "road.xodr", extra: str = "") -> Path:
    path = tmp_path / name
    path.write_text('<?xml version="1.0"?><OpenDRIVE><header revMajor="1" revMinor="6"/>'
                    + "".join(roads) + extra + "</OpenDRIVE>")
    return path


def _by_id(features, suffix: str):
    hits = [(r, c) for r, c in zip(features.records, features.coords) if r["feature_id"].endswith(suffix)]
    assert len(hits) == 1, [r["feature_id"] for r in features.records]
    return hits[0]


def _distance_to(points: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """Distance from each point to a densely sampled curve (nearest sample; the curve is dense)."""
    d = np.linalg.norm(points[:, None, :2] - curve[None, :, :2], axis=2)
    return d.min(axis=1)


def test_arc_of_known_radius_and_its_lane_borders(tmp_path):
    radius, length, width = 50.0, 120.0, 3.5
    geometry = f'<geometry s="0" x="10" y="-5" hdg="0.3" length="{length}"><arc curvature="{1 / radius}"/></geometry>'
    features = read_opendrive(_write(tmp_path, _road(geometry, length=length)))
    centre_xy = np.array([10 - radius * np.sin(0.3), -5 + radius * np.cos(0.3)])  # the arc turns left
    _, reference = _by_id(features, "lane/0/mark/0")
    _, outer = _by_id(features, "lane/-1/mark/0")  # the right lane's outer border, outside the left turn
    assert np.abs(np.linalg.norm(reference[:, :2] - centre_xy, axis=1) - radius).max() < CM
    assert np.abs(np.linalg.norm(outer[:, :2] - centre_xy, axis=1) - (radius + width)).max() < CM
    arc_length = np.linalg.norm(np.diff(reference[:, :2], axis=0), axis=1).sum()
    assert arc_length == pytest.approx(length, abs=0.02)  # chords of 0.5 m steps on R = 50 m


def test_spiral_whose_curvature_is_linear_in_s_matches_the_fresnel_integrals(tmp_path):
    length, k_end = 80.0, 0.04
    geometry = f'<geometry s="0" x="0" y="0" hdg="0" length="{length}"><spiral curvStart="0" curvEnd="{k_end}"/></geometry>'
    roads = read_roads(_write(tmp_path, _road(geometry, length=length)))
    s = np.linspace(0, length, 161)
    x, y, z, hdg = roads["1"].reference(s)
    rate = k_end / length  # curvature = rate * s: x = √(π/rate) C(s √(rate/π)), y = √(π/rate) S(...)
    big_s, big_c = fresnel(s * np.sqrt(rate / np.pi))
    assert np.abs(x - np.sqrt(np.pi / rate) * big_c).max() < 1e-3
    assert np.abs(y - np.sqrt(np.pi / rate) * big_s).max() < 1e-3
    assert np.abs(hdg - 0.5 * rate * s ** 2).max() < 1e-9
    # A spiral starting with curvature: the same curve from s = 20 on, placed where it was.
    s0 = 20.0
    x0, y0, _, h0 = roads["1"].reference(np.array([s0]))
    tail = (f'<geometry s="0" x="{float(x0[0])!r}" y="{float(y0[0])!r}" hdg="{float(h0[0])!r}" length="{length - s0}">'
            f'<spiral curvStart="{rate * s0!r}" curvEnd="{k_end}"/></geometry>')
    tail_roads = read_roads(_write(tmp_path, _road(tail, length=length - s0), name="tail.xodr"))
    xt, yt, _, _ = tail_roads["1"].reference(s[s >= s0] - s0)
    assert np.abs(xt - x[s >= s0]).max() < 1e-3 and np.abs(yt - y[s >= s0]).max() < 1e-3


def test_lane_width_polynomial_and_lane_offset_on_a_straight_road(tmp_path):
    a, b, c, d = 3.0, 0.01, 2e-4, -1e-6
    right = _lane(-1, width=f'a="{a}" b="{b}" c="{c}" d="{d}"') + _lane(-2, width='a="2.5" b="0" c="0" d="0"')
    geometry = '<geometry s="0" x="0" y="0" hdg="0" length="100"><line/></geometry>'
    offset = '<laneOffset s="0" a="0.5" b="0" c="0" d="0"/>'
    features = read_opendrive(_write(tmp_path, _road(geometry, right=right, lanes_extra=offset)))
    _, border1 = _by_id(features, "lane/-1/mark/0")
    _, border2 = _by_id(features, "lane/-2/mark/0")
    s = border1[:, 0]
    w = a + b * s + c * s ** 2 + d * s ** 3
    assert np.abs(border1[:, 1] - (0.5 - w)).max() < 1e-9
    assert np.abs(border2[:, 1] - (0.5 - w - 2.5)).max() < 1e-9
    _, centre = _by_id(features, "lane/-1")
    assert np.abs(centre[:, 1] - (0.5 - w / 2)).max() < CM
    assert np.all(np.diff(centre[:, 0]) > 0)  # a right lane drives along s


def test_polynomial_geometries_are_placed_by_arc_length(tmp_path):
    # paramPoly3 along a straight line with a non-uniform parameter: u = 10 p + 5 p², p in [0, 1].
    line = ('<geometry s="0" x="0" y="0" hdg="0" length="15"><paramPoly3 pRange="normalized" aU="0" bU="10" cU="5" '
            'dU="0" aV="0" bV="0" cV="0" dV="0"/></geometry>')
    roads = read_roads(_write(tmp_path, _road(line, length=15.0)))
    s = np.linspace(0, 15, 31)
    x, y, _, _ = roads["1"].reference(s)
    assert np.abs(x - s).max() < 1e-6 and np.abs(y).max() < 1e-9
    # poly3 v = 0.01 u²: points on the parabola, and s is the parabola's own arc length.
    length = 40.0
    parabola = f'<geometry s="0" x="0" y="0" hdg="0" length="{length}"><poly3 a="0" b="0" c="0.01" d="0"/></geometry>'
    roads = read_roads(_write(tmp_path, _road(parabola, length=length), name="p.xodr"))
    s = np.linspace(0, length, 2001)
    x, y, _, hdg = roads["1"].reference(s)
    assert np.abs(y - 0.01 * x ** 2).max() < 1e-6
    chords = np.concatenate([[0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    assert np.abs(chords - s).max() < 1e-3
    assert np.abs(hdg - np.arctan(0.02 * x)).max() < 1e-6
    # A paramPoly3 quarter circle (cubic approximation) with pRange arcLength ends at the declared length.
    quarter = ('<geometry s="0" x="0" y="0" hdg="0" length="15.7"><paramPoly3 pRange="arcLength" aU="0" bU="1" '
               'cU="0" dU="-0.0021" aV="0" bV="0" cV="0.0318" dV="-0.00067"/></geometry>')
    roads = read_roads(_write(tmp_path, _road(quarter, length=15.7), name="q.xodr"))
    s = np.linspace(0, 10, 1001)
    x, y, _, _ = roads["1"].reference(s)
    chords = np.concatenate([[0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    assert np.abs(chords - s).max() < 1e-3


def test_elevation_and_superelevation_lift_the_borders(tmp_path):
    geometry = '<geometry s="0" x="0" y="0" hdg="0" length="100"><line/></geometry>'
    roll = 0.05
    profile = ('<elevationProfile><elevation s="0" a="2" b="0.03" c="0" d="0"/></elevationProfile>'
               f'<lateralProfile><superelevation s="0" a="{roll}" b="0" c="0" d="0"/></lateralProfile>')
    features = read_opendrive(_write(tmp_path, _road(geometry, left=_lane(1), profile=profile)))
    _, reference = _by_id(features, "lane/0/mark/0")
    _, left = _by_id(features, "lane/1/mark/0")
    assert np.abs(reference[:, 2] - (2 + 0.03 * reference[:, 0])).max() < 1e-9
    assert np.abs(left[:, 1] - 3.5 * np.cos(roll)).max() < 1e-9
    assert np.abs(left[:, 2] - (2 + 0.03 * left[:, 0] + 3.5 * np.sin(roll))).max() < 1e-9


def test_the_shipped_esmini_roads_are_continuous(tmp_path):
    for name in ("e6mini.xodr", "straight_500m_roadmarks.xodr"):
        for road in read_roads(MAPS / name).values():
            for a, b in zip(road.geometries, road.geometries[1:]):
                x, y, h = a.evaluate(np.array([a.length]))
                assert np.hypot(x[0] - b.x, y[0] - b.y) < CM, (name, a.s)
                assert abs(np.angle(np.exp(1j * (h[0] - b.hdg)))) < 1e-3
        features = read_opendrive(MAPS / name)
        for record, coords in zip(features.records, features.coords):
            if record["layer"] in ("marking", "lane_centerline"):
                steps = np.linalg.norm(np.diff(coords, axis=0), axis=1)
                assert steps.max() < 0.6, record["feature_id"]  # no jump between geometries
    e6 = read_opendrive(MAPS / "e6mini.xodr")
    centres = [c for r, c in zip(e6.records, e6.coords) if r["layer"] == "lane_centerline"]
    assert len(centres) == 6  # 3 + 3 driving lanes
    length = np.linalg.norm(np.diff(centres[0][:, :2], axis=0), axis=1).sum()
    assert length == pytest.approx(1464.4, abs=5.0)


def test_road_mark_types_colours_and_dashes_are_those_of_the_file():
    path = MAPS / "straight_500m_roadmarks.xodr"
    expected = {}
    for lane in ET.parse(path).getroot().iter("lane"):
        expected[int(lane.get("id"))] = [(float(m.get("sOffset")), m.get("type"), m.get("color"), m.find("type"))
                                         for m in lane.findall("roadMark")]
    features = read_opendrive(path)
    double = {"solid solid": ("solid", "solid"), "solid broken": ("solid", "dashed"),
              "broken solid": ("dashed", "solid"), "broken broken": ("dashed", "dashed")}
    single = {"solid": "solid", "broken": "dashed"}
    checked = 0
    for lane_id, marks in expected.items():
        for j, (s_offset, kind, color, type_el) in enumerate(marks):
            record, coords = _by_id(features, f"lane/{lane_id}/mark/{j}")
            assert coords[0, 0] == pytest.approx(s_offset, abs=1e-6)  # the road runs along x from 0
            assert record["color"] == {"standard": "white"}.get(color, color)
            if kind in single:
                assert record["pattern"] == single[kind]
            else:  # named inside out; stored left to right along s; a left lane's outside is on the left
                inner, outer = double[kind]
                assert record["pattern"] == (f"{outer}_{inner}" if lane_id > 0 else f"{inner}_{outer}")
            if "dashed" in record["pattern"]:
                line = next(ln for ln in type_el.findall("line") if float(ln.get("space")) > 0)
                assert (record["dash_length_m"], record["gap_length_m"]) == (float(line.get("length")),
                                                                             float(line.get("space")))
            assert record["width_m"] == pytest.approx(0.12)
            checked += 1
    assert checked == sum(len(m) for m in expected.values()) >= 15
    tags = json.loads(_by_id(features, "lane/1/mark/0")[0]["source_tags"])
    assert tags["laneChange"] == "both"


def test_mark_kinds_neighbours_and_default_dashes(tmp_path):
    geometry = '<geometry s="0" x="0" y="0" hdg="0" length="100"><line/></geometry>'
    left = _lane(1) + _lane(2, mark="solid", kind="sidewalk", width='a="2" b="0" c="0" d="0"')
    right = _lane(-1) + _lane(-2, mark="curb", kind="shoulder")
    features = read_opendrive(_write(tmp_path, _road(geometry, left=left, right=right)))
    centre, _ = _by_id(features, "lane/0/mark/0")
    assert (centre["kind"], centre["left_lane_id"], centre["right_lane_id"]) == (
        "center_line", "xodr:road/1/section/0/lane/1", "xodr:road/1/section/0/lane/-1")
    assert _by_id(features, "lane/1/mark/0")[0]["kind"] == "edge_line"  # driving | sidewalk
    assert _by_id(features, "lane/-1/mark/0")[0]["kind"] == "edge_line"  # driving | shoulder
    assert _by_id(features, "lane/2/mark/0")[0]["kind"] == "other"  # outside the sidewalk
    curb, _ = _by_id(features, "lane/-2/mark/0")
    assert (curb["layer"], curb["kind"]) == ("road_edge", "curb")
    broken, _ = _by_id(features, "lane/-1/mark/0")
    assert (broken["dash_length_m"], broken["dash_phase_m"]) == (DEFAULT_DASH_M, 0.0)
    # Centre lines only for drivable lanes; the left lane runs against s.
    centres = {r["lane_id"]: c for r, c in zip(features.records, features.coords) if r["layer"] == "lane_centerline"}
    assert set(centres) == {"xodr:road/1/section/0/lane/1", "xodr:road/1/section/0/lane/-1"}
    assert np.all(np.diff(centres["xodr:road/1/section/0/lane/1"][:, 0]) < 0)
    lht = read_opendrive(_write(tmp_path, _road(geometry, left=_lane(1), rule='rule="LHT"'), name="lht.xodr"))
    lht_centres = {r["lane_id"]: c for r, c in zip(lht.records, lht.coords) if r["layer"] == "lane_centerline"}
    assert np.all(np.diff(lht_centres["xodr:road/1/section/0/lane/1"][:, 0]) > 0)


def test_lane_links_across_sections_roads_and_junctions(tmp_path):
    def road(road_id, x0, link):
        geometry = f'<geometry s="0" x="{x0}" y="0" hdg="0" length="50"><line/></geometry>'
        return _road(geometry, road_id=road_id, length=50.0, link=link,
                     right=_lane(-1, extra='<link><predecessor id="-1"/><successor id="-1"/></link>'))
    roads = [road("1", 0, '<link><successor elementType="road" elementId="2" contactPoint="start"/></link>'),
             road("2", 50, '<link><predecessor elementType="road" elementId="1" contactPoint="end"/>'
                           '<successor elementType="junction" elementId="9"/></link>'),
             road("3", 100, '<link><predecessor elementType="road" elementId="2" contactPoint="end"/></link>')]
    junction = ('<junction id="9"><connection incomingRoad="2" connectingRoad="3" contactPoint="start">'
                '<laneLink from="-1" to="-1"/></connection></junction>')
    features = read_opendrive(_write(tmp_path, *roads, extra=junction))
    lanes = {r["lane_id"]: r for r in features.records if r["layer"] == "lane_centerline"}
    assert lanes["xodr:road/1/section/0/lane/-1"]["successor_ids"] == ["xodr:road/2/section/0/lane/-1"]
    assert lanes["xodr:road/2/section/0/lane/-1"]["successor_ids"] == ["xodr:road/3/section/0/lane/-1"]
    assert lanes["xodr:road/2/section/0/lane/-1"]["predecessor_ids"] == ["xodr:road/1/section/0/lane/-1"]


def test_narrow_stretches_of_a_lane_get_no_centre_line(tmp_path):
    geometry = '<geometry s="0" x="0" y="0" hdg="0" length="100"><line/></geometry>'
    opening = _lane(-1, width='a="0" b="0.07" c="0" d="0"')  # 0 m at s = 0, 7 m at s = 100
    features = read_opendrive(_write(tmp_path, _road(geometry, right=opening)))
    _, centre = _by_id(features, "lane/-1")
    assert centre[0, 0] == pytest.approx(1.5 / 0.07, abs=SAMPLE)


SAMPLE = 0.5


def test_world_stage_reads_an_opendrive_map(tmp_path):
    domain = {"seed": 1, "map": {"kind": "opendrive", "path": str(MAPS / "e6mini.xodr")},
              "poses": {"kind": "synthetic", "n_frames": 20, "spacing_m": 5.0, "lateral_jitter_m": 0.0,
                        "yaw_jitter_deg": 0.0, "pitch_jitter_deg": 0.0, "roll_jitter_deg": 0.0,
                        "min_lane_length_m": 5.0},
              "camera": {"kind": "synthetic", "synthetic": {"width": 640, "height": 360, "hfov_deg": 80.0,
                                                            "height_m": 1.5, "pitch_deg": 3.0, "forward_m": 1.5,
                                                            "k1": 0.0, "principal_row": 0.5}}}
    counts = build_world(domain, 64.0, tmp_path / "tiles", tmp_path / "poses.parquet", tmp_path / "camera.yaml")
    assert counts["poses"] == 20 and counts["tiles"] > 10
    manifest = json.loads((tmp_path / "tiles" / "manifest.json").read_text())
    assert manifest["source"]["format"] == "opendrive" and "+proj=utm" in manifest["frame"]["geo_reference"]


@pytest.mark.parametrize("body, problem", [
    ('<road id="4" length="10"><planView><geometry s="0" x="0" y="0" length="10"><line/></geometry></planView>'
     '<lanes><laneSection s="0"/></lanes></road>', "road 4: <geometry> lacks the attribute 'hdg'"),
    ('<road id="5" length="20"><planView><geometry s="0" x="0" y="0" hdg="0" length="10"><line/></geometry>'
     '<geometry s="10" x="10.5" y="0" hdg="0" length="10"><line/></geometry></planView>'
     '<lanes><laneSection s="0"/></lanes></road>', "road 5: planView geometry at s=0 (line) ends 0.500 m"),
    ('<road id="6" length="10"><planView><geometry s="0" x="0" y="0" hdg="0" length="10"><line/></geometry>'
     '</planView><lanes><laneSection s="0"><right><lane id="-1" type="driving"><width sOffset="0" a="x" b="0" '
     'c="0" d="0"/></lane></right></laneSection></lanes></road>', "road 6: <width> a='x' is not a number"),
    ('<road id="7" length="10"><planView><geometry s="0" x="0" y="0" hdg="0" length="10"><line/></geometry>'
     '</planView><lanes><laneSection s="0"><right><lane id="-1" type="driving"><roadMark sOffset="0" '
     'type="zigzag"/></lane></right></laneSection></lanes></road>', "roadMark type 'zigzag' is not"),
    ('<road id="8" length="10"><planView/><lanes><laneSection s="0"/></lanes></road>', "has no planView geometry"),
    ('<road id="9" length="10"><planView><geometry s="0" x="0" y="0" hdg="0" length="10"><line/></geometry>'
     '</planView><lanes><laneSection s="0"><left><lane id="-1" type="driving"/></left></laneSection></lanes>'
     '</road>', "lane -1 is listed under <left>"),
    ("", "contains no <road>"),
])
def test_bad_opendrive_files_name_the_road_and_the_problem(tmp_path, body, problem):
    path = _write(tmp_path, body)
    with pytest.raises(InputError) as err:
        read_opendrive(path)
    assert str(path) in str(err.value) and problem in str(err.value)


def test_not_opendrive_and_entities_are_refused(tmp_path):
    osm = tmp_path / "map.osm"
    osm.write_text('<?xml version="1.0"?><osm/>')
    with pytest.raises(InputError, match="expected <OpenDRIVE>"):
        read_opendrive(osm)
    bomb = tmp_path / "bomb.xodr"
    bomb.write_text('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><OpenDRIVE>&a;</OpenDRIVE>')
    with pytest.raises(InputError, match="DTD"):
        read_opendrive(bomb)
    with pytest.raises(InputError, match="does not exist"):
        read_opendrive(tmp_path / "missing.xodr")
