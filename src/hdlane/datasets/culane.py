"""The CULane layout: list files, ``*.lines.txt`` lane files, train lists, segmentation labels.

* List file: one image path per line, relative to the dataset root; official lists start with
  '/' (``/driver_100_30frame/05251517_0433.MP4/00000.jpg``). ``list/test.txt`` is the whole test
  set, ``list/test_split/test0_normal.txt`` ... ``test8_night.txt`` its categories.
* Lane file: next to the image, the image path up to its last '.' plus ``.lines.txt``; one lane per
  text line, ``x y`` pairs in pixels of the 1640x590 image, each line ending with a space.
* Train list (``list/train_gt.txt``): ``image label e1 e2 e3 e4`` with the segmentation label PNG
  (``laneseg_label_w16/...png``, values 0..4 by lane slot) and per-slot existence flags.

Reading lane files follows the official evaluator exactly (see :func:`parse_lines_text`); the
strict reader instead rejects anything the official one would silently drop.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ..core.errors import InputError
from ..core.io import atomic_path, read_text

# Category lists of the official test split, in file-name order.
CATEGORIES = ("normal", "crowd", "hlight", "shadow", "noline", "arrow", "curve", "cross", "night")
CATEGORY_FILES = tuple(f"test{i}_{name}.txt" for i, name in enumerate(CATEGORIES))
# The names papers print in tables.
CATEGORY_TITLES = {"normal": "Normal", "crowd": "Crowded", "hlight": "Dazzle light", "shadow": "Shadow",
                   "noline": "No line", "arrow": "Arrow", "curve": "Curve", "cross": "Crossroad", "night": "Night"}

# A number as C++ ``istream >> double`` reads it (libstdc++ num_get + strtod): leading whitespace
# as C's isspace in the classic locale (the six characters below, nothing else: no NBSP, no
# U+2003, no \x1c-\x1f), sign, digits, optional fraction, optional exponent. num_get consumes
# an 'e' and its sign even without exponent digits, and strtod then rejects the whole token.
_C_SPACE = " \t\n\v\f\r"
_NUMBER = re.compile(rf"[{_C_SPACE}]*([+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]*)?)")
# A line that is nothing but such numbers separated by blanks: split() then yields exactly the
# numbers the token-by-token reader finds (the common case, read in one match instead of one per number).
_PLAIN = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_PLAIN_LINE = re.compile(rf"[ \t]*(?:{_PLAIN}(?:[ \t]+{_PLAIN})*)?[ \t]*")


@dataclass(frozen=True)
class ParseIssue:
    path: str
    line: int
    problem: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.problem}"


def lines_name(entry: str) -> str:
    """The lane-file name for a list entry: drop from the last '.' and append ``.lines.txt``
    (an entry without '.' keeps its whole name, as ``std::string::substr(0, npos)``)."""
    dot = entry.rfind(".")
    return (entry[:dot] if dot >= 0 else entry) + ".lines.txt"


def join_root(root: str | Path, entry: str) -> str:
    """Glue a root and a list entry as the official tool does (plain concatenation), inserting a
    '/' only where neither side has one (the official tool would then look for files that do not
    exist and count every lane as missed)."""
    root = str(root)
    if root and not root.endswith("/") and not entry.startswith("/"):
        return root + "/" + entry
    return root + entry


def parse_lines_text(text: str, path: str = "<lines>") -> tuple[list[np.ndarray], list[ParseIssue]]:
    """Parse a lane file exactly as the official evaluator does, reporting what it would drop.

    Every text line is a lane, a blank one too (0 points). Numbers are read in ``x y`` pairs
    until the first token that is not a number; an unpaired trailing number is ignored.
    Coordinates are stored as float32. Returns (lanes as (n, 2) float32 arrays, issues).
    """
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # getline does not return an empty piece after the final newline
    lanes, issues = [], []
    for number, line in enumerate(lines, start=1):
        values = [float(t) for t in line.split()] if _PLAIN_LINE.fullmatch(line) else None
        if values is None or not all(map(math.isfinite, values)):
            values, pos, why = [], 0, "not a number"
            while True:
                m = _NUMBER.match(line, pos)
                if not m:
                    break
                token = m.group(1)
                if token[-1] in "eE+-":  # an exponent without digits: strtod rejects the token
                    why = "exponent without digits"
                    break
                value = float(token)
                if not math.isfinite(value):  # strtod overflow (ERANGE): num_get sets failbit and stops
                    why = "overflows a double"
                    break
                values.append(value)
                pos = m.end()
            rest = line[pos:].strip(_C_SPACE)
            if rest:
                token = re.split(f"[{_C_SPACE}]", rest, maxsplit=1)[0]
                issues.append(ParseIssue(path, number, f"stops reading at {token!r} ({why})"))
        if len(values) % 2:
            issues.append(ParseIssue(path, number, "odd number of coordinates; the last one is ignored"))
            values = values[:-1]
        pts = np.asarray(values, dtype=np.float64).reshape(-1, 2).astype(np.float32)
        if len(pts) < 2:
            issues.append(ParseIssue(path, number, f"lane with {len(pts)} point(s) counts but can never match"))
        lanes.append(pts)
    return lanes, issues


def read_lines_file(path: str | Path, strict: bool = False, issues: list[ParseIssue] | None = None) -> list[np.ndarray]:
    """Read a ``.lines.txt`` file. A missing file means no lanes (as officially).

    ``strict=True`` raises InputError on anything the official reader would drop or misread;
    otherwise such problems are appended to ``issues`` (if given) and parsing follows the official rules.
    """
    path = Path(path)
    try:
        # Bytes, then text without newline translation: getline splits at '\n' only, and a lone
        # '\r' is whitespace inside a line for the official reader, not a line break.
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        return []
    except IsADirectoryError:
        raise InputError(path, "lane file is a folder") from None
    except UnicodeDecodeError:
        raise InputError(path, "lane file is not text") from None
    lanes, found = parse_lines_text(text, str(path))
    if strict and found:
        raise InputError(path, f"line {found[0].line}: {found[0].problem}")
    if issues is not None:
        issues.extend(found)
    return lanes


def format_lines(lanes: Iterable[np.ndarray]) -> str:
    """``.lines.txt`` text: one lane per line, ``x y`` pairs, each line ending with a space."""
    out = []
    for lane in lanes:
        lane = np.asarray(lane, dtype=np.float64)
        out.append("".join(f"{x:.3f} {y:.3f} " for x, y in lane) + "\n")
    return "".join(out)


def write_lines_file(path: str | Path, lanes: Iterable[np.ndarray]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(format_lines(lanes))


def read_list(path: str | Path) -> list[str]:
    """Entries of a list file (image paths), in file order; the first token of each line."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "list file does not exist")
    entries = []
    for line in read_text(path, "list file").split("\n"):
        entries.append(line.split()[0] if line.strip() else "")
    if entries and entries[-1] == "":
        entries.pop()
    return entries


