"""Atomic, deterministic file writing and checked reading.

Every output of hdlane is written to a temporary sibling first and renamed into
place, so an interrupted job never leaves a half-written file that a later rule
could read. Tables are written with fixed row order and no timestamps so that
the same inputs give byte-identical files.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .errors import InputError, OutputError

if TYPE_CHECKING:  # pandas is imported by to_pandas() when a reader asks for a DataFrame
    import pandas as pd


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)


def _disk_full(exc: BaseException, directory: Path) -> bool:
    """Whether a failed write failed for want of space. Writers report it differently: an OSError
    with ENOSPC / EDQUOT (Python, numpy), an OSError without errno whose text names errno 28
    (pyarrow), or a RuntimeError "file write failed" (torch's zip writer) on a full file system."""
    if isinstance(exc, OSError) and exc.errno in _FULL_ERRNOS:
        return True
    text = str(exc).lower()
    if "no space left" in text or "errno 28" in text or "disk quota" in text:
        return True
    if "write failed" in text or (isinstance(exc, OSError) and exc.errno is None):
        try:
            return shutil.disk_usage(directory).free < (1 << 20)
        except OSError:
            return False
    return False


def _no_space(path: Path, detail: str) -> OutputError:
    return OutputError(path, f"no space left on device while writing it ({detail}); nothing was left in its "
                             "place: free space and rerun")


def _mkdir(directory: Path) -> None:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        if exc.errno in _FULL_ERRNOS:
            raise OutputError(directory, "no space left on device; cannot create the folder") from None
        raise


# Temporary siblings (see atomic_path) found in a folder when this process first wrote into it,
# by the name of the output they were written for. Listing the folder once, not at every write,
# keeps writing N files into one folder linear (a chunk of masks is thousands of files); a stale
# sibling is left by an earlier, killed process, so it is already there at the first listing.
_STALE_SIBLING = re.compile(r"\.(?P<name>.+)\.[A-Za-z0-9_]{8}\.tmp")
_stale_siblings: dict[Path, dict[str, list[Path]]] = {}


def _remove_stale_siblings(path: Path) -> None:
    """Remove the temporary siblings an earlier write of ``path`` left when it was killed
    (SIGKILL runs no cleanup): they are named as below, ``.<name>.<8 random characters>.tmp``.
    Only ``path``'s own: another output's may belong to a job writing it right now."""
    folder = path.parent
    if folder not in _stale_siblings:
        found: dict[str, list[Path]] = {}
        with os.scandir(folder) as entries:
            for entry in entries:
                match = _STALE_SIBLING.fullmatch(entry.name)
                if match:
                    found.setdefault(match["name"], []).append(folder / entry.name)
        _stale_siblings[folder] = found
    for sibling in _stale_siblings[folder].pop(path.name, []):
        if sibling.is_dir() and not sibling.is_symlink():
            shutil.rmtree(sibling, ignore_errors=True)
        else:
            sibling.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` on success.

    On any exception the temporary file is removed and ``path`` is untouched; a write that fails
    for want of space becomes an OutputError that says so.
    """
    path = Path(path)
    _mkdir(path.parent)
    _remove_stale_siblings(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        if exc.errno in _FULL_ERRNOS:
            raise OutputError(path, "no space left on device; nothing was written") from None
        raise
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600 files; outputs get normal modes
        os.replace(tmp_path, path)
    except BaseException as exc:
        tmp_path.unlink(missing_ok=True)
        if not isinstance(exc, OutputError) and isinstance(exc, Exception) and _disk_full(exc, path.parent):
            raise _no_space(path, type(exc).__name__) from exc
        raise


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield a temporary directory; it replaces ``path`` (whole) on success."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(path, "exists and is not a folder; cannot write a folder there")
    _mkdir(path.parent)
    _remove_stale_siblings(path)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    except OSError as exc:
        if exc.errno in _FULL_ERRNOS:
            raise OutputError(path, "no space left on device; nothing was written") from None
        raise
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700 folders
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OutputError) and exc.where.startswith(str(tmp) + os.sep):
            # Name the output the user asked for, not the temporary folder that is gone now.
            raise _no_space(path, os.path.relpath(exc.where, tmp)) from exc
        if not isinstance(exc, OutputError) and isinstance(exc, Exception) and _disk_full(exc, path.parent):
            raise _no_space(path, type(exc).__name__) from exc
        raise


def not_a_file(path: Path) -> str:
    """Why ``path`` cannot be read as a file (for the InputError naming it)."""
    return "is a folder, not a file" if path.is_dir() else "file does not exist"


def read_text(path: str | Path, what: str = "file") -> str:
    """A UTF-8 text file; missing, a folder or not text is an InputError naming it."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, not_a_file(path))
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"{what} is not UTF-8 text (byte {exc.start})") from None


def parse_xml(path: str | Path, what: str):
    """The root element of an XML file, parsed with defusedxml: DTDs, entities and external
    references are refused before any expansion ("billion laughs", external-entity files)."""
    import xml.etree.ElementTree as ET

    import defusedxml
    import defusedxml.ElementTree as DET

    path = Path(path)
    try:
        return DET.parse(str(path), forbid_dtd=True, forbid_entities=True, forbid_external=True).getroot()
    except defusedxml.DTDForbidden:
        raise InputError(path, f"{what} declares a DTD; DTDs and entities are refused for safety") from None
    except (defusedxml.EntitiesForbidden, defusedxml.ExternalReferenceForbidden):
        raise InputError(path, f"{what} uses XML entities; they are refused for safety") from None
    except ET.ParseError as exc:
        raise InputError(path, f"not well-formed XML ({exc})") from None
    except LookupError as exc:  # found by tests/test_fuzz_readers.py: <?xml ... encoding='UTF1e309'?>
        raise InputError(path, f"{what} declares an encoding Python does not know ({exc})") from None


def write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj)!r}")


def dumps_json(obj: Any) -> str:
    return json.dumps(obj, indent=2, sort_keys=True, default=_json_default, allow_nan=True) + "\n"


def write_json(path: str | Path, obj: Any) -> None:
    write_text(path, dumps_json(obj))


def read_yaml(path: str | Path, what: str, kind: str = "YAML") -> Any:
    """A user's YAML (or JSON, a subset) file as Python data: not UTF-8, nested too deeply or not
    valid ``kind`` is an InputError naming it. Brackets nested deeper than
    :data:`~hdlane.core.errors.MAX_NESTING` are refused before parsing (PyYAML's scanner is quadratic in
    depth); block nesting PyYAML cannot build ends in its RecursionError, refused too."""
    import yaml

    from .errors import check_nesting, yaml_problem

    path = Path(path)
    text = read_text(path, what)
    check_nesting(text, path, what)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError(path, yaml_problem(exc).replace("YAML", kind, 1)) from None
    except RecursionError:  # PyYAML builds nested collections recursively
        raise InputError(path, f"{what} is nested too deeply to read") from None


def read_json(path: str | Path) -> Any:
    path = Path(path)
    try:
        return json.loads(read_text(path, "JSON file"))
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except RecursionError:  # json decodes nested arrays recursively
        raise InputError(path, "JSON nested too deeply to read") from None


def write_table(path: str | Path, table: pa.Table, metadata: dict[str, Any] | None = None) -> None:
    """Write a Parquet table atomically; ``metadata`` values are stored as JSON."""
    if metadata:
        meta = dict(table.schema.metadata or {})
        for key, value in sorted(metadata.items()):
            meta[key.encode()] = (value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=_json_default)).encode()
        table = table.replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def read_table(path: str | Path, required: dict[str, str] | None = None) -> pa.Table:
    """Read a Parquet table, failing with a clear message if it is missing, corrupt,
    or lacks a required column (``required`` maps column name to a description)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, not_a_file(path))
    try:
        table = pq.read_table(path)
        table.validate(full=True)  # e.g. a string that is not UTF-8, which would fail far from here
    except (pa.ArrowInvalid, OSError, UnicodeDecodeError) as exc:  # the last: a column name that is not UTF-8
        raise InputError(path, f"not a readable Parquet file ({exc})") from None
    for column, what in (required or {}).items():
        if column not in table.column_names:
            raise InputError(path, f"missing column '{column}' ({what})")
    return table


def read_dataframe(path: str | Path, required: dict[str, str] | None = None) -> pd.DataFrame:
    """A Parquet table of a user's as a DataFrame (see read_table); damaged pandas metadata in the
    file (the index and dtype notes pandas writes) is named, not a KeyError or JSON error."""
    table = read_table(path, required)
    try:
        return table.to_pandas()
    except (KeyError, ValueError, TypeError, pa.ArrowException) as exc:
        raise InputError(path, f"not a readable Parquet table: its pandas metadata is damaged ({type(exc).__name__}: "
                               f"{exc})") from None


def table_metadata(table: pa.Table, key: str) -> Any:
    raw = (table.schema.metadata or {}).get(key.encode())
    if raw is None:
        return None
    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        return raw.decode()


def write_png(path: str | Path, image: np.ndarray) -> None:
    import cv2

    with atomic_path(path) as tmp:
        ok, buf = cv2.imencode(".png", image)
        if not ok:
            raise RuntimeError(f"could not encode PNG for {path}")
        tmp.write_bytes(buf.tobytes())


def write_jpeg(path: str | Path, image: np.ndarray, quality: int = 92) -> None:
    import cv2

    with atomic_path(path) as tmp:
        ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
        if not ok:
            raise RuntimeError(f"could not encode JPEG for {path}")
        tmp.write_bytes(buf.tobytes())


def read_image(path: str | Path, flags: int | None = None) -> np.ndarray:
    """Read an image; a missing or undecodable file is an InputError naming it."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "image file does not exist")
    data = np.frombuffer(path.read_bytes(), dtype=np.uint8)
    if data.size == 0:  # OpenCV asserts on an empty buffer instead of returning None
        raise InputError(path, "image file is empty")
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED if flags is None else flags)
    if image is None:
        raise InputError(path, "not a decodable image (corrupt or unsupported format)")
    return image


def file_digest(path: str | Path, what: str = "file") -> str:
    """SHA-256 of a file's bytes; a missing file is an InputError naming it."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except FileNotFoundError:
        raise InputError(path, f"{what} does not exist") from None
    except IsADirectoryError:
        raise InputError(path, f"{what} is a folder, not a file") from None
    return h.hexdigest()


def files_digest(paths: Sequence[str | Path], what: str = "file") -> str:
    """One SHA-256 over the contents of ``paths`` in their order. Names do not enter it (a
    table that lists the files is hashed with them), so a results folder that moves keeps it."""
    h = hashlib.sha256()
    for path in paths:
        h.update(file_digest(path, what).encode())
    return h.hexdigest()
