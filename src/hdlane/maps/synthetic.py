"""The embedded synthetic world: a seeded procedural road network written as map features.

Each road is a reference line built from straights, clothoid-like transitions (curvature
ramping linearly) and constant-curvature arcs, with a smooth hill profile. Along it the number
of lanes per direction changes in sections; a dropped lane tapers to zero width (a merge), an
added one opens from zero (a split). Every lane boundary becomes a marking feature per stretch
of constant pattern: a yellow or white centre line, dashed/solid lane lines, solid edge lines,
and stretches where a marking is missing (pattern ``none``). Road borders (edge of asphalt) and
one centre line per lane (in its travel direction, for sampling poses) complete the map.

All numbers come from a *road convention* (``RoadConvention``), so target worlds with other
lane widths, dash patterns and marking styles are the same code with other parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.errors import InputError
from ..core.schema import from_mapping
from .tiles import MapFeatures

STEP_M = 1.0  # sampling of the reference line; markings inherit it
SURFACE_STRIP = 25  # stations per road-surface outline


@dataclass
class RoadConvention:
    n_roads: int = 6
    road_length_m: float = 1200.0
    road_spacing_m: float = 3000.0
    lanes_per_direction: tuple[int, int] = (1, 4)
    one_way_probability: float = 0.2
    lane_width_m: tuple[float, float] = (2.7, 3.9)
    min_radius_m: float = 120.0
    max_radius_m: float = 1500.0
    straight_length_m: tuple[float, float] = (40.0, 250.0)
    transition_length_m: tuple[float, float] = (20.0, 80.0)
    arc_length_m: tuple[float, float] = (40.0, 250.0)
    max_grade: float = 0.06
    section_length_m: tuple[float, float] = (200.0, 600.0)
    taper_length_m: float = 60.0
    dash_length_m: float = 3.0
    gap_length_m: float = 6.0
    marking_width_m: float = 0.15
    center_line_styles: dict[str, float] = field(default_factory=lambda: {
        "yellow_solid_solid": 0.4, "yellow_dashed": 0.2, "yellow_solid": 0.2, "white_dashed": 0.2})
    solid_lane_line_probability: float = 0.15
    edge_line_probability: float = 0.85
    missing_marking_probability: float = 0.1
    missing_stretch_m: tuple[float, float] = (30.0, 120.0)
    shoulder_m: tuple[float, float] = (0.3, 2.5)

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> "RoadConvention":
        conv = from_mapping(cls, data, "world road convention")
        lo, hi = conv.lanes_per_direction
        if not (1 <= lo <= hi <= 5):
            raise InputError("lanes_per_direction", f"must satisfy 1 <= min <= max <= 5, got {conv.lanes_per_direction}")
        if not (0 < conv.lane_width_m[0] <= conv.lane_width_m[1]):
            raise InputError("lane_width_m", f"must be a positive [min, max] range, got {conv.lane_width_m}")
        if conv.min_radius_m <= 5 * hi * conv.lane_width_m[1]:
            raise InputError("min_radius_m", "is too small for the road width (offset curves would fold)")
        return conv


def _curvature_profile(length: float, conv: RoadConvention, rng: np.random.Generator) -> np.ndarray:
    n = int(round(length / STEP_M)) + 1
    curvature = np.zeros(n)
    i = 0
    while i < n:
        straight = int(rng.uniform(*conv.straight_length_m) / STEP_M)
        i += straight
        if i >= n:
            break
        k = rng.uniform(1.0 / conv.max_radius_m, 1.0 / conv.min_radius_m) * rng.choice([-1.0, 1.0])
        ramp = max(int(rng.uniform(*conv.transition_length_m) / STEP_M), 1)
        arc = int(rng.uniform(*conv.arc_length_m) / STEP_M)
        for j, value in enumerate(np.linspace(0, k, ramp, endpoint=False)):
            if i + j < n:
                curvature[i + j] = value
        i += ramp
        curvature[i:i + arc] = k
        i += arc
        for j, value in enumerate(np.linspace(k, 0, ramp, endpoint=False)):
            if i + j < n:
                curvature[i + j] = value
        i += ramp
    return curvature[:n]


def _reference_line(length: float, start: np.ndarray, heading: float, conv: RoadConvention,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    curvature = _curvature_profile(length, conv, rng)
    theta = heading + np.concatenate([[0.0], np.cumsum(0.5 * (curvature[1:] + curvature[:-1]) * STEP_M)])
    x = start[0] + np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(theta[1:]) + np.cos(theta[:-1])) * STEP_M)])
    y = start[1] + np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(theta[1:]) + np.sin(theta[:-1])) * STEP_M)])
    s = np.arange(len(curvature)) * STEP_M
    z = np.zeros_like(s)
    for _ in range(2):  # two hill components, each at most half the grade budget
        wavelength = rng.uniform(200.0, 700.0)
        amplitude = rng.uniform(0.2, 1.0) * 0.5 * conv.max_grade * wavelength / (2 * np.pi)
        z += amplitude * np.sin(2 * np.pi * s / wavelength + rng.uniform(0, 2 * np.pi))
    return np.stack([x, y, z], axis=1), theta, s


def _lane_counts(n: int, conv: RoadConvention, rng: np.random.Generator, one_way: bool) -> dict[str, np.ndarray]:
    """Lanes per side at every station: sections of constant count, changed by at most one lane."""
    lo, hi = conv.lanes_per_direction
    counts = {}
    for side in ("right", "left"):
        if side == "left" and one_way:
            counts[side] = np.zeros(n, dtype=int)
            continue
        c = np.empty(n, dtype=int)
        i, current = 0, int(rng.integers(lo, hi + 1))
        while i < n:
            run = int(rng.uniform(*conv.section_length_m) / STEP_M)
            c[i:i + run] = current
            i += run
            current = int(np.clip(current + rng.choice([-1, 1]), lo, hi))
        counts[side] = c
    return counts


def _lane_widths(counts: np.ndarray, width: float, taper: int) -> np.ndarray:
    """(n_max, n) width of each lane (1 = innermost) along s; a lane that appears or ends
    tapers linearly over ``taper`` stations centred on the change."""
    n_max = int(counts.max()) if len(counts) else 0
    n = len(counts)
    widths = np.zeros((n_max, n))
    for k in range(n_max):
        present = (counts > k).astype(float)
        if taper > 1:
            kernel = np.ones(taper) / taper
            padded = np.concatenate([np.full(taper, present[0]), present, np.full(taper, present[-1])])
            present = np.convolve(padded, kernel, mode="same")[taper:-taper]
        widths[k] = width * present
    return widths


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index runs where ``mask`` is true."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist()))


class _RoadWriter:
    def __init__(self, features: MapFeatures, prefix: str, ref: np.ndarray, theta: np.ndarray):
        self.features, self.prefix, self.ref = features, prefix, ref
        self.normal = np.stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)], axis=1)  # points left
        self.count = 0

    def curve(self, offset: np.ndarray, start: int, end: int) -> np.ndarray:
        end = min(end + 1, len(self.ref))  # share the end vertex with the next stretch
        return self.ref[start:end] + offset[start:end, None] * self.normal[start:end]

    def add(self, offset: np.ndarray, start: int, end: int, reverse: bool = False, **attrs: Any) -> None:
        coords = self.curve(offset, start, end)
        if len(coords) < 2:
            return
        if reverse:
            coords = coords[::-1]
        self.count += 1
        self.features.add(coords, feature_id=f"{self.prefix}/{self.count:04d}", **attrs)


def _pattern_stretches(n: int, base: str, conv: RoadConvention, rng: np.random.Generator,
                       allow_missing: bool = True) -> np.ndarray:
    """Pattern per station: ``base`` with occasional missing (unpainted) stretches."""
    patterns = np.full(n, base, dtype=object)
    if allow_missing and rng.random() < conv.missing_marking_probability:
        length = int(rng.uniform(*conv.missing_stretch_m) / STEP_M)
        start = int(rng.integers(0, max(n - length, 1)))
        patterns[start:start + length] = "none"
    return patterns


def _add_marking(writer: _RoadWriter, offset: np.ndarray, exists: np.ndarray, patterns: np.ndarray,
                 color: str, kind: str, conv: RoadConvention, left_lane: str | None, right_lane: str | None) -> None:
    change = np.concatenate([[True], patterns[1:] != patterns[:-1]])
    group = np.cumsum(change)
    for start, end in _runs(exists):
        for g in np.unique(group[start:end]):
            idx = np.nonzero(group[start:end] == g)[0] + start
            pattern = patterns[idx[0]]
            dashed = "dashed" in pattern
            writer.add(offset, int(idx[0]), int(idx[-1]) + 1, kind=kind, layer="marking", pattern=pattern,
                       color=color, width_m=conv.marking_width_m,
                       dash_length_m=conv.dash_length_m if dashed else None,
                       gap_length_m=conv.gap_length_m if dashed else None,
                       dash_phase_m=0.0 if dashed else None,
                       left_lane_id=left_lane, right_lane_id=right_lane)


def build_synthetic_map(conv: RoadConvention, seed: int) -> MapFeatures:
    rng = np.random.default_rng(seed)
    features = MapFeatures(frame={"type": "enu", "origin_lat": None, "origin_lon": None, "origin_h": None,
                                  "h_datum": "local", "note": "synthetic world; no geodetic anchor"},
                           source={"format": "synthetic", "seed": int(seed)})
    taper = max(int(conv.taper_length_m / STEP_M), 1)
    for r in range(conv.n_roads):
        start = np.array([r * conv.road_spacing_m, 0.0])
        ref, theta, s = _reference_line(conv.road_length_m, start, rng.uniform(-np.pi, np.pi), conv, rng)
        n = len(s)
        one_way = rng.random() < conv.one_way_probability
        width = rng.uniform(*conv.lane_width_m)
        counts = _lane_counts(n, conv, rng, one_way)
        writer = _RoadWriter(features, f"syn:{seed}/road{r}", ref, theta)
        lane_ids = {}
        side_sign = {"right": -1.0, "left": 1.0}
        outer = {}
        shoulders = {"left": 0.0, "right": 0.0, "left_one_way": rng.uniform(*conv.shoulder_m) if one_way else 0.0}
        for side in ("right", "left"):
            widths = _lane_widths(counts[side], width, taper)
            sign = side_sign[side]
            bounds = np.concatenate([np.zeros((1, n)), np.cumsum(widths, axis=0)]) if len(widths) else np.zeros((1, n))
            outer[side] = sign * bounds[-1]
            for k in range(len(widths)):
                lane_ids[(side, k)] = f"syn:{seed}/road{r}/{side}{k + 1}"
                full = widths[k] >= width - 1e-9
                centre = sign * 0.5 * (bounds[k] + bounds[k + 1])
                for a, b in _runs(full):
                    # Left-side lanes carry traffic against the reference direction.
                    writer.add(centre, a, b, reverse=(side == "left"), layer="lane_centerline", kind="lane",
                               pattern="none", lane_id=lane_ids[(side, k)])
            # Lane lines between lane k and k+1, where both are at full width.
            for k in range(len(widths) - 1):
                exists = (widths[k] >= width - 1e-9) & (widths[k + 1] >= width - 1e-9)
                solid = rng.random() < conv.solid_lane_line_probability
                patterns = _pattern_stretches(n, "solid" if solid else "dashed", conv, rng)
                inner, outer_id = lane_ids[(side, k)], lane_ids[(side, k + 1)]
                left_id, right_id = (inner, outer_id) if side == "right" else (outer_id, inner)
                _add_marking(writer, sign * bounds[k + 1], exists, patterns, "white", "lane_line", conv, left_id, right_id)
            # Edge line at the outer boundary, then the road border beyond the shoulder.
            if counts[side].max() > 0:
                present = bounds[-1] > 0
                if rng.random() < conv.edge_line_probability:
                    patterns = _pattern_stretches(n, "solid", conv, rng)
                    outermost = lane_ids[(side, len(widths) - 1)]
                    left_id, right_id = (outermost, None) if side == "right" else (None, outermost)
                    _add_marking(writer, sign * bounds[-1], present, patterns, "white", "edge_line", conv,
                                 left_id, right_id)
                shoulder = rng.uniform(*conv.shoulder_m)
                shoulders[side] = shoulder
                writer.add(sign * (bounds[-1] + shoulder), 0, n - 1, layer="road_edge", kind="road_border",
                           pattern="none")
        # Asphalt: closed outlines between the two road borders, in strips so each stays local.
        left_border = outer["left"] + shoulders["left"]
        right_border = outer["right"] - shoulders["right"]
        if one_way:
            left_border = np.full(n, shoulders["left_one_way"])
        for a in range(0, n - 1, SURFACE_STRIP):
            b = min(a + SURFACE_STRIP, n - 1)
            left = writer.curve(left_border, a, b)
            right = writer.curve(right_border, a, b)[::-1]
            ring = np.concatenate([left, right, left[:1]])
            writer.count += 1
            features.add(ring, feature_id=f"{writer.prefix}/{writer.count:04d}", layer="road_surface", kind="surface",
                         pattern="none", color="other")
        # Centre line (two-way) or the left edge (one-way) at offset 0.
        zero = np.zeros(n)
        if one_way:
            _add_marking(writer, zero, np.ones(n, bool), _pattern_stretches(n, "solid", conv, rng), "white",
                         "edge_line", conv, None, lane_ids.get(("right", 0)))
            writer.add(zero + shoulders["left_one_way"], 0, n - 1, layer="road_edge", kind="road_border",
                       pattern="none")
        else:
            styles = list(conv.center_line_styles)
            p = np.array([conv.center_line_styles[k] for k in styles], dtype=float)
            style = styles[int(rng.choice(len(styles), p=p / p.sum()))]
            color, pattern = style.split("_", 1)
            patterns = _pattern_stretches(n, pattern, conv, rng)
            _add_marking(writer, zero, np.ones(n, bool), patterns, color, "center_line", conv,
                         lane_ids.get(("left", 0)), lane_ids.get(("right", 0)))
    return features
