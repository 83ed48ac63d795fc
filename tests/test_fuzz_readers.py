"""Fuzzed readers: every reader of a user's file, fed mutations of a valid file, either reads it or
raises one InputError naming the file — never another exception, never a hang.

Mutations (hypothesis, several stacked per example): truncation, byte flips, inserted and deleted
spans, numbers replaced by huge / negative / NaN / infinite ones, deep nesting, unicode (BOM,
NUL, right-to-left mark, accents), wrong types. Each reader gets 200 examples in the fast suite and
2,000 in the slow one, drawn from a fixed seed (``derandomize``: the same inputs on every run, so
CI cannot fail on a draw); ``HDLANE_FUZZ_EXAMPLES=N pytest tests/test_fuzz_readers.py`` explores N
fresh ones per reader in both. Every crash found became a fix and a regression case
(``test_crashes_found_by_fuzzing``).
"""

from __future__ import annotations

import io
import json
import os
import re
import signal
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hdlane.world.camera import Camera
from hdlane.config import load_config
from hdlane.datasets import culane as culane_ds
from hdlane.datasets.tusimple import read_labels, read_predictions
from hdlane.core.errors import InputError
from hdlane.core.io import read_image
from hdlane.maps.lanelet2 import read_lanelet2
from hdlane.maps.opendrive import read_opendrive
from hdlane.photos.domain import _photo_table
from hdlane.world.poses import load_poses

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = int(os.environ.get("HDLANE_FUZZ_EXAMPLES", "0")) or None  # None: the fixed sets below
FAST_EXAMPLES, SLOW_EXAMPLES = 200, 2000
SECONDS_PER_INPUT = 10  # a hang, not a slow machine: the slowest reader takes ~50 ms on a seed

NUMBERS = [b"1e309", b"-1e309", b"nan", b"NaN", b"inf", b"-inf", b"-0", b"0", b"-5", b"1e-320",
           b"99999999999999999999999999", b"0x1F", b"1_000", b"true", b"null", b"[]", b"{}", b'"7"']
UNICODE = ["\ufeff", "\x00", "\u202e", "é", "𝕏", "\r", "\t", "'", '"', "<", "&", "\\"]


@st.composite
def mutated(draw, seed: bytes) -> bytes:
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["truncate", "flip", "insert", "delete", "number", "unicode", "nest"]))
        at = draw(st.integers(0, max(len(data), 1)))
        if kind == "truncate":
            del data[at:]
        elif kind == "flip" and data:
            data[min(at, len(data) - 1)] = draw(st.integers(0, 255))
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif kind == "delete":
            del data[at:at + draw(st.integers(1, 64))]
        elif kind == "number":
            numbers = list(re.finditer(rb"-?\d+(\.\d+)?(e-?\d+)?", bytes(data)))
            if numbers:
                m = numbers[draw(st.integers(0, len(numbers) - 1))]
                data[m.start():m.end()] = draw(st.sampled_from(NUMBERS))
        elif kind == "unicode":
            data[at:at] = draw(st.sampled_from(UNICODE)).encode("utf-8")
        elif kind == "nest":
            depth = draw(st.sampled_from([50, 5000, 100000]))
            opener, closer = draw(st.sampled_from([(b"[", b"]"), (b"{a: ", b"}"), (b"<a>", b"</a>")]))
            data[at:at] = opener * depth + closer * draw(st.sampled_from([0, depth]))
    return bytes(data)


@contextmanager
def time_limit(seconds: int):
    def stop(signum, frame):
        raise TimeoutError(f"the reader ran for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def read_or_refuse(read, path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` and read it: success, or an InputError that names the file."""
    path.write_bytes(data)
    try:
        with time_limit(SECONDS_PER_INPUT):
            read(path)
    except InputError as exc:
        assert str(exc).startswith(str(path)), f"the error does not name the file first: {exc}"


def fuzz(seed: bytes, suffix: str, read, examples: int):
    """A hypothesis test of ``read`` on mutations of ``seed`` written to a file with ``suffix``:
    ``examples`` of a fixed set, or HDLANE_FUZZ_EXAMPLES fresh ones."""
    @settings(max_examples=EXAMPLES or examples, derandomize=EXAMPLES is None, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.function_scoped_fixture])
    @given(data=mutated(seed))
    def run(tmp_path, data):
        read_or_refuse(read, tmp_path / f"input{suffix}", data)
    return run


