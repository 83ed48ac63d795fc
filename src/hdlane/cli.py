"""The ``hdlane`` command line: each stage without the workflow.

    hdlane world  --config config/config.yaml --domain source --out results/world/source
    hdlane masks  --config config/config.yaml --world results/world/source --out results/masks/source
    hdlane eval culane   --anno-dir DIR --detect-dir DIR --list FILE [FILE|DIR ...]
    hdlane eval tusimple --pred FILE --gt FILE
    hdlane detect --model MODEL.pt --images DIR|VIDEO --out DIR [--format culane|tusimple] [--overlay]
    hdlane export --model MODEL.pt --onnx OUT.onnx

Bad input ends with one line naming the file, option or key and the problem, and exit status 2
(a file that cannot be written or read for another reason: status 1).

Each command imports its stage's code when it runs, not at start-up: ``hdlane --help`` and a
short command need not load torch, OpenCV and pandas for stages they do not touch.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .core.checks import cli_type
from .core.errors import InputError, OutputError
from .core.io import atomic_dir


def _world(args: argparse.Namespace) -> None:
    from .config import load_config
    from .world.build import build_world

    config = load_config(args.config)
    if args.domain not in config["domains"]:
        raise InputError(args.config, f"no domain named '{args.domain}' (have: {', '.join(config['domains'])})")
    domain = config["domains"][args.domain]
    with atomic_dir(args.out) as out:  # all three or nothing: a failure leaves no partial world
        counts = build_world(domain, config["tile_size_m"], out / "tiles", out / "poses.parquet",
                             out / "camera.yaml", frame_prefix=domain["frame_prefix"])
    print(json.dumps(counts))


def _masks(args: argparse.Namespace) -> None:
    from .config import load_config
    from .masks.from_map import masks_for_chunk, merge_chunks

    config = load_config(args.config)
    spec = {k: v for k, v in config["masks"].items() if k != "n_chunks"}
    world = Path(args.world)
    n = config["masks"]["n_chunks"]
    with atomic_dir(args.out) as out:  # chunks and tables together, or nothing
        chunks = []
        for chunk in range(n):
            chunk_dir = out / f"chunk{chunk}"
            masks_for_chunk(world / "tiles", world / "poses.parquet", world / "camera.yaml", spec, n, chunk,
                            chunk_dir)
            chunks.append(chunk_dir)
        merge_chunks(chunks, out / "lanes.parquet", out / "frames.parquet")
    print(json.dumps({"chunks": n, "out": str(args.out)}))


def _eval_culane(args: argparse.Namespace) -> None:
    from .metrics.culane import evaluate_culane, evaluate_culane_lists

    kwargs = dict(iou=args.iou, lane_width=args.width, width=args.img_width, height=args.img_height,
                  sweep=args.sweep, workers=args.workers)
    if len(args.list) == 1 and Path(args.list[0]).is_file():
        result = evaluate_culane(args.list[0], args.anno_dir, args.detect_dir, **kwargs)
    else:
        result = evaluate_culane_lists(args.list, args.anno_dir, args.detect_dir, **kwargs)
    if result.get("parse_issues"):
        print(f"hdlane: warning: {result['parse_issues']} lane-file line(s) read leniently as the official tool "
              "does (non-numeric tokens, odd coordinates or lanes with < 2 points)", file=sys.stderr)
    print(json.dumps(result, indent=None if args.compact else 2))


def _eval_tusimple(args: argparse.Namespace) -> None:
    from .metrics.tusimple import MAX_RUN_TIME_MS, evaluate_tusimple

    limit = None if args.no_run_time_limit else MAX_RUN_TIME_MS
    print(json.dumps(evaluate_tusimple(args.pred, args.gt, derived_f1=not args.no_f1, max_run_time_ms=limit),
                     indent=None if args.compact else 2))


def _detect(args: argparse.Namespace) -> None:
    from .detector.apply import detect_folder

    post = {k: v for k, v in (("existence_threshold", args.existence_threshold),
                              ("point_threshold", args.point_threshold)) if v is not None}
    summary = detect_folder(args.images, args.out, model=args.model, onnx=args.onnx, fmt=args.format,
                            overlay=args.overlay, cut_top=args.cut_top, post=post, batch=args.batch,
                            threads=args.threads, precision=args.precision)
    print(json.dumps({k: summary[k] for k in ("images", "videos", "lanes", "format", "cut_top", "cut_from",
                                              "precision", "images_per_s")}))


def _export(args: argparse.Namespace) -> None:
    from .detector.apply import export_onnx

    print(json.dumps(export_onnx(args.model, args.onnx)))


def _digest(args: argparse.Namespace) -> int:
    from .core.digest import compare_digests, output_digests, read_digests, write_digests

    if args.against is None:
        n = write_digests(args.results, args.out) if args.out else None
        if n is None:
            for path, digest in output_digests(args.results).items():
                print(f"{digest}  {path}")
        return 0
    diff = compare_digests(read_digests(args.against), output_digests(args.results))
    for kind in ("missing", "new", "changed"):
        for path in diff[kind]:
            print(f"{kind}\t{path}")
    total = sum(len(v) for v in diff.values())
    print(f"{total} difference(s) between {args.against} and {args.results}", file=sys.stderr)
    return 1 if total else 0


def _config_docs(args: argparse.Namespace) -> int:
    from .config_docs import reference_markdown

    text = reference_markdown()
    if args.out:
        from .core.io import write_text  # atomic: a failed write leaves the old reference

        write_text(args.out, text)
    else:
        sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from .metrics.culane import MAX_CANVAS

    parser = argparse.ArgumentParser(prog="hdlane", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("world", help="build a domain's HD-map tiles, poses and camera")
    p.add_argument("--config", required=True)
    p.add_argument("--domain", default="source")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_world)

    p = sub.add_parser("masks", help="lane masks, lanes.parquet and .lines.txt for a built world")
    p.add_argument("--config", required=True)
    p.add_argument("--world", required=True, help="folder written by 'hdlane world'")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_masks)

    ev = sub.add_parser("eval", help="benchmark metrics (official CULane / TuSimple rules)")
    ev_sub = ev.add_subparsers(dest="benchmark", required=True)
    p = ev_sub.add_parser("culane", help="CULane F1: prints tp, fp, fn, precision, recall, f1 as JSON")
    p.add_argument("--anno-dir", required=True, help="root the list entries are appended to for GT .lines.txt")
    p.add_argument("--detect-dir", required=True, help="root of the predicted .lines.txt files")
    p.add_argument("--list", required=True, nargs="+",
                   help="a list file, several, or a folder of category lists (list/test_split)")
    p.add_argument("--width", type=cli_type(int, 1, MAX_CANVAS), default=30,
                   help=f"lane width in pixels, 1..{MAX_CANVAS} (official: 30)")
    p.add_argument("--iou", type=cli_type(float, 0.0, 1.0, hi_open=True), default=0.5,
                   help="IoU threshold in [0, 1); a lane is a TP if its IoU > threshold")
    p.add_argument("--img-width", type=cli_type(int, 1, MAX_CANVAS), default=1640,
                   help=f"canvas width in pixels, 1..{MAX_CANVAS}")
    p.add_argument("--img-height", type=cli_type(int, 1, MAX_CANVAS), default=590,
                   help=f"canvas height in pixels, 1..{MAX_CANVAS}")
    p.add_argument("--sweep", action="store_true", help="also F1 at IoU 0.50:0.05:0.95 and their mean")
    p.add_argument("--workers", type=cli_type(int, 1), default=None, help="processes, >= 1 (default: all CPUs)")
    p.add_argument("--compact", action="store_true", help="one-line JSON")
    p.set_defaults(func=_eval_culane)
    p = ev_sub.add_parser("tusimple", help="TuSimple accuracy, FP, FN as JSON")
    p.add_argument("--pred", required=True, help="prediction json lines")
    p.add_argument("--gt", required=True, help="label json lines (test_label.json)")
    p.add_argument("--no-f1", action="store_true", help="omit the derived (non-official) F1")
    p.add_argument("--no-run-time-limit", action="store_true",
                   help="leave out the official 200 ms latency rule (frames over it are still counted)")
    p.add_argument("--compact", action="store_true", help="one-line JSON")
    p.set_defaults(func=_eval_tusimple)

    p = sub.add_parser("detect", help="run a trained detector on a folder of images and videos, or on a video")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--model", help="a detector checkpoint (results/detector/<run>/model.pt)")
    which.add_argument("--onnx", help="a model written by 'hdlane export' (needs onnxruntime)")
    p.add_argument("--images", required=True, help="folder of images and videos, searched recursively (any size), "
                                                   "or one video file (read with OpenCV)")
    p.add_argument("--out", required=True, help="output folder (replaced as a whole)")
    p.add_argument("--format", choices=("culane", "tusimple"), default="culane",
                   help="culane: a .lines.txt per image; tusimple: predictions.json")
    p.add_argument("--overlay", action="store_true",
                   help="also write the images (and each video, as .mp4) with the lanes drawn (overlay/)")
    p.add_argument("--cut-top", type=cli_type(float, 0.0, 1.0, hi_open=True), default=None,
                   help="share of the image height above the road, cut before the network, in [0, 1) "
                        "(default: the cut the model was trained with)")
    p.add_argument("--existence-threshold", type=cli_type(float, 0.0, 1.0), default=None,
                   help="lane existence probability a slot needs, in [0, 1] (default: the config default)")
    p.add_argument("--point-threshold", type=cli_type(float, 0.0, 1.0), default=None,
                   help="lane probability a point needs, in [0, 1] (default: the config default)")
    p.add_argument("--batch", type=cli_type(int, 1, 1024), default=8, help="images per batch, 1..1024")
    p.add_argument("--threads", type=cli_type(int, 1, 1024), default=None, help="CPU threads (default: torch's)")
    p.add_argument("--precision", choices=("model", "fp32", "bf16", "auto"), default="model",
                   help="a checkpoint's arithmetic: model = what its run trained with (bf16 on a CPU or GPU that has "
                        "it, for a run trained so), fp32 = the ONNX export's (the same lanes as --onnx)")
    p.set_defaults(func=_detect)

    p = sub.add_parser("export", help="write a detector checkpoint (erfnet or ganet_small) as ONNX (dynamic batch)")
    p.add_argument("--model", required=True, help="a detector checkpoint")
    p.add_argument("--onnx", required=True, help="the .onnx file to write")
    p.set_defaults(func=_export)

    p = sub.add_parser("config-docs", help="the configuration reference (every key: type, default, description), "
                                           "generated from the config schema, as Markdown")
    p.add_argument("--out", help="write it here (docs/configuration.md in a checkout) instead of printing it")
    p.set_defaults(func=_config_docs)

    p = sub.add_parser("digest", help="digests of a run's result files (timings left out), or their differences "
                                      "from an earlier run's")
    p.add_argument("results", help="a results folder (e.g. results)")
    p.add_argument("--out", help="write '<sha256>  <path>' lines here instead of printing them")
    p.add_argument("--against", help="an earlier run's digest file: print what differs, exit 1 if anything does")
    p.set_defaults(func=_digest)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
    except InputError as exc:
        print(f"hdlane: error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"hdlane: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # unreadable folder, permission denied, ...: name the file, no traceback
        where = exc.filename or "hdlane"
        print(f"hdlane: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
