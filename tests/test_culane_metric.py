"""CULane metric: hand-made fixtures with independently derived counts, pixel exactness, parsing."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.optimize import linear_sum_assignment

from hdlane.datasets.culane import format_lines, parse_lines_text, read_lines_file
from hdlane.core.errors import InputError
from hdlane.metrics.assignment import official_assignment
from hdlane.metrics.culane import evaluate_culane, evaluate_culane_lists, match_frame
from hdlane.metrics.culane_spline import spline_points, spline_samples
from hdlane.metrics.lane_pixels import _pixels_many, _spans_many, frames_iou, rasterize_lane

from culane_fixtures import write_random_frames

ROWS = np.arange(590, 250, -10.0)


def vertical(x, rows=ROWS):
    return np.stack([np.full(len(rows), float(x)), rows], 1)


def write_frame(root, name, lanes):
    path = root / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(lanes if isinstance(lanes, str) else format_lines(lanes))


@pytest.fixture
def fixture(tmp_path):
    """Frames whose counts follow from the rules by hand (lanes 30 px wide, far apart unless noted)."""
    gt, pred = tmp_path / "gt", tmp_path / "pred"
    frames = {
        # name: (gt lanes, pred lanes or None for a missing file, tp, fp, fn)
        "same": ([vertical(300), vertical(800)], [vertical(300), vertical(800)], 2, 0, 0),
        "shifted_away": ([vertical(300)], [vertical(400)], 0, 1, 1),  # 100 px apart: no overlap
        "border": ([vertical(3)], [vertical(3)], 1, 0, 0),  # half the band is off the canvas
        "two_points": ([np.array([[500.0, 590], [700, 300]])], [np.array([[500.0, 590], [600, 445], [700, 300]])], 1, 0, 0),
        "reversed": ([vertical(900)[::-1]], [vertical(900)], 1, 0, 0),
        "empty_pred": ([vertical(300), vertical(600)], [], 0, 0, 2),
        "missing_pred": ([vertical(300)], None, 0, 0, 1),
        "more_pred": ([vertical(500)], [vertical(200), vertical(500), vertical(1200)], 1, 2, 0),
        "cross": ([], [vertical(400), vertical(900)], 0, 2, 0),
    }
    for name, (g, p, *_counts) in frames.items():
        write_frame(gt, f"drv/{name}.lines.txt", g)
        if p is not None:
            write_frame(pred, f"drv/{name}.lines.txt", p)
    (tmp_path / "list" / "test_split").mkdir(parents=True)
    (tmp_path / "list" / "test.txt").write_text("".join(f"/drv/{n}.jpg\n" for n in frames))
    (tmp_path / "list" / "test_split" / "test0_normal.txt").write_text(
        "".join(f"/drv/{n}.jpg\n" for n in frames if n != "cross"))
    (tmp_path / "list" / "test_split" / "test7_cross.txt").write_text("/drv/cross.jpg\n")
    return tmp_path, frames


def test_hand_fixture_counts(fixture):
    root, frames = fixture
    tp = sum(f[2] for f in frames.values())
    fp = sum(f[3] for f in frames.values())
    fn = sum(f[4] for f in frames.values())
    result = evaluate_culane(root / "list" / "test.txt", root / "gt", root / "pred", workers=1)
    assert (result["tp"], result["fp"], result["fn"]) == (tp, fp, fn) == (6, 5, 4)
    assert result["precision"] == pytest.approx(6 / 11)
    assert result["recall"] == pytest.approx(6 / 10)
    assert result["f1"] == pytest.approx(2 * (6 / 11) * 0.6 / (6 / 11 + 0.6))


def test_per_frame_counts(fixture):
    root, frames = fixture
    for name, (g, p, tp, fp, fn) in frames.items():
        r = match_frame(g, p or [])
        got_tp = int((r.matched_iou > 0.5).sum())
        assert (got_tp, r.n_pred - got_tp, r.n_gt - got_tp) == (tp, fp, fn), name


def test_categories_and_total(fixture):
    root, _ = fixture
    result = evaluate_culane_lists([root / "list" / "test_split"], root / "gt", root / "pred", workers=1)
    assert set(result["categories"]) == {"normal", "cross"}
    cross = result["categories"]["cross"]
    assert (cross["tp"], cross["fp"], cross["fn"]) == (0, 2, 0)
    assert cross["precision"] == 0.0 and cross["recall"] == -1.0  # no GT: recall undefined, report FP
    whole = evaluate_culane(root / "list" / "test.txt", root / "gt", root / "pred", workers=1)
    assert {k: result["total"][k] for k in ("tp", "fp", "fn")} == {k: whole[k] for k in ("tp", "fp", "fn")}


def test_threshold_is_strict_and_sweep_reports_mean(fixture):
    root, _ = fixture
    r = evaluate_culane(root / "list" / "test.txt", root / "gt", root / "pred", iou=0.999999, sweep=True, workers=1)
    assert r["tp"] == 5  # identical lanes have IoU exactly 1; the 2-point vs 3-point lane does not
    assert set(r["f1_by_iou"]) == {f"{t:.2f}" for t in np.arange(0.5, 0.96, 0.05)}
    assert r["mf1_50_95"] == pytest.approx(np.mean(list(r["f1_by_iou"].values())))
    a = vertical(300)
    assert match_frame([a], [a]).matched_iou[0] == 1.0


def test_unordered_points_are_not_sorted():
    t = np.linspace(0, 1, 12)
    lane = np.stack([300 + 600 * t ** 2, 590 - 300 * t], 1)  # curved: chords in shuffled order leave it
    shuffled = lane[np.random.default_rng(0).permutation(12)]
    assert match_frame([lane], [shuffled]).matched_iou[0] < 0.5  # a zigzag, as in the official tool
    assert match_frame([lane], [lane[::-1]]).matched_iou[0] == 1.0


def test_lane_with_fewer_than_two_points_counts_but_never_matches(tmp_path):
    lanes, issues = parse_lines_text("100 590 100 300 \n\n5 5 \n", "f")
    assert [len(l) for l in lanes] == [2, 0, 1]
    r = match_frame(lanes, [vertical(100)])
    assert r.n_gt == 3 and int((r.matched_iou > 0.5).sum()) == 1
    assert len(issues) == 2


def test_parsing_follows_the_official_reader():
    lanes, issues = parse_lines_text("1 2 3 4 abc 5 6 \n7 8 9\n1e2 -5 +3.5 .5 \n", "p")
    np.testing.assert_array_equal(lanes[0], [[1, 2], [3, 4]])  # stops at the first non-number
    np.testing.assert_array_equal(lanes[1], [[7, 8]])  # unpaired trailing number ignored
    np.testing.assert_array_equal(lanes[2], [[100, -5], [3.5, 0.5]])
    assert lanes[0].dtype == np.float32
    assert [i.line for i in issues] == [1, 2, 2]
    assert "abc" in str(issues[0]) and str(issues[0]).startswith("p:1:")


def test_strict_reader_names_file_and_line(tmp_path):
    path = tmp_path / "a.lines.txt"
    path.write_text("1 2 3 4 \n5 6 x\n")
    with pytest.raises(InputError, match=r"a\.lines\.txt: line 2: stops reading at 'x'"):
        read_lines_file(path, strict=True)
    assert len(read_lines_file(path)) == 2
    assert read_lines_file(tmp_path / "missing.lines.txt") == []


def test_spline_is_the_natural_cubic_spline_by_chord_length():
    rng = np.random.default_rng(1)
    for _ in range(20):
        n = int(rng.integers(3, 15))
        pts = np.stack([np.cumsum(rng.normal(0, 30, n)) + 800, np.linspace(590, 250, n)], 1).astype(np.float32)
        got = spline_points(pts)
        p64 = pts.astype(np.float64)
        s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(p64, axis=0), axis=1))])
        cs = CubicSpline(s, p64, bc_type="natural")
        t = np.concatenate([s[i] + (s[i + 1] - s[i]) * np.arange(50) / 50 for i in range(n - 1)] + [s[-1:]])
        np.testing.assert_allclose(got, cs(t), atol=2e-3)
        assert len(got) == 50 * (n - 1) + 1


def test_crop_rasterization_equals_official_full_canvas_drawing():
    rng = np.random.default_rng(2)
    for _ in range(60):
        n = int(rng.integers(2, 12))
        lane = np.stack([rng.uniform(-150, 1800) + np.cumsum(rng.normal(0, 40, n)),
                         np.sort(rng.uniform(-40, 640, n))[::-1]], 1).astype(np.float32)
        pts = spline_points(lane)
        ipts = np.rint(pts).astype(int)
        full = np.zeros((590, 1640), np.uint8)
        for a, b in zip(ipts[:-1], ipts[1:]):  # the official tool: one cv::line per segment
            cv2.line(full, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, 30)
        r = rasterize_lane(lane, 1640, 590, 30)
        mine = np.zeros_like(full)
        if r.mask is not None:
            mine[r.y0:r.y0 + r.mask.shape[0], r.x0:r.x0 + r.mask.shape[1]] = r.mask
        np.testing.assert_array_equal(mine, full)


def official_drawing(lane):
    """The official tool's pixels of one lane: one cv::line of width 30 per pair of samples."""
    full = np.zeros((590, 1640), np.uint8)
    if len(lane) < 2:
        return full
    with np.errstate(all="ignore"):
        pts = spline_points(np.asarray(lane, np.float32)).astype(np.float64)
        # cvRound of a Point2f (SSE2): NaN, inf and out-of-range values become INT_MIN
        ipts = np.where(np.isfinite(pts) & (np.abs(pts) < 2 ** 31 - 64), np.rint(np.nan_to_num(pts)), -2 ** 31)
    for a, b in zip(ipts.astype(np.int64)[:-1], ipts.astype(np.int64)[1:]):
        cv2.line(full, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, 30)
    return full


