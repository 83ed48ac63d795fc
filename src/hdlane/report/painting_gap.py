"""What paintings lack that photos of the same masks have: a study of two detector training sets
(a painted one and a photographed one, both listing the mask of each image) that measures, on the
ground below the horizon cut, how the markings look (contrast to the asphalt beside them, their width, how much
of each lane's label carries paint — a dashed lane in a photo is painted on part of its rows, a
continuous stroke on all of them), the texture (the share of spectral power along the horizontal
frequency axis, where vertical streaks put theirs, and above a quarter cycle per pixel, where
sharpness lives) and the lighting spread across the set; and, given both detectors' evaluations and
error analyses, where the painted-trained detector loses (CULane categories, lane slots).

The library knows nothing of which runs these are: ``benchmarks/painting_gap.py`` names them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from ..core.errors import InputError
from ..core.io import read_image, read_json, read_table, write_json
from ..generator.inputs import load_label
from ..labels import SLOTS
from ..surroundings.diversity import lane_contrast
from .figures import pyplot, save_figure

# Spectral measures ignore the lowest frequencies (image-scale shading, the horizon, the window).
MIN_FREQUENCY = 0.04  # cycles per pixel
HIGH_FREQUENCY = 0.25
WEDGE_DEG = 10.0
# A marking: a label pixel this many grey levels brighter than the asphalt within this many px beside it.
MARKING_DELTA = 8.0
MARKING_BAND = 3


def road_rows(height: int, cut_top: float) -> slice:
    """The image rows below the horizon cut (what the detector reads)."""
    return slice(int(round(height * cut_top)), height)


def _marking_rows(lum: np.ndarray, label: np.ndarray, slot: int, band: int, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """For each row of ``slot``'s label with asphalt (non-lane pixels) within ``band`` px beside it:
    whether the marking there is ``delta`` brighter than that asphalt, and how many pixels of the
    label and the band are ``delta`` brighter than its darker side (paint bleeding into the band
    must not raise the reference)."""
    on = label == slot
    wide = cv2.dilate(on.astype(np.uint8), np.ones((1, 2 * band + 1), np.uint8)).astype(bool)
    near = wide & ~(label > 0)
    painted, widths = [], []
    for r in np.nonzero(on.any(axis=1))[0]:
        if not near[r].any():
            continue
        side = lum[r, near[r]]
        painted.append(float(lum[r, on[r]].mean() - side.mean()) > delta)
        widths.append(int((lum[r, wide[r]] > side.min() + delta).sum()))
    return np.array(painted, bool), np.array(widths, float)


def paint_coverage(lum: np.ndarray, label: np.ndarray, slot: int, band: int = MARKING_BAND,
                   delta: float = MARKING_DELTA) -> float:
    """Share of the rows of ``slot``'s label where the marking is at least ``delta`` grey levels
    brighter than the non-lane pixels within ``band`` px beside it (NaN: the slot is not in the
    label). A solid painted line covers ~1; a dashed one the dash's duty cycle."""
    painted, _ = _marking_rows(lum, label, slot, band, delta)
    return float(painted.mean()) if painted.size else float("nan")


def marking_width(lum: np.ndarray, label: np.ndarray, slot: int, band: int = MARKING_BAND,
                  delta: float = MARKING_DELTA) -> float:
    """Mean width in px of the paint of ``slot`` on the rows it covers (:func:`paint_coverage`): the
    pixels of the label and of the ``band`` px beside it that are ``delta`` brighter than the asphalt
    there (NaN: no painted row). Compared with the photos', it says whether strokes are too wide."""
    painted, widths = _marking_rows(lum, label, slot, band, delta)
    return float(widths[painted].mean()) if painted.any() else float("nan")


def _nanmean(values: Sequence[float]) -> float:
    """The mean of the finite values (NaN: none is)."""
    values = np.asarray(values, float)
    return float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")


def power_spectrum(gray: np.ndarray) -> np.ndarray:
    """Centred power spectrum of a grey image (mean removed, Hann window against edge leakage)."""
    g = gray.astype(np.float64)
    g = g - g.mean()
    window = np.outer(np.hanning(g.shape[0]), np.hanning(g.shape[1]))
    return np.abs(np.fft.fftshift(np.fft.fft2(g * window))) ** 2


