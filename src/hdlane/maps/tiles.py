"""The canonical HD-map tile format (GeoParquet of 3D polylines in one local ENU frame).

A map is a folder::

    tiles/manifest.json          schema version, map frame, source, tile size, one entry per tile
    tiles/x{ix}_y{iy}.parquet    one row per polyline *piece* inside that grid cell

Each row: ``geometry`` (WKB LineString Z, metres in the map frame), ``layer``, ``feature_id``,
``piece_index``, ``s_start_m``, ``kind``, ``pattern``, ``color``, ``width_m``, ``dash_length_m``,
``gap_length_m``, ``dash_phase_m``, ``lane_id``, ``left_lane_id``, ``right_lane_id``,
``successor_ids``, ``predecessor_ids``, ``source_tags`` (see ``TILE_SCHEMA``). A feature is split
where its segments change grid cell (a segment belongs to the cell of its midpoint), and
consecutive pieces share their boundary vertex, so readers reassemble features exactly.
``pattern`` reads left to right looking along the stored polyline. A ``road_surface`` feature is the
closed outline of a piece of drivable asphalt (first vertex repeated last), used by the renderer.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import shapely

from ..core.errors import InputError
from ..core.io import atomic_dir, dumps_json, read_json

SCHEMA_VERSION = "1.0"
LAYERS = ("marking", "lane_centerline", "road_edge", "road_surface")
KINDS = ("lane_line", "center_line", "edge_line", "stop_line", "crosswalk", "guide_line", "curb",
         "road_border", "virtual", "lane", "surface", "other")
PATTERNS = ("solid", "dashed", "solid_solid", "dashed_dashed", "solid_dashed", "dashed_solid", "dotted", "none")
COLORS = ("white", "yellow", "blue", "other")

TILE_SCHEMA = pa.schema([
    ("geometry", pa.binary()),
    ("layer", pa.string()),
    ("feature_id", pa.string()),
    ("piece_index", pa.int32()),
    ("s_start_m", pa.float64()),
    ("kind", pa.string()),
    ("pattern", pa.string()),
    ("color", pa.string()),
    ("width_m", pa.float32()),
    ("dash_length_m", pa.float32()),
    ("gap_length_m", pa.float32()),
    ("dash_phase_m", pa.float32()),
    ("lane_id", pa.string()),
    ("left_lane_id", pa.string()),
    ("right_lane_id", pa.string()),
    ("successor_ids", pa.list_(pa.string())),
    ("predecessor_ids", pa.list_(pa.string())),
    ("source_tags", pa.string()),
])
ATTRIBUTE_COLUMNS = [f.name for f in TILE_SCHEMA if f.name not in ("geometry", "piece_index", "s_start_m")]
_DEFAULTS: dict[str, Any] = {
    "kind": "lane_line", "pattern": "solid", "color": "white", "width_m": 0.15,
    "dash_length_m": None, "gap_length_m": None, "dash_phase_m": None, "lane_id": None,
    "left_lane_id": None, "right_lane_id": None, "successor_ids": None, "predecessor_ids": None,
    "source_tags": None,
}


@dataclass
class MapFeatures:
    """Whole (reassembled) features of a map: one attribute record and one (n, 3) array each."""

    records: list[dict[str, Any]] = field(default_factory=list)
    coords: list[np.ndarray] = field(default_factory=list)
    frame: dict[str, Any] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)

    def add(self, coords: np.ndarray, **attrs: Any) -> None:
        record = dict(_DEFAULTS)
        record.update(attrs)
        self.records.append(record)
        self.coords.append(np.asarray(coords, dtype=np.float64))

    def __len__(self) -> int:
        return len(self.records)

    def select(self, keep: Iterable[bool]) -> "MapFeatures":
        keep = list(keep)
        return MapFeatures([r for r, k in zip(self.records, keep) if k], [c for c, k in zip(self.coords, keep) if k],
                           self.frame, self.source)

    def column(self, name: str) -> list[Any]:
        return [r[name] for r in self.records]


def validate_feature(record: dict[str, Any], coords: np.ndarray, where: str) -> None:
    """Raise InputError (naming ``where``) if a feature breaks the tile schema."""
    fid = record.get("feature_id")
    label = f"feature '{fid}'"
    if not fid:
        raise InputError(where, "a feature has an empty feature_id")
    for name, allowed in (("layer", LAYERS), ("kind", KINDS), ("pattern", PATTERNS), ("color", COLORS)):
        if record.get(name) not in allowed:
            raise InputError(where, f"{label}: {name} '{record.get(name)}' is not one of {', '.join(allowed)}")
    width = record.get("width_m")
    if width is None or not np.isfinite(width) or width <= 0:
        raise InputError(where, f"{label}: width_m must be a positive number, got {width}")
    if coords.ndim != 2 or coords.shape[1] != 3:
        raise InputError(where, f"{label}: geometry must be 3D (LineString Z)")
    if not np.isfinite(coords).all():
        raise InputError(where, f"{label}: geometry has non-finite coordinates")
    if len(coords) < 2 or np.all(np.linalg.norm(coords - coords[0], axis=1) == 0):
        raise InputError(where, f"{label}: geometry needs at least 2 distinct vertices")
    if np.abs(coords[:, 2]).max() > 10000:
        raise InputError(where, f"{label}: z of {np.abs(coords[:, 2]).max():.0f} m is implausible for a local frame")


def _split_by_cell(coords: np.ndarray, tile_size: float) -> list[tuple[tuple[int, int], int, np.ndarray]]:
    mid = 0.5 * (coords[1:, :2] + coords[:-1, :2])
    cells = np.floor(mid / tile_size).astype(np.int64)
    change = np.nonzero(np.any(cells[1:] != cells[:-1], axis=1))[0] + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(cells)]])
    return [((int(cells[s, 0]), int(cells[s, 1])), int(s), coords[s:e + 1]) for s, e in zip(starts, ends)]


def write_tiles(out_dir: str | Path, features: MapFeatures, tile_size_m: float) -> dict[str, Any]:
    """Validate ``features`` and write them as a tile folder; returns the manifest."""
    out_dir = Path(out_dir)
    if tile_size_m <= 0:
        raise InputError("tile_size_m", f"must be positive, got {tile_size_m}")
    if not features.frame:
        raise InputError(out_dir, "map frame (origin) is not set")
    rows: dict[tuple[int, int], list[dict[str, Any]]] = {}
    order = sorted(range(len(features)), key=lambda i: features.records[i]["feature_id"])
    seen: set[str] = set()
    for i in order:
        record, coords = features.records[i], features.coords[i]
        validate_feature(record, coords, str(out_dir))
        if record["feature_id"] in seen:
            raise InputError(out_dir, f"feature_id '{record['feature_id']}' occurs twice")
        seen.add(record["feature_id"])
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(coords, axis=0), axis=1))])
        for piece_index, (cell, start, piece) in enumerate(_split_by_cell(coords, tile_size_m)):
            row = {k: record.get(k) for k in ATTRIBUTE_COLUMNS}
            row.update(geometry=piece, piece_index=piece_index, s_start_m=float(s[start]))
            rows.setdefault(cell, []).append(row)

    manifest_tiles = []
    with atomic_dir(out_dir) as tmp:
        for (ix, iy) in sorted(rows):
            tile_rows = rows[(ix, iy)]
            tile_id = f"x{ix}_y{iy}"
            flat = np.concatenate([r["geometry"] for r in tile_rows])
            owner = np.repeat(np.arange(len(tile_rows)), [len(r["geometry"]) for r in tile_rows])
            geoms = shapely.linestrings(flat, indices=owner)
            wkb = shapely.to_wkb(geoms, output_dimension=3)
            columns = {"geometry": list(wkb)}
            for f in TILE_SCHEMA:
                if f.name != "geometry":
                    columns[f.name] = [r[f.name] for r in tile_rows]
            table = pa.Table.from_pydict(columns, schema=TILE_SCHEMA)
            all_xyz = np.concatenate([r["geometry"] for r in tile_rows])
            geo = {
                "version": "1.1.0", "primary_column": "geometry",
                "columns": {"geometry": {"encoding": "WKB", "geometry_types": ["LineString Z"], "crs": None,
                                         "bbox": [float(v) for v in (*all_xyz[:, :2].min(0), *all_xyz[:, :2].max(0))]}},
            }
            meta = {b"geo": json.dumps(geo).encode(),
                    b"hdlane:frame": json.dumps(features.frame, sort_keys=True).encode(),
                    b"hdlane:schema_version": SCHEMA_VERSION.encode(),
                    b"hdlane:source": json.dumps(features.source, sort_keys=True).encode()}
            table = table.replace_schema_metadata(meta)
            path = tmp / f"{tile_id}.parquet"
            pq.write_table(table, path, compression="zstd")
            manifest_tiles.append({
                "tile_id": tile_id, "ix": ix, "iy": iy,
                "xmin": ix * tile_size_m, "ymin": iy * tile_size_m,
                "xmax": (ix + 1) * tile_size_m, "ymax": (iy + 1) * tile_size_m,
                "n_features": len(tile_rows),
                "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
            })
        manifest = {"schema_version": SCHEMA_VERSION, "frame": features.frame, "source": features.source,
                    "tile_size_m": tile_size_m, "n_features": len(features), "tiles": manifest_tiles}
        (tmp / "manifest.json").write_text(dumps_json(manifest))
    return manifest


def read_manifest(tiles_dir: str | Path) -> dict[str, Any]:
    tiles_dir = Path(tiles_dir)
    path = tiles_dir / "manifest.json"
    if not path.is_file():
        raise InputError(tiles_dir, "not a tile folder (manifest.json missing)")
    manifest = read_json(path)
    for key in ("schema_version", "frame", "tile_size_m", "tiles"):
        if key not in manifest:
            raise InputError(path, f"missing key '{key}'")
    if str(manifest["schema_version"]).split(".")[0] != SCHEMA_VERSION.split(".")[0]:
        raise InputError(path, f"schema version {manifest['schema_version']} is not supported (need {SCHEMA_VERSION})")
    return manifest


def read_tiles(tiles_dir: str | Path, bbox: tuple[float, float, float, float] | None = None,
               verify_checksums: bool = True) -> MapFeatures:
    """Read the tiles (optionally only those whose cell meets ``bbox`` = xmin, ymin, xmax, ymax),
    validate every row and reassemble features from their pieces."""
    tiles_dir = Path(tiles_dir)
    manifest = read_manifest(tiles_dir)
    pieces: dict[str, list[tuple[int, np.ndarray]]] = {}
    records: dict[str, dict[str, Any]] = {}
    for entry in manifest["tiles"]:
        if bbox is not None and (entry["xmax"] < bbox[0] or entry["xmin"] > bbox[2]
                                 or entry["ymax"] < bbox[1] or entry["ymin"] > bbox[3]):
            continue
        path = tiles_dir / f"{entry['tile_id']}.parquet"
        if not path.is_file():
            raise InputError(path, "tile listed in manifest.json is missing")
        if verify_checksums and hashlib.sha256(path.read_bytes()).hexdigest() != entry.get("sha256"):
            raise InputError(path, "checksum does not match manifest.json (file changed or truncated)")
        try:
            table = pq.read_table(path)
        except (pa.ArrowInvalid, OSError) as exc:
            raise InputError(path, f"not a readable Parquet tile ({exc})") from None
        missing = [f.name for f in TILE_SCHEMA if f.name not in table.column_names]
        if missing:
            raise InputError(path, f"missing column(s): {', '.join(missing)}")
        try:
            geoms = shapely.from_wkb(table.column("geometry").to_numpy(zero_copy_only=False))
        except shapely.errors.GEOSException as exc:
            raise InputError(path, f"geometry is not valid WKB ({exc})") from None
        data = table.select([c for c in ATTRIBUTE_COLUMNS + ["piece_index"]]).to_pylist()
        for row_number, (geom, row) in enumerate(zip(geoms, data)):
            if geom is None or shapely.get_type_id(geom) != 1 or not shapely.has_z(geom):
                raise InputError(path, f"row {row_number}: geometry must be a LineString Z")
            coords = shapely.get_coordinates(geom, include_z=True)
            validate_feature(row, coords, f"{path} row {row_number}")
            fid = row["feature_id"]
            pieces.setdefault(fid, []).append((row.pop("piece_index"), coords))
            records.setdefault(fid, row)
    features = MapFeatures(frame=manifest["frame"], source=manifest.get("source", {}))
    for fid in sorted(pieces):
        parts = sorted(pieces[fid], key=lambda p: p[0])
        # A bbox read can miss the middle of a feature; join only consecutive pieces so a
        # gap never becomes a straight shortcut, and name the extra runs after their first piece.
        runs: list[list[tuple[int, np.ndarray]]] = [[parts[0]]]
        for part in parts[1:]:
            if part[0] == runs[-1][-1][0] + 1:
                runs[-1].append(part)
            else:
                runs.append([part])
        for k, run in enumerate(runs):
            coords = np.concatenate([run[0][1]] + [p[1][1:] for p in run[1:]])
            record = dict(records[fid])
            if k:
                record["feature_id"] = f"{fid}#{run[0][0]}"
            features.records.append(record)
            features.coords.append(coords)
    return features