def assorted_lanes(rng, n):
    """Road-like lanes from the bottom edge, lanes below and along the edges, near the top edge,
    zigzags (rows not monotone), vertical lanes with 20-px rows, and lanes within one pixel."""
    lanes = []
    for i in range(n):
        k = i % 7
        m = int(rng.integers(3, 35))
        if k == 0:
            ys = np.arange(590, 590 - 10 * m, -10.0)
            lane = np.stack([rng.uniform(100, 1500) + np.cumsum(rng.normal(0, 6, m)), ys], 1)
        elif k == 1:
            lane = np.stack([rng.uniform(-150, 1800) + np.cumsum(rng.normal(0, 40, m)),
                             np.sort(rng.uniform(-40, 640, m))[::-1]], 1)
        elif k == 2:
            lane = np.stack([rng.uniform(20, 1620) + np.cumsum(rng.normal(0, 2, m)),
                             rng.uniform(-5, 40) + np.cumsum(rng.uniform(0, 1.5, m))], 1)
        elif k == 3:
            lane = np.stack([rng.uniform(100, 1500) + np.cumsum(rng.normal(0, 8, m)), 300 + np.cumsum(rng.normal(0, 8, m))], 1)
        elif k == 4:
            ys = np.arange(640, 640 - 10 * m, -10.0)
            lane = np.stack([rng.uniform(100, 1500) + np.cumsum(rng.normal(0, 3, m)), ys], 1)
        elif k == 5:
            ys = np.arange(580, 580 - 20 * m, -20.0)
            lane = np.stack([np.full(m, rng.uniform(20, 1620)), ys], 1)
        else:
            lane = rng.uniform(30, 1600, 2) + rng.uniform(0, 0.4, (m, 2))
        lanes.append(lane.astype(np.float32))
    return lanes


