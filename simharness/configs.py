"""Nested config dataclasses addressed by dotted path: ``build.objects.min_detection_rate``.

A run's config is made of its stages' configs (`simharness.run.RunConfig`), so one setting has one
home, and the sweep axes, the CLI and the pytest plugin change it by its path instead of mapping
flat names onto constructors by hand.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Iterator
from typing import Any

from simharness.errors import UsageError, did_you_mean

#: Fills a nested config that is None (a preset chosen later) before a field of it is changed:
#: (the config holding the None field, the field's name) -> the config to change.
Fill = Callable[[Any, str], Any]


def field_types(cls: type) -> dict[str, Any]:
    """Field name -> its type, resolved from the annotations (``from __future__`` strings included)."""
    return typing.get_type_hints(cls)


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
