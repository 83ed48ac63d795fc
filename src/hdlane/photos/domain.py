"""Photos of a domain: the source photos (paired with the masks) and the target benchmarks.

Three steps, each a rule:

1. :func:`plan_photos` decides, per frame, its split, its category (CULane test split), its style
   (drawn from the domain's distribution, with the category's overrides) and its ground truth in
   the camera's own pixels, and writes ``plan.parquet``. Nothing random happens later.
2. :func:`render_chunk` renders one fixed shard of the plan.
3. :func:`assemble_culane` / :func:`assemble_tusimple` / :func:`assemble_source` write the real
   dataset layouts (through :mod:`hdlane.datasets`) or the source photo index.

CULane categories are made by what defines them: ``crowd`` by many vehicles, ``night`` by night
lighting, ``hlight`` by dazzling lights, ``shadow`` by strong cast shadows, ``noline`` by worn-out
paint (the lanes are still labelled, as in CULane), ``arrow`` by road arrows, ``curve`` by the most
curved frames of the world, ``cross`` by a junction ahead (no GT lanes, as in CULane).
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from ..core.errors import InputError
from ..core.io import atomic_dir, not_a_file, read_dataframe, read_image, read_table, write_jpeg, write_png, write_table
from ..datasets import culane as culane_ds
from ..datasets.tusimple import TuSimpleFrame, write_labels
from ..labels import SLOTS, TUSIMPLE_GT_SLOTS, TUSIMPLE_H_SAMPLES, culane_label_rows, tusimple_label_rows
from ..maps.tiles import read_tiles
from ..masks.from_map import MaskProjector, MaskSpec, chunk_slice
from ..world.camera import Camera
from ..world.poses import load_poses
from .render import SceneRenderer
from .style import Style, StyleSpace, sample_style, session_frame_style, session_lengths

CATEGORY_STYLE = {
    "normal": {"lighting": {"day": 0.7, "overcast": 0.3}, "vehicles": (0, 2), "glare_probability": 0.0,
               "arrow_probability": 0.0, "shadow_probability": 0.0},
    "crowd": {"vehicles": (5, 9)},
    "hlight": {"lighting": {"night": 0.6, "dusk": 0.4}, "glare_probability": 1.0},
    "shadow": {"lighting": {"day": 1.0}, "shadow_probability": 1.0, "shadow_strength": (0.45, 0.7), "shadows": (3, 6)},
    "noline": {"marking_fade": (0.85, 0.97)},
    "arrow": {"arrow_probability": 1.0},
    "curve": {"lighting": {"day": 0.7, "overcast": 0.3}},
    "cross": {},
    "night": {"lighting": {"night": 1.0}},
}
STYLE_FIELDS = [f.name for f in fields(Style)]
OCCLUDERS_SUFFIX = ".occluders.png"  # beside each rendered source photo: where vehicles hide the road


def _space(base: dict[str, Any], category: str | None) -> StyleSpace:
    data = dict(base)
    if category:
        data.update({k: list(v) if isinstance(v, tuple) else v for k, v in CATEGORY_STYLE[category].items()})
    return StyleSpace.from_dict(data)


def _category_counts(n: int, weights: dict[str, float]) -> dict[str, int]:
    names = [c for c in culane_ds.CATEGORIES if weights.get(c, 0) > 0]
    if n < len(names):
        raise InputError("benchmark.n_test", f"{n} test frames cannot cover {len(names)} categories")
    w = np.array([weights[c] for c in names], float)
    counts = np.maximum(1, np.floor(n * w / w.sum()).astype(int))
    while counts.sum() > n:
        counts[np.argmax(counts)] -= 1
    order = np.argsort(-w)
    k = 0
    while counts.sum() < n:
        counts[order[k % len(order)]] += 1
        k += 1
    return dict(zip(names, counts.tolist()))


def plan_photos(domain: dict[str, Any], tiles_dir: str | Path, poses_path: str | Path, camera_path: str | Path,
                out_plan: str | Path, mask_spec: dict[str, Any]) -> dict[str, int]:
    """Write the frame plan of a domain; returns frames per split."""
    kind = domain["kind"]
    seed = int(domain["seed"])
    rng = np.random.default_rng([seed, 2])
    poses = load_poses(poses_path)
    camera = Camera.load(camera_path)
    base_style = domain["render"]["style"]
    rows: list[dict[str, Any]] = []

    def add(i: int, split: str, category: str, style: Style, gt: Any, curvature: float, slots=(),
            session: int = -1) -> None:
        row = {"frame_id": poses.frame_ids[i], "split": split, "category": category, "pose_index": i,
               "curvature_per_m": curvature, "gt": json.dumps(gt), "slots": json.dumps([int(s) for s in slots]),
               "session": session}
        row.update({f"style_{k}": v for k, v in style.record().items()})
        rows.append(row)

    if kind == "source":
        space = _space(base_style, None)
        sessions = domain["render"].get("sessions")
        if sessions is None:  # every frame on its own (session -1)
            for i in range(len(poses)):
                add(i, "train", "", sample_style(space, rng), None, float("nan"))
        else:
            # Poses are in drive order (frame ids follow the route), so a session is a contiguous stretch.
            jitter = float(domain["render"].get("session_jitter", 0.1))
            i = 0
            for session, length in enumerate(session_lengths(len(poses), int(sessions), rng)):
                look = sample_style(space, rng)
                for _ in range(length):
                    add(i, "train", "", session_frame_style(look, space, rng, jitter), None, float("nan"),
                        session=session)
                    i += 1
        write_table(out_plan, pd.DataFrame(rows).pipe(pa.Table.from_pandas, preserve_index=False),
                    {"hdlane:kind": kind, "hdlane:sessions": sessions})
        return {"train": len(rows)}

    bench = domain["benchmark"]
    features = read_tiles(tiles_dir)
    gt_slots = SLOTS if kind == "culane" else TUSIMPLE_GT_SLOTS
    # The config's masks are the models' slots (the schema holds them there); a benchmark's ground
    # truth keeps the lanes its dataset annotates (TuSimple: up to 2 + 3).
    label_spec = replace(MaskSpec.from_dict({**mask_spec, "width": camera.width, "height": camera.height}),
                         max_left=gt_slots.left, max_right=gt_slots.right)
    projector = MaskProjector(features, camera, label_spec)
    label_rows = culane_label_rows(camera.height) if kind == "culane" else tusimple_label_rows(camera.height)
    rotations = poses.rotation
    labels, curvature = [], []
    for i in range(len(poses)):
        lanes = projector.camera_lanes(rotations[i], poses.translation[i], label_rows)
        labels.append(lanes)
        k = [abs(c) for s, _, c in lanes if s in SLOTS.ego and np.isfinite(c)]
        curvature.append(max(k) if k else 0.0)
    order = rng.permutation(len(poses))
    usable = [i for i in order if len(labels[i]) >= 1]
    need = bench["n_test"] + bench["n_val"] + bench["n_train"]
    if len(usable) < need:
        raise InputError("benchmark", f"the world gives {len(usable)} frames with lanes, {need} are needed "
                                      "(raise poses.n_frames)")

    def gt_of(i: int, empty: bool = False) -> Any:
        if empty:
            return []
        if kind == "culane":
            return [[[float(x), float(y)] for x, y in zip(xs, label_rows) if np.isfinite(x)] for _, xs, _ in labels[i]]
        return [[float(x) if np.isfinite(x) else -2.0 for x in xs] for _, xs, _ in labels[i]]

    def slots_of(i: int) -> list[int]:
        return [slot for slot, _, _ in labels[i]]

    test_ids = usable[:bench["n_test"]]
    rest = usable[bench["n_test"]:]
    if kind == "culane":
        counts = _category_counts(bench["n_test"], bench["categories"])
        by_curve = sorted(test_ids, key=lambda i: -curvature[i])
        curve_ids = set(by_curve[:counts.get("curve", 0)])
        others = [i for i in test_ids if i not in curve_ids]
        assignment = {i: "curve" for i in curve_ids}
        k = 0
        for category in culane_ds.CATEGORIES:
            if category == "curve":
                continue
            for _ in range(counts.get(category, 0)):
                assignment[others[k]] = category
                k += 1
        for i in test_ids:
            category = assignment[i]
            style = sample_style(_space(base_style, category), rng, crossroad=(category == "cross"))
            empty = category == "cross"
            add(i, "test", category, style, gt_of(i, empty), curvature[i], [] if empty else slots_of(i))
    else:
        for i in test_ids:
            add(i, "test", "", sample_style(_space(base_style, None), rng), gt_of(i), curvature[i], slots_of(i))
    space = _space(base_style, None)
    for split, ids in (("val", rest[:bench["n_val"]]), ("train", rest[bench["n_val"]:bench["n_val"] + bench["n_train"]])):
        for i in ids:
            add(i, split, "", sample_style(space, rng), gt_of(i), curvature[i], slots_of(i))
    rows.sort(key=lambda r: (("test", "val", "train").index(r["split"]), r["pose_index"]))
    write_table(out_plan, pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False),
                {"hdlane:kind": kind, "hdlane:label_rows": [float(r) for r in label_rows]})
    return {s: sum(r["split"] == s for r in rows) for s in ("test", "val", "train")}


def style_of(row: dict[str, Any]) -> Style:
    return Style(**{k: (bool(row[f"style_{k}"]) if k == "crossroad" else row[f"style_{k}"]) for k in STYLE_FIELDS})


def render_chunk(domain: dict[str, Any], tiles_dir: str | Path, poses_path: str | Path, camera_path: str | Path,
                 plan_path: str | Path, n_chunks: int, chunk: int, out_dir: str | Path, width: int | None = None,
                 height: int | None = None) -> int:
    """Render one shard of a plan: ``<frame_id>.png`` (source) or ``.jpg`` (targets) into ``out_dir``;
    a source photo has its occluder mask beside it, ``<frame_id>.occluders.png`` (255 where another
    vehicle hides the road, 0 elsewhere), which an occluder-conditioned painter learns from."""
    plan = read_table(plan_path, {"frame_id": "frame", "pose_index": "pose"}).to_pandas()
    part = plan.iloc[chunk_slice(len(plan), n_chunks, chunk)]
    poses = load_poses(poses_path)
    camera = Camera.load(camera_path)
    width, height = width or camera.width, height or camera.height
    with atomic_dir(out_dir) as tmp:
        if len(part):
            lo = poses.translation[part["pose_index"].to_numpy(), :2].min(0) - 200
            hi = poses.translation[part["pose_index"].to_numpy(), :2].max(0) + 200
            features = read_tiles(tiles_dir, bbox=(lo[0], lo[1], hi[0], hi[1]))
            renderer = SceneRenderer(features, camera, width, height, supersample=domain["render"]["supersample"],
                                     seed=int(domain["seed"]), max_range_m=domain["render"]["max_range_m"])
            rotations = poses.rotation
            for n, row in enumerate(part.to_dict("records")):
                i = int(row["pose_index"])
                image = renderer.render(rotations[i], poses.translation[i], style_of(row))
                if domain["kind"] == "source":
                    write_png(tmp / f"{row['frame_id']}.png", image)
                    write_png(tmp / f"{row['frame_id']}{OCCLUDERS_SUFFIX}", renderer.occluders * 255)
                else:
                    write_jpeg(tmp / f"{row['frame_id']}.jpg", image, quality=92)
                if (n + 1) % 50 == 0:
                    print(f"render: {n + 1}/{len(part)} frames", flush=True)
    return len(part)


def _link(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


def _chunk_file(chunk_dirs: list[Path], frame_id: str, suffix: str) -> Path:
    for d in chunk_dirs:
        p = d / f"{frame_id}{suffix}"
        if p.is_file():
            return p
    raise InputError(frame_id, f"rendered image {frame_id}{suffix} is missing from the chunks")


def culane_entry(row: dict[str, Any]) -> str:
    index = int(row["pose_index"])
    return f"/driver_{row['split']}_30frame/{index // 50:05d}.MP4/{row['frame_id']}.jpg"


def assemble_target(kind: str, plan_path: str | Path, chunk_dirs: list[str | Path], camera_path: str | Path,
                    tiles_dir: str | Path, poses_path: str | Path, mask_spec: dict[str, Any], out_root: str | Path) -> dict:
    """A rendered target benchmark in its dataset's layout (``kind`` 'culane' or 'tusimple'); the
    number of frames per split."""
    if kind == "culane":
        return assemble_culane(plan_path, chunk_dirs, camera_path, tiles_dir, poses_path, mask_spec, out_root)
    if kind == "tusimple":
        return assemble_tusimple(plan_path, chunk_dirs, out_root)
    raise InputError(plan_path, f"no benchmark layout for domain kind {kind!r} (culane or tusimple)")


def assemble_culane(plan_path: str | Path, chunk_dirs: list[str | Path], camera_path: str | Path,
                    tiles_dir: str | Path, poses_path: str | Path, mask_spec: dict[str, Any], out_root: str | Path) -> dict:
    """Write the CULane layout: images + ``.lines.txt``, lists, test_split categories, train/val
    lists with existence flags and ``laneseg_label_w16`` segmentation labels."""
    plan = read_table(plan_path).to_pandas()
    chunks = [Path(c) for c in chunk_dirs]
    camera = Camera.load(camera_path)
    features = read_tiles(tiles_dir)
    poses = load_poses(poses_path)
    seg_spec = MaskSpec.from_dict({**mask_spec, "width": camera.width, "height": camera.height, "line_width_px": 16})
    projector = MaskProjector(features, camera, seg_spec)
    rotations = poses.rotation
    lists: dict[str, list[str]] = {"test": [], "val": [], "train": []}
    by_category: dict[str, list[str]] = {c: [] for c in culane_ds.CATEGORIES}
    train_entries: dict[str, list[culane_ds.TrainEntry]] = {"val": [], "train": []}
    with atomic_dir(out_root) as tmp:
        for row in plan.to_dict("records"):
            entry = culane_entry(row)
            _link(_chunk_file(chunks, row["frame_id"], ".jpg"), tmp / entry.lstrip("/"))
            lanes = [np.asarray(l, float).reshape(-1, 2) for l in json.loads(row["gt"])]
            (tmp / culane_ds.lines_name(entry).lstrip("/")).write_text(culane_ds.format_lines(lanes))
            lists[row["split"]].append(entry)
            if row["split"] == "test":
                by_category[row["category"]].append(entry)
            else:
                i = int(row["pose_index"])
                seg = projector.frame(row["frame_id"], rotations[i], poses.translation[i])
                label = "/laneseg_label_w16" + entry[:-4] + ".png"
                path = tmp / label.lstrip("/")
                path.parent.mkdir(parents=True, exist_ok=True)
                write_png(path, seg.mask)
                exists = tuple(SLOTS.exists(seg.slots))
                train_entries[row["split"]].append(culane_ds.TrainEntry(entry, label, exists))
        (tmp / "list" / "test_split").mkdir(parents=True, exist_ok=True)
        culane_ds.write_list(tmp / "list" / "test.txt", lists["test"])
        for i, category in enumerate(culane_ds.CATEGORIES):
            culane_ds.write_list(tmp / "list" / "test_split" / culane_ds.CATEGORY_FILES[i], by_category[category])
        culane_ds.write_list(tmp / "list" / "val.txt", lists["val"])
        culane_ds.write_list(tmp / "list" / "train.txt", lists["train"])
        culane_ds.write_train_list(tmp / "list" / "val_gt.txt", train_entries["val"])
        culane_ds.write_train_list(tmp / "list" / "train_gt.txt", train_entries["train"])
    return {k: len(v) for k, v in lists.items()}


def tusimple_raw_file(row: dict[str, Any]) -> str:
    return f"clips/{row['split']}/{row['frame_id']}/20.jpg"


def assemble_tusimple(plan_path: str | Path, chunk_dirs: list[str | Path], out_root: str | Path,
                      seg_width: int = 16) -> dict:
    """Write the TuSimple layout: ``clips/.../20.jpg``, ``test_label.json`` (h_samples 160..710),
    ``test_tasks.json``, ``label_data_train.json`` / ``label_data_val.json``, and for the train and
    val frames segmentation labels ``seg_label/...png`` (slots 1..4, ``seg_width`` px) listed in
    ``train_gt.txt`` / ``val_gt.txt`` as ``image label e1 e2 e3 e4`` (the layout lanedet generates)."""
    plan = read_table(plan_path).to_pandas()
    chunks = [Path(c) for c in chunk_dirs]
    frames: dict[str, list[TuSimpleFrame]] = {"test": [], "val": [], "train": []}
    seg_lists: dict[str, list[culane_ds.TrainEntry]] = {"val": [], "train": []}
    with atomic_dir(out_root) as tmp:
        for row in plan.to_dict("records"):
            raw = tusimple_raw_file(row)
            src = _chunk_file(chunks, row["frame_id"], ".jpg")
            _link(src, tmp / raw)
            lanes = json.loads(row["gt"])
            frames[row["split"]].append(TuSimpleFrame(raw, lanes, TUSIMPLE_H_SAMPLES))
            if row["split"] != "test":
                h, w = cv2.imread(str(src), cv2.IMREAD_REDUCED_GRAYSCALE_8).shape[:2]
                seg = np.zeros((h * 8, w * 8), np.uint8)
                slots = json.loads(row["slots"])
                for slot, xs in zip(slots, lanes):
                    pts = [(x, y) for x, y in zip(xs, TUSIMPLE_H_SAMPLES) if x >= 0]
                    if slot in SLOTS.ids and len(pts) >= 2:  # the detector has no slot for a fifth lane
                        cv2.polylines(seg, [np.round(np.array(pts)).astype(np.int32).reshape(-1, 1, 2)], False,
                                      int(slot), seg_width)
                label = f"seg_label/{row['split']}/{row['frame_id']}.png"
                (tmp / label).parent.mkdir(parents=True, exist_ok=True)
                write_png(tmp / label, seg)
                exists = tuple(SLOTS.exists(slots))
                seg_lists[row["split"]].append(culane_ds.TrainEntry("/" + raw, "/" + label, exists))
        culane_ds.write_train_list(tmp / "train_gt.txt", seg_lists["train"])
        culane_ds.write_train_list(tmp / "val_gt.txt", seg_lists["val"])
        write_labels(tmp / "test_label.json", frames["test"])
        (tmp / "test_tasks.json").write_text("".join(json.dumps({"raw_file": f.raw_file, "lanes": [],
                                                                 "h_samples": TUSIMPLE_H_SAMPLES, "run_time": 0}) + "\n"
                                                     for f in frames["test"]))
        write_labels(tmp / "label_data_val.json", frames["val"])
        write_labels(tmp / "label_data_train.json", frames["train"])
    return {k: len(v) for k, v in frames.items()}


def _with_attributes(index: pd.DataFrame, masks: pd.DataFrame, frames_path: str | Path, base: Path) -> pd.DataFrame:
    """The index with each frame's marking-attribute map path (relative to ``base``) when the masks
    stage wrote them (``masks.attributes``: the frames table ``masks``, read from ``frames_path``,
    has the column); unchanged otherwise."""
    if "attributes" not in masks.columns:
        return index
    return index.assign(attributes=[os.path.relpath((Path(frames_path).parent / masks.loc[f, "attributes"]).resolve(),
                                                    base) for f in index["frame_id"]])


def _mask_of(masks: pd.DataFrame, frames_path: str | Path, frame_id: str, base: Path) -> str:
    """A frame's mask path relative to the photo index's folder (``base``), from the mask table."""
    if frame_id not in masks.index:
        raise InputError(frames_path, f"frame '{frame_id}' has a photo but no mask")
    return os.path.relpath((Path(frames_path).parent / masks.loc[frame_id, "mask"]).resolve(), base)


def assemble_source(plan_path: str | Path, chunk_dirs: list[str | Path], frames_path: str | Path,
                    out_index: str | Path) -> int:
    """The source photo index: frame id, photo path, mask path, occluder mask path and the frame's
    style record."""
    plan = read_table(plan_path).to_pandas()
    masks = read_table(frames_path, {"mask": "mask path"}).to_pandas().set_index("frame_id")
    base = Path(out_index).parent.resolve()
    photo, mask, occluders = [], [], []
    chunks = [Path(c) for c in chunk_dirs]
    for fid in plan["frame_id"]:
        photo.append(os.path.relpath(_chunk_file(chunks, fid, ".png").resolve(), base))
        occluders.append(os.path.relpath(_chunk_file(chunks, fid, OCCLUDERS_SUFFIX).resolve(), base))
        mask.append(_mask_of(masks, frames_path, fid, base))
    index = _with_attributes(plan.drop(columns=["gt"]).assign(photo=photo, mask=mask, occluders=occluders), masks,
                             frames_path, base)
    write_table(out_index, pa.Table.from_pandas(index, preserve_index=False))
    return len(index)


def _photo_table(path: Path) -> dict[str, Path]:
    """frame_id -> photo path from a user's CSV / Parquet table (relative paths from its folder)."""
    if path.suffix.lower() == ".csv":
        if not path.is_file():
            raise InputError(path, not_a_file(path))
        try:
            df = pd.read_csv(path, dtype=str, keep_default_na=False)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise InputError(path, f"not a readable CSV file ({exc})") from None
    else:
        df = read_dataframe(path)
    missing = [c for c in ("frame_id", "photo") if c not in df.columns]
    if missing:
        raise InputError(path, f"photo table lacks the column(s) {', '.join(missing)} (needs frame_id, photo)")
    duplicated = df["frame_id"][df["frame_id"].duplicated()]
    if len(duplicated):
        raise InputError(path, f"frame '{duplicated.iloc[0]}' has more than one photo")
    return {str(f): path.parent / str(p) for f, p in zip(df["frame_id"], df["photo"])}


