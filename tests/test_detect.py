"""hdlane detect (a trained detector on any folder of images) and hdlane export (ONNX)."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
import torch

from hdlane.detector.apply import detect_folder, export_onnx
from hdlane.detector.sources import find_images
from hdlane.core.errors import InputError

CFG = {"name": "erfnet", "input_height": 32, "input_width": 96, "width": 0.25, "channels_last": False,
       "precision": "fp32", "device": "cpu"}
# Thresholds of 0: every slot gives a lane at its arg-max columns, so an untrained network still
# gives lanes to compare (the comparison is of the paths, not of the network's quality).
ALL_LANES = {"existence_threshold": 0.0, "point_threshold": 0.0}


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    from hdlane.detector import build_detector

    folder = tmp_path_factory.mktemp("model")
    torch.manual_seed(0)
    net = build_detector("erfnet", input_height=32, input_width=96, width=0.25)
    path = folder / "model.pt"
    torch.save({"model": net.state_dict(), "config": json.dumps(CFG), "cut_top": 0.375}, path)
    return path


@pytest.fixture
def images(tmp_path):
    rng = np.random.default_rng(0)
    root = tmp_path / "images"
    (root / "drive1").mkdir(parents=True)
    for rel, (h, w) in (("a.jpg", (590, 1640)), ("drive1/b.png", (720, 1280)), ("drive1/c.jpeg", (300, 400))):
        img = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
        cv2.line(img, (w // 4, h - 1), (w // 2, h // 2), (255, 255, 255), 6)
        assert cv2.imwrite(str(root / rel), img)
    (root / "notes.txt").write_text("not an image")
    return root


def test_culane_format_mirrors_the_tree_and_equals_the_predictor(model, images, tmp_path):
    from hdlane.datasets.culane import read_lines_file
    from hdlane.detector.apply import culane_rows
    from hdlane.detector.infer import load_predictor
    from hdlane.core.io import read_image

    out = tmp_path / "out"
    summary = detect_folder(images, out, model=model, post=ALL_LANES, overlay=True, batch=2)
    assert summary["images"] == 3 and summary["cut_top"] == 0.375 and summary["cut_from"] == "checkpoint"
    assert [p.as_posix() for p in find_images(images)] == ["a.jpg", "drive1/b.png", "drive1/c.jpeg"]
    predictor = load_predictor(model)
    post = {**summary["post"]}
    for rel in ("a.jpg", "drive1/b.png", "drive1/c.jpeg"):
        image = read_image(images / rel, cv2.IMREAD_COLOR)
        want = predictor.lanes([image], [culane_rows(image.shape[0], 0.375)], 0.375, post)[0]
        got = read_lines_file(out / rel.rsplit(".", 1)[0].__add__(".lines.txt"))
        assert len(got) == len(want) >= 1
        for lane, (_, pts) in zip(got, want):
            np.testing.assert_allclose(lane, np.array(pts, np.float32), atol=1e-3)
        overlay = cv2.imread(str(out / "overlay" / rel.rsplit(".", 1)[0].__add__(".jpg")))
        assert overlay.shape == image.shape  # drawn at the image's own size
    # CULane's own rows on a CULane-sized image: the 18 official rows from 589 up.
    assert culane_rows(590, 240 / 590) == [589 - 20 * m for m in range(18)]
    assert json.loads((out / "detect.json").read_text())["images"] == 3


def test_tusimple_format_is_readable_by_the_tusimple_tools(model, images, tmp_path):
    from hdlane.datasets.tusimple import read_predictions
    from hdlane.detector.apply import tusimple_rows

    detect_folder(images, tmp_path / "out", model=model, fmt="tusimple", cut_top=160 / 720, post=ALL_LANES)
    frames = read_predictions(tmp_path / "out" / "predictions.json")
    assert [f.raw_file for f in frames] == ["a.jpg", "drive1/b.png", "drive1/c.jpeg"]
    lines = [json.loads(line) for line in (tmp_path / "out" / "predictions.json").read_text().splitlines()]
    assert lines[1]["h_samples"] == list(range(160, 720, 10))  # TuSimple's rows for a 720-row image
    assert tusimple_rows(720, 160 / 720) == list(range(160, 720, 10))
    assert all(len(lane) == len(line["h_samples"]) for line in lines for lane in line["lanes"])


def test_bad_folders_and_images_are_named_and_leave_nothing(model, images, tmp_path):
    (images / "drive1" / "broken.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    with pytest.raises(InputError, match="broken.jpg: not a decodable image"):
        detect_folder(images, tmp_path / "out", model=model)
    assert not (tmp_path / "out").exists()
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="empty: has no images"):
        detect_folder(tmp_path / "empty", tmp_path / "out", model=model)
    with pytest.raises(InputError, match="nope: folder of images or video does not exist"):
        detect_folder(tmp_path / "nope", tmp_path / "out", model=model)
    with pytest.raises(InputError, match="give exactly one"):
        detect_folder(images, tmp_path / "out")
    proc = subprocess.run([sys.executable, "-m", "hdlane.cli", "detect", "--model", str(model), "--images",
                           str(images), "--out", str(tmp_path / "out"), "--cut-top", "1.2"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "argument --cut-top: must be in [0, 1)" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_onnx_export_equals_pytorch_and_detects_the_same_lanes(model, images, tmp_path):
    import onnxruntime as ort

    from hdlane.detector.checkpoint import load_detector
    from hdlane.detector.inputs import to_input

    proc = subprocess.run([sys.executable, "-m", "hdlane.cli", "export", "--model", str(model), "--onnx",
                           str(tmp_path / "m.onnx")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.splitlines()[-1])["max_abs_difference"] <= 1e-4
    net, _ = load_detector(model)
    session = ort.InferenceSession(str(tmp_path / "m.onnx"), providers=["CPUExecutionProvider"])
    for batch in (1, 5):  # the batch axis is dynamic
        x = to_input(np.random.default_rng(batch).integers(0, 255, (batch, 32, 96, 3), dtype=np.uint8))
        seg, exist = session.run(None, {"image": x})
        with torch.no_grad():
            want_seg, want_exist = net(torch.from_numpy(x))
        assert np.abs(seg - want_seg.numpy()).max() <= 1e-4 and np.abs(exist - want_exist.numpy()).max() <= 1e-4
    detect_folder(images, tmp_path / "torch", model=model, post=ALL_LANES)
    summary = detect_folder(images, tmp_path / "onnx", onnx=tmp_path / "m.onnx", post=ALL_LANES)
    assert summary["cut_top"] == 0.375  # the cut travels in the ONNX metadata
    for rel in ("a.lines.txt", "drive1/b.lines.txt", "drive1/c.lines.txt"):
        a = (tmp_path / "torch" / rel).read_text().split()
        b = (tmp_path / "onnx" / rel).read_text().split()
        assert len(a) == len(b) > 0
        np.testing.assert_allclose(np.array(a, float), np.array(b, float), atol=0.01)


def test_a_bf16_trained_model_detects_in_bf16_where_the_cpu_has_it_and_in_fp32_gives_the_onnx_lanes(
        model, images, tmp_path):
    """A run trained with precision auto predicts in bf16 on a CPU with native bf16 (as the
    workflow's predict does); --precision fp32 computes what the fp32 ONNX export computes."""
    from hdlane.core.registry import cpu_has_native_bf16

    state = torch.load(model, weights_only=True)
    auto = tmp_path / "auto.pt"
    torch.save({**state, "config": json.dumps({**CFG, "precision": "auto"})}, auto)
    export_onnx(auto, tmp_path / "m.onnx")
    native = cpu_has_native_bf16()
    as_trained = detect_folder(images, tmp_path / "model", model=auto, post=ALL_LANES)
    assert as_trained["precision"] == ("bf16" if native else "fp32")
    fp32 = detect_folder(images, tmp_path / "fp32", model=auto, post=ALL_LANES, precision="fp32")
    onnx = detect_folder(images, tmp_path / "onnx", onnx=tmp_path / "m.onnx", post=ALL_LANES)
    assert fp32["precision"] == onnx["precision"] == "fp32"
    for rel in ("a.lines.txt", "drive1/b.lines.txt", "drive1/c.lines.txt"):
        a = (tmp_path / "fp32" / rel).read_text().split()
        b = (tmp_path / "onnx" / rel).read_text().split()
        assert len(a) == len(b) > 0
        np.testing.assert_allclose(np.array(a, float), np.array(b, float), atol=0.01)
    with pytest.raises(InputError, match="an ONNX model runs in fp32"):
        detect_folder(images, tmp_path / "x", onnx=tmp_path / "m.onnx", precision="bf16")
    assert not (tmp_path / "x").exists()


def test_inference_runs_on_the_device_it_is_given_not_the_training_one(model):
    """The workflow's predict rule passes detector.device (what the SLURM profile's GPU is for);
    a model trained with device 'cpu' then runs where it is told."""
    from hdlane.detector.infer import load_predictor

    assert load_predictor(model).device.type == "cpu"  # the training config's device
    assert load_predictor(model, device="auto").device.type == ("cuda" if torch.cuda.is_available() else "cpu")
    predictor = load_predictor(model, device="meta")  # a device no CPU fallback could pass as
    assert predictor.device.type == "meta" and next(predictor.model.parameters()).device.type == "meta"


def test_several_processes_detecting_with_one_model_give_what_one_gives(model, images, tmp_path):
    """`hdlane detect` run from three processes at once on the same model file and images (as a
    batch system starts array jobs) writes, in each output folder, exactly what one process alone
    writes."""
    def command(out):
        return [sys.executable, "-m", "hdlane.cli", "detect", "--model", str(model), "--images", str(images),
                "--out", str(out), "--existence-threshold", "0", "--point-threshold", "0", "--threads", "1"]

    alone = tmp_path / "alone"
    subprocess.run(command(alone), check=True, capture_output=True)
    outs = [tmp_path / f"at_once{i}" for i in range(3)]
    procs = [subprocess.Popen(command(out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for out in outs]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err.decode()

    def lanes(folder):
        files = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.lines.txt"))
        return {rel: (folder / rel).read_text() for rel in files}

    want = lanes(alone)
    assert len(want) == 3 and all(text.strip() for text in want.values())
    assert all(lanes(out) == want for out in outs)


def _write_video(path, n, size=(320, 180), fps=12.0):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    assert writer.isOpened()
    rng = np.random.default_rng(1)
    for i in range(n):
        frame = rng.integers(0, 255, (size[1], size[0], 3), dtype=np.uint8)
        cv2.line(frame, (size[0] // 4 + 3 * i, size[1] - 1), (size[0] // 2, size[1] // 2), (255, 255, 255), 5)
        writer.write(frame)
    writer.release()


def test_videos_are_read_frame_by_frame_with_progress_and_an_overlay_video(model, images, tmp_path, capsys):
    from hdlane.datasets.culane import read_lines_file

    _write_video(images / "drive1" / "clip.avi", 7)
    summary = detect_folder(images, tmp_path / "out", model=model, post=ALL_LANES, overlay=True, batch=3,
                            progress_every=4)
    assert summary["images"] == 3 + 7 and summary["videos"] == 1
    frames = sorted((tmp_path / "out" / "drive1" / "clip").glob("*.lines.txt"))
    assert [p.name for p in frames] == [f"{i:06d}.lines.txt" for i in range(7)]
    assert all(len(read_lines_file(p)) > 0 for p in frames)
    # The overlay of a video is a video of the same length and size; images still get JPEGs.
    overlay = cv2.VideoCapture(str(tmp_path / "out" / "overlay" / "drive1" / "clip.mp4"))
    assert overlay.isOpened() and (overlay.get(cv2.CAP_PROP_FRAME_WIDTH), overlay.get(cv2.CAP_PROP_FRAME_HEIGHT)) \
        == (320, 180)
    n = 0
    while overlay.read()[0]:
        n += 1
    assert n == 7 and (tmp_path / "out" / "overlay" / "a.jpg").is_file()
    printed = capsys.readouterr().out
    assert "detect: 6/10 frames" in printed and "detect: 10/10 frames" in printed and "s left)" in printed

    # One video file given alone; TuSimple's raw_file names the frame.
    alone = detect_folder(images / "drive1" / "clip.avi", tmp_path / "alone", model=model, post=ALL_LANES,
                          fmt="tusimple")
    rows = [json.loads(line) for line in (tmp_path / "alone" / "predictions.json").read_text().splitlines()]
    assert alone["images"] == 7 and [r["raw_file"] for r in rows] == [f"clip/{i:06d}.jpg" for i in range(7)]
    # The same frames give the same lanes whichever way they were reached.
    a = (tmp_path / "out" / "drive1" / "clip" / "000003.lines.txt").read_text()
    lanes_again = detect_folder(images / "drive1" / "clip.avi", tmp_path / "again", model=model, post=ALL_LANES)
    assert lanes_again["images"] == 7 and (tmp_path / "again" / "clip" / "000003.lines.txt").read_text() == a


def test_an_unreadable_video_stops_the_run_naming_it_and_writes_nothing(model, images, tmp_path):
    (images / "broken.mp4").write_bytes(b"not a video" * 100)
    with pytest.raises(InputError, match=r"broken\.mp4.*not a readable video"):
        detect_folder(images, tmp_path / "out", model=model, post=ALL_LANES)
    assert not (tmp_path / "out").exists()
    proc = subprocess.run([sys.executable, "-m", "hdlane.cli", "detect", "--model", str(model), "--images",
                           str(images / "broken.mp4"), "--out", str(tmp_path / "cli")], capture_output=True, text=True)
    assert proc.returncode != 0 and "broken.mp4" in proc.stderr and "not a readable video" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "cli").exists()
