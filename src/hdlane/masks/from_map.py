"""Lane label masks from an HD map, poses and a camera.

For each pose, the marking features near the vehicle are moved into the vehicle frame and
ranked by their lateral offset at a look-ahead distance; the nearest ``max_left`` on the left
and ``max_right`` on the right become *lane slots* numbered left to right (with 2 + 2 slots:
1 = second left, 2 = ego left, 3 = ego right, 4 = second right, as CULane's labels). Features of
one lane boundary (stretches of different pattern) are merged into one lane. Each lane is
clipped to the camera frustum, projected (with distortion), and written as

* a PNG mask at the training resolution (0 background, 1..4 slots, ``line_width_px`` thick),
* one row in ``lanes.parquet``: the x of the lane at ``n_rows`` fixed mask rows (NaN where the
  lane is not visible) plus the frame's pose, and
* a CULane ``.lines.txt`` in the camera's own resolution (points every 10 rows from the bottom), and
* optionally (``attributes``), an attribute map beside the mask: the same lane lines, each pixel the
  class of its marking (:data:`hdlane.maps.markings.ATTRIBUTE_NAMES`: white / yellow x solid / dashed /
  double), drawn only where the line is painted — a dashed line has its gaps where the map's dash
  length, gap and phase put them along the feature, as the renderer paints it. The slot mask does
  not change (the detector's labels stay continuous lanes).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pyarrow as pa
from scipy.spatial import cKDTree

from ..core.errors import InputError
from ..core.io import atomic_dir, read_table, write_table
from ..core.schema import from_mapping
from ..labels import culane_label_rows
from ..maps.markings import attribute_class, painted_stretches
from ..maps.tiles import MapFeatures
from ..world.camera import Camera, clip_polyline
from ..world.geometry import polyline_lengths, resample_polyline, vertex_runs
from ..world.poses import Poses

VERTEX_SPACING_M = 1.0  # dense enough that a radius query finds every nearby segment


@dataclass(frozen=True)
class MaskSpec:
    width: int = 384
    height: int = 128
    line_width_px: int = 4
    lookahead_m: float = 12.0
    max_left: int = 2
    max_right: int = 2
    near_m: float = 1.0
    max_range_m: float = 80.0
    kinds: tuple[str, ...] = ("lane_line", "center_line", "edge_line")
    include_unpainted: bool = False
    max_heading_deg: float = 30.0
    max_lateral_m: float = 10.0
    merge_distance_m: float = 0.8
    n_rows: int = 50
    row_top: float = 0.3
    culane_row_step: int = 10
    attributes: bool = True

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "MaskSpec":
        spec = from_mapping(cls, data, "masks")
        if spec.width <= 0 or spec.height <= 0:
            raise InputError("masks.width/height", "must be positive")
        if spec.line_width_px <= 0:
            raise InputError("masks.line_width_px", f"must be positive, got {spec.line_width_px}")
        if spec.max_left + spec.max_right > 254:
            raise InputError("masks.max_left/max_right", "too many slots for an 8-bit mask")
        return spec

    @property
    def n_slots(self) -> int:
        return self.max_left + self.max_right

    def sample_rows(self) -> np.ndarray:
        """Mask rows (float pixel centres) at which lanes are sampled, top to bottom."""
        return np.linspace(self.row_top * (self.height - 1), self.height - 1, self.n_rows)


@dataclass
class FrameLanes:
    frame_id: str
    mask: np.ndarray  # (H, W) uint8
    slots: list[int]
    lane_x: list[np.ndarray]  # per lane: x at spec.sample_rows() in mask pixels (NaN = not visible)
    feature_ids: list[list[str]]
    curvature: list[float]
    culane: list[list[tuple[float, int]]]  # per lane: (x, y) in camera pixels
    attributes: np.ndarray | None = None  # (H, W) uint8 attribute classes, when MaskSpec.attributes


class MarkingIndex:
    """The map's lane-boundary markings, densified and indexed by a 2D k-d tree."""

    def __init__(self, features: MapFeatures, spec: MaskSpec):
        keep = [r["layer"] == "marking" and r["kind"] in spec.kinds and (spec.include_unpainted or r["pattern"] != "none")
                for r in features.records]
        kept = features.select(keep)
        self.feature_ids = kept.column("feature_id")
        self.records = list(kept.records)
        points, owner, arclength = [], [], []
        for i, coords in enumerate(kept.coords):
            dense = resample_polyline(coords, VERTEX_SPACING_M)
            points.append(dense)
            owner.append(np.full(len(dense), i, dtype=np.int64))
            arclength.append(polyline_lengths(dense))  # as the renderer measures it, for the dashes
        self.points = np.concatenate(points) if points else np.zeros((0, 3))
        self.owner = np.concatenate(owner) if owner else np.zeros(0, dtype=np.int64)
        self.arclength = np.concatenate(arclength) if arclength else np.zeros(0)
        self.tree = cKDTree(self.points[:, :2]) if len(self.points) else None

    def nearby_runs(self, xy: np.ndarray, radius: float) -> list[tuple[int, np.ndarray]]:
        """(feature index, vertex indices) runs of consecutive vertices within ``radius``."""
        return [(int(self.owner[run[0]]), run) for run in vertex_runs(self.tree, self.owner, xy, radius)
                if len(run) >= 2]