def index_own_photos(photos: dict[str, Any], plan_path: str | Path, frames_path: str | Path,
                     camera_path: str | Path, out_index: str | Path, calibration: str = "the calibration") -> int:
    """The source photo index over photos of the user's own mapping drive: one per planned frame
    (pose), found by frame id in a folder (``photos.pattern``) or a table, each readable and of the
    calibration's size (the masks and ``.lines.txt`` are projected with that camera). No style
    columns: nothing was rendered."""
    kind, where = photos["kind"], Path(photos["path"])
    plan = read_table(plan_path, {"frame_id": "frame"}).to_pandas()
    masks = read_table(frames_path, {"mask": "mask path"}).to_pandas().set_index("frame_id")
    camera = Camera.load(camera_path)
    if kind == "folder":
        if not where.is_dir():
            raise InputError(where, "photo folder does not exist" if not where.exists() else "is not a folder")
        located = {fid: where / photos["pattern"].format(frame_id=fid) for fid in plan["frame_id"]}
    elif kind == "table":
        table = _photo_table(where)
        located = {}
        for fid in plan["frame_id"]:
            if fid not in table:
                raise InputError(where, f"frame '{fid}' has a pose but no row in the photo table")
            located[fid] = table[fid]
    else:
        raise InputError("photos.kind", f"'{kind}' photos are rendered, not indexed")
    base = Path(out_index).parent.resolve()
    photo, mask = [], []
    for fid in plan["frame_id"]:
        path = located[fid]
        if not path.is_file():
            raise InputError(path, f"frame '{fid}' has a pose but no photo" + (" (this is a folder)" if path.is_dir() else ""))
        h, w = read_image(path, cv2.IMREAD_COLOR).shape[:2]
        if (w, h) != (camera.width, camera.height):
            raise InputError(path, f"photo is {w} x {h} px but {calibration} is for {camera.width} x {camera.height} "
                                   "px; photos must be those the calibration describes")
        photo.append(os.path.relpath(path.resolve(), base))
        mask.append(_mask_of(masks, frames_path, fid, base))
    style = [c for c in plan.columns if c.startswith("style_")]
    index = _with_attributes(plan.drop(columns=["gt", *style]).assign(photo=photo, mask=mask), masks, frames_path,
                             base)
    write_table(out_index, pa.Table.from_pandas(index, preserve_index=False), {"hdlane:photos": kind})
    return len(index)


def index_source_photos(photos: dict[str, Any], plan_path: str | Path, frames_path: str | Path,
                        camera_path: str | Path, out_index: str | Path, chunk_dirs: list[str | Path] | None = None,
                        calibration: str = "the calibration") -> int:
    """The source photo index, from the rendered chunks or from the user's own photos."""
    if photos["kind"] == "render":
        return assemble_source(plan_path, chunk_dirs or [], frames_path, out_index)
    return index_own_photos(photos, plan_path, frames_path, camera_path, out_index, calibration)
