"""Running a trained detector outside the workflow: any folder of images and videos (any size), or
one video file (:mod:`.sources`) -> lanes in a benchmark's format, optionally drawn over the
frames; and ONNX export of the detector.

* **Cut.** The network sees the image below a cut (the rows above the horizon are removed). A
  checkpoint records the cut of the domain it was trained on (``cut_top``, a fraction of the
  height: that domain's ``crop.json``); images from another camera need their own
  (``cut_top=``). Checkpoints written before the cut was recorded fall back to CULane's
  reference 240 / 590.
* **Rows.** ``culane``: CULane's rule for any height — every 20 rows from the bottom up to the cut
  (the 18 official rows for a 590-row image). ``tusimple``: every 10 rows from the cut row to the
  bottom (160, 170, ..., 710 for a 720-row image with TuSimple's cut of 160).
* **Output.** ``culane``: ``<out>/<image path without suffix>.lines.txt`` mirroring the image tree;
  ``tusimple``: ``<out>/predictions.json`` (one JSON line per image: raw_file, lanes, h_samples,
  run_time in ms); frame i of a video is named ``<video path without suffix>/<i:06d>.jpg`` in both;
  ``overlay``: ``<out>/overlay/<image path>.jpg`` with the lanes drawn (magenta, slot number at the
  lowest point, as the error-analysis sheets draw predictions), ``<out>/overlay/<video path>.mp4``
  for a video;
  ``<out>/detect.json``: what was run, on what, how fast. The folder is written atomically.
* **ONNX.** :func:`export_onnx` writes the network (image batch -> its heads' outputs) with a
  dynamic batch axis and the checkpoint's config and cut in the model's metadata, so
  ``detect_folder(onnx=...)`` needs nothing else. Post-processing stays in numpy, shared by both.
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np

from ..core.checks import check_choice, check_number
from ..core.errors import InputError
from ..core.io import atomic_dir, atomic_path, write_jpeg, write_json
from ..world.horizon import REFERENCE_CUT
from .sources import OverlayVideos, Progress, find_inputs, frames

FORMATS = ("culane", "tusimple")
ONNX_OPSET = 18


def default_post() -> dict[str, Any]:
    """The post-processing the workflow uses by default (the schema's detector defaults)."""
    from ..config import validate_config
    from . import KEYPOINT_POSTPROCESS_KEYS, SLOT_POSTPROCESS_KEYS

    detector = validate_config({})["detector"]
    # Both kinds' options: a slot model takes its own, a keypoint model (ganet_small) its own.
    return {**{k: detector[k] for k in SLOT_POSTPROCESS_KEYS},
            **{k: detector["ganet"][k] for k in KEYPOINT_POSTPROCESS_KEYS}}


def culane_rows(height: int, cut_top: float) -> list[int]:
    from .infer import sample_rows

    return sample_rows(height, cut_top)


def tusimple_rows(height: int, cut_top: float) -> list[int]:
    from ..labels import tusimple_output_rows
    from .data import crop_rows

    return tusimple_output_rows(height, crop_rows(height, cut_top))


class OnnxPredictor:
    """An exported detector run with onnxruntime; the same interface as ``LanePredictor``."""

    def __init__(self, path: str | Path, threads: int | None = None):
        path = Path(path)
        try:
            import onnxruntime as ort
        except ImportError:
            raise InputError(path, "running an ONNX model needs onnxruntime: pip install 'hdlane[export]'") from None
        if not path.is_file():
            raise InputError(path, "ONNX model does not exist")
        options = ort.SessionOptions()
        if threads:
            options.intra_op_num_threads = int(threads)
        try:
            self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
            meta = self.session.get_modelmeta().custom_metadata_map
            self.cfg = json.loads(meta["hdlane_config"])
            self.cut_top = float(meta["hdlane_cut_top"]) if meta.get("hdlane_cut_top") else None
        except (KeyError, ValueError) as exc:
            raise InputError(path, f"not an ONNX model exported by hdlane ({type(exc).__name__} {exc})") from None
        except Exception as exc:  # onnxruntime's own errors for unreadable or invalid files
            raise InputError(path, f"not a readable ONNX model ({type(exc).__name__})") from None
        self.size = (self.cfg["input_width"], self.cfg["input_height"])
        from . import KEYPOINT_DETECTORS

        self.keypoints = self.cfg.get("name") in KEYPOINT_DETECTORS

    def probabilities(self, inputs_uint8: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from .inputs import to_input

        if self.keypoints:
            raise TypeError("a keypoint model has no slot probabilities; use outputs()")
        seg, exist = self.session.run(None, {"image": to_input(inputs_uint8)})
        seg = seg - seg.max(axis=1, keepdims=True)  # softmax over classes, as LanePredictor does
        prob = np.exp(seg)
        prob /= prob.sum(axis=1, keepdims=True)
        return prob.astype(np.float32), exist.astype(np.float32)

    def outputs(self, inputs_uint8: np.ndarray) -> dict[str, np.ndarray]:
        """What the shared decoder reads, as ``LanePredictor.outputs`` gives it."""
        from .inputs import to_input

        if not self.keypoints:
            prob, exist = self.probabilities(inputs_uint8)
            return {"prob": prob, "exist": exist}
        heatmap, start, sub = self.session.run(None, {"image": to_input(inputs_uint8)})
        return {"heatmap": (1.0 / (1.0 + np.exp(-heatmap[:, 0]))).astype(np.float32),
                "start_offset": start.astype(np.float32), "sub_offset": sub.astype(np.float32)}

    def lanes_of_inputs(self, inputs_uint8, rows, native_sizes, cuts, post):
        from .infer import LanePredictor

        return LanePredictor.lanes_of_inputs(self, inputs_uint8, rows, native_sizes, cuts, post)

    def lanes(self, images, rows, cut_top, post, native_sizes=None):
        from .infer import LanePredictor

        return LanePredictor.lanes(self, images, rows, cut_top, post, native_sizes)


PRECISIONS = ("model", "fp32", "bf16", "auto")


def _load(model: str | Path | None, onnx: str | Path | None, threads: int | None, precision: str = "model"):
    """(predictor, recorded cut or None, what was loaded, the precision it computes in)."""
    if (model is None) == (onnx is None):
        raise InputError("model/onnx", "give exactly one of a checkpoint (model) or an ONNX file (onnx)")
    check_choice("precision", precision, PRECISIONS)
    if onnx is not None:
        if precision == "bf16":
            raise InputError("precision", "an ONNX model runs in fp32 (onnxruntime's CPU provider); give fp32 or "
                                          "model")
        predictor = OnnxPredictor(onnx, threads)
        return predictor, predictor.cut_top, {"onnx": str(onnx)}, "fp32"
    from .infer import LanePredictor

    net, cfg, cut = load_checkpoint(model)
    predictor = LanePredictor(net, cfg, threads=threads, precision=None if precision == "model" else precision)
    return predictor, cut, {"model": str(model)}, predictor.precision


def load_checkpoint(model: str | Path):
    """(network, training config, recorded cut or None) of a detector checkpoint, read once."""
    from ..core.model_files import load_model_file
    from .checkpoint import detector_from_state

    state = load_model_file(model, "detector checkpoint", ("model", "config"))
    net, cfg = detector_from_state(state, model)
    return net, cfg, float(state["cut_top"]) if "cut_top" in state else None


def draw_lanes(image: np.ndarray, lanes: Sequence[tuple[int, Sequence[tuple[float, float]]]]) -> np.ndarray:
    """The image with each lane drawn and its slot number at its lowest point."""
    out = image.copy()
    thick = max(2, round(out.shape[0] / 200))
    for slot, pts in lanes:
        xy = np.round(np.asarray(pts, float)).astype(np.int32)
        cv2.polylines(out, [xy.reshape(-1, 1, 2)], False, (230, 40, 230), thick, cv2.LINE_AA)
        x, y = xy[np.argmax(xy[:, 1])]
        cv2.putText(out, str(slot), (int(x) + 4, int(y) - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4 + thick * 0.15,
                    (255, 255, 255), max(1, thick // 2), cv2.LINE_AA)
    return out


def detect_folder(images_dir: str | Path, out_dir: str | Path, model: str | Path | None = None,
                  onnx: str | Path | None = None, fmt: str = "culane", overlay: bool = False,
                  cut_top: float | None = None, post: dict[str, Any] | None = None, batch: int = 8,
                  threads: int | None = None, progress_every: int = 50, precision: str = "model") -> dict[str, Any]:
    """Lanes of every image under ``images_dir`` (module docstring); returns the summary written
    to ``<out_dir>/detect.json``. ``precision`` of a checkpoint's network: ``model`` = what its
    run trained with (as the workflow's ``predict``: bf16 autocast for a run trained in bf16 where
    the device has it), ``fp32`` = the ONNX export's arithmetic, so both give the same lanes,
    ``bf16`` / ``auto`` as for training."""
    check_choice("format", fmt, FORMATS)
    check_number("batch", batch, 1, integer=True)
    if threads is not None:
        check_number("threads", threads, 1, integer=True)
    if cut_top is not None:
        check_number("cut_top", cut_top, 0.0, 1.0, hi_open=True)
    post = {**default_post(), **(post or {})}
    for key in ("existence_threshold", "point_threshold"):
        check_number(key, post[key], 0.0, 1.0)
    root, inputs = find_inputs(images_dir)
    predictor, recorded, source, computed_in = _load(model, onnx, threads, precision)
    cut = cut_top if cut_top is not None else recorded if recorded is not None else REFERENCE_CUT["culane"]
    cut_from = "given" if cut_top is not None else "checkpoint" if recorded is not None else "CULane reference"
    out_frames, n_lanes, n_frames = [], 0, 0
    progress = Progress(sum(i.frames for i in inputs), progress_every)
    t0 = time.perf_counter()
    with atomic_dir(out_dir) as tmp:
        videos = OverlayVideos(tmp / "overlay")
        stream = frames(root, inputs)
        try:
            while batch_items := list(itertools.islice(stream, batch)):
                pictures = [picture for _, _, picture in batch_items]
                rows = [(culane_rows if fmt == "culane" else tusimple_rows)(im.shape[0], cut) for im in pictures]
                t = time.perf_counter()
                found = predictor.lanes(pictures, rows, cut, post)
                per_image_ms = (time.perf_counter() - t) * 1000.0 / len(batch_items)
                for (item, rel, picture), r, lanes in zip(batch_items, rows, found):
                    n_lanes += len(lanes)
                    if fmt == "culane":
                        from ..datasets.culane import write_lines_file

                        write_lines_file(tmp / rel.with_suffix(".lines.txt"), [np.array(pts) for _, pts in lanes])
                    else:
                        by_lane = [{int(y): x for x, y in pts} for _, pts in lanes]
                        out_frames.append({"raw_file": rel.as_posix(), "h_samples": r,
                                           "run_time": round(per_image_ms, 2),
                                           "lanes": [[float(b.get(int(h), -2)) for h in r] for b in by_lane]})
                    if overlay and item.video:
                        videos.write(item, draw_lanes(picture, lanes))
                    elif overlay:
                        write_jpeg(tmp / "overlay" / rel.with_suffix(".jpg"), draw_lanes(picture, lanes))
                n_frames += len(batch_items)
                progress.step(len(batch_items))
        finally:
            videos.close()
        if fmt == "tusimple":
            with atomic_path(tmp / "predictions.json") as part:
                part.write_text("".join(json.dumps(f, sort_keys=True) + "\n" for f in out_frames))
        seconds = time.perf_counter() - t0
        summary = {**source, "images": n_frames, "videos": sum(i.video for i in inputs), "lanes": n_lanes,
                   "format": fmt, "overlay": overlay,
                   "cut_top": cut, "cut_from": cut_from, "post": post, "precision": computed_in,
                   "input_size": list(predictor.size),
                   "seconds": seconds, "images_per_s": n_frames / max(seconds, 1e-9)}
        write_json(tmp / "detect.json", summary)
    return summary


def _keypoint_heads(net):
    """GANet-small's network returning, as a tuple, the outputs decoding reads (the LFA offsets
    are a training target only): what ONNX gets of a keypoint model."""
    import torch

    class KeypointHeads(torch.nn.Module):
        def __init__(self, inner):
            super().__init__()
            self.inner = inner

        def forward(self, x):
            out = self.inner(x)
            return out["heatmap"], out["start_offset"], out["sub_offset"]

    return KeypointHeads(net).eval()


def export_onnx(model: str | Path, out: str | Path, opset: int = ONNX_OPSET) -> dict[str, Any]:
    """The checkpoint's network as ONNX, dynamic batch, with the training config and recorded cut
    as metadata; checked against PyTorch before it is kept. Input ``image``: N x 3 x H x W float in
    the detector's normalisation. Outputs: a slot model (erfnet) ``seg`` logits N x 5 x H x W and
    ``exist`` N x 4; a keypoint model (ganet_small) ``heatmap`` logits N x 1 x h x w,
    ``start_offset`` and ``sub_offset`` N x 2 x h x w. Decoding stays in the shared numpy code."""
    import torch

    try:
        import onnx  # noqa: F401 - the exporter writes through it
        import onnxscript  # noqa: F401
    except ImportError:
        raise InputError(out, "ONNX export needs onnx and onnxscript: pip install 'hdlane[export]'") from None
    from . import KEYPOINT_DETECTORS

    net, cfg, cut = load_checkpoint(model)
    if cfg["name"] in KEYPOINT_DETECTORS:
        net, names = _keypoint_heads(net), ["heatmap", "start_offset", "sub_offset"]
    else:
        names = ["seg", "exist"]
    h, w = cfg["input_height"], cfg["input_width"]
    example = torch.rand(2, 3, h, w)
    batch_dim = torch.export.Dim("batch", min=1, max=4096)
    with atomic_path(out) as tmp:
        program = torch.onnx.export(net, (example,), None, input_names=["image"], output_names=names,
                                    dynamic_shapes=({0: batch_dim},), dynamo=True, opset_version=opset,
                                    verbose=False)
        program.save(str(tmp))
        proto = onnx.load(str(tmp))
        for key, value in (("hdlane_config", json.dumps(cfg, sort_keys=True)),
                           ("hdlane_cut_top", "" if cut is None else repr(cut))):
            entry = proto.metadata_props.add()
            entry.key, entry.value = key, value
        onnx.save(proto, str(tmp))
        # Kept only if onnxruntime gives PyTorch's outputs on a batch size other than the example's.
        check = torch.rand(3, 3, h, w, generator=torch.Generator().manual_seed(0))
        with torch.no_grad():
            want = [t.numpy() for t in net(check)]
        got = OnnxPredictor(tmp).session.run(None, {"image": check.numpy()})
        diff = max(float(np.abs(a - b).max()) for a, b in zip(want, got))
        if diff > 1e-4:
            raise InputError(out, f"exported model differs from the checkpoint by {diff:.2e} (> 1e-4); not written")
    return {"onnx": str(out), "input": ["batch", 3, h, w], "outputs": names, "opset": opset, "cut_top": cut,
            "max_abs_difference": diff}
