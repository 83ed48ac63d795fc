"""GANet-small: shapes, the deformable sampling, targets, decoding and one training step."""

import math

import cv2
import numpy as np
import pytest
import torch

from hdlane.detector import build_detector
from hdlane.detector.ganet import (STRIDE, GANetSmall, decode_keypoints, deformable_sample, ganet_loss,
                                   keypoint_targets, lane_keypoints, lanes_at_rows, stack_targets)


@pytest.mark.parametrize("size", [(96, 320), (128, 384), (256, 768)])
def test_output_shapes_at_three_input_sizes(size):
    h, w = size
    torch.manual_seed(0)
    model = GANetSmall(h, w, width=0.25, neck_channels=16, lfa_points=5).eval()
    with torch.no_grad():
        out = model(torch.rand(2, 3, h, w))
    assert out["heatmap"].shape == (2, 1, h // 8, w // 8)
    assert out["start_offset"].shape == (2, 2, h // 8, w // 8)
    assert out["sub_offset"].shape == (2, 2, h // 8, w // 8)
    assert out["lfa_offset"].shape == (2, 10, h // 8, w // 8)
    assert all(torch.isfinite(v).all() for v in out.values())


def test_full_width_ganet_small_has_the_reference_size():
    model = build_detector("ganet_small", input_height=320, input_width=800, width=1.0, neck_channels=64)
    backbone = sum(p.numel() for p in model.backbone.parameters())
    assert 11.1e6 < backbone < 11.3e6  # ResNet-18 without its classifier: 11.2M
    assert 11.2e6 < sum(p.numel() for p in model.parameters()) < 12.7e6  # reference ~12M with neck + heads


def test_sizes_not_divisible_by_32_are_refused():
    with pytest.raises(ValueError, match="divisible by 32"):
        GANetSmall(100, 320)


def _bilinear(f, x, y):
    """f (C, H, W) at (x, y) index coordinates, zero outside: the four neighbours by hand."""
    c, h, w = f.shape
    x0, y0 = math.floor(x), math.floor(y)
    out = torch.zeros(c, dtype=f.dtype)
    for yy in (y0, y0 + 1):
        for xx in (x0, x0 + 1):
            if 0 <= xx < w and 0 <= yy < h:
                out += f[:, yy, xx] * (1 - abs(x - xx)) * (1 - abs(y - yy))
    return out


def test_deformable_sampling_equals_the_direct_computation():
    g = torch.Generator().manual_seed(3)
    f = torch.rand(2, 3, 5, 7, generator=g, dtype=torch.float64)
    offsets = (torch.rand(2, 2 * 3, 5, 7, generator=g, dtype=torch.float64) - 0.5) * 6  # some fall outside
    sampled = deformable_sample(f, offsets)
    assert sampled.shape == (2, 3, 3, 5, 7)
    for b in range(2):
        for k in range(3):
            for i in range(5):
                for j in range(7):
                    x = j + float(offsets[b, 2 * k, i, j])
                    y = i + float(offsets[b, 2 * k + 1, i, j])
                    assert torch.allclose(sampled[b, k, :, i, j], _bilinear(f[b], x, y), atol=1e-10)


def test_zero_offsets_sample_the_cell_itself():
    f = torch.rand(1, 4, 6, 9)
    assert torch.allclose(deformable_sample(f, torch.zeros(1, 2, 6, 9))[:, 0], f, atol=1e-6)


def _label(h=128, w=384, lanes=((60, 140), (330, 230)), thickness=6):
    """Straight lanes from (bottom x) to (top x at row 16), slots 1.. in order."""
    label = np.zeros((h, w), np.uint8)
    for slot, (xb, xt) in enumerate(lanes, start=1):
        cv2.line(label, (xb, h - 1), (xt, 16), int(slot), thickness)
    return label


def test_targets_put_one_keypoint_per_row_and_point_at_the_lowest():
    label = _label()
    t = keypoint_targets(label, lfa_points=5)
    rows = label.shape[0] // STRIDE
    keypoints = lane_keypoints(label)
    assert sorted(keypoints) == [1, 2]
    for points in keypoints.values():
        assert set(points) == set(range(2, rows))  # rows from the lane's top (row 16) down
    assert t.keypoint.sum() == 2 * (rows - 2)
    assert np.all(t.heatmap[t.keypoint] == 1.0) and t.heatmap.max() == 1.0
    # every keypoint's start offset lands on its lane's lowest keypoint
    for slot, points in keypoints.items():
        bottom = max(points)
        for i, x in points.items():
            j = int(round(x))
            assert t.start_offset[1, i, j] == bottom - i
            assert abs(j + t.start_offset[0, i, j] - points[bottom]) < 1e-5
            assert abs(t.sub_offset[0, i, j]) <= 0.5
    # LFA targets: the same lane's keypoints on the rows around, where the lane has them
    i, j = 5, int(round(keypoints[1][5]))
    for k in range(5):
        row = i + k - 2
        assert t.lfa_valid[k, i, j] == (row in keypoints[1])
        if row in keypoints[1]:
            assert abs(j + t.lfa_offset[2 * k, i, j] - keypoints[1][row]) < 1e-5


def test_targets_decode_back_to_the_drawn_lanes():
    label = _label(lanes=((40, 150), (200, 190), (350, 230)))
    t = keypoint_targets(label)
    lanes = decode_keypoints(t.heatmap, t.start_offset, t.sub_offset)
    truth = lane_keypoints(label)
    assert len(lanes) == 3
    for pts, slot in zip(lanes, sorted(truth)):
        expected = truth[slot]
        assert len(pts) == len(expected)
        for x, y in pts:
            assert abs(x - expected[int(round(y))]) < 1e-5


def _lane_outputs(h8, w8, lanes, gap=()):
    """Heatmap and offsets as a perfect network would give them for lanes given as {row: x}."""
    heat = np.zeros((h8, w8), np.float32)
    start = np.zeros((2, h8, w8), np.float32)
    sub = np.zeros((2, h8, w8), np.float32)
    for points in lanes:
        bottom = max(points)
        for i, x in points.items():
            if i in gap:
                continue
            j = int(round(x))
            heat[i, j] = 0.9
            start[:, i, j] = (points[bottom] - j, bottom - i)
            sub[0, i, j] = x - j
    return heat, start, sub


def test_two_lanes_that_touch_at_the_top_are_not_merged():
    h8, w8 = 16, 48
    left = {i: 12 + (15 - i) * 0.74 for i in range(2, 16)}   # converging: x ~ 21.6 at the top row ...
    right = {i: 34 - (15 - i) * 0.74 for i in range(2, 16)}  # ... and x ~ 24.4, under 3 cells apart
    heat, start, sub = _lane_outputs(h8, w8, [left, right])
    lanes = decode_keypoints(heat, start, sub)
    assert len(lanes) == 2
    assert len(lanes[0]) == len(left) and len(lanes[1]) == len(right)
    assert lanes[0][:, 0].mean() < lanes[1][:, 0].mean()
    assert all(abs(x - left[int(round(y))]) < 1e-5 for x, y in lanes[0])


def test_a_lane_with_a_gap_keeps_one_start_point():
    h8, w8 = 16, 48
    lane = {i: 20 + 0.3 * i for i in range(1, 16)}
    heat, start, sub = _lane_outputs(h8, w8, [lane], gap=range(6, 10))
    lanes = decode_keypoints(heat, start, sub)
    assert len(lanes) == 1
    assert sorted(int(round(y)) for _, y in lanes[0]) == [i for i in range(1, 16) if not 6 <= i < 10]


def test_weak_and_short_lanes_are_dropped():
    heat, start, sub = _lane_outputs(16, 48, [{i: 10.0 for i in range(13, 16)}, {i: 30.0 for i in range(2, 16)}])
    assert len(decode_keypoints(heat, start, sub, min_points=4)) == 1
    assert decode_keypoints(heat * 0.3, start, sub) == []


def test_lanes_at_rows_maps_to_native_pixels_and_keeps_the_lane_span():
    pts = np.array([[10.0, 15.0], [12.0, 5.0]])  # feature index coordinates, bottom first
    (number, points), = lanes_at_rows([pts], rows=[590, 500, 400, 300], input_size=(128, 384),
                                      native_w=1640, native_h=590, cut=240)
    assert number == 1
    ys = [y for _, y in points]
    # keypoint rows 15 and 5 are input rows 123.5 and 43.5, native rows ~578.6 and ~359.8; each
    # reaches half a cell (4 input rows, ~10.9 native rows) further: rows 349 .. 589.5
    assert ys == [500, 400]
    x_at = {y: x for x, y in points}
    assert x_at[500] < x_at[400]  # the lane leans right going up, as its keypoints
    (_, points), = lanes_at_rows([pts], rows=[589, 349, 348], input_size=(128, 384), native_w=1640, native_h=590,
                                 cut=240)
    assert [y for _, y in points] == [589, 349]
    native = [((x + 0.5) * 8 * 1640 / 384 - 0.5, 240 + (y + 0.5) * 8 * 350 / 128 - 0.5) for x, y in pts]
    (xb, yb), (xt, yt) = native
    slope = (xt - xb) / (yt - yb)  # the end segment, carried past both ends
    assert points[0][0] == pytest.approx(xb + (589 - yb) * slope)
    assert points[1][0] == pytest.approx(xt + (349 - yt) * slope)


def test_one_training_step_lowers_the_loss_on_a_fixed_batch():
    torch.manual_seed(0)
    h, w = 96, 320
    model = GANetSmall(h, w, width=0.25, neck_channels=16, lfa_points=5)
    labels = [_label(h, w, lanes=((40, 120), (280, 200))), _label(h, w, lanes=((100, 150), (250, 180)))]
    targets = stack_targets([keypoint_targets(lab, lfa_points=5) for lab in labels])
    x = torch.rand(2, 3, h, w)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    model.train()
    before, terms = ganet_loss(model(x), targets)
    assert set(terms) == {"heatmap", "sub_offset", "start_offset", "lfa"}
    optimizer.zero_grad()
    before.backward()
    optimizer.step()
    after, _ = ganet_loss(model(x), targets)
    assert float(after.detach()) < float(before.detach())


# --- through the trainer, the checkpoint and the predictor -----------------------------------------

GANET_CFG = dict(name="ganet_small", width=0.25, input_width=192, input_height=64, steps=4, batch_size=4,
                 optimizer="adam", lr=0.002, momentum=0.9, weight_decay=1e-4, poly_power=0.9, warmup_steps=2,
                 background_weight=0.4, existence_weight=0.1, rotation_deg=0.0, flip_probability=0.0, device="cpu",
                 precision="fp32", channels_last=False, val_every=2,
                 ganet=dict(neck_channels=16, lfa_points=5, heatmap_radius=2))
GANET_POST = dict(keypoint_threshold=0.4, start_radius=1.5, assign_radius=1.5, min_points=3)


def _road_set(folder, n, seed=0, h=64, w=192):
    """Training and validation manifests of road-like images: 2-4 bright lines converging to a
    vanishing point, their slot masks, and the lanes as points."""
    import json

    import pandas as pd

    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rows, val = [], []
    for i in range(n):
        img = rng.normal(90, 12, (h, w, 3)).clip(0, 255).astype(np.uint8)
        mask = np.zeros((h, w), np.uint8)
        shift = int(rng.integers(-6, 7))
        slots = sorted(rng.choice(4, size=int(rng.integers(2, 5)), replace=False) + 1)
        for slot in slots:
            x0 = (20, 70, 122, 172)[slot - 1] + shift
            cv2.line(img, (x0, h - 1), (w // 2 + shift, 4), (235, 235, 235), 3)
            cv2.line(mask, (x0, h - 1), (w // 2 + shift, 4), int(slot), 3)
        cv2.imwrite(str(folder / f"{i}.png"), img)
        cv2.imwrite(str(folder / f"{i}_m.png"), mask)
        rows.append({"frame_id": str(i), "image": f"{i}.png", "label": f"{i}_m.png",
                     "exists": [int(s in slots) for s in range(1, 5)]})
        lanes = []
        for slot in slots:
            ys, xs = np.nonzero(mask == slot)
            lanes.append([[float(xs[ys == y].mean()), float(y)] for y in sorted(set(ys.tolist()))[::4]])
        val.append({"frame_id": str(i), "image": f"{i}.png", "lanes": json.dumps(lanes), "gt_width": w,
                    "gt_height": h})
    pd.DataFrame(rows).to_parquet(folder / "train.parquet")
    pd.DataFrame(val).to_parquet(folder / "val.parquet")
    return folder / "train.parquet", folder / "val.parquet"


def test_ganet_trains_through_the_detector_trainer_and_finds_the_lanes(tmp_path):
    from hdlane.detector.checkpoint import load_detector
    from hdlane.detector.infer import LanePredictor, sample_rows
    from hdlane.detector.train import train_detector

    manifest, val = _road_set(tmp_path, n=24)
    cfg = {**GANET_CFG, "steps": 240, "warmup_steps": 20, "val_every": 80}
    summary = train_detector(manifest, cfg, 0, tmp_path / "m.pt", tmp_path / "ck", val, GANET_POST, 0.0)
    assert summary["selected_val"]["f1"] > 0.6, summary["history"]
    model, saved = load_detector(tmp_path / "m.pt")
    assert saved["name"] == "ganet_small" and isinstance(model, GANetSmall)
    predictor = LanePredictor(model, saved, device=torch.device("cpu"))
    image = cv2.imread(str(tmp_path / "0.png"))
    (lanes,) = predictor.lanes([image], [sample_rows(64, 0.0, 4)], 0.0, GANET_POST)
    assert [number for number, _ in lanes] == list(range(1, len(lanes) + 1))
    starts = [min(pts, key=lambda p: -p[1])[0] for _, pts in lanes]
    assert starts == sorted(starts)  # numbered left to right
    with pytest.raises(TypeError, match="no slot probabilities"):
        predictor.probabilities(image[None])


def test_ganet_resume_gives_the_same_weights(tmp_path):
    from hdlane.detector.train import train_detector

    manifest, val = _road_set(tmp_path, n=8)
    train_detector(manifest, GANET_CFG, 0, tmp_path / "whole.pt", tmp_path / "ck1", val, GANET_POST, 0.0)
    first = train_detector(manifest, GANET_CFG, 0, tmp_path / "m.pt", tmp_path / "ck2", val, GANET_POST, 0.0,
                           stop_after_steps=2)
    assert first["interrupted_after_step"] == 2
    second = train_detector(manifest, GANET_CFG, 0, tmp_path / "m.pt", tmp_path / "ck2", val, GANET_POST, 0.0)
    assert [h["step"] for h in second["history"]] == [2, 4]
    a = torch.load(tmp_path / "whole.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "m.pt", weights_only=True)["model"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_a_checkpoint_of_one_detector_is_refused_by_the_other(tmp_path):
    import json
    import shutil

    from hdlane.detector.checkpoint import load_detector
    from hdlane.detector.train import train_detector
    from hdlane.core.errors import InputError

    manifest, val = _road_set(tmp_path, n=8)
    erfnet_cfg = {k: v for k, v in GANET_CFG.items() if k != "ganet"} | {"name": "erfnet", "input_height": 64}
    post = {"existence_threshold": 0.5, "point_threshold": 0.3, "blur": 1, "lane_probability": "slot",
            "point_search": "row", "track_window": 0.06}
    train_detector(manifest, erfnet_cfg, 0, tmp_path / "erfnet.pt", tmp_path / "ck_e", val, post, 0.0,
                   stop_after_steps=2)
    train_detector(manifest, {**erfnet_cfg, "steps": 2}, 0, tmp_path / "erfnet.pt", tmp_path / "ck_e2", val, post, 0.0)
    train_detector(manifest, {**GANET_CFG, "steps": 2}, 0, tmp_path / "ganet.pt", tmp_path / "ck_g", val, GANET_POST,
                   0.0)
    # A model file whose config names the other detector: one error naming the file.
    for weights, other in (("erfnet.pt", GANET_CFG), ("ganet.pt", erfnet_cfg)):
        state = torch.load(tmp_path / weights, weights_only=True)
        state["config"] = json.dumps({**other, "steps": 2, "seed": 0})
        torch.save(state, tmp_path / f"swapped-{weights}")
        with pytest.raises(InputError, match=r"swapped-.*weights do not fit the configured detector"):
            load_detector(tmp_path / f"swapped-{weights}")
    # An erfnet run's resumable checkpoint put where the ganet run keeps its own: refused, not resumed.
    (erfnet_latest,) = (tmp_path / "ck_e").glob("*/latest.pt")
    (ganet_folder,) = [p for p in (tmp_path / "ck_g").iterdir() if p.is_dir()]
    shutil.copy(erfnet_latest, ganet_folder / "latest.pt")
    with pytest.raises(InputError, match="checkpoint was made with another detector training config"):
        train_detector(manifest, {**GANET_CFG, "steps": 2}, 0, tmp_path / "g2.pt", tmp_path / "ck_g", val, GANET_POST,
                       0.0)


def test_hdlane_detect_runs_a_ganet_checkpoint_and_its_onnx_export_gives_the_same_lanes(tmp_path):
    import onnxruntime as ort

    from hdlane.datasets.culane import read_lines_file
    from hdlane.detector.apply import detect_folder, export_onnx
    from hdlane.detector.checkpoint import load_detector
    from hdlane.detector.inputs import to_input
    from hdlane.detector.train import train_detector

    manifest, val = _road_set(tmp_path / "set", n=8)
    train_detector(manifest, {**GANET_CFG, "steps": 2}, 0, tmp_path / "g.pt", tmp_path / "ck", val, GANET_POST, 0.0)
    images = tmp_path / "images"
    images.mkdir()
    for i in range(3):
        (images / f"{i}.jpg").write_bytes(cv2.imencode(".jpg", cv2.imread(str(tmp_path / "set" / f"{i}.png")))[1])
    # the keypoint decoder's options, all keypoints kept: every written lane is a CULane lines file entry
    post = {"keypoint_threshold": 0.01, "min_points": 2}
    summary = detect_folder(images, tmp_path / "out", model=tmp_path / "g.pt", cut_top=0.0, post=post, overlay=True)
    assert summary["images"] == 3 and summary["post"]["keypoint_threshold"] == 0.01
    written = sorted((tmp_path / "out").glob("*.lines.txt"))
    assert len(written) == 3 and sum(len(read_lines_file(p)) for p in written) == summary["lanes"] > 0
    assert len(list((tmp_path / "out" / "overlay").glob("*.jpg"))) == 3

    # The network to ONNX (deformable sampling as GridSample); decoding stays the shared numpy code.
    exported = export_onnx(tmp_path / "g.pt", tmp_path / "g.onnx")
    assert exported["outputs"] == ["heatmap", "start_offset", "sub_offset"] and exported["max_abs_difference"] <= 1e-4
    net, cfg = load_detector(tmp_path / "g.pt")
    session = ort.InferenceSession(str(tmp_path / "g.onnx"), providers=["CPUExecutionProvider"])
    for batch in (1, 4):  # the batch axis is dynamic
        x = to_input(np.random.default_rng(batch).integers(0, 255, (batch, cfg["input_height"], cfg["input_width"], 3),
                                                           dtype=np.uint8))
        with torch.no_grad():
            want = net(torch.from_numpy(x))
        for name, got in zip(("heatmap", "start_offset", "sub_offset"), session.run(None, {"image": x})):
            assert np.abs(got - want[name].numpy()).max() <= 1e-4, name
    onnx = detect_folder(images, tmp_path / "onnx", onnx=tmp_path / "g.onnx", cut_top=0.0, post=post)
    assert onnx["lanes"] == summary["lanes"]
    for path in written:
        a, b = read_lines_file(path), read_lines_file(tmp_path / "onnx" / path.name)
        assert len(a) == len(b)
        for lane_a, lane_b in zip(a, b):
            np.testing.assert_allclose(lane_a, lane_b, atol=0.01)
