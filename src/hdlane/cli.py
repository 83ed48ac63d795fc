"""The ``hdlane`` command line: each stage without the workflow.

    hdlane world  --config config/config.yaml --domain source --out results/world/source
    hdlane masks  --config config/config.yaml --world results/world/source --out results/masks/source
    hdlane eval culane   --anno-dir DIR --detect-dir DIR --list FILE [FILE|DIR ...]
    hdlane eval tusimple --pred FILE --gt FILE

Bad input ends with one line naming the file or key and the problem, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import InputError


def _world(args: argparse.Namespace) -> None:
    from .config import load_config
    from .world import build_world

    config = load_config(args.config)
    if args.domain not in config["domains"]:
        raise InputError(args.config, f"no domain named '{args.domain}' (have: {', '.join(config['domains'])})")
    domain = config["domains"][args.domain]
    out = Path(args.out)
    counts = build_world(domain, config["tile_size_m"], out / "tiles", out / "poses.parquet", out / "camera.yaml",
                         frame_prefix=domain["frame_prefix"])
    print(json.dumps(counts))


def _masks(args: argparse.Namespace) -> None:
    from .config import load_config
    from .masks import masks_for_chunk, merge_chunks

    config = load_config(args.config)
    spec = {k: v for k, v in config["masks"].items() if k != "n_chunks"}
    world, out = Path(args.world), Path(args.out)
    n = config["masks"]["n_chunks"]
    chunks = []
    for chunk in range(n):
        chunk_dir = out / f"chunk{chunk}"
        masks_for_chunk(world / "tiles", world / "poses.parquet", world / "camera.yaml", spec, n, chunk, chunk_dir)
        chunks.append(chunk_dir)
    merge_chunks(chunks, out / "lanes.parquet", out / "frames.parquet")
    print(json.dumps({"chunks": n, "out": str(out)}))


def build_parser() -> argparse.ArgumentParser:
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
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except InputError as exc:
        print(f"hdlane: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
