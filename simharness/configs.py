"""Nested config dataclasses addressed by dotted path: ``build.objects.min_detection_rate``.

A run's config is made of its stages' configs (`simharness.run.RunConfig`), so one setting has one
home, and the sweep axes, the CLI and the pytest plugin change it by its path instead of mapping
flat names onto constructors by hand. Config files (``--config FILE``, JSON or TOML) are nested
tables of the same paths, merged onto a base config by `merge`, every value checked against its
field's type.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import tomllib
import types
import typing
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from simharness.errors import ERRORS, ConfigError, UsageError, did_you_mean

#: Fills a nested config that is None (a preset chosen later) before a field of it is changed:
#: (the config holding the None field, the field's name) -> the config to change.
Fill = Callable[[Any, str], Any]


@functools.cache
def field_types(cls: type) -> Mapping[str, Any]:
    """Field name -> its type, resolved from the annotations (``from __future__`` strings included).

    Cached (read-only): a class's annotations do not change, and resolving them evaluates every string
    again, which was most of the time it takes to build the command line's parser."""
    return types.MappingProxyType(typing.get_type_hints(cls))


def config_class(hint: Any) -> type | None:
    """The dataclass a field's type names (``X`` or ``X | None``), None for a plain value."""
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return hint
    inner = [a for a in typing.get_args(hint) if a is not type(None)]
    if len(inner) == 1 and dataclasses.is_dataclass(inner[0]) and isinstance(inner[0], type):
        return inner[0]
    return None


def get_at(config: Any, path: str) -> Any:
    """The value at dotted `path` of `config`."""
    value = config
    for name in path.split("."):
        _check_field(value, name, path)
        value = getattr(value, name)
    return value


def replace_at(config: Any, path: str, value: Any, fill: Fill | None = None) -> Any:
    """A copy of `config` with the field at dotted `path` set to `value` (each level `dataclasses.replace`d,
    so every config checks itself again); `fill` makes a None sub-config on the way."""
    head, _, rest = path.partition(".")
    _check_field(config, head, path)
    if not rest:
        return dataclasses.replace(config, **{head: value})
    inner = getattr(config, head)
    if inner is None:
        if fill is None:
            raise UsageError(f"{path}: {head} is None here, so it has no field {rest!r} to set")
        inner = fill(config, head)
    return dataclasses.replace(config, **{head: replace_at(inner, rest, value, fill)})


def _check_field(config: Any, name: str, path: str) -> None:
    if not dataclasses.is_dataclass(config):
        raise UsageError(f"{path}: {type(config).__name__} has no fields (at {name!r})")
    names = [f.name for f in dataclasses.fields(config)]
    if name not in names:
        raise UsageError(f"{path}: {type(config).__name__} has no field {name!r}.{did_you_mean(name, names)} "
                         f"Fields: {', '.join(names)}")


def leaves(config: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted path, value) of every plain field of `config`, nested configs walked (a None one is a leaf)."""
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            yield from leaves(value, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", value


def read_config_file(path: str | Path) -> dict:
    """The table of settings in a config file: TOML where its name ends in ``.toml``, else JSON."""
    p = Path(path)
    toml = p.suffix.lower() == ".toml"
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"--config {path}: cannot be read ({getattr(e, 'strerror', None) or e})") from None
    try:
        doc = tomllib.loads(text) if toml else json.loads(text)
    except ValueError as e:  # tomllib.TOMLDecodeError and json.JSONDecodeError both are
        raise ConfigError(f"--config {path}: is not {'TOML' if toml else 'JSON'} ({e})") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"--config {path}: holds a {type(doc).__name__}, not a table of settings")
    return doc


def merge(base: Any, doc: Mapping, where: str, at: str = "", fill: Fill | None = None) -> Any:
    """`base` with the settings of `doc`, a nested table of its fields as a config file holds them.

    Each value is checked against its field's type (a whole number for an int, a list of two for a
    pair, null only where the field may be None); each level is replaced once with all its changes,
    so that fields checked together (a spec's rooms and program) are checked as the file gives them.
    `fill` makes a None sub-config a table is given for (`replace_at`); else its class's defaults.
    Raises `ConfigError` naming `where` (the file) and the key's dotted path; with `where` empty (values
    of the command line, typed already) a config's own refusal is raised as it is.
    """
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{where}: {at.rstrip('.') or 'the file'} must be a table of settings, not {doc!r}")
    cls = type(base)
    hints = field_types(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    changes: dict[str, Any] = {}
    for key, value in doc.items():
        path = at + key
        if key not in names:
            raise ConfigError(f"{where}: unknown key {path!r}.{did_you_mean(key, names)} Keys of "
                              f"{at.rstrip('.') or 'the top level'}: {', '.join(names)}")
        sub = config_class(hints[key])
        if sub is None:
            changes[key] = _value(hints[key], value, path, where)
        elif value is None and _optional(hints[key]):
            changes[key] = None
        else:
            inner = getattr(base, key)
            if inner is None:
                inner = fill(base, key) if fill is not None else _made(sub, path, where)
            changes[key] = merge(inner, value, where, path + ".", fill)
    try:
        return dataclasses.replace(base, **changes)
    except (*ERRORS, ValueError, TypeError) as e:
        if not where:
            raise
        raise ConfigError(f"{where}: {at.rstrip('.') or 'settings'}: {e}") from None


def nest(paths: Mapping[str, Any]) -> dict:
    """Dotted paths and their values as the nested table `merge` takes: ``{"a.b": 1}`` -> ``{"a": {"b": 1}}``."""
    out: dict = {}
    for path, value in paths.items():
        *parents, name = path.split(".")
        table = out
        for parent in parents:
            table = table.setdefault(parent, {})
        table[name] = value
    return out


def _made(cls: type, path: str, where: str) -> Any:
    try:
        return cls()
    except TypeError:
        raise ConfigError(f"{where}: {path} is unset in the base config; give it whole") from None


def _optional(hint: Any) -> bool:
    return typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in typing.get_args(hint)


def _value(hint: Any, value: Any, path: str, where: str) -> Any:
    """`value` of a config file checked against a plain field type; ints for floats, lists for tuples."""
    def bad(want: str) -> ConfigError:
        return ConfigError(f"{where}: {path} = {json.dumps(value)}: must be {want}")

    if value is None:
        if _optional(hint):
            return None
        raise bad("set (null is not valid here)")
    if _optional(hint):
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise bad("a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_value(args[0], v, f"{path}[{i}]", where) for i, v in enumerate(value))
        if len(value) != len(args):
            raise bad(f"a list of {len(args)}")
        return tuple(_value(a, v, f"{path}[{i}]", where) for i, (a, v) in enumerate(zip(args, value)))
    if hint is bool:
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("a whole number")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            raise bad("a number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise bad("a string")
        return value
    raise ConfigError(f"{where}: {path}: a field of type {hint!r} cannot be set from a config file")