def test_row_runs_give_the_official_pixels_of_every_lane_they_take():
    # The fast path: a lane's pixels as one run per row, from stencils of OpenCV's thick line
    # away from the canvas edges and OpenCV strips along them. Every lane it takes must have
    # exactly the official pixels; the others are drawn whole (checked above).
    rng = np.random.default_rng(7)
    lanes = assorted_lanes(rng, 140)
    ipts, counts, drawable = _pixels_many(*spline_samples(lanes))
    spans, ok = _spans_many(ipts, counts, 1640, 590, 30)
    assert ok.sum() > 50  # the path is taken (edge, tiny and road-like lanes)
    for k, i in enumerate(np.flatnonzero(drawable)):
        if not ok[k]:
            continue
        mine = np.zeros((590, 1640), np.uint8)
        for row in np.flatnonzero(spans[k, 0] <= spans[k, 1]):
            mine[row, spans[k, 0, row]:spans[k, 1, row] + 1] = 1
        np.testing.assert_array_equal(mine, official_drawing(lanes[i]), err_msg=f"lane {i}")


def test_frame_ious_equal_official_pixel_counts():
    rng = np.random.default_rng(8)
    frames = []
    for _ in range(24):
        gt = assorted_lanes(rng, int(rng.integers(0, 5)))
        pred = [lane + np.float32(rng.normal(0, 4)) for lane in gt] if rng.random() < 0.5 else \
            assorted_lanes(rng, int(rng.integers(0, 5)))
        frames.append((gt, pred))
    for (gt, pred), sim in zip(frames, frames_iou(frames, 1640, 590, 30)):
        drawn_gt = [official_drawing(lane) for lane in gt]
        drawn_pred = [official_drawing(lane) for lane in pred]
        expected = np.zeros((len(gt), len(pred)))
        for i, a in enumerate(drawn_gt):
            for j, b in enumerate(drawn_pred):
                inter = int((a & b).sum())
                union = int(a.sum()) + int(b.sum()) - inter
                expected[i, j] = inter / union if union else np.nan  # 0 / 0, as in the official C++
        np.testing.assert_array_equal(sim, expected)  # NaN where both are NaN


