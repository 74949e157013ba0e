"""Exceptions raised by `scenes`.

`scenes` imports nothing else of ours, so its tree is rooted here; `simharness.errors` gathers the
roots of every package for the CLI. Every error names the bad value and what would be valid.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class ScenesError(Exception):
    """Root of every error raised by the `scenes` package."""


class SpecError(ScenesError, ValueError):
    """An `ApartmentSpec` field holds a value that cannot be built.

    Attributes
    ----------
    field : str
        Name of the offending field, e.g. ``"footprint"``.
    value : object
        The value that was given.
    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        super().__init__(f"spec field {field!r} = {value!r}: {reason}")


class UnknownNameError(ScenesError, KeyError):
    """A room type or object category that the catalog does not know."""

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        known = sorted(known)
        self.kind = kind
        self.name = name
        super().__init__(f"unknown {kind} {name!r}.{did_you_mean(name, known)} Known: {', '.join(known)}")

    def __str__(self) -> str:  # KeyError would quote the whole message otherwise
        return self.args[0]


class FloorplanError(ScenesError):
    """The floorplan could not be laid out for a spec that passed validation."""


class PlacementError(ScenesError):
    """Object placement produced a collision or an unreachable door (a generator bug)."""


class SceneFormatError(ScenesError, ValueError):
    """A scene file is malformed or has an unsupported schema."""


def did_you_mean(name: object, known: Iterable[str], cutoff: float = 0.6) -> str:
    """``" Did you mean 'x'?"`` for the known name closest to `name`, or ``""`` when none is close.

    The one "did you mean" of `scenes` (each package keeps one: none may import another's upward).
    `cutoff` is difflib's similarity ratio in [0, 1] below which a name is not suggested.
    """
    close = difflib.get_close_matches(str(name), sorted(known), n=1, cutoff=cutoff)
    return f" Did you mean {close[0]!r}?" if close else ""
