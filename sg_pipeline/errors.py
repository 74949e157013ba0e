"""Exceptions raised by `sg_pipeline`; every message names the bad value and what is valid."""

from __future__ import annotations

from collections.abc import Iterable

# One "did you mean" for the project's lower packages: sg_pipeline may import sensors, so it uses
# sensors' instead of keeping a copy.
from sensors.errors import did_you_mean
from sensors.errors import unknown_name_error as _unknown_name_error

__all__ = ["ConfigError", "LLMError", "LLMHTTPError", "LLMResponseError", "LLMTimeout", "PipelineError",
           "ReplayMissError", "did_you_mean", "unknown_name_error"]


class PipelineError(Exception):
    """Root of every error raised by the `sg_pipeline` package."""


class ConfigError(PipelineError, ValueError):
    """A configuration value that cannot be used (a missing API key variable, a bad URL, ...)."""


def unknown_name_error(kind: str, name: object, known: Iterable[str], error: type[Exception] = ConfigError,
                       cutoff: float = 0.6) -> Exception:
    """A `ConfigError` (or `error`): ``unknown KIND 'name'. Did you mean 'x'? Known: a, b``."""
    return _unknown_name_error(kind, name, known, error, cutoff)


class LLMError(PipelineError):
    """An LLM call that failed for good (after its retries)."""


class LLMTimeout(LLMError):
    """The server did not answer within the timeout."""


class LLMHTTPError(LLMError):
    """The server answered with an HTTP error status.

    Attributes
    ----------
    status : int
        The HTTP status code.
    """

    def __init__(self, status: int, message: str) -> None:
        self.status = status
        super().__init__(message)


class LLMResponseError(LLMError):
    """The server answered, but not with a chat completion (garbage, truncated JSON, no choices)."""


class ReplayMissError(LLMError):
    """A replay backend has no recorded answer for a request."""
