"""Miniature CULane and TuSimple roots in the layouts the datasets are downloaded in: the real
image sizes, path names, list files and label formats, a few frames each (images of a road with the
labelled lanes painted on, so a label is where its marking is)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

CULANE_SIZE = (1640, 590)
TUSIMPLE_SIZE = (1280, 720)
TUSIMPLE_H_SAMPLES = list(range(160, 720, 10))
CULANE_CATEGORIES = ("normal", "crowd", "hlight", "shadow", "noline", "arrow", "curve", "cross", "night")


def _lanes(rng: np.random.Generator, size: tuple[int, int], horizon: float) -> tuple[float, list[float]]:
    """A vanishing point's column and the bottom-row x of 2-4 lanes around the image centre."""
    w, _ = size
    vx = w / 2 + rng.uniform(-0.05, 0.05) * w
    spacing = rng.uniform(0.45, 0.6) * w
    shift = rng.uniform(-0.2, 0.2) * spacing
    n_left, n_right = int(rng.integers(1, 3)), int(rng.integers(1, 3))
    xs = [w / 2 + shift - (k + 0.5) * spacing for k in range(n_left)][::-1] + \
         [w / 2 + shift + (k + 0.5) * spacing for k in range(n_right)]
    return vx, xs


def _x_at(vx: float, bx: float, horizon: float, height: int, y: np.ndarray) -> np.ndarray:
    return vx + (bx - vx) * (y - horizon) / (height - 1 - horizon)


