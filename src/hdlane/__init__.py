"""hdlane: HD-map lane masks -> diverse core sets -> GAN surroundings -> lane detectors.

The library holds all logic of the workflow; it knows nothing of Snakemake.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

__version__ = "0.1.0"

__all__ = ["pairwise_ms_ssim", "select_diverse", "source_hash", "__version__"]


def __getattr__(name: str):
    # ``hdlane.select_diverse`` without importing the selection code (and numpy) at package import.
    if name == "select_diverse":
        from .selection.core_set import select_diverse

        return select_diverse
    if name == "pairwise_ms_ssim":
        from .selection.ms_ssim import pairwise_ms_ssim

        return pairwise_ms_ssim
    raise AttributeError(name)

_ROOT = Path(__file__).parent


def _module_file(name: str) -> Path | None:
    rel = name.split(".")[1:]
    candidate = _ROOT.joinpath(*rel)
    if candidate.with_suffix(".py").is_file():
        return candidate.with_suffix(".py")
    if (candidate / "__init__.py").is_file():
        return candidate / "__init__.py"
    return None


def _local_imports(path: Path, package: str) -> set[str]:
    tree = ast.parse(path.read_text())
    found: set[str] = set()
    pkg_parts = package.split(".")
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("hdlane"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_parts[: len(pkg_parts) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("hdlane"):
                # ``from . import oasis`` needs the submodule, not the package's own code;
                # ``from . import build_generator`` needs the package.
                subs = {f"{mod}.{a.name}" for a in node.names if _module_file(f"{mod}.{a.name}") is not None}
                found.update(subs)
                if len(subs) < len(node.names):
                    found.add(mod)
    return found


def source_hash(*modules: str) -> str:
    """Hash of the named hdlane modules and every hdlane module they import, transitively
    (all of the package when none is named).

    Rules pass it as a param: Snakemake's code trigger only sees the script file, so this is
    what reruns a rule, and only that rule, when the library code it runs changes.
    """
    every = [".".join(("hdlane", *p.relative_to(_ROOT).with_suffix("").parts)).removesuffix(".__init__")
             for p in sorted(_ROOT.rglob("*.py"))]
    todo = list(modules) or every
    seen: dict[str, Path] = {}
    while todo:
        name = todo.pop()
        path = _module_file(name)
        if path is None or name in seen:
            continue
        seen[name] = path
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        todo.extend(_local_imports(path, package))
    digest = hashlib.sha256(__version__.encode())
    for name in sorted(seen):
        digest.update(name.encode())
        digest.update(seen[name].read_bytes())
    return digest.hexdigest()[:16]
