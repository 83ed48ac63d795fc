"""TuSimple metric: per-frame rules derived by hand, whole-file checks with the official messages."""

import json
import subprocess
import sys

import pytest

from hdlane.datasets.tusimple import TuSimpleFrame, read_labels, read_predictions, write_labels, write_predictions
from hdlane.core.errors import InputError
from hdlane.metrics.tusimple import SubmissionError, bench, evaluate_tusimple, official_output

H = list(range(160, 720, 10))  # 56 rows


def lane(x0, slope=0.0, absent_above=None):
    xs = [x0 + slope * (y - 160) for y in H]
    if absent_above is not None:
        xs = [x if y >= absent_above else -2 for x, y in zip(xs, H)]
    return xs


def test_perfect_prediction():
    gt = [lane(300), lane(600), lane(900)]
    assert bench(gt, gt, H, 10.0) == (1.0, 0.0, 0.0)


def test_threshold_is_20_px_for_vertical_lanes_and_widens_with_slope():
    gt = [lane(500)]
    assert bench([[x + 19.9 for x in gt[0]]], gt, H, 0)[0] == 1.0
    assert bench([[x + 20.0 for x in gt[0]]], gt, H, 0)[0] == 0.0  # strict <
    slanted = [lane(200, slope=1.0)]  # threshold 20 / cos(45 deg) = 28.28
    assert bench([[x + 28.0 for x in slanted[0]]], slanted, H, 0)[0] == 1.0
    assert bench([[x + 28.5 for x in slanted[0]]], slanted, H, 0)[0] == 0.0


def test_85_percent_rule():
    gt = [lane(500)]
    good47 = [x if i >= 9 else x + 50 for i, x in enumerate(gt[0])]  # 47/56 = 0.839
    good48 = [x if i >= 8 else x + 50 for i, x in enumerate(gt[0])]  # 48/56 = 0.857
    acc, fp, fn = bench([good47], gt, H, 0)
    assert (acc, fp, fn) == pytest.approx((47 / 56, 1.0, 1.0))
    acc, fp, fn = bench([good48], gt, H, 0)
    assert (acc, fp, fn) == pytest.approx((48 / 56, 0.0, 0.0))


def test_absent_rows_agree_and_negative_values_are_absent():
    gt = [lane(500, absent_above=400)]
    pred = [[x if x >= 0 else -7 for x in lane(505, absent_above=400)]]
    assert bench(pred, gt, H, 0)[0] == 1.0
    longer = [lane(505)]  # predicts rows the GT does not have: those rows are wrong
    assert bench(longer, gt, H, 0)[0] == pytest.approx(sum(y >= 400 for y in H) / 56)


def test_run_time_and_too_many_lanes_zero_the_frame():
    gt = [lane(300), lane(600)]
    assert bench(gt, gt, H, 201.0) == (0.0, 0.0, 1.0)
    assert bench(gt, gt, H, 200.0) == (1.0, 0.0, 0.0)
    four = gt + [lane(100), lane(1000)]
    assert bench(four, gt, H, 0)[0] == 1.0  # GT + 2 is still scored
    assert bench(four + [lane(1200)], gt, H, 0) == (0.0, 0.0, 1.0)


def test_best_match_is_not_one_to_one_so_fp_can_be_negative():
    gt = [lane(500), lane(510)]  # two GT lanes 10 px apart
    acc, fp, fn = bench([lane(505)], gt, H, 0)
    assert acc == 1.0 and fn == 0.0
    assert fp == -1.0  # 1 prediction - 2 matched


def test_more_than_four_gt_lanes_forgive_one_miss():
    gt = [lane(100 + 200 * i) for i in range(5)]
    pred = gt[:4]
    acc, fp, fn = bench(pred, gt, H, 0)
    # the missed lane (accuracy 0) is the lowest and is dropped; one FN is forgiven
    assert (acc, fp, fn) == (1.0, 0.0, 0.0)
    acc, fp, fn = bench(gt[:3], gt, H, 0)
    assert (acc, fp, fn) == pytest.approx((3 / 4, 0.0, 1 / 4))


def test_frame_without_gt():
    assert bench([], [], H, 0) == (0.0, 0.0, 0.0)
    assert bench([lane(3)], [], H, 0) == (0.0, 1.0, 0.0)  # scored: every prediction is an FP
    assert bench([lane(3), lane(300), lane(600)], [], H, 0) == (0.0, 0.0, 1.0)  # more than GT + 2


def _files(tmp_path, preds, gts):
    write_labels(tmp_path / "gt.json", gts)
    write_predictions(tmp_path / "pred.json", preds)
    return tmp_path / "pred.json", tmp_path / "gt.json"


def test_whole_file_means_over_gt_frames(tmp_path):
    g1 = TuSimpleFrame("clips/a/20.jpg", [lane(300), lane(700)], H)
    g2 = TuSimpleFrame("clips/b/20.jpg", [lane(400)], H)
    p1 = TuSimpleFrame("clips/a/20.jpg", [lane(300), lane(700), lane(1100)], run_time=5)
    p2 = TuSimpleFrame("clips/b/20.jpg", [], run_time=5)
    result = evaluate_tusimple(*_files(tmp_path, [p2, p1], [g1, g2]))  # order of lines is free
    assert result["accuracy"] == pytest.approx((1.0 + 0.0) / 2)
    assert result["fp"] == pytest.approx((1 / 3 + 0.0) / 2)
    assert result["fn"] == pytest.approx((0.0 + 1.0) / 2)
    assert "derived_f1_not_official" in result
    out = json.loads(official_output(result))
    assert [o["name"] for o in out] == ["Accuracy", "FP", "FN"]


