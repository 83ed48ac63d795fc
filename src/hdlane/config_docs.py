"""The configuration reference (docs/configuration.md), generated from the config schema.

The schema is the one owner of every key's type, default and description; this module only lays
it out, one table per top-level section, so the reference cannot drift from what the workflow
validates (a test compares the committed file with this output).
"""

from __future__ import annotations

import json
from typing import Any, Iterator

from .core.schema import load_schema

HEADER = """# Configuration reference

Generated from the config schema (`src/hdlane/schema/`: `config.schema.yaml` and one file per
section it refers to; the workflow validates every config against it) by `hdlane config-docs
--out docs/configuration.md`; do not edit by hand.
A test fails when this file differs from what the schema says.

`config/config.yaml` is the default run: where it sets a key listed here it sets the default
below (a test checks this), and it adds the entries of the maps — its domains, experiments and
generator variants. A file given with `--configfile` changes only the keys it names. `<d>` is a
domain's name (the source domain is `source`; `kind` says what a domain is), `<name>` an entry a
user adds (an experiment, a generator variant). Unknown keys are errors, named with their path.
"""


def resolve_ref(node: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
    """``node`` with a local ``$ref`` (``#/$defs/...``) merged in; the keywords beside the ``$ref``
    (description, default) win, as they say what the reference means at this place."""
    ref = node.get("$ref")
    if not ref:
        return node
    if not ref.startswith("#/"):
        raise ValueError(f"only local references are used in the config schema, not {ref!r}")
    target: Any = schema
    for part in ref[2:].split("/"):
        target = target[part]
    return {**resolve_ref(target, schema), **{k: v for k, v in node.items() if k != "$ref"}}


def _type_of(node: dict[str, Any]) -> str:
    if "enum" in node:
        return " \\| ".join("null" if v is None else str(v) for v in node["enum"])
    kind = node.get("type", "")
    kinds = kind if isinstance(kind, list) else [kind]
    if "array" in kinds and isinstance(node.get("items"), dict) and "enum" in node["items"]:
        listed = "list of " + " \\| ".join(str(v) for v in node["items"]["enum"])
        return listed + (" or null" if "null" in kinds else "")
    return " or ".join(str(k) for k in kinds if k)


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _default(node: dict[str, Any]) -> str:
    if "default" not in node:
        return ""
    return "`" + json.dumps(node["default"], separators=(", ", ": ")).replace("|", "\\|") + "`"


def _leaves(path: str, node: dict[str, Any], schema: dict[str, Any]) -> Iterator[tuple[str, dict[str, Any]]]:
    """(dotted key, schema node) of every key under ``node`` that is set as a value; an object
    with named keys is opened, a map of user-named entries is opened once under ``<name>``."""
    node = resolve_ref(node, schema)
    props = node.get("properties")
    extra = node.get("additionalProperties")
    if not props and not isinstance(extra, dict):
        yield path, node
        return
    for name, sub in (props or {}).items():
        yield from _leaves(f"{path}.{name}" if path else name, sub, schema)
    if isinstance(extra, dict):
        yield from _leaves(f"{path}.<name>", extra, schema)


def _table(rows: list[tuple[str, dict[str, Any]]]) -> list[str]:
    lines = ["| key | type | default | description |", "|---|---|---|---|"]
    for key, leaf in rows:
        lines.append(f"| `{key}` | {_type_of(leaf)} | {_default(leaf)} | {_cell(leaf.get('description', ''))} |")
    return lines


def reference_markdown() -> str:
    """The whole reference as Markdown (deterministic: the schema's own key order)."""
    schema = load_schema()
    sections = {name: resolve_ref(node, schema) for name, node in schema["properties"].items()}
    top = [(name, node) for name, node in sections.items() if list(_leaves(name, node, schema)) == [(name, node)]]
    out = [HEADER, "## Top-level keys", "", *_table(top)]
    for name, node in sections.items():
        if (name, node) in top:
            continue
        if name == "domains":  # every domain has the source's keys: list them once, as domains.<d>
            rows = [("domains.<d>" + key[len("domains.source"):], leaf)
                    for key, leaf in _leaves("domains.source", node["properties"]["source"], schema)]
        else:
            rows = list(_leaves(name, node, schema))
        out += ["", f"## `{name}`", "", _cell(node.get("description", "")), "", *_table(rows)]
    return "\n".join(out) + "\n"
