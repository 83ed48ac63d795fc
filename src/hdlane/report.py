"""Report pieces: lane statistics of a mask set (the paper's Fig. 2a), and metrics.json."""

from __future__ import annotations

import platform
from pathlib import Path
from typing import Any

import numpy as np

from .io import read_table, write_json
from .labels import SLOT_COLOURS, slot_colour


def lane_statistics(lanes_path: str | Path, frames_path: str | Path) -> dict[str, Any]:
    lanes = read_table(lanes_path, {"frame_id": "frame", "curvature_per_m": "lane curvature"}).to_pandas()
    frames = read_table(frames_path, {"n_lanes": "lanes per frame"}).to_pandas()
    counts = frames["n_lanes"].to_numpy()
    curvature = lanes["curvature_per_m"].to_numpy(dtype=float)
    curvature = curvature[np.isfinite(curvature)]
    hist = {int(k): int((counts == k).sum()) for k in range(int(counts.max(initial=0)) + 1)}
    return {
        "frames": int(len(frames)),
        "lanes": int(len(lanes)),
        "frames_without_lanes": int((counts == 0).sum()),
        "lane_count_histogram": hist,
        "lanes_per_slot": {int(s): int(n) for s, n in lanes["slot"].value_counts().sort_index().items()},
        "abs_curvature_per_m": {
            "median": float(np.median(np.abs(curvature))) if len(curvature) else float("nan"),
            "p95": float(np.percentile(np.abs(curvature), 95)) if len(curvature) else float("nan"),
            "max": float(np.abs(curvature).max()) if len(curvature) else float("nan"),
        },
    }


def plot_lane_statistics(lanes_path: str | Path, frames_path: str | Path, out_png: str | Path, title: str,
                         curvature_bins: int = 30) -> None:
    """Lane-count and curvature histograms of a mask set, side by side (like the paper's Fig. 2a)."""
    from .figures import pyplot, save_figure

    plt = pyplot()

    lanes = read_table(lanes_path).to_pandas()
    frames = read_table(frames_path).to_pandas()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.2))
    counts = frames["n_lanes"].to_numpy()
    values = np.arange(0, max(int(counts.max(initial=0)), 4) + 1)
    ax1.bar(values, [(counts == v).sum() for v in values], color="#4477aa")
    ax1.set_xlabel("lanes per frame")
    ax1.set_ylabel("frames")
    ax1.set_xticks(values)
    curvature = lanes["curvature_per_m"].to_numpy(dtype=float)
    curvature = curvature[np.isfinite(curvature)]
    ax2.hist(curvature * 1000.0, bins=curvature_bins, color="#cc6677")
    ax2.set_xlabel("lane curvature (1/km, > 0 bends left)")
    ax2.set_ylabel("lanes")
    fig.suptitle(f"{title}: {len(frames)} frames, {len(lanes)} lanes")
    save_figure(fig, out_png, dpi=110)


def run_metadata(config_hash: str, seed: int) -> dict[str, Any]:
    import numpy
    import pyarrow

    from . import __version__

    return {"hdlane_version": __version__, "config_hash": config_hash, "seed": seed,
            "python": platform.python_version(), "numpy": numpy.__version__, "pyarrow": pyarrow.__version__}


def write_metrics(out: str | Path, statistics: dict[str, dict[str, Any]], experiments: dict[str, Any],
                  metadata: dict[str, Any], comparisons: list[dict[str, Any]] | None = None,
                  transfer: dict[str, Any] | None = None) -> None:
    """``results/metrics.json``: run metadata, the data each domain produced, one entry per
    experiment x target, every stated comparison with its paired-bootstrap interval, and each
    experiment's painting → photo transfer (:func:`hdlane.results.transfer`)."""
    write_json(out, {"run": metadata, "data": statistics, "experiments": experiments,
                     "comparisons": comparisons or [], "transfer": transfer or {}})




