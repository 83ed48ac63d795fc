"""One exception type for bad input, so every stage fails the same way.

The message always starts with the offending file (or config key) and then says
what is wrong with it, so a user reading a Snakemake log sees one clear line.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Mapping


class InputError(ValueError):
    """Bad user input: a file, a config value or a table row that cannot be used."""

    def __init__(self, where: str | Path, problem: str):
        self.where = str(where)
        self.problem = problem
        super().__init__(f"{self.where}: {problem}")


class OutputError(RuntimeError):
    """An output could not be written (disk full, quota): nothing was left in its place."""

    def __init__(self, where: str | Path, problem: str):
        self.where = str(where)
        self.problem = problem
        super().__init__(f"{self.where}: {problem}")


MAX_NESTING = 100  # a config or calibration nests a few levels; PyYAML slows quadratically with depth


def check_nesting(text: str, where, what: str, limit: int = MAX_NESTING) -> None:
    """Refuse a YAML / JSON text whose brackets nest deeper than ``limit`` before parsing it: PyYAML
    takes minutes over 100,000 nested '[' (found by tests/test_fuzz_readers.py) before its recursion
    error. Brackets inside strings count too, which only makes the bound safe."""
    depth = deepest = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > limit:
                    raise InputError(where, f"{what} nests brackets more than {limit} levels deep")
        elif ch in "]}":
            depth = max(depth - 1, 0)


def yaml_problem(exc: Exception) -> str:
    """A YAML parser error as one line: where (line, column) and what."""
    mark = getattr(exc, "problem_mark", None)
    what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if mark is not None:
        return f"not valid YAML (line {mark.line + 1}, column {mark.column + 1}: {what})"
    return f"not valid YAML ({what})"


def redo_hint(where: str, made_by: Mapping) -> str | None:
    """If ``where`` is (inside) a file another workflow rule makes, say which rule and how to redo
    it. ``made_by``: ``{"files": {input path: rule}, "patterns": [[output regex, rule], ...]}`` (the
    regexes of the rules' outputs, relative to the working directory)."""
    files, patterns = made_by.get("files", {}), made_by.get("patterns", [])
    rule = found = None
    target = os.path.abspath(where)
    for path, name in files.items():
        p = os.path.abspath(path)
        if target == p or target.startswith(p.rstrip(os.sep) + os.sep):
            rule, found = name, path
            break
    if rule is None:
        import re

        rel = os.path.relpath(target)
        # The file itself or a folder above it (a directory output holds the file).
        candidates = [rel] + [str(p) for p in Path(rel).parents if str(p) not in (".", "")]
        for pattern, name in patterns:
            hit = next((c for c in candidates if re.match(pattern, c)), None)
            if hit is not None:
                rule, found = name, hit
                break
    if rule is None:
        return None
    return (f"{found} is made by rule '{rule}'; if it is damaged, redo it with "
            f"`snakemake --forcerun {rule}` (and the same targets and config)")


def explain_failures(made_by: Mapping | None = None) -> None:
    """Make a job end with the project's own message as its log's last line: after the traceback,
    ``hdlane: error: FILE: problem`` for bad input and failed writes, plus, for an unreadable file
    an earlier rule made, the rule and the ``--forcerun`` that redoes it."""
    made_by = dict(made_by or {})
    previous = sys.excepthook

    def hook(exc_type, exc, tb):
        previous(exc_type, exc, tb)
        from .preemption import Preempted

        if isinstance(exc, Preempted):
            print(f"hdlane: {exc}", file=sys.stderr, flush=True)
        elif isinstance(exc, (InputError, OutputError)):
            lines = [f"hdlane: error: {exc}"]
            hint = redo_hint(exc.where, made_by)
            if hint:
                lines.append(f"hdlane: {hint}")
            print("\n".join(lines), file=sys.stderr, flush=True)

    sys.excepthook = hook