# --- seeds: small valid files of each format ------------------------------------------------------

LANELET2 = ("<?xml version='1.0' encoding='UTF-8'?>\n<osm version='0.6'>\n"
            + "".join(f"  <node id='{i}' lat='49.00{i}' lon='8.40{i}'/>\n" for i in range(1, 7))
            + "  <way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/>"
              "<tag k='type' v='line_thin'/><tag k='subtype' v='dashed'/></way>\n"
              "  <way id='11'><nd ref='4'/><nd ref='5'/><nd ref='6'/>"
              "<tag k='type' v='line_thin'/><tag k='subtype' v='solid'/></way>\n"
              "  <relation id='20'><member type='way' ref='10' role='left'/>"
              "<member type='way' ref='11' role='right'/>"
              "<tag k='type' v='lanelet'/><tag k='subtype' v='road'/></relation>\n</osm>\n").encode()

OPENDRIVE = (ROOT / "data/maps/opendrive/straight_500m_roadmarks.xodr").read_bytes()


def _poses_frame() -> pd.DataFrame:
    n = 4
    return pd.DataFrame({"frame_id": [f"f{i:03d}" for i in range(n)], "x": np.arange(n) * 2.5,
                         "y": np.zeros(n), "z": np.zeros(n), "qw": np.ones(n), "qx": np.zeros(n),
                         "qy": np.zeros(n), "qz": np.zeros(n)})


def _parquet(df: pd.DataFrame) -> bytes:
    sink = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), sink)
    return sink.getvalue()


POSES_CSV = _poses_frame().to_csv(index=False).encode()
POSES_PARQUET = _parquet(_poses_frame())
# One byte of the pandas notes in the file's ARROW:schema (base64: '"numpy_type"' becomes '"a5mpy_type"'),
# the flip that made to_pandas() raise KeyError; the pattern must be there (pinned pyarrow writes it).
ONE_PANDAS_METADATA_FLIP = (b"IiwgIm51bX", b"IiwgImE1bX")
assert ONE_PANDAS_METADATA_FLIP[0] in POSES_PARQUET
CALIBRATION = {"image_width": 1640, "image_height": 590, "fx": 1000.0, "fy": 1000.0, "cx": 820.0, "cy": 295.0,
               "distortion": [0.0, 0.0, 0.0, 0.0, 0.0],
               "camera_to_vehicle": {"translation_m": [1.5, 0.0, 1.4],
                                     "rotation_deg": {"roll": 0.0, "pitch": 2.0, "yaw": 0.0}}}
CULANE_LINES = b"100.5 589 140.25 569 180 549\n1500 589 1460.5 569\n"
CULANE_LIST = b"/driver_1/a/00000.jpg\n/driver_1/a/00030.jpg\n"
CULANE_TRAIN_LIST = (b"/driver_1/a/00000.jpg /laneseg_label_w16/driver_1/a/00000.png 1 1 1 0\n"
                     b"/driver_1/a/00030.jpg /laneseg_label_w16/driver_1/a/00030.png 0 1 1 1\n")
TUSIMPLE_LABELS = (json.dumps({"raw_file": "clips/a/1/20.jpg", "h_samples": [160, 170, 180],
                               "lanes": [[-2, 600, 610], [700, 690, -2]]}) + "\n").encode()
TUSIMPLE_PREDICTIONS = (json.dumps({"raw_file": "clips/a/1/20.jpg", "run_time": 12.5,
                                    "lanes": [[-2, 600, 610]]}) + "\n").encode()
PHOTO_TABLE = pd.DataFrame({"frame_id": ["f000", "f001"], "photo": ["a.png", "b.png"]})


def _png() -> bytes:
    import cv2

    ok, buf = cv2.imencode(".png", np.arange(48, dtype=np.uint8).reshape(4, 4, 3))
    assert ok
    return buf.tobytes()


def _calibration_reader(path):
    Camera.load(path)


def _config_reader(path):
    load_config(path)


def test_the_seeds_are_valid(tmp_path):
    """The mutations start from files each reader accepts."""
    for seed, suffix, read in READERS:
        path = tmp_path / f"seed{suffix}"
        path.write_bytes(seed)
        read(path)