def _photo_entries(kind: str, plan_path: str | Path, source_index: str | Path | None, target_root: str | Path | None):
    """(frame id, image path, category, [(slot, points (n, 2))] or a mask path) of a domain's photos."""
    import json

    from .datasets.tusimple import lane_points
    from .labels import TUSIMPLE_H_SAMPLES
    from .photos import culane_entry, tusimple_raw_file

    plan = read_table(plan_path).to_pandas()
    out = []
    if kind == "source":
        index = read_table(source_index).to_pandas().set_index("frame_id")
        base = Path(source_index).parent
        for row in plan.to_dict("records"):
            item = index.loc[row["frame_id"]]
            out.append((row["frame_id"], base / item["photo"], "", base / item["mask"]))
        return out
    for row in plan.to_dict("records"):
        slots = json.loads(row.get("slots", "[]") or "[]")
        gt = json.loads(row["gt"])
        if kind == "culane":
            image = Path(target_root) / culane_entry(row).lstrip("/")
            lanes = [np.asarray(l, float).reshape(-1, 2) for l in gt]
        else:
            image = Path(target_root) / tusimple_raw_file(row)
            lanes = [lane_points(l, TUSIMPLE_H_SAMPLES) for l in gt]
        out.append((row["frame_id"], image, row["category"] if row["split"] == "test" else f"{row['split']}",
                    list(zip(slots or range(1, len(lanes) + 1), lanes))))
    return out


