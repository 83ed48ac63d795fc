"""One exception type for bad input, so every stage fails the same way.

The message always starts with the offending file (or config key) and then says
what is wrong with it, so a user reading a Snakemake log sees one clear line.
"""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """Bad user input: a file, a config value or a table row that cannot be used."""

    def __init__(self, where: str | Path, problem: str):
        self.where = str(where)
        self.problem = problem
        super().__init__(f"{self.where}: {problem}")
