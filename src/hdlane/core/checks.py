"""Argument checks shared by the library's public functions and the command line.

Every check raises :class:`~hdlane.core.errors.InputError` naming the argument (or option) and the
allowed range, so a bad value stops at the door instead of producing numbers, NaNs or a
traceback from deep inside numpy, torch or OpenCV.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any

from .errors import InputError


def _describe(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    return f"{'<' if hi_open else '<='} {hi:g}"


def check_number(name: str, value: Any, lo: float | None = None, hi: float | None = None, *,
                 lo_open: bool = False, hi_open: bool = False, integer: bool = False) -> Any:
    """``value`` if it is a finite number (an integer with ``integer``) within the bounds; else an
    InputError naming ``name``. Booleans are not numbers here."""
    kind = "an integer" if integer else "a number"
    ok_type = isinstance(value, Integral) if integer else isinstance(value, Real)
    if isinstance(value, bool) or not ok_type:
        raise InputError(name, f"must be {kind}, got {value!r}")
    if not integer and not math.isfinite(float(value)):
        raise InputError(name, f"must be a finite number, got {value!r}")
    bad = (lo is not None and (value <= lo if lo_open else value < lo)) or \
          (hi is not None and (value >= hi if hi_open else value > hi))
    if bad:
        raise InputError(name, f"must be {_describe(lo, hi, lo_open, hi_open)}, got {value!r}")
    return value


def check_choice(name: str, value: Any, choices: tuple) -> Any:
    if value not in choices:
        raise InputError(name, f"must be one of {', '.join(map(str, choices))}, got {value!r}")
    return value


def check_workers(name: str, value: Any) -> int | None:
    """A process / thread count: None (the library's default) or an integer >= 1."""
    if value is None:
        return None
    return check_number(name, value, 1, integer=True)


def cli_type(kind: type, lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
             hi_open: bool = False):
    """An argparse ``type=`` that parses ``kind`` and enforces the range; argparse then names the
    option in its message (``argument --iou: must be in (0, 1), got 1.5``) and exits with status 2."""
    import argparse

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {'an integer' if kind is int else 'a number'}: {text!r}") from None
        try:
            check_number("value", value, lo, hi, lo_open=lo_open, hi_open=hi_open, integer=kind is int)
        except InputError as exc:
            raise argparse.ArgumentTypeError(exc.problem) from None
        return value

    parse.__name__ = kind.__name__  # argparse names the type in its "invalid ... value" message
    return parse