def _frequency_grid(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    fy = np.fft.fftshift(np.fft.fftfreq(shape[0]))[:, None] * np.ones((1, shape[1]))
    fx = np.fft.fftshift(np.fft.fftfreq(shape[1]))[None, :] * np.ones((shape[0], 1))
    return fx, fy


def spectral_shares(power: np.ndarray) -> dict[str, float]:
    """Shares of the power above MIN_FREQUENCY: within WEDGE_DEG of the horizontal frequency axis
    (intensity varying along x only: vertical streaks), of the vertical axis (horizontal bands), and
    above HIGH_FREQUENCY (fine detail; low in blurred images)."""
    fx, fy = _frequency_grid(power.shape)
    radius = np.hypot(fx, fy)
    keep = radius >= MIN_FREQUENCY
    total = power[keep].sum()
    if total <= 0:
        return {"horizontal_axis": float("nan"), "vertical_axis": float("nan"), "high_frequency": float("nan")}
    angle = np.degrees(np.arctan2(np.abs(fy), np.abs(fx)))  # 0 on the fx axis, 90 on the fy axis
    return {"horizontal_axis": float(power[keep & (angle <= WEDGE_DEG)].sum() / total),
            "vertical_axis": float(power[keep & (angle >= 90 - WEDGE_DEG)].sum() / total),
            "high_frequency": float(power[keep & (radius >= HIGH_FREQUENCY)].sum() / total)}


def image_measures(image_bgr: np.ndarray, label: np.ndarray, cut_top: float) -> dict[str, Any]:
    """The per-image measures of :func:`painting_gap` on the rows below the cut."""
    rows = road_rows(image_bgr.shape[0], cut_top)
    rgb = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2RGB)[rows]
    lab = label[rows]
    lum = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
    power = power_spectrum(lum)
    coverage, widths = {}, []
    for slot in range(1, SLOTS.count + 1):  # one pass per slot gives both (as paint_coverage / marking_width)
        painted, slot_widths = _marking_rows(lum, lab, slot, MARKING_BAND, MARKING_DELTA)
        coverage[slot] = float(painted.mean()) if painted.size else float("nan")
        widths.append(float(slot_widths[painted].mean()) if painted.any() else float("nan"))
    return {"lane_contrast": lane_contrast(rgb, lab), "coverage": coverage, "marking_width": _nanmean(widths),
            "luminance": float(lum.mean()), "power": power, **spectral_shares(power)}


def _manifest(path: str | Path) -> tuple[list[dict], Path]:
    table = read_table(path, {"image": "image path", "label": "lane mask path",
                              "source_frame": "the source frame whose mask the image shows"}).to_pandas()
    if table.empty:
        raise InputError(path, "training manifest lists no image")
    return table.to_dict("records"), Path(path).parent


def _set_measures(rows: list[dict], base: Path, frames: set[str], per_frame: int, cut_top: float) -> dict[str, Any]:
    kept: dict[str, int] = {}
    images, power = [], None
    for r in rows:
        if r["source_frame"] not in frames or kept.get(r["source_frame"], 0) >= per_frame:
            continue
        kept[r["source_frame"]] = kept.get(r["source_frame"], 0) + 1
        image = read_image(base / r["image"], cv2.IMREAD_COLOR)
        label = load_label(base / r["label"], image.shape[1], image.shape[0])
        m = image_measures(image, label, cut_top)
        power = m["power"] if power is None else power + m["power"]
        images.append(m)

    def mean(key: str) -> float:
        return _nanmean([m[key] for m in images])

    coverage = {}
    for s in range(1, SLOTS.count + 1):
        value = _nanmean([m["coverage"][s] for m in images])
        coverage[str(s)] = None if np.isnan(value) else value  # None: no image of the set has this slot
    lum = np.array([m["luminance"] for m in images])
    return {"images": len(images), "frames": len(kept), "lane_contrast": mean("lane_contrast"),
            "marking_width_px": mean("marking_width"),
            "paint_coverage_per_slot": coverage, "spectral_horizontal_axis_share": mean("horizontal_axis"),
            "spectral_vertical_axis_share": mean("vertical_axis"), "spectral_high_frequency_share": mean("high_frequency"),
            "luminance_mean": float(lum.mean()), "luminance_spread_across_images": float(lum.std()),
            "_power": power / len(images)}


def _detector_summary(evaluation: str | Path | None, errors: str | Path | None) -> dict[str, Any] | None:
    if evaluation is None:
        return None
    out: dict[str, Any] = {}
    ev = read_json(evaluation)
    out["f1"] = ev["total"]["f1"]
    out["category_f1"] = {c: v["f1"] for c, v in ev.get("categories", {}).items()}
    if errors is not None:
        er = read_json(errors)
        out["recall_per_slot"] = er.get("recall_per_slot")
        out["false_lanes"], out["predicted_lanes"], out["gt_lanes"] = er["false_lanes"], er["predicted_lanes"], er["gt_lanes"]
        out["frames_with_fewer_lanes_than_gt"] = er["frames_with_fewer_lanes_than_gt"]
        out["frames"] = er["frames"]
    return out


