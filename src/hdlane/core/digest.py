"""Digests of a run's outputs, to show that two runs (two commits, two machines, a local and a
cluster run) made the same results.

Every file under ``results/`` is hashed (SHA-256) except what measures the run rather than its
results: logs, Snakemake benchmark files, the time table and its timeline, and the detector's
decoded-image caches (named by their images' modification times; their content is the images'). JSON and JSON-lines files are
hashed after dropping the keys that hold measured times (``*_s``, ``*_seconds``, ``*_per_s``,
``*_ms``, TuSimple's ``run_time`` and the frames over its limit), so a training summary or a
TuSimple prediction file compares by what it says about lanes, not by how long it took; Markdown
tables are hashed with the cells of their timing columns (a header ending in `` s``,
``seconds`` or ``/s``, such as ``tables.md``'s "train s") blanked; a torch model file (a zip) is
hashed by its members, whatever its inner folder is called.
"""

from __future__ import annotations

import hashlib
import json
import re
import zipfile
from pathlib import Path
from typing import Any

from .errors import InputError
from .io import write_text

# Folders and files that record how the run went, not what it made.
SKIPPED_PARTS = ("logs", "benchmarks", "cache")
SKIPPED_NAMES = ("time_table.md", "time_table.tsv", "time_table.json", "timeline.png")
TIMING_KEY = re.compile(r"(_s|_seconds|_per_s|_ms)$|^(run_time|over_run_time)$")
TIMING_HEADER = re.compile(r"(^|\s)(s|seconds|it/s|images/s)$")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _markdown_without_timing(text: str) -> str:
    """``text`` with the cells of every Markdown table column whose header reads as a time blanked."""
    lines, out, timing = text.splitlines(), [], set()
    for i, line in enumerate(lines):
        if not line.lstrip().startswith("|"):
            timing = set()
        elif i + 1 < len(lines) and re.fullmatch(r"\s*\|[\s:|-]+\|\s*", lines[i + 1]) and "-" in lines[i + 1]:
            timing = {j for j, c in enumerate(_cells(line)) if TIMING_HEADER.search(c)}
        elif timing and not re.fullmatch(r"\s*\|[\s:|-]+\|\s*", line):
            line = "| " + " | ".join("" if j in timing else c for j, c in enumerate(_cells(line))) + " |"
        out.append(line)
    return "\n".join(out)


def _without_timing(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_timing(v) for k, v in value.items() if not TIMING_KEY.search(str(k))}
    if isinstance(value, list):
        return [_without_timing(v) for v in value]
    return value


def _zip_digest(path: Path) -> str | None:
    """Digest of a torch model file (a zip) by its members without the archive's inner folder name
    (files written before model files were saved deterministically carry a random one)."""
    try:
        with zipfile.ZipFile(path) as archive:
            h = hashlib.sha256()
            for info in sorted(archive.infolist(), key=lambda i: i.filename.split("/", 1)[-1]):
                h.update(info.filename.split("/", 1)[-1].encode() + b"\0")
                h.update(archive.read(info))
            return h.hexdigest()
    except zipfile.BadZipFile:
        return None


def file_digest(path: Path) -> str:
    if path.suffix == ".pt":
        digest = _zip_digest(path)
        if digest is not None:
            return digest
    data = path.read_bytes()
    if path.suffix == ".json":
        try:
            records = [json.loads(data)]
        except ValueError:  # JSON lines (TuSimple label and prediction files)
            try:
                records = [json.loads(line) for line in data.splitlines() if line.strip()]
            except ValueError:
                records = None
        if records is not None:
            data = "\n".join(json.dumps(_without_timing(r), sort_keys=True) for r in records).encode()
    elif path.suffix == ".md":
        data = _markdown_without_timing(data.decode("utf-8", errors="replace")).encode()
    return hashlib.sha256(data).hexdigest()


def output_digests(results: str | Path) -> dict[str, str]:
    """``{path relative to results: digest}`` of every result file, sorted by path."""
    results = Path(results)
    if not results.is_dir():
        raise InputError(results, "is not a results folder")
    out = {}
    for path in sorted(results.rglob("*")):
        rel = path.relative_to(results)
        if not path.is_file() or path.name.startswith(".") or any(p in SKIPPED_PARTS for p in rel.parts[:-1]) \
                or rel.name in SKIPPED_NAMES:
            continue
        out[rel.as_posix()] = file_digest(path)
    return out


def write_digests(results: str | Path, out: str | Path) -> int:
    digests = output_digests(results)
    write_text(out, "".join(f"{d}  {p}\n" for p, d in digests.items()))
    return len(digests)


def read_digests(path: str | Path) -> dict[str, str]:
    out = {}
    for number, line in enumerate(Path(path).read_text().splitlines(), 1):
        digest, sep, rel = line.partition("  ")
        if not sep or len(digest) != 64:
            raise InputError(path, f"line {number}: expected '<sha256>  <path>'")
        out[rel] = digest
    return out


def compare_digests(before: dict[str, str], after: dict[str, str]) -> dict[str, list[str]]:
    """Paths only in ``before`` (missing), only in ``after`` (new), and in both with other digests."""
    return {"missing": sorted(set(before) - set(after)), "new": sorted(set(after) - set(before)),
            "changed": sorted(p for p in set(before) & set(after) if before[p] != after[p])}
