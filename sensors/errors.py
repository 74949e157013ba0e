"""Exceptions raised by `sensors`; every message names the bad value and what is valid."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class SensorsError(Exception):
    """Root of every error raised by the `sensors` package."""


class CameraError(SensorsError, ValueError):
    """Bad intrinsics or an unknown camera preset."""


class RendererUnavailable(SensorsError):
    """A render backend that cannot start here; the message says what is missing."""


class DatasetError(SensorsError, ValueError):
    """A dataset folder that is missing a file, holds a corrupt one, or breaks the format."""


class NoiseError(SensorsError, ValueError):
    """A bad noise or detector setting, an input array of the wrong shape or dtype, or an unknown preset."""


def did_you_mean(name: object, known: Iterable[str], cutoff: float = 0.6) -> str:
    """``" Did you mean 'x'?"`` for the known name closest to `name`, or ``""`` when none is close.

    The one "did you mean" of `sensors` (and of `sg_pipeline`, which re-exports it): `sensors`
    imports nothing of ours, so it cannot use `scenes`'. `cutoff` is difflib's similarity ratio in
    [0, 1] below which a name is not suggested.
    """
    close = difflib.get_close_matches(str(name), list(known), n=1, cutoff=cutoff)
    return f" Did you mean {close[0]!r}?" if close else ""


def unknown_name_error(kind: str, name: object, known: Iterable[str],
                       error: type[Exception] = SensorsError, cutoff: float = 0.6) -> Exception:
    """An `error` saying ``unknown KIND 'name'. Did you mean 'x'? Known: a, b`` (known in the order given)."""
    known = list(known)
    return error(f"unknown {kind} {name!r}.{did_you_mean(name, known, cutoff)} Known: {', '.join(known)}")