def painting_gap(painted_manifest: str | Path, photo_manifest: str | Path, cut_top: float, out_json: str | Path,
                 out_png: str | Path | None = None, per_frame: int = 5,
                 painted_eval: dict[str, str | Path | None] | None = None,
                 photo_eval: dict[str, str | Path | None] | None = None) -> dict[str, Any]:
    """Compare a painted and a photographed training set on the masks both hold (up to
    ``per_frame`` images of each mask, below the source camera's ``cut_top``), and, given
    ``{"evaluation": PATH, "errors": PATH}`` of the detector trained on each, where they read
    targets differently. Writes ``out_json`` (and a figure: photo / paintings of a few masks, both
    sets' mean log spectra) and returns the dict."""
    painted, painted_base = _manifest(painted_manifest)
    photos, photo_base = _manifest(photo_manifest)
    shared = {r["source_frame"] for r in painted} & {r["source_frame"] for r in photos}
    if not shared:
        raise InputError(painted_manifest, f"shows none of the masks of {photo_manifest}")
    sets = {"painted": _set_measures(painted, painted_base, shared, per_frame, cut_top),
            "photos": _set_measures(photos, photo_base, shared, per_frame, cut_top)}
    powers = {k: v.pop("_power") for k, v in sets.items()}
    result: dict[str, Any] = {"painted_manifest": str(painted_manifest), "photo_manifest": str(photo_manifest),
                              "shared_masks": len(shared), "cut_top": float(cut_top), "sets": sets,
                              "note": "measured below cut_top; coverage = share of a slot's label rows "
                                      f"whose marking is >= {MARKING_DELTA:g} grey levels brighter than the asphalt within "
                                      f"{MARKING_BAND} px; "
                                      f"spectral shares of the power above {MIN_FREQUENCY} cycles/px"}
    detectors = {"painted": _detector_summary(**painted_eval) if painted_eval else None,
                 "photos": _detector_summary(**photo_eval) if photo_eval else None}
    if any(detectors.values()):
        result["detectors"] = detectors
    if out_png is not None:
        _figure(painted, painted_base, photos, photo_base, sorted(shared), powers, out_png)
        result["figure"] = str(out_png)
    write_json(out_json, result)
    return result


def _figure(painted, painted_base, photos, photo_base, shared: Sequence[str], powers, out_png,
            n_masks: int = 4, n_paintings: int = 3) -> None:
    plt = pyplot()

    picks = [shared[int(i)] for i in np.linspace(0, len(shared) - 1, min(n_masks, len(shared)))]
    fig, axes = plt.subplots(len(picks) + 1, 1 + n_paintings, figsize=(3.2 * (1 + n_paintings), 1.3 * (len(picks) + 1) + 1.2))
    axes = np.atleast_2d(axes)
    for i, frame in enumerate(picks):
        photo = next(r for r in photos if r["source_frame"] == frame)
        paints = [r for r in painted if r["source_frame"] == frame][:n_paintings]
        for j, (row, base) in enumerate([(photo, photo_base)] + [(p, painted_base) for p in paints]):
            axes[i, j].imshow(cv2.cvtColor(read_image(base / row["image"], cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB))
            axes[i, j].set_title(("photo " if j == 0 else "painting ") + frame, fontsize=7)
        for ax in axes[i]:
            ax.axis("off")
    spectra = {k: np.log10(v + 1e-9) for k, v in powers.items()}
    lo = min(s.min() for s in spectra.values())
    hi = max(s.max() for s in spectra.values())
    for j, key in enumerate(("photos", "painted")):
        axes[-1, j].imshow(spectra[key], cmap="magma", vmin=lo, vmax=hi)
        axes[-1, j].set_title(f"{key}: mean log power spectrum", fontsize=7)
    diff = spectra["painted"] - spectra["photos"]
    bound = float(np.abs(diff).max()) or 1.0
    axes[-1, 2 if n_paintings >= 2 else -1].imshow(diff, cmap="coolwarm", vmin=-bound, vmax=bound)
    axes[-1, 2 if n_paintings >= 2 else -1].set_title("painted - photos (log10)", fontsize=7)
    for ax in axes[-1]:
        ax.axis("off")
    save_figure(fig, out_png, dpi=110)