READERS = [
    (LANELET2, ".osm", read_lanelet2),
    (OPENDRIVE, ".xodr", read_opendrive),
    (POSES_CSV, ".csv", load_poses),
    (POSES_PARQUET, ".parquet", load_poses),
    (yaml.safe_dump(CALIBRATION).encode(), ".yaml", _calibration_reader),
    (json.dumps(CALIBRATION).encode(), ".json", _calibration_reader),
    ((ROOT / "config/smoke.yaml").read_bytes(), ".yaml", _config_reader),
    (CULANE_LINES, ".lines.txt", lambda p: culane_ds.read_lines_file(p, strict=True)),
    (CULANE_LIST, ".txt", culane_ds.read_list),
    (CULANE_TRAIN_LIST, ".txt", culane_ds.read_train_list),
    (TUSIMPLE_LABELS, ".json", read_labels),
    (TUSIMPLE_PREDICTIONS, ".json", read_predictions),
    (PHOTO_TABLE.to_csv(index=False).encode(), ".csv", _photo_table),
    (_parquet(PHOTO_TABLE), ".parquet", _photo_table),
    (_png(), ".png", read_image),
]
NAMES = ["lanelet2_osm", "opendrive", "poses_csv", "poses_parquet", "calibration_yaml", "calibration_json",
         "config_yaml", "culane_lines", "culane_list", "culane_train_list", "tusimple_labels",
         "tusimple_predictions", "photo_table_csv", "photo_table_parquet", "photo_png"]


@pytest.mark.parametrize("seed, suffix, read", READERS, ids=NAMES)
def test_a_mutated_file_is_read_or_refused_naming_it(seed, suffix, read, tmp_path_factory):
    fuzz(seed, suffix, read, FAST_EXAMPLES)(tmp_path_factory.mktemp("fuzz"))


@pytest.mark.slow
@pytest.mark.parametrize("seed, suffix, read", READERS, ids=NAMES)
def test_many_mutated_files_are_read_or_refused_naming_them(seed, suffix, read, tmp_path_factory):
    fuzz(seed, suffix, read, SLOW_EXAMPLES)(tmp_path_factory.mktemp("fuzz"))


@pytest.mark.parametrize("seed, suffix, read, data", [
    (LANELET2, ".osm", read_lanelet2, LANELET2.replace(b"UTF-8", b"UTF1e309")),  # unknown XML encoding
    (LANELET2, ".osm", read_lanelet2, LANELET2.replace(b"<nd ref='1'/>", b"<nd ref='1e309'/>")),  # int()
    (LANELET2, ".osm", read_lanelet2, LANELET2.replace(b"<nd ref='3'/>", b"<nd _ref='3'/>")),  # int(None)
    (POSES_CSV, ".csv", load_poses, b""),  # pandas' EmptyDataError
    (None, ".png", read_image, b""),  # OpenCV asserts on an empty buffer
    (None, ".yaml", _calibration_reader, b"[" * 5000),  # PyYAML's RecursionError
    (None, ".json", _calibration_reader, b"[" * 100000),  # PyYAML: minutes before its RecursionError
    (None, ".yaml", _config_reader, b"{a: " * 5000),
    (None, ".json", read_labels, b"[" * 100000 + b"\n"),  # json's RecursionError
    # found at 2,000 examples per reader:
    (None, ".yaml", _calibration_reader, yaml.safe_dump({**CALIBRATION, "fx": 10**400}).encode()),  # float() overflows
    (None, ".json", _calibration_reader, json.dumps({**CALIBRATION, "image_width": 10**30}).encode()),
    (None, ".parquet", load_poses, POSES_PARQUET.replace(*ONE_PANDAS_METADATA_FLIP, 1)),  # to_pandas() KeyError
    (None, ".parquet", _photo_table, _parquet(PHOTO_TABLE).replace(b"f000", b"\x80000")),  # not UTF-8, failed late
], ids=["xml_encoding", "osm_id_not_integer", "osm_ref_missing", "empty_csv", "empty_png", "deep_yaml", "deep_json_calibration", "deep_config",
        "deep_json_lines", "calibration_overflow", "calibration_huge_size", "parquet_pandas_metadata", "parquet_not_utf8"])
def test_crashes_found_by_fuzzing(seed, suffix, read, data, tmp_path):
    path = tmp_path / f"input{suffix}"
    path.write_bytes(data)
    with time_limit(SECONDS_PER_INPUT), pytest.raises(InputError) as info:
        read(path)
    assert str(info.value).startswith(str(path))