def test_a_lane_within_one_pixel_is_drawn_as_its_round_cap():
    # All 50-per-piece samples round to one pixel: the official zero-length lines still draw the
    # cap there (before, dropping the repeated points left nothing to draw, and IoU 0).
    lane = np.array([[800.1, 300.2], [800.2, 300.3], [800.3, 300.1]], np.float32)
    assert rasterize_lane(lane, 1640, 590, 30).area == int(official_drawing(lane).sum()) > 600
    assert match_frame([lane], [lane]).matched_iou[0] == 1.0


def test_a_repeated_point_is_drawn_as_the_official_tool_draws_it(tmp_path):
    # A repeated point makes the spline divide by zero: its samples are NaN, which the official
    # Point2f -> Point conversion turns into (INT_MIN, INT_MIN), so the lane is drawn as thick lines
    # from its last point towards the far upper left. Counts of this frame from the official
    # evaluator (built from its sources): TP 4, FP 0, FN 0 at IoU 0.3. (hdlane drew nothing for such
    # a lane before, giving 3 / 1 / 1; older code stopped with ZeroDivisionError.)
    gt = ("1271.2 91.3 179 632\n"
          "26.10 170.42 154.74 171.2 383.13 172.99 416 174.550 446.360 175 530.2 174.775 565.8 174.5 577.7 "
          "174.198 613.134 175.35 627.2 172.6 742.4 173 752.482 170.8 782.9 170.845 827 172.170 948 171 1017.400 "
          "169.0 1052.3 170 1140.0 171.8 1146.7 172.278 1202.808 173.5 1236.6 173 1321.913 173.9 1545.973 175.604 "
          "1561.863 176.2\n"
          "149.352 600.000 149.4 580.00 149.352 560.000 149.4 540.00 149 520 149.4 500 149.35 480.0 149.4 460.000 "
          "149.352 440.000 149.35 420.0 149.35 400.0 149 380.000 149 360.00\n"
          "722.8 281 722.8 281 722.902 281 723 281.107 722.62 280.32 723.00 280.8 723 280.20 723.516 281\n")
    pred = ("1271.6 91 179.274 631.5\n"
            "25.4 170 154 170.439 382.38 172 415.70 174 446 174.45 529.41 174.04 565.066 173.734 577 173.47 612.39 "
            "174.62 626.457 172 741.7 172.11 751.735 170.1 782.155 170.1 827 171 946.9 170.528 1017 168.2 1051.547 "
            "170 1139.22 171.048 1146 171.5 1202.1 172.802 1235.9 172 1321.165 173.2 1545.225 175 1561.116 175.5\n"
            "149 540.0 149.4 360.0 149.4 520 149.4 440.0 149.352 380.000 149.4 420.0 149.352 560 149.35 580.00 "
            "149.4 400.0 149 500 149.352 600.00 149.4 460.000 149 480.00\n"
            "728.7 278 729 278.316 728.8 278 729.096 278 728.5 277.34 728.9 278 729.3 277 729.44 278.0\n")
    write_frame(tmp_path / "gt", "d/f.lines.txt", gt)
    write_frame(tmp_path / "pred", "d/f.lines.txt", pred)
    (tmp_path / "list.txt").write_text("/d/f.jpg\n")
    r = evaluate_culane(tmp_path / "list.txt", tmp_path / "gt", tmp_path / "pred", iou=0.3, workers=1)
    assert (r["tp"], r["fp"], r["fn"]) == (4, 0, 0)


