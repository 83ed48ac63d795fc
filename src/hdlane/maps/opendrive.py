"""OpenDRIVE (.xodr) roads -> canonical map features (pure Python: defusedxml + numpy).

Read, per road:

* **plan view**: ``line``, ``arc``, ``spiral`` (curvature linear in s), ``poly3`` and
  ``paramPoly3`` (``pRange`` ``arcLength`` or ``normalized``), evaluated at true arc lengths
  (:mod:`.opendrive_geometry`), so widths and road marks sit at true distances along the road.
  Consecutive geometries must meet within ``MAX_GEOMETRY_GAP_M`` or the file is refused.
* **elevation profile** (z of the reference line) and **superelevation** (the road's roll about
  it: a point ``t`` to the left lies ``t cos φ`` across and ``t sin φ`` up);
* **lane offset** and **lane sections** with each lane's ``width`` polynomials (or ``border``
  polynomials), giving every lane's outer border;
* **road marks** on each lane's outer border (the centre lane's on the offset reference line):
  type (``solid``, ``broken``, the four doubles, ``botts dots``, ``curb``, ``grass``, ``edge``),
  colour, width, and the dash pattern of a broken mark from its ``<type><line>`` records (length,
  space, sOffset as the phase), else ``DEFAULT_DASH_M`` / ``DEFAULT_GAP_M``. Double marks are named
  from the inside of the road out (the centre lane's left to right), as the standard says, and
  stored left to right looking along s, as the tile format reads them. A mark between two drivable
  lanes is a ``lane_line``, one on the centre lane between the two directions a ``center_line``,
  one with a drivable lane on one side only an ``edge_line``, others ``other``.
* **road edges** (outer border of the outermost lane of each side), **road surface** (one
  outline per paved lane and section) and **lane centre lines** of drivable lanes in their driving
  direction (right-hand traffic unless the road says ``rule="LHT"``), cut where the lane is
  narrower than ``MIN_DRIVABLE_WIDTH_M``, with successor / predecessor lanes from lane links,
  road links and junction connections.

Left out: ``<objects>`` and ``<signals>`` (hdlane renders its own roadside), lane ``height``,
``<header><offset>`` and ``<geoReference>`` (the map stays in the file's own x/y/z frame, which is
what poses given for an OpenDRIVE map are expressed in; geoReference strings are often
inconsistent), explicit road-mark geometry (``<explicit>``) and road-mark ``sway``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import InputError
from ..core.io import parse_xml
from .opendrive_geometry import Geometry, eval_cubics
from .tiles import MapFeatures

SAMPLE_STEP_M = 0.5
MAX_GEOMETRY_GAP_M = 0.1
MIN_DRIVABLE_WIDTH_M = 1.5
DEFAULT_DASH_M = 3.0  # 10 ft dashes, 30 ft gaps (MUTCD); the standard leaves "broken" unspecified
DEFAULT_GAP_M = 9.0
DRIVABLE_TYPES = {"driving", "bidirectional", "entry", "exit", "onRamp", "offRamp", "connectingRamp",
                  "slipLane", "mwyEntry", "mwyExit", "bus", "taxi", "HOV"}
PAVED_TYPES = DRIVABLE_TYPES | {"stop", "shoulder", "parking", "restricted", "median"}
SINGLE_MARKS = {"solid": "solid", "broken": "dashed", "botts dots": "dotted", "edge": "solid"}
DOUBLE_MARKS = {"solid solid": ("solid", "solid"), "solid broken": ("solid", "dashed"),
                "broken solid": ("dashed", "solid"), "broken broken": ("dashed", "dashed")}
EDGE_MARKS = {"curb": "curb", "grass": "road_border"}
COLORS = {"standard": "white", "white": "white", "yellow": "yellow", "blue": "blue"}


# --- numbers from the XML -------------------------------------------------------------------------

class _Reader:
    """Attribute access that names the file, the road and the element in every error."""

    def __init__(self, path: Path):
        self.path = path
        self.road = "?"

    def fail(self, problem: str) -> InputError:
        return InputError(self.path, f"road {self.road}: {problem}")

    def num(self, element, name: str, default: float | None = None) -> float:
        text = element.get(name)
        if text is None:
            if default is None:
                raise self.fail(f"<{element.tag}> lacks the attribute '{name}'")
            return default
        try:
            value = float(text)
        except ValueError:
            raise self.fail(f"<{element.tag}> {name}={text!r} is not a number") from None
        if not np.isfinite(value):
            raise self.fail(f"<{element.tag}> {name}={text!r} is not finite")
        return value

    def cubic(self, element, start: str = "s") -> tuple[float, float, float, float, float]:
        return (self.num(element, start), self.num(element, "a"), self.num(element, "b"),
                self.num(element, "c"), self.num(element, "d"))


# --- roads ----------------------------------------------------------------------------------------

@dataclass
class Mark:
    s_offset: float
    type: str
    color: str
    width_m: float
    lines: list[dict[str, float]]
    attrs: dict[str, str]


@dataclass
class Lane:
    id: int
    type: str
    widths: list[tuple[float, float, float, float, float]]
    borders: list[tuple[float, float, float, float, float]]
    marks: list[Mark]
    successor: int | None
    predecessor: int | None


@dataclass
class Section:
    s: float
    end: float
    lanes: dict[int, Lane]


@dataclass
class Road:
    id: str
    length: float
    rule: str
    geometries: list[Geometry]
    elevation: list[tuple[float, float, float, float, float]]
    superelevation: list[tuple[float, float, float, float, float]]
    lane_offset: list[tuple[float, float, float, float, float]]
    sections: list[Section]
    links: dict[str, tuple[str, str, str] | None]

    def reference(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, z, heading) of the reference line at ``s``."""
        starts = np.array([g.s for g in self.geometries])
        k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(starts) - 1)
        x, y, hdg = np.empty_like(s), np.empty_like(s), np.empty_like(s)
        for i in np.unique(k):
            sel = k == i
            g = self.geometries[i]
            x[sel], y[sel], hdg[sel] = g.evaluate(s[sel] - g.s)
        return x, y, eval_cubics(self.elevation, s), hdg

    def frame(self, s: np.ndarray) -> "Frame":
        """The reference line and the road's roll at ``s``, to place many offsets at the same s."""
        return Frame(*self.reference(s), eval_cubics(self.superelevation, s))

    def points(self, s: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(n, 3) points at (s, t): t metres to the left of the reference line on the rolled road."""
        return self.frame(s).place(t)


@dataclass(frozen=True)
class Frame:
    """Reference-line samples (x, y, z, heading) and roll, shared by every lane border at them."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    hdg: np.ndarray
    roll: np.ndarray

    def place(self, t: np.ndarray, sel: slice | np.ndarray = slice(None)) -> np.ndarray:
        """(n, 3) points ``t`` metres left of the reference line at the samples ``sel``."""
        hdg, roll = self.hdg[sel], self.roll[sel]
        across = t * np.cos(roll)
        return np.stack([self.x[sel] - np.sin(hdg) * across, self.y[sel] + np.cos(hdg) * across,
                         self.z[sel] + t * np.sin(roll)], axis=1)


def _parse_geometry(r: _Reader, el) -> Geometry:
    shape = next((c for c in el if c.tag in ("line", "arc", "spiral", "poly3", "paramPoly3")), None)
    base = dict(s=r.num(el, "s"), x=r.num(el, "x"), y=r.num(el, "y"), hdg=r.num(el, "hdg"), length=r.num(el, "length"))
    if base["length"] <= 0:
        raise r.fail(f"planView geometry at s={base['s']:g} has length {base['length']:g}")
    if shape is None:
        raise r.fail(f"planView geometry at s={base['s']:g} has no line, arc, spiral, poly3 or paramPoly3")
    if shape.tag == "line":
        return Geometry(**base, kind="line")
    if shape.tag == "arc":
        return Geometry(**base, kind="arc", params=(r.num(shape, "curvature"),))
    if shape.tag == "spiral":
        return Geometry(**base, kind="spiral", params=(r.num(shape, "curvStart"), r.num(shape, "curvEnd")))
    if shape.tag == "poly3":
        return Geometry(**base, kind="poly3", params=tuple(r.num(shape, k) for k in "abcd"))
    p_range = shape.get("pRange", "normalized")
    if p_range not in ("normalized", "arcLength"):
        raise r.fail(f"paramPoly3 pRange '{p_range}' is not 'arcLength' or 'normalized'")
    params = tuple(r.num(shape, f"{c}{axis}") for axis in "UV" for c in "abcd")
    return Geometry(**base, kind="paramPoly3", params=params, normalized=p_range == "normalized")


def _parse_mark(r: _Reader, el, lane_id: int) -> Mark:
    kind = el.get("type", "none")
    known = {"none", "custom"} | set(SINGLE_MARKS) | set(DOUBLE_MARKS) | set(EDGE_MARKS)
    if kind not in known:
        raise r.fail(f"lane {lane_id}: roadMark type '{kind}' is not an OpenDRIVE road-mark type")
    width = r.num(el, "width", 0.0)
    if width <= 0:
        width = 0.3 if el.get("weight") == "bold" else 0.15
    lines = []
    for type_el in el.findall("type"):
        for line in type_el.findall("line"):
            lines.append({"length": r.num(line, "length", 0.0), "space": r.num(line, "space", 0.0),
                          "t_offset": r.num(line, "tOffset", 0.0), "s_offset": r.num(line, "sOffset", 0.0)})
    return Mark(r.num(el, "sOffset", 0.0), kind, COLORS.get(el.get("color", "standard"), "other"), width, lines,
                {k: v for k, v in el.attrib.items()})


def _parse_lane(r: _Reader, el) -> Lane:
    try:
        lane_id = int(el.get("id"))
    except (TypeError, ValueError):
        raise r.fail(f"<lane> id {el.get('id')!r} is not an integer") from None
    link = el.find("link")

    def linked(tag: str) -> int | None:
        target = link.find(tag) if link is not None else None
        if target is None:
            return None
        try:
            return int(target.get("id"))
        except (TypeError, ValueError):
            raise r.fail(f"lane {lane_id}: <{tag}> id {target.get('id')!r} is not an integer") from None

    return Lane(lane_id, el.get("type", "none"),
                [r.cubic(w, "sOffset") for w in el.findall("width")],
                [r.cubic(b, "sOffset") for b in el.findall("border")],
                sorted((_parse_mark(r, m, lane_id) for m in el.findall("roadMark")), key=lambda m: m.s_offset),
                linked("successor"), linked("predecessor"))


def _road_link(el, tag: str) -> tuple[str, str, str] | None:
    target = el.find(f"link/{tag}")
    if target is None or target.get("elementId") is None:
        return None
    return target.get("elementType", "road"), target.get("elementId"), target.get("contactPoint", "start")


def _parse_road(r: _Reader, el) -> Road:
    r.road = el.get("id", "?")
    length = r.num(el, "length")
    geometries = sorted((_parse_geometry(r, g) for g in el.findall("planView/geometry")), key=lambda g: g.s)
    if not geometries:
        raise r.fail("has no planView geometry")
    for a, b in zip(geometries, geometries[1:]):
        end_x, end_y, _ = a.evaluate(np.array([a.length]))
        gap = float(np.hypot(end_x[0] - b.x, end_y[0] - b.y))
        if gap > MAX_GEOMETRY_GAP_M:
            raise r.fail(f"planView geometry at s={a.s:g} ({a.kind}) ends {gap:.3f} m from where the next one "
                         f"(s={b.s:g}) starts; consecutive geometries must join")
    section_els = sorted(el.findall("lanes/laneSection"), key=lambda s: r.num(s, "s"))
    if not section_els:
        raise r.fail("has no lanes/laneSection")
    sections = []
    for i, sec in enumerate(section_els):
        start = r.num(sec, "s")
        end = r.num(section_els[i + 1], "s") if i + 1 < len(section_els) else length
        lanes = {}
        for side in ("left", "center", "right"):
            for lane_el in sec.findall(f"{side}/lane"):
                lane = _parse_lane(r, lane_el)
                expected = {"left": lane.id > 0, "center": lane.id == 0, "right": lane.id < 0}[side]
                if not expected:
                    raise r.fail(f"lane section at s={start:g}: lane {lane.id} is listed under <{side}>")
                lanes[lane.id] = lane
        if end > start:
            sections.append(Section(start, end, lanes))
    rule = el.get("rule", "RHT")
    if rule not in ("RHT", "LHT"):
        raise r.fail(f"rule '{rule}' is not RHT or LHT")
    return Road(r.road, length, rule, geometries,
                [r.cubic(e) for e in el.findall("elevationProfile/elevation")],
                [r.cubic(e) for e in el.findall("lateralProfile/superelevation")],
                [r.cubic(e) for e in el.findall("lanes/laneOffset")],
                sections, {"successor": _road_link(el, "successor"), "predecessor": _road_link(el, "predecessor")})


# --- features -------------------------------------------------------------------------------------

def _lane_key(road: str, section: int, lane: int) -> str:
    return f"xodr:road/{road}/section/{section}/lane/{lane}"


def _section_samples(road: Road, section: Section) -> np.ndarray:
    s0, s1 = section.s, section.end
    cuts = [g.s for g in road.geometries] + [section.s + m.s_offset for lane in section.lanes.values()
                                              for m in lane.marks]
    cuts += [section.s + w[0] for lane in section.lanes.values() for w in lane.widths + lane.borders]
    cuts += [e[0] for e in road.elevation + road.lane_offset + road.superelevation]
    inside = [c for c in cuts if s0 < c < s1]
    n = max(int(np.ceil((s1 - s0) / SAMPLE_STEP_M)), 1)
    return np.union1d(np.linspace(s0, s1, n + 1), inside)


def _outer_borders(road: Road, section: Section, s: np.ndarray) -> dict[int, np.ndarray]:
    """t of every lane's outer border (lane 0: the lane-offset line) at samples ``s``."""
    offset = eval_cubics(road.lane_offset, s)
    t = {0: offset}
    for sign in (1, -1):
        previous = offset
        for lane_id in sorted((i for i in section.lanes if i * sign > 0), key=abs):
            lane = section.lanes[lane_id]
            if lane.borders and not lane.widths:
                t[lane_id] = offset + eval_cubics(lane.borders, s, origin=section.s)
            else:
                t[lane_id] = previous + sign * np.maximum(eval_cubics(lane.widths, s, origin=section.s), 0.0)
            previous = t[lane_id]
    return t


def _mark_pattern(mark: Mark, lane_id: int) -> str | None:
    if mark.type in SINGLE_MARKS:
        return SINGLE_MARKS[mark.type]
    if mark.type in DOUBLE_MARKS:
        inner, outer = DOUBLE_MARKS[mark.type]
        # Named inside-out (the centre lane's left to right); the tile reads left to right along s,
        # and a left lane's outside is on the left.
        left, right = (outer, inner) if lane_id > 0 else (inner, outer)
        return f"{left}_{right}"
    if mark.type == "custom" and 1 <= len(mark.lines) <= 2:
        kinds = ["dashed" if line["space"] > 0 else "solid"
                 for line in sorted(mark.lines, key=lambda line: -line["t_offset"])]
        return kinds[0] if len(kinds) == 1 else "_".join(kinds)
    return None


def _dash(mark: Mark) -> tuple[float, float, float]:
    for line in mark.lines:
        if line["length"] > 0 and line["space"] > 0:
            return line["length"], line["space"], line["s_offset"]
    return DEFAULT_DASH_M, DEFAULT_GAP_M, 0.0


class _Links:
    """Successor / predecessor lanes along s, across sections, roads and junctions."""

    def __init__(self, roads: dict[str, Road], connections: dict[str, list[tuple[str, str, str, dict[int, int]]]]):
        self.roads = roads
        self.connections = connections

    def along_s(self, road: Road, k: int, lane: Lane, ahead: bool) -> list[str]:
        step, own = (1, lane.successor) if ahead else (-1, lane.predecessor)
        if 0 <= k + step < len(road.sections):
            return [_lane_key(road.id, k + step, own)] if own is not None else []
        link = road.links["successor" if ahead else "predecessor"]
        if link is None:
            return []
        element, element_id, contact = link
        if element == "road":
            target = self.roads.get(element_id)
            if target is None or own is None:
                return []
            return [_lane_key(target.id, 0 if contact == "start" else len(target.sections) - 1, own)]
        out = []
        for incoming, connecting, contact, lane_links in self.connections.get(element_id, []):
            target = self.roads.get(connecting)
            if incoming == road.id and target is not None and lane.id in lane_links:
                out.append(_lane_key(connecting, 0 if contact == "start" else len(target.sections) - 1,
                                     lane_links[lane.id]))
        return sorted(out)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]))


