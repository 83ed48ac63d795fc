"""Contact sheets: a grid of each domain's photos (with their lane labels drawn), and the source
drive's session sheet (a row per session: its frames, lane counts, curvature and look)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..core.io import atomic_dir, read_image, read_table, write_png
from ..datasets.culane import CATEGORIES
from ..datasets.tusimple import lane_points
from ..labels import SLOT_COLOURS, TUSIMPLE_H_SAMPLES, slot_colour
from ..photos.domain import culane_entry, tusimple_raw_file
from .figures import pyplot, save_figure


def photo_entries(kind: str, plan_path: str | Path, source_index: str | Path | None, target_root: str | Path | None):
    """(frame id, image path, category, [(slot, points (n, 2))] or a mask path) of a domain's photos."""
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
    out = image.copy()
    if isinstance(labels, Path):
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
    sources = iter(source_index)
    targets = iter(target_roots)
    written = []
    with atomic_dir(out_dir) as tmp:
        for domain, kind, plan in zip(domains, kinds, plans):
            entries = photo_entries(kind, plan, next(sources) if kind == "source" else None,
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
