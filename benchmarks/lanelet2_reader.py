"""hdlane's Lanelet2 reader: the shipped example map, and how fast hostile XML is refused.

    python benchmarks/lanelet2_reader.py [--repeat 5] [--depth 10]

Times (best of ``--repeat``) ``read_lanelet2`` on ``data/maps/lanelet2/mapping_example.osm`` beside
the peer, the official ``lanelet2`` library (``lanelet2.io.load`` with a ``LocalCartesianProjector``
at hdlane's origin; a test extra with wheels for Linux x86-64, skipped where it is not installed).
Then the time hdlane takes to refuse a "billion laughs" file (``--depth`` nested entities of ten
references each: 10^(depth - 1) copies of "lol" if expanded) and an external entity, beside the standard
library's ElementTree on the same bomb (expat >= 2.4 stops it at its amplification limit; older
expat would expand it, so that row is skipped there). hdlane refuses any DTD before expanding
anything, so its time should not grow with ``--depth``. The test suite checks only that these files
are refused with an error naming them; the timing lives here, where a busy machine cannot fail it.
"""

from __future__ import annotations

import argparse
import importlib.util
import tempfile
import time
from pathlib import Path

from hdlane.core.errors import InputError
from hdlane.maps.lanelet2 import read_lanelet2

MAP = Path(__file__).resolve().parents[1] / "data" / "maps" / "lanelet2" / "mapping_example.osm"


def billion_laughs(path: Path, depth: int) -> Path:
    entities = "".join(f'<!ENTITY l{i} "{"&l%d;" % (i - 1) * 10 if i else "lol"}">' for i in range(depth))
    path.write_text(f'<?xml version="1.0"?><!DOCTYPE osm [{entities}]>'
                    f'<osm><node id="1" lat="&l{depth - 1};" lon="0"/></osm>')
    return path


def external_entity(path: Path) -> Path:
    path.write_text('<?xml version="1.0"?><!DOCTYPE osm [<!ENTITY x SYSTEM "file:///etc/passwd">]><osm>&x;</osm>')
    return path


def _best_time(fn, repeat: int) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def _refusal(path: Path):
    try:
        read_lanelet2(path)
    except InputError as exc:
        return f"InputError: {exc.problem}"
    return "read (not refused!)"


def _official(path: Path, origin: tuple[float, float, float]):
    import lanelet2
    from lanelet2.io import Origin
    from lanelet2.projection import LocalCartesianProjector

    return lanelet2.io.load(str(path), LocalCartesianProjector(Origin(*origin)))


def _stdlib(path: Path):
    import xml.etree.ElementTree as ET

    try:
        ET.parse(path)
    except ET.ParseError as exc:
        return f"ParseError: {str(exc).split(':')[0]}"
    return "parsed (expanded)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--depth", type=int, default=10, help="nesting depth of the billion-laughs entities")
    args = parser.parse_args()
    import pyexpat

    work = Path(tempfile.mkdtemp(prefix="lanelet2_reader_"))
    bomb = billion_laughs(work / "bomb.osm", args.depth)
    xxe = external_entity(work / "xxe.osm")
    print(f"best of {args.repeat}, 1 process; {MAP.name} {MAP.stat().st_size / 1e6:.1f} MB; "
          f"bomb depth {args.depth} ({bomb.stat().st_size} bytes, 10^{args.depth - 1} copies of 'lol' if expanded); "
          f"{pyexpat.EXPAT_VERSION}\n")
    print("| file | reader | seconds | result |")
    print("|---|---|---|---|")
    s, features = _best_time(lambda: read_lanelet2(MAP), args.repeat)
    lanelets = features.column("layer").count("lane_centerline")
    print(f"| {MAP.name} | hdlane `read_lanelet2` | {s:.3f} | {len(features)} features, {lanelets} lanelets |")
    if importlib.util.find_spec("lanelet2") is None:
        print(f"| {MAP.name} | official `lanelet2.io.load` | - | not installed (`pip install lanelet2`) |")
    else:
        frame = features.frame
        origin = (frame["origin_lat"], frame["origin_lon"], frame["origin_h"])
        s, official = _best_time(lambda: _official(MAP, origin), args.repeat)
        print(f"| {MAP.name} | official `lanelet2.io.load` | {s:.3f} | "
              f"{len(official.laneletLayer)} lanelets, {len(official.lineStringLayer)} line strings |")
    for path in (bomb, xxe):
        s, result = _best_time(lambda: _refusal(path), args.repeat)
        print(f"| {path.name} | hdlane `read_lanelet2` | {s:.4f} | {result} |")
    major, minor = (int(v) for v in pyexpat.version_info[:2])
    if (major, minor) >= (2, 4):
        s, result = _best_time(lambda: _stdlib(bomb), args.repeat)
        print(f"| {bomb.name} | stdlib `xml.etree.ElementTree` | {s:.4f} | {result} |")
    else:
        print(f"| {bomb.name} | stdlib `xml.etree.ElementTree` | - | skipped: {pyexpat.EXPAT_VERSION} has no "
              "amplification limit |")


if __name__ == "__main__":
    main()
