"""Exceptions raised by `sensors`; every message names the bad value and what is valid."""

from __future__ import annotations


class SensorsError(Exception):
    """Root of every error raised by the `sensors` package."""


class CameraError(SensorsError, ValueError):
    """Bad intrinsics or an unknown camera preset."""


class RendererUnavailable(SensorsError):
    """A render backend that cannot start here; the message says what is missing."""


class DatasetError(SensorsError, ValueError):
    """A dataset folder that is missing a file, holds a corrupt one, or breaks the format."""
