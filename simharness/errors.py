"""The harness's exception tree, and the roots of every package's tree for the CLI to catch.

Packages lower in the import order cannot import this module, so each keeps its own root
(`scenes.errors.ScenesError`, ...); `ERRORS` lists them all.
"""

from __future__ import annotations

from prompts.templates_io import PromptError
from scenes.errors import ScenesError
from sensors.errors import SensorsError
from sg_pipeline.errors import PipelineError


class HarnessError(Exception):
    """Root of every error raised by the `simharness` package."""


class UsageError(HarnessError, ValueError):
    """A command-line value that cannot be used; the message names it and what is valid."""


#: Every project error root: what the CLI reports as a one-line error instead of a traceback.
ERRORS: tuple[type[Exception], ...] = (ScenesError, SensorsError, PromptError, PipelineError, HarnessError)