@pytest.mark.parametrize("mutate, message", [
    (lambda p: p.pop(), "We do not get the predictions of all the test tasks"),
    (lambda p: p[0].pop("run_time"), "raw_file or lanes or run_time not in some predictions"),
    (lambda p: p[1].__setitem__("raw_file", "clips/zzz/20.jpg"), "do not exist in the test tasks"),
    (lambda p: p[0]["lanes"].append([1, 2, 3]), "Format of lanes error"),
    (lambda p: p[0].__setitem__("run_time", [3]), "Format of lanes error"),
])
def test_submission_checks_reject_the_file(tmp_path, mutate, message):
    gts = [TuSimpleFrame(f"clips/{c}/20.jpg", [lane(300)], H) for c in "ab"]
    preds = [{"raw_file": g.raw_file, "lanes": [lane(300)], "run_time": 1} for g in gts]
    mutate(preds)
    write_labels(tmp_path / "gt.json", gts)
    (tmp_path / "pred.json").write_text("".join(json.dumps(p) + "\n" for p in preds))
    with pytest.raises(SubmissionError, match=message) as info:
        evaluate_tusimple(tmp_path / "pred.json", tmp_path / "gt.json")
    assert str(tmp_path / "pred.json") in str(info.value)


def test_bad_json_line_is_named(tmp_path):
    write_labels(tmp_path / "gt.json", [TuSimpleFrame("a.jpg", [lane(3)], H)])
    (tmp_path / "pred.json").write_text('{"raw_file": "a.jpg", "lanes": [], "run_time": 1\n')
    with pytest.raises(SubmissionError, match=r"Fail to load json file of the prediction. \(line 1"):
        evaluate_tusimple(tmp_path / "pred.json", tmp_path / "gt.json")


def test_label_reader_explains_malformed_lines(tmp_path):
    path = tmp_path / "labels.json"
    path.write_text(json.dumps({"raw_file": "a", "lanes": [[1, 2]], "h_samples": [1, 2]}) + "\n" +
                    json.dumps({"raw_file": "b", "lanes": [[1, 2, 3]], "h_samples": [1, 2]}) + "\n")
    with pytest.raises(InputError, match=r"labels.json: line 2: lane 0 must have one number per h_sample \(2\)"):
        read_labels(path)
    path.write_text('{"raw_file": "a", "lanes": []}\n')
    with pytest.raises(InputError, match="line 1: needs raw_file, lanes and h_samples"):
        read_labels(path)
    path.write_text('{"raw_file": "a", "lanes": [], "run_time": "fast"}\n')
    with pytest.raises(InputError, match="run_time must be a single number"):
        read_predictions(path)


def test_round_trip_through_writers(tmp_path):
    frames = [TuSimpleFrame("clips/x/20.jpg", [lane(300.25, absent_above=300)], H)]
    write_labels(tmp_path / "l.json", frames)
    back = read_labels(tmp_path / "l.json")
    assert back[0].lanes == frames[0].lanes and back[0].h_samples == H


def test_cli(tmp_path):
    g = [TuSimpleFrame("a.jpg", [lane(300)], H)]
    p = [TuSimpleFrame("a.jpg", [lane(300)], run_time=3)]
    pred, gt = _files(tmp_path, p, g)
    out = subprocess.run([sys.executable, "-m", "hdlane.cli", "eval", "tusimple", "--pred", str(pred), "--gt", str(gt)],
                         capture_output=True, text=True, check=True).stdout
    assert json.loads(out)["accuracy"] == 1.0


def test_latency_rule_is_official_by_default_and_can_be_left_out(tmp_path):
    """A frame over 200 ms scores (0, 0, 1) officially; the workflow leaves the rule out (its run
    times measure the shared machine's load) and still counts those frames."""
    g1 = TuSimpleFrame("clips/a/20.jpg", [lane(300), lane(700)], H)
    g2 = TuSimpleFrame("clips/b/20.jpg", [lane(400)], H)
    p1 = TuSimpleFrame("clips/a/20.jpg", [lane(300), lane(700)], run_time=450.5)
    p2 = TuSimpleFrame("clips/b/20.jpg", [lane(400)], run_time=200)
    files = _files(tmp_path, [p1, p2], [g1, g2])
    official = evaluate_tusimple(*files)
    assert (official["accuracy"], official["fn"], official["over_run_time"]) == (0.5, 0.5, 1)
    assert official["run_time_rule"] == "official (200 ms)"
    relaxed = evaluate_tusimple(*files, max_run_time_ms=None)
    assert (relaxed["accuracy"], relaxed["fn"], relaxed["over_run_time"]) == (1.0, 0.0, 1)
    assert relaxed["run_time_rule"] == "not applied"


def test_workflow_evaluation_does_not_depend_on_the_measured_run_time(tmp_path):
    from hdlane.metrics.evaluate import evaluate_target

    gts = [TuSimpleFrame(f"clips/{c}/20.jpg", [lane(300), lane(700)], H) for c in "ab"]
    (tmp_path / "target").mkdir()
    (tmp_path / "pred").mkdir()
    write_labels(tmp_path / "target" / "test_label.json", gts)
    for run_time, name in ((5, "fast"), (900, "slow")):
        (tmp_path / "pred" / name).mkdir()
        write_predictions(tmp_path / "pred" / name / "predictions.json",
                          [TuSimpleFrame(g.raw_file, g.lanes, run_time=run_time) for g in gts])
    fast = evaluate_target("tusimple", tmp_path / "target", tmp_path / "pred" / "fast")
    slow = evaluate_target("tusimple", tmp_path / "target", tmp_path / "pred" / "slow")
    assert fast["accuracy"] == slow["accuracy"] == 1.0
    assert (fast["over_run_time"], slow["over_run_time"]) == (0, 2)