def write_list(path: str | Path, entries: Sequence[str]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text("".join(f"{e}\n" for e in entries))


@dataclass(frozen=True)
class TrainEntry:
    image: str
    label: str
    exists: tuple[int, int, int, int]


def read_train_list(path: str | Path) -> list[TrainEntry]:
    """``image label e1 e2 e3 e4`` lines; malformed lines are errors naming file and line."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "train list does not exist")
    out = []
    for number, line in enumerate(read_text(path, "train list").splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != 6 or any(p not in ("0", "1") for p in parts[2:]):
            raise InputError(path, f"line {number}: expected 'image label e1 e2 e3 e4' with 0/1 flags, got {line!r}")
        out.append(TrainEntry(parts[0], parts[1], tuple(int(p) for p in parts[2:])))
    return out


def write_train_list(path: str | Path, entries: Sequence[TrainEntry]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text("".join(f"{e.image} {e.label} {' '.join(map(str, e.exists))}\n" for e in entries))


def category_lists(path: str | Path) -> dict[str, Path]:
    """Category name -> list file, for a ``test_split`` folder (or any folder of ``*.txt`` lists)."""
    path = Path(path)
    if not path.is_dir():
        raise InputError(path, "not a folder of list files")
    found = {}
    for file in sorted(path.glob("*.txt")):
        m = re.match(r"test\d+_(\w+)\.txt$", file.name)
        found[m.group(1) if m else file.stem] = file
    if not found:
        raise InputError(path, "contains no .txt list files")
    return found
