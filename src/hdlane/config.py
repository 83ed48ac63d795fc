"""Workflow configuration: safe YAML loading, JSON-schema validation with defaults, hashing.

The schema (``config.schema.yaml`` in this package; ``workflow/schemas/`` links to it) gives
every key a description and a default and forbids unknown keys, so a typo fails loudly with
the key's path instead of being ignored.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

from .errors import InputError

SCHEMA_PATH = Path(__file__).with_name("config.schema.yaml")


def load_schema() -> dict[str, Any]:
    return yaml.safe_load(SCHEMA_PATH.read_text())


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


def validate_config(config: dict[str, Any], where: str = "config") -> dict[str, Any]:
    """Fill defaults into (a copy of) ``config`` and validate it; errors name the key path."""
    config = copy.deepcopy(config if config is not None else {})
    if not isinstance(config, dict):
        raise InputError(where, "configuration must be a mapping")
    validator = _validator_with_defaults()(load_schema())
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        err = errors[0]
        key = "/".join(str(p) for p in err.absolute_path) or "(top level)"
        raise InputError(where, f"config key '{key}': {err.message}")
    return config


def load_config(path: str | Path, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "config file does not exist")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise InputError(path, f"not valid YAML ({exc})") from None
    if overrides:
        data = deep_update(data, overrides)
    return validate_config(data, str(path))


def deep_update(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_update(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def from_mapping(cls, data: dict[str, Any] | None, where: str):
    """Build a parameter dataclass from a config mapping: unknown keys are an InputError naming
    ``where``, YAML lists become tuples (the dataclasses' range fields)."""
    from dataclasses import fields

    data = dict(data or {})
    unknown = sorted(set(data) - {f.name for f in fields(cls)})
    if unknown:
        raise InputError(where, f"unknown key(s): {', '.join(unknown)}")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


def config_hash(config: Any) -> str:
    """A short, order-independent hash of a (sub)config, recorded in outputs' metadata."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:16]