@pytest.mark.parametrize("first_gt, first_pred, counts", [
    # Both first lanes lie right of the canvas: no pixel, IoU 0 / 0 = NaN in the official tool,
    # which its assignment passes over, pairing the second GT lane with the empty prediction.
    ("1742.52 448.99 1798.2 441.753 1793 383 1861.8 -13 1870 -12.893",
     "1739.816 448.108 1795.508 440.9 1790.7 382 1859.068 -13.56 1867 -13.78", (0, 2, 2)),
    # One-point lanes are never compared (IoU 0), so the second pair matches.
    ("500 300", "600 300", (1, 1, 1)),
])
def test_lanes_without_pixels_take_part_in_the_assignment_as_officially(tmp_path, first_gt, first_pred, counts):
    # Counts from the official evaluator (built from its sources) on these two frames.
    write_frame(tmp_path / "gt", "d/f.lines.txt", first_gt + "\n242.884 29 241.8 30.368 242.8 32.2 238 34.03 236.5 34\n")
    write_frame(tmp_path / "pred", "d/f.lines.txt", first_pred + "\n236.46 34 238.04 34.032 242.8 32.2 242 30 242.88 28.64\n")
    (tmp_path / "list.txt").write_text("/d/f.jpg\n")
    r = evaluate_culane(tmp_path / "list.txt", tmp_path / "gt", tmp_path / "pred", iou=0.5, workers=1)
    assert (r["tp"], r["fp"], r["fn"]) == counts


def test_opencv_draws_thick_lines_like_the_official_build():
    # OpenCV 4.6 (the reference C++ build) and 4.12 give 17372 pixels here; 4.13+ give 17374,
    # which is enough to move IoUs across a threshold. hdlane pins a matching OpenCV.
    im = np.zeros((590, 1640), np.uint8)
    cv2.line(im, (-49, 590), (515, 380), 1, 30)
    assert int(im.sum()) == 17372, f"OpenCV {cv2.__version__} rasterizes thick lines unlike the official tool"


def test_official_matching_tolerance_can_differ_from_the_optimum():
    # Derived by hand: row 0 starts at label 0.5, so both its edges (0.5, 0.495) are tight;
    # row 1 (label 0.006) finds column 0 tight (|0.006 - 0| < 0.01) and takes it by moving row 0
    # to column 1, although the optimum keeps row 0 on column 0.
    sim = np.array([[0.5, 0.495], [0.0, 0.006]])
    assert official_assignment(sim).tolist() == [1, 0]
    assert linear_sum_assignment(sim, maximize=True)[1].tolist() == [0, 1]
    # Ordinary cases agree with the optimum; more GT than predictions transposes.
    rng = np.random.default_rng(3)
    for _ in range(50):
        sim = rng.choice([0.0, 0.3, 0.6, 0.9], size=(int(rng.integers(1, 6)), int(rng.integers(1, 6))))
        got = official_assignment(sim)
        rows, cols = linear_sum_assignment(sim, maximize=True)
        assert sum(sim[i, j] for i, j in enumerate(got) if j >= 0) == pytest.approx(sim[rows, cols].sum())
        assert len({j for j in got if j >= 0}) == sum(j >= 0 for j in got)


def test_parallel_counts_equal_serial(tmp_path):
    write_random_frames(tmp_path, 150, seed=4)
    one = evaluate_culane(tmp_path / "list" / "test.txt", tmp_path / "gt", tmp_path / "pred", workers=1)
    two = evaluate_culane(tmp_path / "list" / "test.txt", tmp_path / "gt", tmp_path / "pred", workers=2)
    assert (one["tp"], one["fp"], one["fn"]) == (two["tp"], two["fp"], two["fn"])
    assert one["tp"] > 0 and one["fp"] > 0


def test_cli_prints_one_json_object(fixture):
    root, _ = fixture
    cmd = [sys.executable, "-m", "hdlane.cli", "eval", "culane", "--anno-dir", str(root / "gt"),
           "--detect-dir", str(root / "pred"), "--list", str(root / "list" / "test.txt"), "--workers", "1"]
    out = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    assert {"tp", "fp", "fn", "precision", "recall", "f1"} <= set(out)
    assert (out["tp"], out["fp"], out["fn"]) == (6, 5, 4)
    cmd[cmd.index("--list") + 1] = str(root / "list" / "test_split")
    out = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    assert set(out["categories"]) == {"normal", "cross"}
    bad = subprocess.run(cmd[:-4] + ["--list", str(root / "nope.txt")], capture_output=True, text=True)
    assert bad.returncode == 2 and "nope.txt" in bad.stderr and "Traceback" not in bad.stderr
