"""Lanelet2 OSM maps -> canonical map features (pure Python: defusedxml + pyproj).

Marking ways (``line_thin``/``line_thick`` with ``solid``/``dashed``/``solid_solid``/...,
``stop_line``, zebra markings), curbs and road borders become features; every lanelet gives a
centre line in its driving direction, with its neighbours' ids, so poses can be sampled along it.
Elements JOSM marks ``action='delete'`` are skipped, as the official library does.

Centre lines: a lanelet's own ``centerline`` way when it has one; else the *arc-length midline* —
both bounds resampled at the same fractions of their lengths (about 1 m apart) and averaged. It
starts and ends at the midpoints of the lanelet's end segments and is as smooth as its bounds,
which is what pose sampling needs. The official library pairs bound points by proximity instead;
on the example map the two agree within 0.08 m (median) and differ by up to 1.75 m on lanelets
whose bounds differ much in length (inner and outer bound of a curve, junction lanelets). Masks do
not depend on it (only where poses are sampled does).
Coordinates are exact ENU (geodetic -> ECEF -> topocentric) about an origin that should lie
inside the map: the given one, or the mean of the nodes' latitudes and longitudes.

The XML is parsed with defusedxml with DTDs forbidden, so entity-expansion ("billion laughs")
and external-entity files are rejected before any expansion happens.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import InputError
from ..core.io import parse_xml
from ..world.geometry import polyline_lengths
from .tiles import MapFeatures

LINE_PATTERNS = {"solid": "solid", "dashed": "dashed", "solid_solid": "solid_solid", "dashed_solid": "dashed_solid",
                 "solid_dashed": "solid_dashed", "dashed_dashed": "dashed_dashed"}
DRIVABLE_SUBTYPES = {"road", "highway"}


def _way_feature(tags: dict[str, str]) -> dict[str, Any] | None:
    """Map a way's tags to (layer, kind, pattern, width); None for ways we do not keep."""
    kind_type = tags.get("type")
    subtype = tags.get("subtype")
    color = tags.get("color", "white")
    color = color if color in ("white", "yellow", "blue") else "other"
    if tags.get("area") == "yes":
        return None
    if kind_type in ("line_thin", "line_thick"):
        width = 0.3 if kind_type == "line_thick" else 0.15
        if "width" in tags:
            try:
                width = float(tags["width"])
            except ValueError:
                pass
        return {"layer": "marking", "kind": "lane_line", "pattern": LINE_PATTERNS.get(subtype, "solid"),
                "color": color, "width_m": width}
    if kind_type == "virtual":
        return {"layer": "marking", "kind": "virtual", "pattern": "none", "color": color, "width_m": 0.15}
    if kind_type == "stop_line":
        return {"layer": "marking", "kind": "stop_line", "pattern": "solid", "color": color, "width_m": 0.3}
    if kind_type in ("zebra_marking", "pedestrian_marking"):
        return {"layer": "marking", "kind": "crosswalk", "pattern": "dashed", "color": color, "width_m": 0.5}
    if kind_type == "curbstone":
        return {"layer": "road_edge", "kind": "curb", "pattern": "none", "color": "other", "width_m": 0.15}
    if kind_type in ("road_border", "guard_rail", "wall", "fence", "jersey_barrier"):
        return {"layer": "road_edge", "kind": "road_border", "pattern": "none", "color": "other", "width_m": 0.15}
    return None


def enu_transformer(origin_lat: float, origin_lon: float, origin_h: float):
    from pyproj import Transformer

    return Transformer.from_pipeline(
        "+proj=pipeline +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={origin_lat!r} +lon_0={origin_lon!r} +h_0={origin_h!r}")


def _orient_bounds(left: np.ndarray, right: np.ndarray) -> tuple[bool, bool]:
    """Return (flip_left, flip_right) so both bounds run in the lanelet's driving direction,
    defined as the one that keeps the left bound on the left."""
    flip_right = np.linalg.norm(right[0, :2] - left[0, :2]) + np.linalg.norm(right[-1, :2] - left[-1, :2]) > \
        np.linalg.norm(right[-1, :2] - left[0, :2]) + np.linalg.norm(right[0, :2] - left[-1, :2])
    r = right[::-1] if flip_right else right
    direction = (left[-1, :2] - left[0, :2]) + (r[-1, :2] - r[0, :2])
    across = left.mean(axis=0)[:2] - r.mean(axis=0)[:2]  # from right bound to left bound
    left_is_left = direction[0] * across[1] - direction[1] * across[0] > 0
    if left_is_left:
        return False, flip_right
    return True, not flip_right