def _lane_run(pts: np.ndarray, spec: MaskSpec) -> tuple[float, bool, np.ndarray] | None:
    """Anchor a marking run (vehicle frame) at the look-ahead distance and keep only the part of it
    that runs along the vehicle's direction.

    Returns (lateral offset y at the anchor, whether the run actually crosses the look-ahead
    distance, the trimmed run ordered away from the vehicle), or None when no part of the run is
    ahead and roughly parallel to the vehicle. If the run does not reach the look-ahead distance,
    its parallel vertex ahead nearest to that distance anchors it (a lane line that starts or ends
    in view). From the anchor the run is followed in both directions until its heading departs
    by more than ``max_heading_deg``, so a marking that turns into a side street or crosses the
    road is cut where it turns, as a human labeller would.
    """
    if pts[-1, 0] < pts[0, 0]:
        pts = pts[::-1]
    x, y = pts[:, 0], pts[:, 1]
    dx, dy = np.diff(x), np.diff(y)
    parallel = (np.degrees(np.abs(np.arctan2(dy, dx))) < spec.max_heading_deg) & (dx > 0)
    d = spec.lookahead_m
    crosses = parallel & (x[:-1] <= d) & (x[1:] >= d)
    if crosses.any():
        cand = np.nonzero(crosses)[0]
        ys = y[cand] + (d - x[cand]) / dx[cand] * dy[cand]
        k = int(np.argmin(np.abs(ys)))
        seg, offset, crossed = int(cand[k]), float(ys[k]), True
    else:
        ok = parallel & (x[1:] >= spec.near_m) & (x[:-1] <= spec.max_range_m)
        if not ok.any():
            return None
        cand = np.nonzero(ok)[0]
        mid = 0.5 * (x[cand] + x[cand + 1])
        seg = int(cand[np.argmin(np.abs(mid - d))])
        offset, crossed = float(0.5 * (y[seg] + y[seg + 1])), False
    last = seg
    while last + 1 < len(parallel) and parallel[last + 1]:
        last += 1
    first = seg
    while first - 1 >= 0 and parallel[first - 1]:
        first -= 1
    return offset, crossed, pts[first:last + 2]


def lane_curvature(runs: list[tuple[int, np.ndarray]], near_m: float, far_m: float = 60.0) -> float:
    """Signed curvature (1/m, > 0 bending left) of a lane near the vehicle: a quadratic
    y = a + b x + c x^2 fitted to its vehicle-frame points between ``near_m`` and ``far_m``."""
    pts = np.concatenate([p for _, p in runs])
    pts = pts[(pts[:, 0] >= near_m) & (pts[:, 0] <= far_m)]
    if len(pts) < 5 or np.ptp(pts[:, 0]) < 10.0:
        return float("nan")
    c, b, _ = np.polyfit(pts[:, 0], pts[:, 1], 2)
    return float(2 * c / (1 + b * b) ** 1.5)


def _x_at_rows(pieces: list[tuple[np.ndarray, np.ndarray]], rows: np.ndarray, width: float) -> np.ndarray:
    """x where a projected lane crosses each row: on the nearest (smallest depth) segment that
    spans the row; NaN where no segment does or the crossing is outside [0, width)."""
    if not pieces:
        return np.full(len(rows), np.nan)
    uv = [p[0] for p in pieces]
    depth = [p[1] for p in pieces]
    u0 = np.concatenate([a[:-1, 0] for a in uv]); u1 = np.concatenate([a[1:, 0] for a in uv])
    v0 = np.concatenate([a[:-1, 1] for a in uv]); v1 = np.concatenate([a[1:, 1] for a in uv])
    dep = np.concatenate([0.5 * (d[:-1] + d[1:]) for d in depth])
    lo, hi = np.minimum(v0, v1), np.maximum(v0, v1)
    span = (lo[:, None] <= rows[None, :]) & (rows[None, :] <= hi[:, None]) & (hi > lo)[:, None]
    cost = np.where(span, dep[:, None], np.inf)
    j = np.argmin(cost, axis=0)
    ok = np.isfinite(cost[j, np.arange(len(rows))])
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (rows - v0[j]) / (v1[j] - v0[j])
        x = u0[j] + t * (u1[j] - u0[j])
    x = np.where(ok, x, np.nan)
    x[(x < 0) | (x >= width)] = np.nan
    return x


