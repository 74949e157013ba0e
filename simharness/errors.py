"""The harness's exception tree, and the roots of every package's tree for the CLI to catch.

Packages lower in the import order cannot import this module, so each keeps its own root
(`scenes.errors.ScenesError`, ...); `ERRORS` lists them all.
"""

from __future__ import annotations

from collections.abc import Iterable

from prompts.templates_io import PromptError
from scenes.errors import ScenesError
from sensors.errors import SensorsError
from sensors.errors import unknown_name_error as _unknown_name_error
from sg_pipeline.errors import PipelineError, did_you_mean

__all__ = ["ERRORS", "ConfigError", "HarnessError", "UsageError", "check_range", "did_you_mean",
           "unknown_name_error"]


class HarnessError(Exception):
    """Root of every error raised by the `simharness` package."""


class UsageError(HarnessError, ValueError):
    """A command-line value that cannot be used; the message names it and what is valid."""


class ConfigError(UsageError):
    """A config file (``--config FILE``) that cannot be used: the message names the file, the key path and
    what is valid there."""


def unknown_name_error(kind: str, name: object, known: Iterable[str], error: type[Exception] = UsageError,
                       cutoff: float = 0.6) -> Exception:
    """A `UsageError` (or `error`): ``unknown KIND 'name'. Did you mean 'x'? Known: a, b``.

    The harness's one "did you mean" is the lower packages' (`sensors.errors`), re-exported here.
    """
    return _unknown_name_error(kind, name, known, error, cutoff)


def check_range(what: str, value: object, lo: float, hi: float, *, integer: bool = False, above: bool = False,
                unit: str = "") -> None:
    """`UsageError` ``"<what> = <value>: must be in [lo, hi] <unit>"`` unless `value` is a number (an
    integer where `integer`) in [lo, hi] (above `lo` where `above`). The bounds of the options that
    scale work: each keeps a command's time and memory finite, and says what is valid."""
    number = not isinstance(value, bool) and isinstance(value, int if integer else (int, float))
    if not number or not ((value > lo) if above else (value >= lo)) or not value <= hi:
        kind = "an integer" if integer else "a number"
        shown = [str(int(b)) if integer else f"{b:g}" for b in (lo, hi)]
        valid = f"{'>' if above else '>='} {shown[0]}" if hi == float("inf") else \
            f"in {'(' if above else '['}{shown[0]}, {shown[1]}]"
        raise UsageError(f"{what} = {value!r}: must be {kind} {valid}{' ' + unit if unit else ''}")


#: Every project error root: what the CLI reports as a one-line error instead of a traceback.
ERRORS: tuple[type[Exception], ...] = (ScenesError, SensorsError, PromptError, PipelineError, HarnessError)
