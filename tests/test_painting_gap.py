"""The painting-gap study measures what it says: paint coverage follows the dashes, the spectral
shares find streaks and blur, and two training sets are compared on the masks both hold."""

import json

import cv2
import numpy as np
import pandas as pd
import pytest

from hdlane.core.errors import InputError
from hdlane.report.painting_gap import marking_width, paint_coverage, painting_gap, power_spectrum, spectral_shares

H, W = 64, 96


def _label() -> np.ndarray:
    label = np.zeros((H, W), np.uint8)
    label[:, 30:33] = 2  # two vertical lane lines, slots 2 and 3
    label[:, 60:63] = 3
    return label


def _image(label: np.ndarray, asphalt: int, dashed: bool) -> np.ndarray:
    image = np.full((H, W, 3), asphalt, np.uint8)
    for slot in (2, 3):
        on = label == slot
        if dashed:  # paint on every other run of 8 rows
            on &= ((np.arange(H) // 8) % 2 == 0)[:, None]
        image[on] = min(255, asphalt + 80)
    return image


def test_paint_coverage_is_the_share_of_label_rows_that_carry_paint():
    label = _label()
    solid = cv2.cvtColor(_image(label, 90, dashed=False), cv2.COLOR_BGR2GRAY).astype(np.float32)
    dashed = cv2.cvtColor(_image(label, 90, dashed=True), cv2.COLOR_BGR2GRAY).astype(np.float32)
    assert paint_coverage(solid, label, 2) == 1.0
    assert paint_coverage(dashed, label, 2) == pytest.approx(0.5)
    assert np.isnan(paint_coverage(solid, label, 1))  # slot 1 is not in the label
    unpainted = np.full((H, W), 90, np.float32)
    assert paint_coverage(unpainted, label, 3) == 0.0
    assert marking_width(solid, label, 2) == 3.0  # the label's 3 columns, nothing beside them
    wide = solid.copy()
    wide[:, 33:35] = wide[:, 31:32]  # paint bleeding 2 px right of the label
    assert marking_width(wide, label, 2) == 5.0
    assert np.isnan(marking_width(unpainted, label, 2))


def test_spectral_shares_find_streaks_bands_and_blur():
    x = np.arange(128)
    vertical_streaks = np.tile(np.cos(2 * np.pi * x / 6.0), (96, 1))  # varies along x only
    horizontal_bands = np.tile(np.cos(2 * np.pi * np.arange(96) / 6.0)[:, None], (1, 128))
    streaks = spectral_shares(power_spectrum(vertical_streaks))
    bands = spectral_shares(power_spectrum(horizontal_bands))
    assert streaks["horizontal_axis"] > 0.95 and streaks["vertical_axis"] < 0.01
    assert bands["vertical_axis"] > 0.95 and bands["horizontal_axis"] < 0.01
    noise = np.random.default_rng(0).normal(128, 30, (96, 128))
    sharp = spectral_shares(power_spectrum(noise))["high_frequency"]
    blurred = spectral_shares(power_spectrum(cv2.GaussianBlur(noise, (0, 0), 2.0)))["high_frequency"]
    assert sharp > 0.5 and blurred < 0.05


def _write_set(folder, name, frames, asphalt, dashed, per_frame):
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for f in frames:
        label_path = folder / f"{f}_label.png"
        cv2.imwrite(str(label_path), _label())
        for i in range(per_frame):
            image_path = folder / f"{name}_{f}_{i}.png"
            cv2.imwrite(str(image_path), _image(_label(), asphalt(f, i), dashed))
            rows.append({"frame_id": f"{f}_{i}", "image": image_path.name, "label": label_path.name,
                         "source_frame": f})
    path = folder / f"{name}.parquet"
    pd.DataFrame(rows).to_parquet(path)
    return path


def test_two_sets_are_compared_on_the_masks_both_hold(tmp_path):
    frames = [f"src{i:03d}" for i in range(6)]
    # photos: dashed markings under lighting that varies per frame; paintings: solid strokes, one look
    photos = _write_set(tmp_path / "photos", "photos", frames[:4], lambda f, i: 40 + 25 * int(f[-1]), True, 1)
    painted = _write_set(tmp_path / "painted", "painted", frames[1:], lambda f, i: 100, False, 3)
    out = painting_gap(painted, photos, 0.25, tmp_path / "gap.json", tmp_path / "gap.png", per_frame=2)
    assert out["shared_masks"] == 3  # src001..src003
    assert out["sets"]["painted"]["images"] == 6 and out["sets"]["photos"]["images"] == 3
    assert out["sets"]["photos"]["paint_coverage_per_slot"]["2"] == pytest.approx(0.5)
    assert out["sets"]["painted"]["paint_coverage_per_slot"]["2"] == 1.0
    assert out["sets"]["painted"]["paint_coverage_per_slot"]["1"] is None
    assert out["sets"]["painted"]["luminance_spread_across_images"] < 1.0
    assert out["sets"]["photos"]["luminance_spread_across_images"] > 10.0
    assert json.loads((tmp_path / "gap.json").read_text())["shared_masks"] == 3
    assert cv2.imread(str(tmp_path / "gap.png")) is not None


def test_sets_without_a_shared_mask_are_refused_naming_the_file(tmp_path):
    photos = _write_set(tmp_path / "photos", "photos", ["src000"], lambda f, i: 90, True, 1)
    painted = _write_set(tmp_path / "painted", "painted", ["src001"], lambda f, i: 90, False, 1)
    with pytest.raises(InputError, match=r"painted.parquet.*shows none of the masks"):
        painting_gap(painted, photos, 0.25, tmp_path / "gap.json")
    assert not (tmp_path / "gap.json").exists()
