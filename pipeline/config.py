"""Typed flow configs: dataclass defaults, then a TOML file, then `--set key=value` overrides.

Every flow declares one dataclass (nested dataclasses for sections such as `world`). Resolution
checks every key and type and fails with an `InputError` naming the key, so a typo never silently
runs the defaults. The resolved config is a plain dict that goes into `manifest.json`.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

from schemas.errors import InputError
from schemas.ranges import Range


def resolve(config_class: type, config_file: Path | None = None, overrides: list[str] = ()) -> Any:
    """Build a config instance from defaults, an optional TOML file and `key=value` overrides.

    Args:
        config_class: the flow's config dataclass.
        config_file: a TOML file whose tables mirror the dataclass sections.
        overrides: `key=value` strings; dotted keys reach into sections (`world.friction=0.4`);
            values are TOML literals (`3`, `0.5`, `true`, `[1, 2]`, `"x"`), bare words are strings.

    Raises:
        InputError: unreadable file, unknown key or a value of the wrong type, naming the key.
    """
    values: dict[str, Any] = {}
    if config_file is not None:
        values = _read_toml(Path(config_file))
    for item in overrides:
        key, value = _parse_override(item)
        _set_dotted(values, key.split("."), value, config_class)
    return _validated(_build(config_class, values, prefix="", source=config_file))


def resolve_dict(config_class: type, values: dict[str, Any], validate: bool = True) -> Any:
    """Build a config instance from an already-parsed dict (e.g. a stored manifest config); with
    `validate` False, the types and ranges are checked but not the flow's own checks (which may
    load meshes or scan data sets)."""
    config = _build(config_class, values, prefix="", source=None)
    return _validated(config) if validate else config


def _validated(config: Any) -> Any:
    """Run the flow config's own checks. Its sections are checked by it, not here: a section the
    flow does not use (the demo's real grasps without the shared data sets) must not fail it."""
    validate = getattr(config, "validate", None)
    if validate is not None:
        validate()
    return config


def to_dict(config: Any) -> dict[str, Any]:
    """The config as plain JSON-ready values (tuples become lists)."""
    return _plain(dataclasses.asdict(config))


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _read_toml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise InputError("config file not found", source=path)
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"not valid TOML ({error})", source=path) from None


def _parse_override(item: str) -> tuple[str, Any]:
    key, sep, text = item.partition("=")
    if not sep or not key.strip():
        raise InputError(f"expected key=value, got '{item}'", source="--set")
    return key.strip(), _parse_value(text)


def _parse_value(text: str) -> Any:
    """A TOML value; or a bare word such as `polyflap`; or a list of them such as `[cylinder,box]`."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        stripped = text.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            inner = stripped[1:-1].strip()
            return [_parse_value(word.strip()) for word in inner.split(",")] if inner else []
        return text


def _set_dotted(values: dict, parts: list[str], value: Any, config_class: type) -> None:
    node, cls = values, config_class
    for depth, part in enumerate(parts[:-1]):
        field_type = _field_types(cls).get(part)
        if field_type is None or not dataclasses.is_dataclass(field_type):
            raise InputError("unknown config section", source="--set", field=".".join(parts[: depth + 1]))
        node = node.setdefault(part, {})
        cls = field_type
    node[parts[-1]] = value


def _field_types(cls: type) -> dict[str, Any]:
    hints = typing.get_type_hints(cls, include_extras=True)  # with the ranges of `Annotated` fields
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def _default_of(cls: type, name: str) -> Any:
    """The default value of field `name` of dataclass `cls` (None if it has none)."""
    found = next(f for f in dataclasses.fields(cls) if f.name == name)
    if found.default_factory is not dataclasses.MISSING:
        return found.default_factory()
    return None if found.default is dataclasses.MISSING else found.default


def _build(cls: type, values: dict[str, Any], prefix: str, source: Path | None) -> Any:
    where = source if source is not None else "config"
    if not isinstance(values, dict):
        raise InputError("expected a table of keys", source=where, field=prefix.rstrip(".") or None)
    types_by_name = _field_types(cls)
    for key in values:
        if key not in types_by_name:
            known = ", ".join(sorted(types_by_name))
            raise InputError(f"unknown config key (known: {known})", source=where, field=prefix + key)
    kwargs = {}
    for name, field_type in types_by_name.items():
        if name not in values:
            continue
        if dataclasses.is_dataclass(field_type):
            section = _build(field_type, values[name], f"{prefix}{name}.", source)
            # Keys not given keep the flow's own default for the section, not the section class's.
            default = _default_of(cls, name)
            given = {key for key in values[name]} if isinstance(values[name], dict) else set()
            kwargs[name] = section if default is None else dataclasses.replace(
                default, **{key: getattr(section, key) for key in given})
        else:
            kwargs[name] = _coerce(values[name], field_type, prefix + name, where)
    return cls(**kwargs)


def _coerce(value: Any, expected: Any, key: str, where: Any) -> Any:
    """Check `value` against a type annotation and its ranges (`schemas.ranges`); ints pass for
    floats, nothing else is converted; a float must be finite."""
    origin, args = typing.get_origin(expected), typing.get_args(expected)
    if expected is Any:
        return value
    if origin is typing.Annotated:
        value = _coerce(value, args[0], key, where)
        for marker in expected.__metadata__:
            problem = marker.problem(value) if isinstance(marker, Range) else None
            if problem:
                raise InputError(problem, source=where, field=key)
        return value
    if origin in (typing.Union, types.UnionType):
        for option in args:
            try:
                return _coerce(value, option, key, where)
            except InputError:
                continue
        raise _type_error(value, expected, key, where)
    if origin is typing.Literal:
        if value in args:
            return value
        raise InputError(f"must be one of {list(args)}, got {value!r}", source=where, field=key)
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise _type_error(value, expected, key, where)
        if origin is tuple and len(args) > 1 and args[1] is not Ellipsis and len(value) != len(args):
            raise InputError(f"expected {len(args)} values, got {len(value)}", source=where, field=key)
        item_type = args[0] if args else Any
        items = [_coerce(v, item_type, f"{key}[{i}]", where) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if expected is type(None):
        if value is None:
            return None
        raise _type_error(value, expected, key, where)
    if expected is float and isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"must be a finite number, got {value!r}", source=where, field=key)
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if expected in (int, float) and isinstance(value, bool):
        raise _type_error(value, expected, key, where)
    if isinstance(expected, type) and isinstance(value, expected):
        return value
    raise _type_error(value, expected, key, where)


def _type_error(value: Any, expected: Any, key: str, where: Any) -> InputError:
    name = getattr(expected, "__name__", str(expected))
    return InputError(f"expected {name}, got {type(value).__name__} {value!r}", source=where, field=key)
