"""Label consistency of painted images: the source-only detector's lanes on painted candidates are
scored against the lanes of the scene they were painted from, beside the same on source photos."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from hdlane.detector.data import crop_rows
from hdlane.core.errors import InputError
from hdlane.core.io import write_table
from hdlane.surroundings.label_consistency import consistency_scores
from hdlane.report.tables import surroundings_markdown

CANVAS = (640, 240)  # the source camera
CUT = 100 / 240
LANE_X = (120.0, 320.0, 520.0)  # bottom x of three lanes, 200 px apart (no overlap at 30 px)


def _lanes(shift: float = 0.0) -> list[np.ndarray]:
    ys = np.arange(239, 99, -10, dtype=float)
    return [np.stack([x + shift + 0.3 * (ys - 239) * (1 if x > 320 else -1 if x < 320 else 0), ys], 1) for x in LANE_X]


def _draw(lanes: list[np.ndarray], size: tuple[int, int]) -> np.ndarray:
    """A grey image with the lanes as white strokes, drawn at ``size`` (scaled from the canvas)."""
    w, h = size
    img = np.full((h, w, 3), 60, np.uint8)
    sx, sy = w / CANVAS[0], h / CANVAS[1]
    for lane in lanes:
        pts = np.round(np.stack([lane[:, 0] * sx, lane[:, 1] * sy], 1) * 8).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], False, (255, 255, 255), thickness=max(2, int(8 * sx)), shift=3)
    return img


class StrokeReader:
    """A stand-in detector: the bright strokes of each sampled row, left to right, as lanes."""

    size = (320, 120)

    def lanes_of_inputs(self, inputs, rows, native_sizes, cuts, post):
        out = []
        in_w, in_h = self.size
        for img, rs, (w, h), cut in zip(inputs, rows, native_sizes, cuts):
            top = crop_rows(h, cut)
            per_lane: dict[int, list[tuple[float, float]]] = {}
            for y in rs:
                yi = int(np.clip(round((y - top) * in_h / (h - top)), 0, in_h - 1))
                bright = img[yi, :, 0] > 150
                edges = np.flatnonzero(np.diff(np.r_[0, bright.astype(np.int8), 0]))
                for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
                    per_lane.setdefault(k, []).append(((a + b - 1) / 2 * w / in_w, float(y)))
            out.append([(k + 1, np.array(p)) for k, p in sorted(per_lane.items()) if len(p) >= 2])
        return out


@pytest.fixture
def world(tmp_path):
    """Two held-out source photos; scene s1 painted on its lanes, scene s2 painted 100 px beside them."""
    lanes = _lanes()
    for fid in ("v1", "v2"):
        cv2.imwrite(str(tmp_path / f"{fid}.png"), _draw(lanes, CANVAS))
    write_table(tmp_path / "val.parquet", pa.Table.from_pandas(pd.DataFrame(
        [{"frame_id": f, "image": f"{f}.png", "lanes": json.dumps([l.tolist() for l in lanes]),
          "gt_width": CANVAS[0], "gt_height": CANVAS[1]} for f in ("v1", "v2")]), preserve_index=False))
    text = "".join("".join(f"{x:.3f} {int(y)} " for x, y in lane) + "\n" for lane in lanes)
    for fid in ("v1", "v2", "s1", "s2"):
        (tmp_path / f"{fid}.lines.txt").write_text(text)
    write_table(tmp_path / "frames.parquet", pa.Table.from_pandas(pd.DataFrame(
        [{"frame_id": f, "slots": [1, 2, 3], "lines": f"{f}.lines.txt"} for f in ("v1", "v2", "s1", "s2")]),
        preserve_index=False))
    write_table(tmp_path / "scenes.parquet", pa.Table.from_pandas(pd.DataFrame({"frame_id": ["s1", "s2"]}),
                                                                  preserve_index=False))
    chunk = tmp_path / "chunk0"
    chunk.mkdir()
    rows = []
    for scene, shift in (("s1", 0.0), ("s2", 100.0)):
        for c in range(3):
            # painted at half the camera resolution, as the generator paints on CPU
            rel = f"{scene}/{c:03d}.png"
            (chunk / scene).mkdir(exist_ok=True)
            cv2.imwrite(str(chunk / rel), _draw(_lanes(shift if c < 2 else 0.0), (320, 120)))
            rows.append({"scene_id": scene, "candidate": c, "seed": c, "path": rel})
    write_table(chunk / "index.parquet", pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False))
    return tmp_path


def test_painted_lanes_off_their_label_lower_consistency_and_slot_recall(world):
    out = consistency_scores(StrokeReader(), world / "val.parquet", world / "scenes.parquet", [world / "chunk0"],
                             world / "frames.parquet", {}, candidates_per_scene=2, cut_top=CUT)
    assert out["source_photos"]["frames"] == 2 and out["source_photos"]["f1"] == pytest.approx(1.0)
    painted = out["painted"]
    # s1's two candidates are read on their label, s2's two are read 100 px beside it
    assert painted["frames"] == 4 and (painted["tp"], painted["fp"], painted["fn"]) == (6, 6, 6)
    assert painted["f1"] == pytest.approx(0.5) and out["f1_ratio"] == pytest.approx(0.5)
    assert painted["slot_recall"] == {"1": 0.5, "2": 0.5, "3": 0.5}
    assert out["canvas"] == list(CANVAS)


def test_the_sheet_shows_one_candidate_per_scene_with_both_lane_sets(world):
    from hdlane.surroundings.label_consistency import consistency_sheet

    frames: list = []
    consistency_scores(StrokeReader(), world / "val.parquet", world / "scenes.parquet", [world / "chunk0"],
                       world / "frames.parquet", {}, candidates_per_scene=2, cut_top=CUT, sheet=frames)
    assert len(frames) == 2  # the first candidate of s1 and of s2
    (img1, gt1, found1), (img2, gt2, found2) = frames
    assert len(gt1) == len(found1) == 3
    first = np.asarray(found1[0][1])
    assert np.allclose(first[:, 0], np.interp(first[:, 1], gt1[0][::-1, 1], gt1[0][::-1, 0]), atol=2.0)
    second = np.asarray(found2[0][1])  # s2 is read 100 px beside its label
    assert np.abs(second[:, 0] - np.interp(second[:, 1], gt2[0][::-1, 1], gt2[0][::-1, 0])).min() > 90
    sheet = consistency_sheet(frames, CANVAS, cols=2)
    assert sheet.shape == (round(CANVAS[1] * 384 / CANVAS[0]) + 2, 2 * 386, 3)  # two tiles side by side
    green = (sheet[..., 1] > 150) & (sheet[..., 0] < 120) & (sheet[..., 2] < 120)
    magenta = (sheet[..., 0] > 150) & (sheet[..., 2] > 150) & (sheet[..., 1] < 120)
    assert green.sum() > 100 and magenta.sum() > 100


def test_the_first_candidates_by_index_are_read(world):
    # s2's third candidate is painted on its label: taking three per scene reads it too
    out = consistency_scores(StrokeReader(), world / "val.parquet", world / "scenes.parquet", [world / "chunk0"],
                             world / "frames.parquet", {}, candidates_per_scene=3, cut_top=CUT)
    assert out["painted"]["frames"] == 6 and out["painted"]["tp"] == 12


def test_a_scene_without_candidates_is_an_error_naming_the_manifest(world):
    write_table(world / "scenes.parquet", pa.Table.from_pandas(pd.DataFrame({"frame_id": ["s1", "v1"]}),
                                                               preserve_index=False))
    with pytest.raises(InputError, match="scene v1 has no candidate images") as err:
        consistency_scores(StrokeReader(), world / "val.parquet", world / "scenes.parquet", [world / "chunk0"],
                           world / "frames.parquet", {}, candidates_per_scene=2, cut_top=CUT)
    assert "scenes.parquet" in str(err.value)


def test_report_table_shows_consistency_and_diversity_per_generator():
    text = surroundings_markdown({"source": {
        "generator": "oasis", "ms_ssim_within_scene_mean": 0.42, "ms_ssim_between_source_photos_mean": 0.24,
        "label_consistency": {"painted": {"f1": 0.61}, "source_photos": {"f1": 0.8}, "f1_ratio": 0.7625}}})
    assert "| source | oasis | 0.610 | 0.800 | 0.76 | 0.420 | 0.240 |" in text
    # without a source-only detector the consistency columns stay empty, not zero
    text = surroundings_markdown({"source": {"generator": "oasis", "ms_ssim_within_scene_mean": 0.42,
                                             "ms_ssim_between_source_photos_mean": 0.24}})
    assert "| source | oasis | - | - | - | 0.420 | 0.240 |" in text


class BlindReader(StrokeReader):
    """Reads no lanes anywhere (an untrained detector)."""

    def lanes_of_inputs(self, inputs, rows, native_sizes, cuts, post):
        return [[] for _ in inputs]


def test_a_detector_that_reads_nothing_on_photos_gives_no_ratio_not_an_error(world, tmp_path):
    out = consistency_scores(BlindReader(), world / "val.parquet", world / "scenes.parquet", [world / "chunk0"],
                             world / "frames.parquet", {}, candidates_per_scene=2, cut_top=CUT)
    assert out["source_photos"]["tp"] == 0 and out["f1_ratio"] is None
    assert out["painted"]["fn"] == 12