def _add_section(features: MapFeatures, road: Road, k: int, links: _Links) -> None:
    section = road.sections[k]
    s = _section_samples(road, section)
    t = _outer_borders(road, section, s)
    at = road.frame(s)
    lanes = section.lanes

    def key(lane_id: int) -> str | None:
        return _lane_key(road.id, k, lane_id) if lane_id in lanes and lane_id != 0 else None

    def drivable(lane_id: int) -> bool:
        return lane_id in lanes and lane_id != 0 and lanes[lane_id].type in DRIVABLE_TYPES

    def inner_t(lane_id: int) -> np.ndarray:
        return t[lane_id - (1 if lane_id > 0 else -1)]

    for lane_id in sorted(lanes):
        lane = lanes[lane_id]
        inner, outer = (lane_id, lane_id + (1 if lane_id > 0 else -1)) if lane_id else (1, -1)
        left, right = (outer, inner) if lane_id > 0 else (inner, outer)
        n_drivable = drivable(inner) + drivable(outer)
        line_kind = ("center_line" if lane_id == 0 else "lane_line") if n_drivable == 2 else \
            ("edge_line" if n_drivable == 1 else "other")
        for j, mark in enumerate(lane.marks):
            a = section.s + mark.s_offset
            b = section.s + lane.marks[j + 1].s_offset if j + 1 < len(lane.marks) else section.end
            b = min(b, section.end)
            sel = (s >= a - 1e-9) & (s <= b + 1e-9)
            if b - a < 0.01 or sel.sum() < 2 or mark.type == "none":
                continue
            coords = at.place(t[lane_id][sel], sel)
            fid = f"{_lane_key(road.id, k, lane_id)}/mark/{j}"
            tags = json.dumps({"format": "opendrive", "road": road.id, "lane": lane_id, **mark.attrs}, sort_keys=True)
            if mark.type in EDGE_MARKS:
                features.add(coords, feature_id=fid, layer="road_edge", kind=EDGE_MARKS[mark.type], pattern="none",
                             color="other", width_m=mark.width_m, left_lane_id=key(left), right_lane_id=key(right),
                             source_tags=tags)
                continue
            pattern = _mark_pattern(mark, lane_id)
            if pattern is None:
                continue
            dashed = "dashed" in pattern
            dash, gap, phase = _dash(mark) if dashed else (None, None, None)
            features.add(coords, feature_id=fid, layer="marking", kind=line_kind, pattern=pattern, color=mark.color,
                         width_m=mark.width_m, dash_length_m=dash, gap_length_m=gap, dash_phase_m=phase,
                         left_lane_id=key(left), right_lane_id=key(right), source_tags=tags)

    for sign, side in ((1, "left"), (-1, "right")):
        ids = [i for i in lanes if i * sign > 0]
        if ids:
            outermost = max(ids, key=abs)
            features.add(at.place(t[outermost]), feature_id=f"xodr:road/{road.id}/section/{k}/edge/{side}",
                         layer="road_edge", kind="curb" if lanes[outermost].type == "curb" else "road_border",
                         pattern="none", color="other", left_lane_id=key(outermost) if sign < 0 else None,
                         right_lane_id=key(outermost) if sign > 0 else None)

    for lane_id in sorted(i for i in lanes if i != 0):
        lane = lanes[lane_id]
        width = np.abs(t[lane_id] - inner_t(lane_id))
        if lane.type in PAVED_TYPES and width.max() > 0.05:
            inner_pts, outer_pts = at.place(inner_t(lane_id)), at.place(t[lane_id])
            features.add(np.concatenate([inner_pts, outer_pts[::-1], inner_pts[:1]]),
                         feature_id=f"{_lane_key(road.id, k, lane_id)}/surface", layer="road_surface",
                         kind="surface", pattern="none", color="other", lane_id=key(lane_id))
        if lane.type not in DRIVABLE_TYPES:
            continue
        forward = (lane_id < 0) == (road.rule == "RHT")
        ahead = links.along_s(road, k, lane, ahead=True)
        behind = links.along_s(road, k, lane, ahead=False)
        successors, predecessors = (ahead, behind) if forward else (behind, ahead)
        runs = [(a, b) for a, b in _runs(width >= MIN_DRIVABLE_WIDTH_M) if b - a >= 2]
        for n, (a, b) in enumerate(runs):
            centre = at.place(0.5 * (t[lane_id][a:b] + inner_t(lane_id)[a:b]), slice(a, b))
            if not forward:
                centre = centre[::-1]
            lane_key = key(lane_id)
            features.add(centre, feature_id=lane_key if n == 0 else f"{lane_key}#{n}", layer="lane_centerline",
                         kind="lane", pattern="none", lane_id=lane_key,
                         successor_ids=successors if len(runs) == 1 else None,
                         predecessor_ids=predecessors if len(runs) == 1 else None,
                         source_tags=json.dumps({"format": "opendrive", "road": road.id, "lane": lane_id,
                                                 "type": lane.type}, sort_keys=True))


