"""Training and validation sets of the detector, and the decoded-once image cache.

A **training manifest** (Parquet) has ``frame_id, image, label, exists`` with paths relative to
the manifest's folder, so every experiment — source photos, selected synthetic images, a target's
own training split for the upper bound — trains through the same code. The cut above the horizon
(``cut_top``, the share of the image height removed before resizing to the network input; CULane
practice: the reference cuts 240 of 590 rows) is not in a manifest: it is a property of the
domain's camera (:mod:`hdlane.world.horizon`, one ``crop.json`` per domain), handed to
:func:`load_cached` by whoever trains or validates.

A **validation manifest** has ``frame_id, image, lanes, gt_width, gt_height``: the
ground-truth lanes (JSON ``[[[x, y], ...], ...]`` in a ``gt_width`` x ``gt_height`` pixel frame)
of the validation split *of the domain a run trains on* — held-out source frames for the source
and every synthetic experiment, a target's ``val`` split for ``target_only``. The builders below
read only validation files (``val_gt.txt`` / ``label_data_val.json`` / held-out source frames);
nothing here can open a test list.

Images are decoded, cropped and resized **once per training set** (:func:`load_cached`): a uint8
array cache beside the manifest, keyed by the manifest's bytes, every image's size and mtime, the
input size and the cut, so a changed manifest, image or cut rebuilds it.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa

from ..core.errors import InputError
from ..core.io import atomic_path, file_digest, files_digest, read_image, read_table, write_table
from ..datasets.culane import lines_name, read_lines_file, read_train_list
from ..datasets.tusimple import lane_points, read_labels
from ..labels import SLOTS
from ..splits import source_val_frames
from .inputs import crop_rows

CACHE_VERSION = 1


# --- training manifests --------------------------------------------------------------------------

def _rel(path: Path, base_out: Path) -> str:
    return os.path.relpath(path.resolve(), base_out.resolve())


def _exists(slots) -> list[int]:
    return SLOTS.exists(slots)


def source_rows(photos_index: str | Path, frames_path: str | Path, base_out: Path, val_fraction: float,
                val_block: int, val_seed: int, only: set[str] | None = None) -> list[dict]:
    """Manifest rows of the source photos minus the held-out validation frames (and, with ``only``,
    of those frames alone); each row names its source frame and drive session."""
    photos = read_table(photos_index, {"photo": "photo path", "mask": "mask path"}).to_pandas()
    frames = read_table(frames_path, {"slots": "lane slots"}).to_pandas().set_index("frame_id")
    held = source_val_frames(list(photos["frame_id"]), val_fraction, val_block, val_seed)
    sessions = _sessions(photos)
    base_in = Path(photos_index).parent
    return [{"frame_id": r.frame_id, "image": _rel(base_in / r.photo, base_out), "label": _rel(base_in / r.mask, base_out),
             "exists": _exists(frames.loc[r.frame_id, "slots"]), "source_frame": r.frame_id,
             "session": sessions[r.frame_id]}
            for r in photos.itertuples() if r.frame_id not in held and (only is None or r.frame_id in only)]


def _sessions(photos: pd.DataFrame) -> dict[str, int]:
    """frame id -> drive session (-1: a drive without sessions, or a benchmark source)."""
    column = photos["session"] if "session" in photos else pd.Series(-1, index=photos.index)
    return dict(zip(photos["frame_id"], column.astype(int)))


def manifest_from_source(photos_index: str | Path, frames_path: str | Path, out: str | Path, val_fraction: float,
                         val_block: int, val_seed: int, only: set[str] | None = None) -> int:
    """The source photos minus the held-out validation frames (``only``: of those frames alone,
    the photos of a scene set)."""
    return _write(source_rows(photos_index, frames_path, Path(out).parent, val_fraction, val_block, val_seed, only),
                  out)


def manifest_from_culane_list(root: str | Path, train_list: str | Path, out: str | Path) -> int:
    """From a CULane-layout ``train_gt.txt`` (``image label e1..e4``, paths relative to ``root``)."""
    root, base_out = Path(root), Path(out).parent
    rows = [{"frame_id": Path(e.image).stem, "image": _rel(root / e.image.lstrip("/"), base_out),
             "label": _rel(root / e.label.lstrip("/"), base_out), "exists": list(e.exists)}
            for e in read_train_list(train_list)]
    return _write(rows, out)


def manifest_from_synthetic(scenes: str | Path, candidate_dirs: list[str | Path], selected: str | Path | None,
                            frames_path: str | Path, scene_set: str, images: str, k: int, seed: int,
                            out: str | Path, photos_index: str | Path | None = None,
                            with_source: dict | None = None) -> int:
    """Painted candidates of a scene set (diverse or random scenes; diverse or random K images each),
    labelled with their scene's lane mask (painted with the source camera, so cut like its photos). With
    ``with_source`` (the held-out split's ``val_fraction``, ``val_block``, ``val_seed``) the source
    training photos are added (``photos_index`` names them; it also gives each scene's session)."""
    from ..surroundings.diversity import synthetic_training_rows

    frames = read_table(frames_path, {"slots": "lane slots"}).to_pandas().set_index("frame_id")
    sessions = _sessions(read_table(photos_index, {"photo": "photo path"}).to_pandas()) if photos_index else {}
    base_out = Path(out).parent
    rows = [{"frame_id": r["frame_id"], "image": _rel(Path(r["image"]), base_out),
             "label": _rel(Path(r["label"]), base_out), "exists": _exists(frames.loc[r["scene_id"], "slots"]),
             "source_frame": r["scene_id"], "session": sessions.get(r["scene_id"], -1)}
            for r in synthetic_training_rows(scenes, candidate_dirs, selected, scene_set, images, k, seed)]
    if with_source is not None:
        if photos_index is None:
            raise ValueError("adding the source photos needs the photo index")
        rows += source_rows(photos_index, frames_path, base_out, with_source["val_fraction"],
                            with_source["val_block"], with_source["val_seed"])
    return _write(rows, out)


def manifest_of_target_images(kind: str, root: str | Path, out: str | Path) -> int:
    """The unlabelled images of a target's train split (``frame_id, image``) that a
    domain-adaptation run learns from (:func:`hdlane.datasets.unlabelled_train_images`: an image
    list, never a label)."""
    from ..datasets import unlabelled_train_images

    root, base_out = Path(root), Path(out).parent
    rows = [{"frame_id": Path(e).with_suffix("").as_posix().replace("/", "_"), "image": _rel(root / e, base_out)}
            for e in unlabelled_train_images(kind, root)]
    return _write(rows, out, "adaptation set (target images)")


def _write(rows: list[dict], out: str | Path, what: str = "training set") -> int:
    if not rows:
        raise InputError(out, f"{what} would be empty")
    write_table(out, pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False))
    return len(rows)


# --- validation manifests ------------------------------------------------------------------------

def _val_row(frame_id: str, image: Path, lanes: list[np.ndarray], gt_size: tuple[int, int], base_out: Path) -> dict:
    return {"frame_id": frame_id, "image": _rel(image, base_out),
            "lanes": json.dumps([np.asarray(l, float).round(3).tolist() for l in lanes]),
            "gt_width": int(gt_size[0]), "gt_height": int(gt_size[1])}


def _image_size(path: Path) -> tuple[int, int]:
    image = read_image(path, cv2.IMREAD_COLOR)
    return image.shape[1], image.shape[0]


def val_from_source(photos_index: str | Path, frames_path: str | Path, camera_size: tuple[int, int], out: str | Path,
                    val_fraction: float, val_block: int, val_seed: int) -> int:
    """The held-out source frames with their map-projected lanes (``.lines.txt``, camera pixels)."""
    photos = read_table(photos_index, {"photo": "photo path"}).to_pandas()
    frames = read_table(frames_path, {"lines": "lane file"}).to_pandas().set_index("frame_id")
    held = source_val_frames(list(photos["frame_id"]), val_fraction, val_block, val_seed)
    base_in, frames_dir, base_out = Path(photos_index).parent, Path(frames_path).parent, Path(out).parent
    rows = [_val_row(r.frame_id, base_in / r.photo, read_lines_file(frames_dir / frames.loc[r.frame_id, "lines"]),
                     camera_size, base_out)
            for r in photos.itertuples() if r.frame_id in held]
    return _write(rows, out, "validation set")


def val_from_culane(root: str | Path, val_list: str | Path, out: str | Path) -> int:
    """A CULane-layout validation list (``list/val_gt.txt``): images and their ``.lines.txt``."""
    root, base_out = Path(root), Path(out).parent
    rows = []
    for e in read_train_list(val_list):
        image = root / e.image.lstrip("/")
        rows.append(_val_row(Path(e.image).stem, image, read_lines_file(root / lines_name(e.image).lstrip("/")),
                             _image_size(image), base_out))
    return _write(rows, out, "validation set")


def val_from_tusimple(root: str | Path, label_file: str | Path, out: str | Path) -> int:
    """A TuSimple-layout validation label file (``label_data_val.json``)."""
    root, base_out = Path(root), Path(out).parent
    rows = []
    for f in read_labels(label_file):
        lanes = [lane_points(lane, f.h_samples) for lane in f.lanes]
        image = root / f.raw_file
        rows.append(_val_row(str(Path(f.raw_file).parent).replace("/", "_"), image, [l for l in lanes if len(l) >= 2],
                             _image_size(image), base_out))
    return _write(rows, out, "validation set")



def read_val_lanes(text: str) -> list[np.ndarray]:
    return [np.asarray(l, float).reshape(-1, 2) for l in json.loads(text)]


# --- crop, resize, cache -------------------------------------------------------------------------

def prepare_image(image: np.ndarray, size: tuple[int, int], cut_top: float) -> np.ndarray:
    """Cut the rows above the horizon, resize to the network input (area filter)."""
    return cv2.resize(image[crop_rows(image.shape[0], cut_top):], size, interpolation=cv2.INTER_AREA)


def prepare_label(label: np.ndarray, size: tuple[int, int], cut_top: float, where: str | Path) -> np.ndarray:
    SLOTS.check_label(label, where, allow_ignore=True)
    return cv2.resize(label[crop_rows(label.shape[0], cut_top):], size, interpolation=cv2.INTER_NEAREST)


def listed_files(manifest: str | Path, with_labels: bool) -> list[Path]:
    """The images (and, for a training manifest, the labels) a manifest lists, as paths."""
    cols = {"image": "image path"} | ({"label": "label path"} if with_labels else {})
    rows = read_table(manifest, cols).to_pandas()
    base = Path(manifest).parent
    return [base / p for p in rows["image"]] + ([base / p for p in rows["label"]] if with_labels else [])


def training_data_digest(manifest: str | Path, val_manifest: str | Path, cut_top: float,
                         adapt: tuple[str | Path, float] | None = None,
                         paint_maps: list[Path] | None = None) -> str:
    """Digest of everything a detector training run reads: the manifests' bytes, the content of
    every image and label they list and the cut they are read with (the validation set decides
    which step's weights are kept; an adaptation run's target images, ``adapt`` = (manifest, cut),
    are trained on; ``paint_maps``, the attribute maps augment map_gaps reads, are too)."""
    parts = [file_digest(manifest, "training manifest"), file_digest(val_manifest, "validation manifest"),
             files_digest(listed_files(manifest, True), "image file"),
             files_digest(listed_files(val_manifest, False), "image file"), f"cut {float(cut_top)!r}"]
    if paint_maps is not None:
        parts.append(files_digest(paint_maps, "attribute map"))
    if adapt is not None:
        adapt_manifest, adapt_cut = adapt
        parts += [file_digest(adapt_manifest, "adaptation manifest"),
                  files_digest(listed_files(adapt_manifest, False), "image file"), f"target cut {float(adapt_cut)!r}"]
    return hashlib.sha256(" ".join(parts).encode()).hexdigest()


def training_set_counts(manifest: str | Path) -> dict[str, int]:
    """What a training set holds: images, distinct masks (label files: a painted set has several
    images per mask) and distinct drive sessions of the source they come from (0 when unknown)."""
    rows = read_table(manifest, {"label": "label path"}).to_pandas()
    sessions = set(rows["session"]) - {-1} if "session" in rows else set()
    return {"images": int(len(rows)), "distinct_masks": int(rows["label"].nunique()),
            "distinct_sessions": len(sessions)}


def _cache_key(manifest: Path, paths: list[Path], size: tuple[int, int], extra: str) -> str:
    from .. import source_hash

    h = hashlib.sha256()
    # The code that decodes, cuts and resizes is part of the key: an edit of it must not reuse
    # arrays an earlier version made.
    h.update(f"v{CACHE_VERSION} {source_hash('hdlane.detector.data')} {size} {extra}\n".encode())
    h.update(manifest.read_bytes())
    for p in paths:
        try:
            st = p.stat()
        except FileNotFoundError:
            raise InputError(p, "image file does not exist") from None
        h.update(f"{p} {st.st_size} {st.st_mtime_ns}\n".encode())
    return h.hexdigest()[:20]


class DecodedImages:
    """A manifest's images (or seg labels) decoded, cut and resized each time they are indexed,
    standing in for the cached arrays of a set too large to hold in memory (CULane's train split is
    52 GB decoded at 768 x 192). Indexed as those arrays are: by an int, a slice or an array of ints;
    an item is the array the cache would hold, so a run trains on the same batches either way."""

    def __init__(self, paths: list[Path], size: tuple[int, int], cut_top: float, labels: bool):
        self.paths, self.size, self.cut_top, self.labels = list(paths), tuple(size), float(cut_top), labels

    def __len__(self) -> int:
        return len(self.paths)

    @property
    def shape(self) -> tuple[int, ...]:
        return (len(self), self.size[1], self.size[0]) + (() if self.labels else (3,))

    def _one(self, i: int) -> np.ndarray:
        path = self.paths[i]
        if self.labels:
            return prepare_label(read_image(path, cv2.IMREAD_UNCHANGED), self.size, self.cut_top, path)
        return prepare_image(read_image(path, cv2.IMREAD_COLOR), self.size, self.cut_top)

    def __getitem__(self, index):
        if isinstance(index, (int, np.integer)):
            return self._one(int(index))
        picks = range(len(self))[index] if isinstance(index, slice) else np.asarray(index).ravel()
        return np.stack([self._one(int(i)) for i in picks])


class PaintMaps(DecodedImages):
    """The HD map's paint of a training set's labels: for each label ``<frame>.png`` its attribute map
    ``<frame>.attributes.png`` (written beside the mask with ``masks.attributes``: the lane lines drawn
    only along their painted stretches), cut and resized as the labels are; an item is True where
    the map has paint. Indexed as :class:`DecodedImages`."""

    def __init__(self, manifest: str | Path, size: tuple[int, int], cut_top: float):
        paths = paint_map_paths(manifest)
        super().__init__(paths, size, cut_top, labels=True)

    def _one(self, i: int) -> np.ndarray:
        attributes = read_image(self.paths[i], cv2.IMREAD_UNCHANGED)
        return cv2.resize(attributes[crop_rows(attributes.shape[0], self.cut_top):], self.size,
                          interpolation=cv2.INTER_NEAREST) > 0


def paint_map_paths(manifest: str | Path) -> list[Path]:
    """The attribute map beside every label a training manifest lists (InputError naming the first
    label without one: a benchmark's labels or masks made without ``masks.attributes`` have none)."""
    rows = read_table(manifest, {"label": "label path"}).to_pandas()
    base = Path(manifest).parent
    paths = []
    for label in rows["label"]:
        path = base / label
        paint = path.with_name(path.stem + ".attributes.png")
        if not paint.is_file():
            raise InputError(paint, "no attribute map beside the label: the HD map's paint, which masks.attributes: "
                                    "true writes (a benchmark's labels have none)")
        paths.append(paint)
    return paths


def decoded_bytes(n: int, size: tuple[int, int], with_labels: bool) -> int:
    """Memory of ``n`` decoded training (``with_labels``) or validation images at ``size``."""
    return n * size[0] * size[1] * (4 if with_labels else 3)


def load_cached(manifest: str | Path, size: tuple[int, int], with_labels: bool, cut_top: float,
                cache_dir: str | Path | None = None, max_bytes: float | None = None) -> dict[str, np.ndarray]:
    """Every image of a (training or validation) manifest, its top ``cut_top`` share cut away and
    resized once, as uint8 arrays:
    ``images`` (N, H, W, 3) BGR and, for training sets, ``labels`` (N, H, W) plus the lane flags
    ``exists`` (N, 4) float32 (read from the manifest, not cached). The cache file
    (``<cache_dir>/<manifest stem>-<key>.npz``, default beside the manifest) is reused while its key
    matches and replaced (old files removed) when the manifest, an image or the cut changes.
    A set whose arrays would take more than ``max_bytes`` is not cached: ``images`` and ``labels``
    are then :class:`DecodedImages`, which decode on indexing (in the loader's workers)."""
    manifest = Path(manifest)
    cols = {"image": "image path"}
    if with_labels:
        cols.update(label="label path", exists="lane flags")
    rows = read_table(manifest, cols).to_pandas()
    flags = {}
    if with_labels:
        bad = [i for i, r in enumerate(rows["exists"]) if len(r) != SLOTS.count]
        if bad:
            raise InputError(manifest, f"row {bad[0]}: exists needs {SLOTS.count} flags (one per lane slot)")
        flags["exists"] = np.stack([np.asarray(r, np.float32) for r in rows["exists"]])
    base = manifest.parent
    images = [base / p for p in rows["image"]]
    labels = [base / p for p in rows["label"]] if with_labels else []
    key = _cache_key(manifest, images + labels, size, f"{with_labels} {float(cut_top)!r}")  # every file exists
    need = decoded_bytes(len(images), size, with_labels)
    if max_bytes is not None and need > max_bytes:
        print(f"{manifest}: {len(images)} images are {need / 1e9:.2f} GB decoded, over the "
              f"{max_bytes / 1e9:g} GB cache limit: decoding each batch's images as it is built", flush=True)
        lazy = {"images": DecodedImages(images, size, cut_top, labels=False)}
        if with_labels:
            lazy["labels"] = DecodedImages(labels, size, cut_top, labels=True)
        return {**lazy, **flags}
    cache_dir = Path(cache_dir) if cache_dir else base / "cache"
    path = cache_dir / f"{manifest.stem}-{key}.npz"
    if path.is_file():
        try:
            with np.load(path) as data:
                return {**{k: data[k] for k in data.files}, **flags}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:  # a damaged cache is rebuilt
            print(f"{path}: unreadable cache ({type(exc).__name__}), rebuilding it", flush=True)
    out = {"images": DecodedImages(images, size, cut_top, labels=False)[:]}
    if with_labels:
        out["labels"] = DecodedImages(labels, size, cut_top, labels=True)[:]
    cache_dir.mkdir(parents=True, exist_ok=True)
    for old in cache_dir.glob(f"{manifest.stem}-*.npz"):
        old.unlink()
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **out)  # about half the disk (40 MB for the 540 source photos)
    return {**out, **flags}


MIRROR = SLOTS.mirror_lookup()  # label lookup of a mirrored image (ignore stays ignore)


def augment(image: np.ndarray, label: np.ndarray, exists: np.ndarray, rng: np.random.Generator,
            rotation_deg: float, flip_probability: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation by up to ``rotation_deg`` (the paper's only augmentation) and, optionally, a
    horizontal flip that also mirrors the slots (1 <-> 4, 2 <-> 3 with 2 + 2) so slot order stays left to right."""
    h, w = label.shape
    if rotation_deg > 0:
        angle = rng.uniform(-rotation_deg, rotation_deg)
        m = cv2.getRotationMatrix2D((w / 2, h / 2), angle, 1.0)
        image = cv2.warpAffine(image, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        label = cv2.warpAffine(label, m, (w, h), flags=cv2.INTER_NEAREST, borderValue=255)
    if flip_probability > 0 and rng.random() < flip_probability:
        image, label, exists = image[:, ::-1], MIRROR[label[:, ::-1]], exists[::-1]
    return np.ascontiguousarray(image), np.ascontiguousarray(label), np.ascontiguousarray(exists)
