"""Checks a decoded JSON message against its JSON Schema, on read, so that a recording's damaged or
foreign message is refused by name instead of failing later as a `KeyError` deep in a stage.

Written here rather than taken from a validation library: our schemas (`schemas/messages/`) use a
small subset of draft 2020-12 — `type`, `properties`, `required`, `additionalProperties`, `items`,
`minItems`, `maxItems`, `minimum`, `maximum`, `exclusiveMinimum`, `exclusiveMaximum`, `enum` —
and this checks exactly those, naming the first problem; other keywords are not checked.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "integer": lambda v: (isinstance(v, int) and not isinstance(v, bool)) or (isinstance(v, float) and v.is_integer()),
}


def conformance_test(schema: dict) -> Callable[[Any], bool]:
    """A fast yes/no test of values against `schema` (built once, used on every message; the words
    for a value that fails come from `first_problem`)."""
    types = schema.get("type")
    allowed = [_TYPES[t] for t in ([types] if isinstance(types, str) else types or [])]
    numbers = _number_test(schema)
    if numbers is not None:
        return numbers
    tests: list[Callable[[Any], bool]] = []
    if allowed:
        tests.append(lambda v: any(test(v) for test in allowed))
    if "enum" in schema:
        tests.append(lambda v: v in schema["enum"])
    if (_BOUND_KEYS - {"type", "description"}) & set(schema):
        tests.append(lambda v: not _TYPES["number"](v) or _bounds(schema, v, "") is None)
    if types == "object" or "properties" in schema:
        required = set(schema.get("required", ()))
        properties = {key: conformance_test(sub) for key, sub in schema.get("properties", {}).items()}
        extra = schema.get("additionalProperties", True)
        other = (lambda v: True) if extra is True else (lambda v: False) if extra is False else conformance_test(extra)
        tests.append(lambda v: not isinstance(v, dict) or (
            required <= v.keys() and all(properties.get(key, other)(item) for key, item in v.items())))
    if types == "array" or "items" in schema:
        low, high = schema.get("minItems", 0), schema.get("maxItems", math.inf)
        items = conformance_test(schema["items"]) if isinstance(schema.get("items"), dict) else None
        tests.append(lambda v: not isinstance(v, list) or (
            low <= len(v) <= high and (items is None or all(map(items, v)))))
    return lambda v: all(test(v) for test in tests)


def first_problem(schema: dict, value: Any, where: str = "") -> str | None:
    """The first way `value` breaks `schema`, in words naming the key (e.g. "lacks key 'trial'",
    "'start' has 2 items, at least 3 needed"), or None when it conforms."""
    name = f"'{where}'" if where else "the message"
    types = schema.get("type")
    if types is not None:
        allowed = [types] if isinstance(types, str) else list(types)
        if not any(_TYPES[t](value) for t in allowed):
            return f"{name} is {_kind(value)}, not {' or '.join(allowed)}"
    if "enum" in schema and value not in schema["enum"]:
        return f"{name} is {value!r}, not one of {schema['enum']}"
    if _TYPES["number"](value):
        return _bounds(schema, value, name)
    if isinstance(value, dict):
        return _object(schema, value, where)
    if isinstance(value, list):
        return _array(schema, value, where, name)
    return None


def _bounds(schema: dict, value: float, name: str) -> str | None:
    if isinstance(value, float) and not math.isfinite(value):
        return f"{name} is {value}, not a finite number"
    for key, broken in (("minimum", value < schema.get("minimum", -math.inf)),
                        ("maximum", value > schema.get("maximum", math.inf)),
                        ("exclusiveMinimum", value <= schema.get("exclusiveMinimum", -math.inf)),
                        ("exclusiveMaximum", value >= schema.get("exclusiveMaximum", math.inf))):
        if broken:
            return f"{name} is {value}, beyond its {key} {schema[key]}"
    return None


def _object(schema: dict, value: dict, where: str) -> str | None:
    prefix = f"{where}." if where else ""
    for key in schema.get("required", ()):
        if key not in value:
            return f"{f'{where!r} ' if where else ''}lacks key '{key}'"
    properties = schema.get("properties", {})
    extra = schema.get("additionalProperties", True)
    for key, item in value.items():
        if key in properties:
            problem = first_problem(properties[key], item, prefix + key)
        elif extra is False:
            problem = f"has unknown key '{prefix + key}'"
        elif isinstance(extra, dict):
            problem = first_problem(extra, item, prefix + key)
        else:
            problem = None
        if problem:
            return problem
    return None


def _array(schema: dict, value: list, where: str, name: str) -> str | None:
    if len(value) < schema.get("minItems", 0):
        return f"{name} has {len(value)} items, at least {schema['minItems']} needed"
    if len(value) > schema.get("maxItems", math.inf):
        return f"{name} has {len(value)} items, at most {schema['maxItems']} allowed"
    items = schema.get("items")
    if isinstance(items, dict):
        for index, item in enumerate(value):
            problem = first_problem(items, item, f"{where}[{index}]")
            if problem:
                return problem
    return None


_BOUND_KEYS = {"type", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "description"}


def _number_test(schema: dict) -> Callable[[Any], bool] | None:
    """The test of a schema of a bounded number or integer (None for other schemas)."""
    if schema.get("type") not in ("number", "integer") or not set(schema) <= _BOUND_KEYS:
        return None
    low, high = schema.get("minimum", -math.inf), schema.get("maximum", math.inf)
    above, below = schema.get("exclusiveMinimum", -math.inf), schema.get("exclusiveMaximum", math.inf)
    whole = schema["type"] == "integer"

    def fits(v) -> bool:
        kind = type(v) is int or (type(v) is float and (v.is_integer() if whole else math.isfinite(v)))
        return kind and low <= v <= high and above < v < below

    return fits


def _kind(value: Any) -> str:
    for kind in ("boolean", "integer", "number", "string", "array", "object", "null"):
        if _TYPES[kind](value):
            return "an " + kind if kind[0] in "aeiou" else "a " + kind
    return type(value).__name__