def _junction_connections(r: _Reader, root) -> dict[str, list[tuple[str, str, str, dict[int, int]]]]:
    out: dict[str, list[tuple[str, str, str, dict[int, int]]]] = {}
    for junction in root.findall("junction"):
        jid = junction.get("id")
        r.road = f"(junction {jid})"
        for conn in junction.findall("connection"):
            lane_links = {}
            for ll in conn.findall("laneLink"):
                lane_links[int(r.num(ll, "from"))] = int(r.num(ll, "to"))
            out.setdefault(jid, []).append((conn.get("incomingRoad"), conn.get("connectingRoad"),
                                            conn.get("contactPoint", "start"), lane_links))
    return out


def lane_borders(road: Road, k: int) -> dict[int, np.ndarray]:
    """(n, 3) outer border of every lane of section ``k`` (lane 0: the lane-offset reference line),
    sampled as the features are (for inspection and comparison with other readers)."""
    section = road.sections[k]
    s = _section_samples(road, section)
    at = road.frame(s)
    return {lane_id: at.place(t) for lane_id, t in _outer_borders(road, section, s).items()}


def _read(path: Path):
    if not path.is_file():
        raise InputError(path, "OpenDRIVE map file does not exist" if not path.is_dir() else "is a folder, not a file")
    root = parse_xml(path, "OpenDRIVE file")
    if root.tag != "OpenDRIVE":
        raise InputError(path, f"root element is <{root.tag}>, expected <OpenDRIVE>")
    r = _Reader(path)
    roads: dict[str, Road] = {}
    for el in root.findall("road"):
        road = _parse_road(r, el)
        if road.id in roads:
            raise r.fail("the road id occurs twice")
        roads[road.id] = road
    if not roads:
        raise InputError(path, "contains no <road>")
    return root, roads, _Links(roads, _junction_connections(r, root))


def read_roads(path: str | Path) -> dict[str, Road]:
    """The parsed roads of an OpenDRIVE file by id (reference line, lanes, marks), for inspection."""
    return _read(Path(path))[1]


def read_opendrive(path: str | Path) -> MapFeatures:
    """Every road of an OpenDRIVE file as canonical features, in the file's own x/y/z frame."""
    path = Path(path)
    root, roads, links = _read(path)
    header = root.find("header")
    geo = header.findtext("geoReference") if header is not None else None
    features = MapFeatures(
        frame={"type": "opendrive", "origin_lat": None, "origin_lon": None, "origin_h": None, "h_datum": "local",
               "geo_reference": geo.strip() if geo and geo.strip() else None,
               "note": "the OpenDRIVE file's own x/y/z (metres); its geoReference is recorded, not applied"},
        source={"format": "opendrive", "file": path.name, "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                "revision": f"{header.get('revMajor', '?')}.{header.get('revMinor', '?')}" if header is not None else None})
    for road_id in sorted(roads):
        for k in range(len(roads[road_id].sections)):
            _add_section(features, roads[road_id], k, links)
    return features
