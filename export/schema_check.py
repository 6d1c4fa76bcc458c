"""A small JSON Schema validator for ``sprite.schema.json``.

It knows the keywords that schema uses (draft 2020-12): ``type``, ``properties``,
``required``, ``additionalProperties``, ``items``, ``prefixItems``, ``minItems``,
``maxItems``, ``enum``, ``const``, ``minimum``, ``maximum``, ``minLength``, ``pattern``,
``anyOf`` and local ``$ref`` (``#/$defs/NAME``). A keyword it does not know is an error, so
the schema cannot quietly ask for a check that is not made. Any full validator (Python's
``jsonschema``, JavaScript's ``ajv``) reads the same file.
"""

from __future__ import annotations

import json
import re
from importlib import resources

_KNOWN = {"$schema", "$id", "$defs", "$ref", "title", "description", "type", "properties", "required",
          "additionalProperties", "items", "prefixItems", "minItems", "maxItems", "enum", "const", "minimum",
          "maximum", "minLength", "pattern", "anyOf"}


class SchemaViolation(ValueError):
    """A document that does not match the schema; the message gives the path of the first mismatch."""


def load_schema() -> dict:
    """The sprite.json schema shipped with the package."""
    return json.loads(resources.files("peopletex.export").joinpath("web", "sprite.schema.json").read_text("utf-8"))


def _type_ok(v, t: str) -> bool:
    if t == "object":
        return isinstance(v, dict)
    if t == "array":
        return isinstance(v, list)
    if t == "string":
        return isinstance(v, str)
    if t == "boolean":
        return isinstance(v, bool)
    if t == "null":
        return v is None
    if t == "integer":
        return (isinstance(v, int) and not isinstance(v, bool)) or (isinstance(v, float) and v.is_integer())
    if t == "number":
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    raise SchemaViolation(f"schema uses an unknown type {t!r}")


def validate(doc, schema: dict | None = None) -> None:
    """Raise :class:`SchemaViolation` where ``doc`` does not match ``schema`` (default: sprite.json's)."""
    root = load_schema() if schema is None else schema
    _check(doc, root, root, "$")


def _check(v, s: dict, root: dict, path: str) -> None:
    unknown = set(s) - _KNOWN
    if unknown:
        raise SchemaViolation(f"schema at {path} uses keywords this validator does not know: {sorted(unknown)}")
    if "$ref" in s:
        ref = s["$ref"]
        if not ref.startswith("#/$defs/"):
            raise SchemaViolation(f"schema at {path}: only local #/$defs/ references are supported, got {ref!r}")
        _check(v, root["$defs"][ref[len("#/$defs/"):]], root, path)
    if "anyOf" in s:
        errors = []
        for sub in s["anyOf"]:
            try:
                _check(v, sub, root, path)
                break
            except SchemaViolation as exc:
                errors.append(str(exc))
        else:
            raise SchemaViolation(f"{path}: matches none of the allowed forms ({'; '.join(errors)})")
    if "type" in s:
        types = s["type"] if isinstance(s["type"], list) else [s["type"]]
        if not any(_type_ok(v, t) for t in types):
            raise SchemaViolation(f"{path}: expected {' or '.join(types)}, got {type(v).__name__} {v!r:.60}")
    if "const" in s and v != s["const"]:
        raise SchemaViolation(f"{path}: must be {s['const']!r}, got {v!r:.60}")
    if "enum" in s and v not in s["enum"]:
        raise SchemaViolation(f"{path}: must be one of {s['enum']}, got {v!r:.60}")
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        if "minimum" in s and v < s["minimum"]:
            raise SchemaViolation(f"{path}: {v} is below the minimum {s['minimum']}")
        if "maximum" in s and v > s["maximum"]:
            raise SchemaViolation(f"{path}: {v} is above the maximum {s['maximum']}")
    if isinstance(v, str):
        if "minLength" in s and len(v) < s["minLength"]:
            raise SchemaViolation(f"{path}: shorter than {s['minLength']} characters")
        if "pattern" in s and not re.search(s["pattern"], v):
            raise SchemaViolation(f"{path}: {v!r:.60} does not match {s['pattern']!r}")
    if isinstance(v, dict):
        for key in s.get("required", ()):
            if key not in v:
                raise SchemaViolation(f"{path}: the required key {key!r} is missing")
        props = s.get("properties", {})
        extra = s.get("additionalProperties", True)
        for key, item in v.items():
            if key in props:
                _check(item, props[key], root, f"{path}.{key}")
            elif extra is False:
                raise SchemaViolation(f"{path}: unexpected key {key!r}")
            elif isinstance(extra, dict):
                _check(item, extra, root, f"{path}.{key}")
    if isinstance(v, list):
        if "minItems" in s and len(v) < s["minItems"]:
            raise SchemaViolation(f"{path}: {len(v)} items, fewer than {s['minItems']}")
        if "maxItems" in s and len(v) > s["maxItems"]:
            raise SchemaViolation(f"{path}: {len(v)} items, more than {s['maxItems']}")
        prefix = s.get("prefixItems", [])
        for i, item in enumerate(v):
            if i < len(prefix):
                _check(item, prefix[i], root, f"{path}[{i}]")
            elif "items" in s:
                if s["items"] is False:
                    raise SchemaViolation(f"{path}: more than {len(prefix)} items")
                _check(item, s["items"], root, f"{path}[{i}]")