def _centerline(left: np.ndarray, right: np.ndarray, n: int = 0) -> np.ndarray:
    n = n or max(int(max(polyline_lengths(left)[-1], polyline_lengths(right)[-1]) / 1.0), 2)

    def at_fraction(line: np.ndarray) -> np.ndarray:
        s = polyline_lengths(line)
        t = np.linspace(0, s[-1], n)
        return np.stack([np.interp(t, s, line[:, k]) for k in range(3)], axis=1)

    return 0.5 * (at_fraction(left) + at_fraction(right))


def _live(root, tag: str):
    """The elements of one kind that are in the map: JOSM keeps deleted elements in the file with
    ``action='delete'`` until upload, and the official Lanelet2 reader skips them."""
    return (e for e in root.iter(tag) if e.get("action") != "delete")


def _osm_id(value, path: Path, what: str) -> int:
    """An OSM element id or reference (integers; negative for elements an editor has not uploaded)."""
    try:
        return int(value)
    except (TypeError, ValueError):  # found by tests/test_fuzz_readers.py: ref='1e309', a missing ref
        raise InputError(path, f"{what} {value!r} is not an integer id") from None


def read_lanelet2(path: str | Path, origin: list[float] | None = None) -> MapFeatures:
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "Lanelet2 map file does not exist")
    root = parse_xml(path, "OSM file")
    if root.tag != "osm":
        raise InputError(path, f"root element is <{root.tag}>, expected <osm>")

    node_ids, lat, lon, ele = [], [], [], []
    for node in _live(root, "node"):
        try:
            nid = int(node.get("id"))
            la, lo = float(node.get("lat")), float(node.get("lon"))
        except (TypeError, ValueError):
            raise InputError(path, f"node {node.get('id')!r} lacks a numeric id, lat or lon") from None
        if not (-90 <= la <= 90 and -180 <= lo <= 180):
            raise InputError(path, f"node {nid}: lat/lon ({la}, {lo}) out of range")
        h = 0.0
        for tag in node.iter("tag"):
            if tag.get("k") == "ele":
                try:
                    h = float(tag.get("v"))
                except (TypeError, ValueError):
                    raise InputError(path, f"node {nid}: ele {tag.get('v')!r} is not a number") from None
        node_ids.append(nid)
        lat.append(la)
        lon.append(lo)
        ele.append(h)
    if not node_ids:
        raise InputError(path, "contains no nodes")
    lat_a, lon_a, ele_a = np.array(lat), np.array(lon), np.array(ele)
    if origin is None:
        origin = [float(lat_a.mean()), float(lon_a.mean()), 0.0]
    if len(origin) != 3:
        raise InputError("origin", "must be [lat, lon, h]")
    # pyproj treats length-1 arrays as scalars (deprecated in numpy), so transform at least two.
    pad = 1 if len(lon_a) == 1 else 0
    east, north, up = enu_transformer(*origin).transform(np.r_[lon_a, lon_a[:pad]], np.r_[lat_a, lat_a[:pad]],
                                                         np.r_[ele_a, ele_a[:pad]])
    xyz = np.stack([east, north, up], axis=1)[: len(lon_a)]
    index = {nid: i for i, nid in enumerate(node_ids)}

    ways: dict[int, tuple[list[int], dict[str, str]]] = {}
    for way in _live(root, "way"):
        wid = _osm_id(way.get("id"), path, "way id")
        refs = [_osm_id(nd.get("ref"), path, f"way {wid}: node reference") for nd in way.iter("nd")]
        for ref in refs:
            if ref not in index:
                raise InputError(path, f"way {wid} references node {ref}, which is not in the file")
        ways[wid] = (refs, {t.get("k"): t.get("v") for t in way.iter("tag")})

    features = MapFeatures(
        frame={"type": "enu", "origin_lat": origin[0], "origin_lon": origin[1], "origin_h": origin[2],
               "h_datum": "ellipsoidal"},
        source={"format": "lanelet2", "file": path.name, "sha256": hashlib.sha256(path.read_bytes()).hexdigest()})

    def coords_of(refs: list[int]) -> np.ndarray:
        return xyz[[index[r] for r in refs]]

    # Lanelets: orient bounds, centre lines, and which lanelet lies left/right of each way.
    lanelets = []
    side_of_way: dict[int, dict[str, str]] = {}
    for rel in _live(root, "relation"):
        tags = {t.get("k"): t.get("v") for t in rel.iter("tag")}
        if tags.get("type") != "lanelet":
            continue
        rid = _osm_id(rel.get("id"), path, "relation id")
        members = {m.get("role"): _osm_id(m.get("ref"), path, f"lanelet {rid}: member reference")
                   for m in rel.iter("member") if m.get("type") == "way"}
        if "left" not in members or "right" not in members:
            raise InputError(path, f"lanelet {rid} lacks a left or right bound")
        for role in ("left", "right", "centerline"):
            if role in members and members[role] not in ways:
                raise InputError(path, f"lanelet {rid}: {role} way {members[role]} is not in the file")
        left_refs, right_refs = ways[members["left"]][0], ways[members["right"]][0]
        if len(left_refs) < 2 or len(right_refs) < 2:
            raise InputError(path, f"lanelet {rid}: a bound has fewer than 2 nodes")
        flip_l, flip_r = _orient_bounds(coords_of(left_refs), coords_of(right_refs))
        lr = left_refs[::-1] if flip_l else left_refs
        rr = right_refs[::-1] if flip_r else right_refs
        lane_id = f"ll2:lanelet/{rid}"
        # Looking along a way: a lanelet whose left bound it is lies to its right (unless flipped).
        side_of_way.setdefault(members["left"], {})["left_lane_id" if flip_l else "right_lane_id"] = lane_id
        side_of_way.setdefault(members["right"], {})["right_lane_id" if flip_r else "left_lane_id"] = lane_id
        if "centerline" in members:
            centre = coords_of(ways[members["centerline"]][0])
            if np.dot(centre[-1, :2] - centre[0, :2], coords_of(lr)[-1, :2] - coords_of(lr)[0, :2]) < 0:
                centre = centre[::-1]
        else:
            centre = _centerline(coords_of(lr), coords_of(rr))
        lanelets.append({"id": lane_id, "subtype": tags.get("subtype", "road"), "start": (lr[0], rr[0]),
                         "end": (lr[-1], rr[-1]), "centre": centre, "tags": tags,
                         "outline": np.concatenate([coords_of(lr), coords_of(rr)[::-1], coords_of(lr)[:1]])})

    by_start: dict[tuple[int, int], list[str]] = {}
    by_end: dict[tuple[int, int], list[str]] = {}
    for ll in lanelets:
        by_start.setdefault(ll["start"], []).append(ll["id"])
        by_end.setdefault(ll["end"], []).append(ll["id"])

    for wid in sorted(ways):
        refs, tags = ways[wid]
        spec = _way_feature(tags)
        if spec is None or len(refs) < 2:
            continue
        coords = coords_of(refs)
        if np.all(np.linalg.norm(coords - coords[0], axis=1) == 0):
            continue
        features.add(coords, feature_id=f"ll2:way/{wid}", source_tags=json.dumps(tags, sort_keys=True),
                     **spec, **side_of_way.get(wid, {}))
    for ll in sorted(lanelets, key=lambda item: item["id"]):
        if len(ll["centre"]) < 2:
            continue
        features.add(ll["centre"], feature_id=ll["id"], layer="lane_centerline", kind="lane", pattern="none",
                     lane_id=ll["id"], successor_ids=sorted(by_start.get(ll["end"], [])),
                     predecessor_ids=sorted(by_end.get(ll["start"], [])),
                     source_tags=json.dumps(ll["tags"], sort_keys=True))
        if ll["subtype"] in DRIVABLE_SUBTYPES:
            features.add(ll["outline"], feature_id=f"{ll['id']}/surface", layer="road_surface", kind="surface",
                         pattern="none", color="other", lane_id=ll["id"])
    return features


def drivable_centerlines(features: MapFeatures) -> tuple[list[np.ndarray], list[str]]:
    """Centre lines of lanes a car drives (Lanelet2 subtypes road/highway; all synthetic lanes)."""
    lines, ids = [], []
    for record, coords in zip(features.records, features.coords):
        if record["layer"] != "lane_centerline":
            continue
        tags = json.loads(record["source_tags"]) if record.get("source_tags") else {}
        if tags.get("type") == "lanelet" and tags.get("subtype", "road") not in DRIVABLE_SUBTYPES:
            continue
        lines.append(coords)
        ids.append(record["lane_id"] or record["feature_id"])
    return lines, ids