class MaskProjector:
    def __init__(self, features: MapFeatures, camera: Camera, spec: MaskSpec):
        self.camera, self.spec = camera, spec
        self.index = MarkingIndex(features, spec)
        self.planes = camera.clip_planes(spec.near_m, spec.max_range_m)
        self.scale = np.array([spec.width / camera.width, spec.height / camera.height])
        self.rows = spec.sample_rows()
        self.culane_rows = culane_label_rows(camera.height, spec.culane_row_step)

    def select_lanes(self, rotation: np.ndarray, translation: np.ndarray) -> list[tuple[int, list[tuple[int, np.ndarray]]]]:
        """Slots and the (feature, vehicle-frame points) runs of each chosen lane; each run's
        points carry the feature's arc length of the vertex as a fourth column."""
        spec = self.spec
        candidates = []  # (offset, crosses, feature, pts_vehicle)
        for feature, run in self.index.nearby_runs(translation[:2], spec.max_range_m + spec.lookahead_m):
            pts = np.column_stack([(self.index.points[run] - translation) @ rotation, self.index.arclength[run]])
            found = _lane_run(pts, spec)
            if found is not None and abs(found[0]) <= spec.max_lateral_m:
                candidates.append((found[0], found[1], feature, found[2]))
        # Merge runs whose offsets are within merge_distance: one lane boundary in several stretches.
        candidates.sort(key=lambda c: (c[0], c[2]))
        lanes: list[dict[str, Any]] = []
        for offset, crosses, feature, pts in candidates:
            if lanes and abs(offset - lanes[-1]["ref"]) < spec.merge_distance_m:
                lane = lanes[-1]
                lane["runs"].append((feature, pts))
                if crosses and not lane["crosses"]:
                    lane["offset"], lane["crosses"] = offset, True
            else:
                lanes.append({"offset": offset, "ref": offset, "crosses": crosses, "runs": [(feature, pts)]})
        left = sorted([l for l in lanes if l["offset"] > 0], key=lambda l: l["offset"])[:spec.max_left]
        right = sorted([l for l in lanes if l["offset"] <= 0], key=lambda l: -l["offset"])[:spec.max_right]
        chosen = [(spec.max_left - rank, lane["runs"]) for rank, lane in enumerate(left)]
        chosen += [(spec.max_left + 1 + rank, lane["runs"]) for rank, lane in enumerate(right)]
        return sorted(chosen, key=lambda c: c[0])

    def project_runs(self, runs: list[tuple[int, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Vehicle-frame runs -> clipped, projected pieces: (uv in camera pixels, depth)."""
        out = []
        for _, pts in runs:
            cam = self.camera.vehicle_to_camera(pts[:, :3])
            for piece in clip_polyline(cam, self.planes):
                out.append((self.camera.project(piece), piece[:, 2]))
        return out

    def camera_lanes(self, rotation: np.ndarray, translation: np.ndarray, rows: np.ndarray
                     ) -> list[tuple[int, np.ndarray, float]]:
        """Lanes in the camera's own pixels: (slot, x at ``rows`` (NaN = not visible), curvature)."""
        out = []
        for slot, runs in self.select_lanes(rotation, translation):
            pieces = self.project_runs(runs)
            if not pieces:
                continue
            xs = _x_at_rows(pieces, np.asarray(rows, float), self.camera.width)
            if np.isfinite(xs).sum() >= 2:
                out.append((slot, xs, lane_curvature(runs, self.spec.near_m)))
        return out

    def frame(self, frame_id: str, rotation: np.ndarray, translation: np.ndarray) -> FrameLanes:
        import cv2

        spec = self.spec
        mask = np.zeros((spec.height, spec.width), dtype=np.uint8)
        attributes = np.zeros_like(mask) if spec.attributes else None
        slots, lane_x, fids, curv, culane = [], [], [], [], []
        for slot, runs in self.select_lanes(rotation, translation):
            pieces = self.project_runs(runs)
            if not pieces:
                continue
            scaled = [(uv * self.scale, d) for uv, d in pieces]
            x_rows = _x_at_rows(scaled, self.rows, spec.width)
            if np.isnan(x_rows).all():
                continue
            polylines = [np.round(uv * 8).astype(np.int32).reshape(-1, 1, 2) for uv, _ in scaled]
            cv2.polylines(mask, polylines, False, int(slot), thickness=spec.line_width_px, lineType=cv2.LINE_8, shift=3)
            xc = _x_at_rows(pieces, self.culane_rows, self.camera.width)
            slots.append(slot)
            lane_x.append(x_rows)
            fids.append(sorted({self.index.feature_ids[f] for f, _ in runs}))
            curv.append(lane_curvature(runs, spec.near_m))
            culane.append([(float(x), int(y)) for x, y in zip(xc, self.culane_rows) if np.isfinite(x)])
            if attributes is not None:
                self._draw_attributes(attributes, runs)
        return FrameLanes(frame_id, mask, slots, lane_x, fids, curv, culane, attributes)

    def _draw_attributes(self, attributes: np.ndarray, runs: list[tuple[int, np.ndarray]]) -> None:
        """Each run's painted stretches, in its marking's attribute class, with the mask's line width."""
        import cv2

        for feature, pts in runs:
            record = self.index.records[feature]
            value = attribute_class(record)
            if pts[-1, 3] < pts[0, 3]:
                pts = pts[::-1]
            s = pts[:, 3]
            pieces = []
            for a, b in painted_stretches(record, s):
                ss = np.concatenate([[a], s[(s > a) & (s < b)], [b]])
                pieces.append((feature, np.stack([np.interp(ss, s, pts[:, j]) for j in range(4)], 1)))
            for uv, _ in self.project_runs(pieces):
                poly = np.round(uv * self.scale * 8).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(attributes, [poly], False, value, thickness=self.spec.line_width_px,
                              lineType=cv2.LINE_8, shift=3)


def format_culane_lines(lanes: Iterable[list[tuple[float, int]]]) -> str:
    """CULane ``.lines.txt`` text: one lane per line, ``x y`` pairs, each line ending with a space."""
    out = []
    for points in lanes:
        if len(points) >= 2:
            out.append("".join(f"{x:.3f} {y} " for x, y in points))
    return "".join(line + "\n" for line in out)


LANES_SCHEMA = pa.schema([
    ("frame_id", pa.string()), ("slot", pa.int8()), ("lane_x", pa.list_(pa.float32())),
    ("n_visible", pa.int16()), ("curvature_per_m", pa.float64()), ("feature_ids", pa.list_(pa.string())),
    ("pose_x", pa.float64()), ("pose_y", pa.float64()), ("pose_z", pa.float64()),
    ("pose_qw", pa.float64()), ("pose_qx", pa.float64()), ("pose_qy", pa.float64()), ("pose_qz", pa.float64()),
])
FRAMES_SCHEMA = pa.schema([
    ("frame_id", pa.string()), ("n_lanes", pa.int8()), ("slots", pa.list_(pa.int8())),
    ("mask", pa.string()), ("lines", pa.string()),
])


def chunk_slice(n_items: int, n_chunks: int, chunk: int) -> slice:
    """Contiguous, balanced slice of ``n_items`` for ``chunk`` of ``n_chunks``."""
    if not 0 <= chunk < n_chunks:
        raise InputError("chunk", f"{chunk} is not in 0..{n_chunks - 1}")
    return slice(chunk * n_items // n_chunks, (chunk + 1) * n_items // n_chunks)


def lanes_metadata(spec: MaskSpec, camera_width: int, camera_height: int) -> dict[str, Any]:
    """Metadata of the lanes and frames tables: sample rows, mask size, the pixel size the
    ``.lines.txt`` are in, slot count."""
    return {"hdlane:rows": [float(r) for r in spec.sample_rows()], "hdlane:mask_width": spec.width,
            "hdlane:mask_height": spec.height, "hdlane:camera_width": camera_width,
            "hdlane:camera_height": camera_height, "hdlane:n_slots": spec.n_slots}


def render_mask_chunk(features: MapFeatures, poses: Poses, camera: Camera, spec: MaskSpec, out_dir: str | Path,
                      progress: bool = True) -> tuple[int, int]:
    """Write masks, ``.lines.txt`` files, ``lanes.parquet`` and ``frames.parquet`` for ``poses``
    into ``out_dir`` (atomically, as a whole folder). Returns (frames, lanes)."""
    from ..core.io import write_png

    projector = MaskProjector(features, camera, spec)
    lane_rows: dict[str, list] = {f.name: [] for f in LANES_SCHEMA}
    frame_rows: dict[str, list] = {f.name: [] for f in FRAMES_SCHEMA}
    rotations = poses.rotation
    attribute_paths: list[str] = []
    with atomic_dir(out_dir) as tmp:
        for i, fid in enumerate(poses.frame_ids):
            result = projector.frame(fid, rotations[i], poses.translation[i])
            write_png(tmp / f"{fid}.png", result.mask)
            if result.attributes is not None:
                write_png(tmp / f"{fid}.attributes.png", result.attributes)
                attribute_paths.append(f"{fid}.attributes.png")
            (tmp / f"{fid}.lines.txt").write_text(format_culane_lines(result.culane))
            frame_rows["frame_id"].append(fid)
            frame_rows["n_lanes"].append(len(result.slots))
            frame_rows["slots"].append(result.slots)
            frame_rows["mask"].append(f"{fid}.png")
            frame_rows["lines"].append(f"{fid}.lines.txt")
            for slot, xs, feats, lane_curv in zip(result.slots, result.lane_x, result.feature_ids, result.curvature):
                lane_rows["frame_id"].append(fid)
                lane_rows["slot"].append(slot)
                lane_rows["lane_x"].append(xs.astype(np.float32))
                lane_rows["n_visible"].append(int(np.isfinite(xs).sum()))
                lane_rows["feature_ids"].append(feats)
                lane_rows["curvature_per_m"].append(lane_curv)
                for k, col in enumerate(("pose_x", "pose_y", "pose_z")):
                    lane_rows[col].append(float(poses.translation[i, k]))
                for k, col in enumerate(("pose_qw", "pose_qx", "pose_qy", "pose_qz")):
                    lane_rows[col].append(float(poses.quaternion[i, k]))
            if progress and (i + 1) % 200 == 0:
                print(f"masks: {i + 1}/{len(poses)} frames", flush=True)
        meta = lanes_metadata(spec, camera.width, camera.height)
        write_table(tmp / "lanes.parquet", pa.Table.from_pydict(lane_rows, schema=LANES_SCHEMA), meta)
        frames = pa.Table.from_pydict(frame_rows, schema=FRAMES_SCHEMA)
        if spec.attributes:  # the column exists only when the maps do, so masks without them stay as they were
            frames = frames.append_column("attributes", pa.array(attribute_paths, pa.string()))
        write_table(tmp / "frames.parquet", frames, meta)
    return len(poses), len(lane_rows["frame_id"])


def merge_chunks(chunk_dirs: list[str | Path], lanes_out: str | Path, frames_out: str | Path) -> None:
    """Concatenate per-chunk tables; mask/lines paths become relative to the merged tables' folder."""
    import pyarrow.compute as pc

    base = Path(frames_out).parent
    lanes, frames = [], []
    meta = None
    for chunk in chunk_dirs:
        chunk = Path(chunk)
        lt = read_table(chunk / "lanes.parquet")
        ft = read_table(chunk / "frames.parquet")
        rel = Path(chunk).resolve().relative_to(base.resolve()) if Path(chunk).resolve().is_relative_to(base.resolve()) \
            else Path(chunk).resolve()
        for col in [c for c in ("mask", "lines", "attributes") if c in ft.column_names]:
            ft = ft.set_column(ft.column_names.index(col), col, pc.binary_join_element_wise(str(rel), ft[col], "/"))
        lanes.append(lt)
        frames.append(ft)
        meta = meta or lt.schema.metadata
    lanes_t = pa.concat_tables(lanes).replace_schema_metadata(meta)
    frames_t = pa.concat_tables(frames).replace_schema_metadata(meta)
    write_table(lanes_out, lanes_t)
    write_table(frames_out, frames_t)


def masks_for_chunk(tiles_dir: str | Path, poses_path: str | Path, camera_path: str | Path, spec: dict[str, Any],
                    n_chunks: int, chunk: int, out_dir: str | Path) -> tuple[int, int]:
    """The masks stage for one chunk of frames: load only the tiles the chunk can see."""
    from ..maps.tiles import read_tiles
    from ..world.poses import load_poses

    mask_spec = MaskSpec.from_dict(spec)
    camera = Camera.load(camera_path)
    poses = load_poses(poses_path)
    part = poses.subset(np.arange(len(poses))[chunk_slice(len(poses), n_chunks, chunk)])
    if len(part):
        reach = mask_spec.max_range_m + mask_spec.lookahead_m + 5.0
        lo, hi = part.translation[:, :2].min(0) - reach, part.translation[:, :2].max(0) + reach
        features = read_tiles(tiles_dir, bbox=(lo[0], lo[1], hi[0], hi[1]))
    else:
        features = MapFeatures()
    return render_mask_chunk(features, part, camera, mask_spec, out_dir)