def _photo(rng: np.random.Generator, size: tuple[int, int], horizon: float, vx: float, lanes: list[float]) -> np.ndarray:
    w, h = size
    image = np.empty((h, w, 3), np.uint8)
    image[:int(horizon)] = (200, 180, 160)  # sky
    image[int(horizon):] = (70, 110, 70)  # verges
    road = np.array([[vx - 4, horizon], [vx + 4, horizon], [w * 1.6, h - 1], [-w * 0.6, h - 1]], np.int32)
    cv2.fillPoly(image, [road], (95, 95, 95))
    rows = np.arange(int(horizon) + 6, h, dtype=float)
    for bx in lanes:
        pts = np.column_stack([_x_at(vx, bx, horizon, h, rows), rows])
        cv2.polylines(image, [np.round(pts).astype(np.int32).reshape(-1, 1, 2)], False, (235, 235, 235),
                      max(2, w // 200))
    noise = rng.normal(0, 4, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def _write_jpg(path: Path, image: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), image, [cv2.IMWRITE_JPEG_QUALITY, 90])


def write_culane_root(root: Path, n_train: int = 8, n_val: int = 4, n_test: int = 18, seed: int = 0) -> Path:
    """CULane as downloaded: ``driver_*_30frame/<video>.MP4/<frame>.jpg`` with ``.lines.txt``
    beside (x y pairs from the bottom row up every 10 rows), ``laneseg_label_w16/`` (slot ids,
    16 px), and ``list/`` with train.txt, train_gt.txt, val.txt, val_gt.txt, test.txt and
    test_split/test0_normal.txt ... test8_night.txt (test frames spread over the nine)."""
    rng = np.random.default_rng(seed)
    w, h = CULANE_SIZE
    lists: dict[str, list[str]] = {"train": [], "train_gt": [], "val": [], "val_gt": [], "test": []}
    categories: dict[str, list[str]] = {c: [] for c in CULANE_CATEGORIES}
    drivers = {"train": "driver_23_30frame", "val": "driver_23_30frame", "test": "driver_37_30frame"}
    for split, count in (("train", n_train), ("val", n_val), ("test", n_test)):
        for k in range(count):
            video = f"05151{640 + k // 3:03d}_{dict(train=422, val=922, test=1322)[split]:04d}.MP4"
            entry = f"/{drivers[split]}/{video}/{(k % 3) * 30:05d}.jpg"
            horizon = 250 + rng.uniform(-15, 15)
            vx, lanes = _lanes(rng, CULANE_SIZE, horizon)
            _write_jpg(root / entry.lstrip("/"), _photo(rng, CULANE_SIZE, horizon, vx, lanes))
            rows = np.arange(h, int(horizon) + 20, -10, dtype=float)
            text = ""
            label = np.zeros((h, w), np.uint8)
            n_left = sum(1 for bx in lanes if bx < w / 2)
            slots = [2 - i for i in range(n_left)][::-1] + [3 + i for i in range(len(lanes) - n_left)]
            for bx, slot in zip(lanes, slots):
                xs = _x_at(vx, bx, horizon, h, rows)
                keep = (xs >= 0) & (xs < w)
                text += "".join(f"{x:.3f} {int(y)} " for x, y in zip(xs[keep], rows[keep])) + "\n"
                pts = np.round(np.column_stack([xs[keep], rows[keep]])).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(label, [pts], False, slot, 16)
            (root / (entry.lstrip("/").rsplit(".", 1)[0] + ".lines.txt")).write_text(text)
            lists[split].append(entry)
            if split == "test":
                categories[CULANE_CATEGORIES[k % len(CULANE_CATEGORIES)]].append(entry)
            else:
                seg = f"/laneseg_label_w16{entry[:-4]}.png"
                (root / seg.lstrip("/")).parent.mkdir(parents=True, exist_ok=True)
                assert cv2.imwrite(str(root / seg.lstrip("/")), label)
                flags = " ".join(str(int(s in slots)) for s in (1, 2, 3, 4))
                lists[f"{split}_gt"].append(f"{entry} {seg} {flags}")
    (root / "list" / "test_split").mkdir(parents=True, exist_ok=True)
    for name, lines in lists.items():
        (root / "list" / f"{name}.txt").write_text("".join(line + "\n" for line in lines))
    for i, (name, entries) in enumerate(categories.items()):
        (root / "list" / "test_split" / f"test{i}_{name}.txt").write_text("".join(e + "\n" for e in entries))
    return root


def _tusimple_frame(rng: np.random.Generator, raw_file: str, root: Path) -> dict:
    w, h = TUSIMPLE_SIZE
    horizon = 250 + rng.uniform(-20, 20)
    vx, lanes = _lanes(rng, TUSIMPLE_SIZE, horizon)
    image = _photo(rng, TUSIMPLE_SIZE, horizon, vx, lanes)
    _write_jpg(root / raw_file, image)
    _write_jpg(root / raw_file.replace("/20.jpg", "/19.jpg"), image)  # a clip is 20 frames; the 20th is labelled
    rows = np.array(TUSIMPLE_H_SAMPLES, float)
    out = []
    for bx in rng.permutation(lanes):  # TuSimple lists a frame's lanes in no fixed order
        xs = _x_at(vx, bx, horizon, h, rows)
        xs[(rows < horizon + 20) | (xs < 0) | (xs >= w)] = -2
        out.append([round(float(x), 2) if x >= 0 else -2 for x in xs])
    return {"lanes": out, "h_samples": TUSIMPLE_H_SAMPLES, "raw_file": raw_file}


def write_tusimple_root(root: Path, counts: dict[str, int] | None = None, n_test: int = 6, seed: int = 0) -> Path:
    """TuSimple as downloaded, train_set.zip and test_set.zip unpacked into one root and
    test_label.json beside: ``clips/<date>/<clip>/{19,20}.jpg``, ``label_data_0313.json``,
    ``label_data_0531.json``, ``label_data_0601.json`` (JSON lines: lanes, h_samples, raw_file),
    ``test_tasks_0627.json`` and ``test_label.json``."""
    rng = np.random.default_rng(seed)
    counts = counts or {"0313": 8, "0531": 3, "0601": 4}
    folders = {"0313": ["0313-1", "0313-2"], "0531": ["0531"], "0601": ["0601"]}
    clip = 1492626047222176976
    for date, count in counts.items():
        lines = []
        for k in range(count):
            clip += 17
            folder = folders[date][k % len(folders[date])]
            lines.append(_tusimple_frame(rng, f"clips/{folder}/{clip}_0/20.jpg", root))
        (root / f"label_data_{date}.json").write_text("".join(json.dumps(f) + "\n" for f in lines))
    tests = []
    for k in range(n_test):
        clip += 17
        tests.append(_tusimple_frame(rng, f"clips/{('0530', '0531', '0601')[k % 3]}/{clip}_0/20.jpg", root))
    (root / "test_label.json").write_text("".join(json.dumps(f) + "\n" for f in tests))
    (root / "test_tasks_0627.json").write_text("".join(
        json.dumps({"h_samples": f["h_samples"], "lanes": [], "run_time": 0, "raw_file": f["raw_file"]}) + "\n"
        for f in tests))
    return root
