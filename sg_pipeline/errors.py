"""Exceptions raised by `sg_pipeline`; every message names the bad value and what is valid."""

from __future__ import annotations


class PipelineError(Exception):
    """Root of every error raised by the `sg_pipeline` package."""


class ConfigError(PipelineError, ValueError):
    """A configuration value that cannot be used (a missing API key variable, a bad URL, ...)."""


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
