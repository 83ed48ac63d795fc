"""Identifiers that end up in file names are checked here, once."""

from __future__ import annotations

import re

from .errors import InputError

_SAFE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")


def check_frame_id(frame_id: str, where: str) -> str:
    """A frame id becomes a file name: letters, digits, '_', '-', '.', no '..', no separators."""
    if not isinstance(frame_id, str) or not _SAFE_ID.match(frame_id) or ".." in frame_id:
        raise InputError(where, f"frame id {frame_id!r} is not safe as a file name "
                                "(use letters, digits, '_', '-', '.'; no '..' or path separators)")
    return frame_id
