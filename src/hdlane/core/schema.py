"""The configuration schema, and the parameter blocks it documents, for library code.

Library modules (the map builder, the renderer, the trainers) read their parameter blocks with
these helpers; the workflow-level checks live in :mod:`hdlane.config`, which imports the
experiments and so the detector package. Kept apart so a library module's :func:`hdlane.source_hash`
(and so the rules that rerun with it) does not take in the experiment and detector code: an edit
there must not rerun the world or the GAN training.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

from .errors import InputError

SCHEMA_DIR = Path(__file__).resolve().parents[1] / "schema"
SCHEMA_PATH = SCHEMA_DIR / "config.schema.yaml"


def bundle_schema(node: Any, base: Path) -> Any:
    """``node`` with every reference to another schema file (a relative ``$ref``, ``file#/pointer``)
    replaced by the schema it points at, its siblings (the default the referring file gives) kept beside it: the one
    document the library's checks, defaults and docs walk. References inside the document
    (``#/...``) are left as they are; Snakemake's ``validate`` resolves the files itself."""
    if isinstance(node, list):
        return [bundle_schema(v, base) for v in node]
    if not isinstance(node, dict):
        return node
    ref = node.get("$ref")
    if isinstance(ref, str) and not ref.startswith("#"):
        name, _, pointer = ref.partition("#")
        target = yaml.safe_load((base / name).read_text())
        for step in filter(None, pointer.split("/")):
            target = target[step]
        siblings = {k: bundle_schema(v, base) for k, v in node.items() if k != "$ref"}
        return {**bundle_schema(target, (base / name).parent), **siblings}
    return {k: bundle_schema(v, base) for k, v in node.items()}


@functools.lru_cache(maxsize=1)
def _schema() -> dict[str, Any]:
    return bundle_schema(yaml.safe_load(SCHEMA_PATH.read_text()), SCHEMA_DIR)


def load_schema() -> dict[str, Any]:
    return copy.deepcopy(_schema())


def _validator_with_defaults():
    from jsonschema import Draft202012Validator, validators

    properties = Draft202012Validator.VALIDATORS["properties"]

    def fill_then_validate(validator, props, instance, schema):
        if isinstance(instance, dict):
            for name, sub in props.items():
                if "default" in sub and name not in instance:
                    instance[name] = copy.deepcopy(sub["default"])
        yield from properties(validator, props, instance, schema)

    return validators.extend(Draft202012Validator, {"properties": fill_then_validate})


# Where a parameter block's keys are documented in the schema (a path of schema keywords), so a
# library caller that passes a block by hand gets the same ranges as a config file.
# Values: (the block's config key path, its schema path).
SCHEMA_SECTIONS = {
    "masks": ("masks", ("properties", "masks")),
    "world road convention": ("road", ("$defs", "domain", "properties", "road")),
    "detector": ("detector", ("properties", "detector")),
    "generator": ("generator", ("properties", "generator")),
    "render style": ("render.style", ("$defs", "domain", "properties", "render", "properties", "style")),
}


def _section_schema(where: str) -> dict[str, Any]:
    """The schema of section ``where`` (a key of SCHEMA_SECTIONS), read only."""
    schema = _schema()
    for step in SCHEMA_SECTIONS[where][1]:
        schema = schema[step]
    return schema


def check_section(data: dict[str, Any], where: str) -> None:
    """Check the keys present in ``data`` against the schema section ``where`` (a key of
    SCHEMA_SECTIONS): types and ranges, naming ``where.key``. Missing keys take their defaults."""
    from jsonschema import Draft202012Validator

    prefix = SCHEMA_SECTIONS[where][0]
    schema = {k: v for k, v in _section_schema(where).items() if k not in ("default", "required")}
    errors = sorted(Draft202012Validator(schema).iter_errors(data), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        err = errors[0]
        key = ".".join(str(p) for p in err.absolute_path)
        raise InputError(f"{prefix}.{key}" if key else prefix, err.message)


def with_section_defaults(data: dict[str, Any], where: str) -> dict[str, Any]:
    """``data`` with the schema defaults of section ``where`` for its missing top-level keys (a
    hand-made config written before a key existed keeps working)."""
    schema = _section_schema(where)
    defaults = {k: copy.deepcopy(v["default"]) for k, v in schema.get("properties", {}).items() if "default" in v}
    return {**defaults, **data}


def block_with_defaults(data: dict[str, Any] | None, where: str, key: str) -> dict[str, Any]:
    """The object-valued key ``key`` of section ``where`` (e.g. detector.photometric) with the
    schema's defaults for whatever ``data`` leaves out, nested keys included."""
    schema = _section_schema(where)
    block = copy.deepcopy(dict(data or {}))
    for _ in _validator_with_defaults()(schema["properties"][key]).iter_errors(block):
        pass  # filling is a side effect of validating; ranges are check_section's
    return block


def from_mapping(cls, data: dict[str, Any] | None, where: str):
    """Build a parameter dataclass from a config mapping: unknown keys are an InputError naming
    ``where``, values outside the schema's documented ranges too (for the blocks in
    SCHEMA_SECTIONS); YAML lists become tuples (the dataclasses' range fields)."""
    from dataclasses import fields

    data = dict(data or {})
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InputError(where, f"unknown key(s): {', '.join(unknown)}")
    if where in SCHEMA_SECTIONS:
        check_section({k: list(v) if isinstance(v, tuple) else v for k, v in data.items()}, where)
        # The schema owns the defaults; the dataclass's own equal them (tests/test_config.py).
        data = {k: v for k, v in with_section_defaults(data, where).items() if k in names}
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


def config_hash(config: Any) -> str:
    """A short, order-independent hash of a (sub)config, recorded in outputs' metadata."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:16]