def _overlay(image: np.ndarray, labels) -> np.ndarray:
    import cv2

    out = image.copy()
    if isinstance(labels, Path):
        from .io import read_image

        mask = read_image(labels)
        mask = cv2.resize(mask, (image.shape[1], image.shape[0]), interpolation=cv2.INTER_NEAREST)
        for slot, colour in SLOT_COLOURS.items():
            out[mask == slot] = colour
        return out
    thickness = max(1, image.shape[1] // 400)
    for slot, pts in labels:
        if len(pts) >= 2:
            cv2.polylines(out, [np.round(pts).astype(np.int32).reshape(-1, 1, 2)], False,
                          slot_colour(slot), thickness, cv2.LINE_AA)
    return out


def _sheet(entries, out_png: Path, title: str, n: int = 12, cols: int = 4, overlay: bool = False) -> None:
    import cv2

    from .io import read_image, write_png

    pick = entries[:: max(1, len(entries) // n)][:n]
    tiles = []
    for fid, path, category, labels in pick:
        img = read_image(path, cv2.IMREAD_COLOR)
        if overlay:
            img = _overlay(img, labels)
        img = cv2.resize(img, (360, int(360 * img.shape[0] / img.shape[1])), interpolation=cv2.INTER_AREA)
        cv2.putText(img, f"{fid} {category}".strip(), (5, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                    cv2.LINE_AA)
        tiles.append(img)
    if not tiles:
        return
    hmax = max(t.shape[0] for t in tiles)
    tiles = [cv2.copyMakeBorder(t, 0, hmax - t.shape[0] + 2, 0, 2, cv2.BORDER_CONSTANT, value=(40, 40, 40)) for t in tiles]
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    grid = np.vstack([np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)])
    band = np.full((24, grid.shape[1], 3), 30, np.uint8)
    cv2.putText(band, title, (6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    write_png(out_png, np.vstack([band, grid]))


def contact_sheets(domains, kinds, plans, source_index, target_roots, out_dir: str | Path) -> list[str]:
    """Per domain: photos, and photos with their labels drawn on; per CULane category likewise."""
    from .datasets.culane import CATEGORIES
    from .io import atomic_dir

    sources = iter(source_index)
    targets = iter(target_roots)
    written = []
    with atomic_dir(out_dir) as tmp:
        for domain, kind, plan in zip(domains, kinds, plans):
            entries = _photo_entries(kind, plan, next(sources) if kind == "source" else None,
                                     next(targets) if kind != "source" else None)
            _sheet(entries, tmp / f"{domain}.png", f"{domain} ({kind}): photos")
            _sheet(entries, tmp / f"{domain}_labels.png", f"{domain} ({kind}): labels drawn on the photos", overlay=True)
            written += [f"{domain}.png", f"{domain}_labels.png"]
            if kind == "culane":
                for category in CATEGORIES:
                    sub = [e for e in entries if e[2] == category]
                    _sheet(sub, tmp / f"{domain}_{category}.png", f"{domain}: {category} (labels drawn)", n=8,
                           overlay=True)
                    written.append(f"{domain}_{category}.png")
    return written


def session_sheet(photos_index: str | Path, frames_path: str | Path, lanes_path: str | Path, out_png: str | Path,
                  title: str, n_photos: int = 4) -> dict[str, Any]:
    """One row per session of a source drive: photos spread over the session, its lane-count
    histogram, and its look (lighting, ground, asphalt, roadside density, traffic, paint wear) with
    the median |curvature| of its lanes, so a reader sees which roads went with which look. A drive
    without sessions (session -1: every frame drawn on its own) is one row. Returns the per-session
    summary (also what the figure prints)."""
    import cv2

    from .figures import pyplot, save_figure
    from .io import read_image

    plt = pyplot()

    index = read_table(photos_index, {"photo": "photo path"}).to_pandas()
    if "session" not in index:
        index["session"] = -1
    frames = read_table(frames_path, {"n_lanes": "lanes per frame"}).to_pandas().set_index("frame_id")
    lanes = read_table(lanes_path, {"curvature_per_m": "lane curvature"}).to_pandas()
    base = Path(photos_index).parent
    sessions = sorted(index["session"].unique())
    fig, axes = plt.subplots(len(sessions), n_photos + 2, figsize=(2.4 * n_photos + 5.2, 1.25 * len(sessions) + 0.6),
                             squeeze=False, gridspec_kw={"width_ratios": [1.6] * n_photos + [0.9, 1.5]})
    summary = {}
    for row, session in zip(axes, sessions):
        part = index[index["session"] == session]
        ids = list(part["frame_id"])
        counts = frames.loc[ids, "n_lanes"].to_numpy()
        curvature = lanes.loc[lanes["frame_id"].isin(ids), "curvature_per_m"].to_numpy(dtype=float)
        curvature = np.abs(curvature[np.isfinite(curvature)])
        look = {"frames": len(ids), "first": ids[0], "last": ids[-1],
                "lane_count_histogram": {int(k): int((counts == k).sum()) for k in range(5)},
                "median_abs_curvature_per_km": float(np.median(curvature) * 1000) if len(curvature) else None}
        for key in ("lighting", "ground"):
            if f"style_{key}" in part:
                look[key] = "/".join(sorted(part[f"style_{key}"].astype(str).unique()))
        for key in ("asphalt", "roadside_density", "n_vehicles", "marking_fade"):
            if f"style_{key}" in part:
                look[key] = float(part[f"style_{key}"].mean())
        summary[int(session)] = look
        for ax, i in zip(row[:n_photos], np.linspace(0, len(part) - 1, n_photos).round().astype(int)):
            image = read_image(base / part["photo"].iloc[i], cv2.IMREAD_COLOR)
            ax.imshow(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
            ax.set_title(part["frame_id"].iloc[i], fontsize=6, pad=1)
            ax.set_axis_off()
        row[0].text(-0.04, 0.5, f"session {session}" if session >= 0 else "no sessions", rotation=90,
                    transform=row[0].transAxes, ha="right", va="center", fontsize=7)
        hist = row[n_photos]
        hist.bar(range(5), [look["lane_count_histogram"][k] for k in range(5)], color="#4477aa")
        hist.set_xticks(range(5))
        hist.tick_params(labelsize=6)
        hist.set_title("lanes per frame", fontsize=6, pad=1)
        text = row[n_photos + 1]
        text.set_axis_off()
        curv = look["median_abs_curvature_per_km"]
        lines = [f"{look['frames']} frames ({look['first']} … {look['last']})",
                 f"median |curvature| {curv:.1f}/km" if curv is not None else "no lanes"]
        if "lighting" in look:
            lines += [f"{look['lighting']}, {look.get('ground', '')}",
                      f"asphalt {look.get('asphalt', float('nan')):.0f}, roadside {look.get('roadside_density', float('nan')):.2f}",
                      f"vehicles {look.get('n_vehicles', float('nan')):.1f}, paint wear {look.get('marking_fade', float('nan')):.2f}"]
        text.text(0.0, 0.5, "\n".join(lines), fontsize=6.5, va="center", family="monospace")
    fig.suptitle(title, fontsize=9)
    save_figure(fig, out_png, dpi=120, pad=0.3)
    return summary


def _image_features(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import cv2

    from .io import read_image

    img = read_image(path, cv2.IMREAD_COLOR)
    small = cv2.resize(img, (96, 32), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    grey = small.mean(axis=2)
    hsv = cv2.cvtColor((small * 255).astype(np.uint8), cv2.COLOR_BGR2HSV).astype(np.float32) / 255.0
    tiny = cv2.resize(grey, (24, 8), interpolation=cv2.INTER_AREA).ravel()
    stats = np.concatenate([small.reshape(-1, 3).mean(0), small.reshape(-1, 3).std(0), hsv.reshape(-1, 3).mean(0),
                            [np.abs(np.diff(grey, axis=1)).mean(), np.abs(np.diff(grey, axis=0)).mean()]])
    hist = np.histogram(grey, bins=32, range=(0, 1))[0] / grey.size
    return np.concatenate([tiny, stats]), hist, small.reshape(-1, 3).mean(0)


def domain_gap(domains, kinds, plans, source_index, target_roots, cameras, source_lanes, source_frames,
               out_png: str | Path, out_json: str | Path, max_images: int = 120) -> dict[str, Any]:
    """Image and lane statistics of every domain, side by side (the paper's Fig. 2b)."""
    import json

    from .camera import Camera
    from .figures import pyplot, save_figure

    plt = pyplot()

    sources = iter(zip(source_index, source_lanes, source_frames))
    targets = iter(target_roots)
    feats, labels, summary = [], [], {}
    hist_by_domain = {}
    for domain, kind, plan, camera_path in zip(domains, kinds, plans, cameras):
        src, lanes_path, frames_path = next(sources) if kind == "source" else (None, None, None)
        entries = _photo_entries(kind, plan, src, next(targets) if kind != "source" else None)
        pick = entries[:: max(1, len(entries) // max_images)][:max_images]
        f, h, c = zip(*[_image_features(p) for _, p, _, _ in pick])
        feats.append(np.array(f))
        labels += [domain] * len(pick)
        hist_by_domain[domain] = np.mean(h, axis=0)
        table = read_table(plan).to_pandas()
        if kind == "source":
            lanes_table = read_table(lanes_path)
            frames = read_table(frames_path).to_pandas()
            lanes = lanes_table.to_pandas()
            n_lanes = frames["n_lanes"].to_numpy()
            curvature = lanes["curvature_per_m"].to_numpy(float)
            width = _ego_width_masks(lanes, int(lanes_table.schema.metadata[b"hdlane:mask_width"]))
        else:
            camera = Camera.load(camera_path)
            test = table[table["category"] != "cross"] if kind == "culane" else table
            n_lanes = np.array([len(json.loads(g)) for g in test["gt"]])
            curvature = test["curvature_per_m"].to_numpy(float)
            width = _ego_width_plan(test, kind, camera.width)
        curvature = curvature[np.isfinite(curvature)]
        summary[domain] = {
            "kind": kind, "images_analysed": len(pick),
            "mean_brightness": float(np.mean([cc.mean() for cc in c])),
            "brightness_std": float(np.std([cc.mean() for cc in c])),
            "mean_bgr": [float(v) for v in np.mean(c, axis=0)],
            "lanes_per_frame": float(n_lanes.mean()) if len(n_lanes) else float("nan"),
            "median_abs_curvature_per_km": float(np.median(np.abs(curvature)) * 1000) if len(curvature) else float("nan"),
            "ego_lane_width_share": float(np.median(width)) if len(width) else float("nan"),
        }
    x = np.concatenate(feats)
    x = (x - x.mean(0)) / (x.std(0) + 1e-6)
    u, s, vt = np.linalg.svd(x - x.mean(0), full_matrices=False)
    pcs = x @ vt[:2].T
    labels = np.array(labels)
    centre = {d: pcs[labels == d].mean(0) for d in domains}
    for d in domains:
        summary[d]["pca_distance_to_source"] = float(np.linalg.norm(centre[d] - centre[domains[kinds.index("source")]]))
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for d in domains:
        axes[0].plot(np.linspace(0, 1, 32), hist_by_domain[d], label=d)
        axes[1].scatter(pcs[labels == d, 0], pcs[labels == d, 1], s=8, label=d, alpha=0.7)
    axes[0].set_xlabel("grey level")
    axes[0].set_ylabel("share of pixels")
    axes[0].set_title("brightness histogram")
    axes[1].set_title("PCA of image features")
    axes[1].set_xlabel("PC 1")
    axes[1].set_ylabel("PC 2")
    names = list(domains)
    metrics = ["lanes_per_frame", "median_abs_curvature_per_km", "ego_lane_width_share"]
    pos = np.arange(len(metrics))
    for k, d in enumerate(names):
        vals = [summary[d][m] for m in metrics]
        norm = [v / max(max(summary[n][m] for n in names), 1e-9) for v, m in zip(vals, metrics)]
        axes[2].bar(pos + k * 0.8 / len(names), norm, width=0.8 / len(names), label=d)
    axes[2].set_xticks(pos + 0.4 - 0.4 / len(names))
    axes[2].set_xticklabels(["lanes/frame", "|curvature|", "ego width / W"])
    axes[2].set_title("lane statistics (relative to the largest)")
    for ax in axes:
        ax.legend(fontsize=8)
    save_figure(fig, out_png, dpi=100)
    write_json(out_json, summary)
    return summary


def _ego_width_masks(lanes, width: int) -> np.ndarray:
    out = []
    for _, group in lanes.groupby("frame_id"):
        by_slot = {int(s): np.asarray(x, float) for s, x in zip(group["slot"], group["lane_x"])}
        if 2 in by_slot and 3 in by_slot:
            both = np.isfinite(by_slot[2]) & np.isfinite(by_slot[3])
            if both.any():
                j = np.nonzero(both)[0][-1]
                out.append((by_slot[3][j] - by_slot[2][j]) / width)
    return np.array(out)


def _ego_width_plan(table, kind: str, width: int) -> np.ndarray:
    import json

    out = []
    for gt, slots in zip(table["gt"], table["slots"]):
        gt, slots = json.loads(gt), json.loads(slots)
        if 2 in slots and 3 in slots:
            a, b = gt[slots.index(2)], gt[slots.index(3)]
            if kind == "culane":
                ya = {round(p[1]): p[0] for p in a}
                common = [y for y in (round(p[1]) for p in b) if y in ya]
                if common:
                    y = max(common)
                    xb = {round(p[1]): p[0] for p in b}[y]
                    out.append((xb - ya[y]) / width)
            else:
                both = [(xa, xb) for xa, xb in zip(a, b) if xa >= 0 and xb >= 0]
                if both:
                    out.append((both[-1][1] - both[-1][0]) / width)
    return np.array(out)
