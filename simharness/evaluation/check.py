"""Regression check of a metrics.json (from `simharness score`) against a baseline metrics.json.

Each metric in `CHECKED` is compared with its baseline value in its better direction, with an
absolute tolerance (`DEFAULT_TOLERANCES`, overridden by a `CheckConfig`): a metric regresses when
it gets worse by more than its tolerance, or when the baseline has it and the new metrics do not.
A layer the baseline lacks (its section absent or null) is reported ("new" or "skipped") but can
never fail the check, so a baseline written before a layer was scored still checks the layers it
has. A baseline that cannot guard a metric it should (the key gone from its section, NaN, or null
where the new metrics have a value) is a damaged or outdated baseline: `check` raises `UsageError`
(exit 2) naming the keys, rather than letting the metric pass unguarded. NaN in the new metrics is
a damaged file too (the scorer never writes one).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

from scenes.io import atomic_write
from sensors.files import read_bounded
from simharness.errors import UsageError, did_you_mean
from simharness.text_table import text_table

#: The schema of the metrics files this module reads (what `simharness.evaluation.scoring.score` writes).
METRICS_SCHEMA = "simharness.metrics/1"
#: The schema of `CheckResult.to_dict`.
CHECK_SCHEMA = "simharness.evaluation.check/1"
#: The schema of a sweep's summary.json (`simharness.suites.sweep`): per cell, metrics.json sections of
#: means over seeds, checked cell by cell.
SUMMARY_SCHEMA = "simharness.sweep-summary/1"

#: How a metric gets better: "higher" or "lower" value; "abs_lower": smaller absolute value (a signed
#: error, where -2 is as bad as +2); "stays_true": a boolean that must not go from true to false.
Direction = Literal["higher", "lower", "abs_lower", "stays_true"]

#: Status of one metric: "ok" (within tolerance), "improved" / "regressed" (better / worse by more than
#: the tolerance), "missing" (in the baseline, absent or null now: a regression, since a layer that
#: stops being scored must not pass silently), "new" (absent or null in the baseline, present now) and
#: "skipped" (in neither).
Status = Literal["ok", "improved", "regressed", "missing", "new", "skipped"]

#: The regression-checked metrics, by dotted key into metrics.json, and their better direction.
#: Counts (nodes, matched, vertices, places, predicted, ...) are left out: more is not better or worse
#: in itself, and the rates above them already say whether the change is good. `places.min_clearance`
#: is left out too: a minimum over places moves with where the one nearest place lands, not quality.
CHECKED: dict[str, Direction] = {
    "objects.precision": "higher",
    "objects.recall": "higher",
    "objects.f1": "higher",
    "objects.label_accuracy": "higher",
    "objects.split_rate": "lower",
    "objects.pointcloud_mean_error": "lower",
    "mesh.accuracy": "higher",
    "mesh.completeness": "higher",
    "places.in_free_space": "higher",
    "places.connected_per_floor": "stays_true",
    "rooms.precision": "higher",
    "rooms.recall": "higher",
    "rooms.f1": "higher",
    "rooms.count_error": "abs_lower",
    "rooms.label_accuracy": "higher",
    "rooms.label_coverage": "higher",
    "rooms.direct_label_accuracy": "higher",
    "rooms.object_parent_accuracy": "higher",
    "floors.accuracy": "higher",
    "floors.room_floor_accuracy": "higher",
    "floors.elevation_error": "lower",
    "queries.success": "higher",
    "queries.success_gt": "higher",
    "tasks.success": "higher",
    "tasks.spl": "higher",
    "tasks.success_oracle": "higher",
}

#: The values a checked metric can take: a rate or share in [0, 1] unless named here (metres, a count).
RANGES: dict[str, tuple[float, float]] = {"objects.pointcloud_mean_error": (0.0, math.inf),
                                         "floors.elevation_error": (0.0, math.inf),
                                         "rooms.count_error": (-math.inf, math.inf)}

# Two points of a rate or fraction: about two objects in a hundred-object apartment flipping, which is
# the run-to-run wobble of LLM-backed stages and float differences between machines. On a dozen rooms
# one room is already 0.08, so any room whose outcome changes is caught.
_RATE = 0.02

#: The absolute tolerance of each numeric metric in `CHECKED` (booleans take none).
DEFAULT_TOLERANCES: dict[str, float] = {
    **{k: _RATE for k, d in CHECKED.items() if d in ("higher", "lower")},
    # Metres. 5 mm is a tenth of the scorer's 5 cm surface tolerance: above the float noise of fusing
    # the same frames again, below the shift of a cloud that is misregistered or half background.
    "objects.pointcloud_mean_error": 0.005,
    # Metres. 5 cm is a fraction of a floor slab's thickness: float noise stays far under it, while an
    # estimate that settles on another surface (a stair landing, furniture tops) moves well past it.
    "floors.elevation_error": 0.05,
    # A count: the number of rooms found may not drift further from the truth at all by default.
    "rooms.count_error": 0,
}

# Slack on every comparison so a value exactly at the tolerance edge passes: 0.80 - 0.02 is not
# exactly 0.78 in binary floating point.
_EPS = 1e-12

_TOLERANCE_FORMS = "one tolerance for every metric (e.g. 0.05) or METRIC=TOLERANCE (e.g. rooms.precision=0.05)"


def _check_tolerance(key: str | None, value: float) -> None:
    """Raise `UsageError` unless `value` can be the tolerance of `key` (of every metric if None)."""
    what = "tolerance" if key is None else f"tolerance of {key}"
    if key is not None:
        if key not in CHECKED:
            raise UsageError(f"{what}: {key!r} is not a checked metric.{did_you_mean(key, CHECKED)} "
                             f"Checked: {', '.join(CHECKED)}")
        if CHECKED[key] == "stays_true":
            raise UsageError(f"{what}: {key} is true or false, so it takes no tolerance")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise UsageError(f"{what} = {value!r}: must be a finite number >= 0")


@dataclass(frozen=True)
class CheckConfig:
    """Tolerances of a regression check; every one is absolute, in the metric's own unit.

    Attributes
    ----------
    tolerance : float or None
        One tolerance for every numeric checked metric, replacing `DEFAULT_TOLERANCES` (for
        rooms.count_error, an integer, a tolerance under 1 allows no change).
    tolerances : tuple of (str, float)
        Per-metric tolerances, (key in `CHECKED`, tolerance); they win over `tolerance`, and a later
        pair for the same key over an earlier one (as a repeated command-line option does).
    """

    tolerance: float | None = None
    tolerances: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if self.tolerance is not None:
            _check_tolerance(None, self.tolerance)
        for pair in self.tolerances:
            if not (isinstance(pair, tuple) and len(pair) == 2):
                raise UsageError(f"tolerances entry {pair!r}: must be a (metric, tolerance) pair")
            _check_tolerance(*pair)

    def tolerance_of(self, key: str) -> float | None:
        """The tolerance `key` is checked with; None for a boolean metric."""
        if CHECKED[key] == "stays_true":
            return None
        overrides = dict(self.tolerances)  # the last pair for a key wins
        if key in overrides:
            return overrides[key]
        return self.tolerance if self.tolerance is not None else DEFAULT_TOLERANCES[key]


@dataclass(frozen=True)
class MetricCheck:
    """One checked metric.

    Attributes
    ----------
    key : str
        Dotted key into metrics.json, e.g. "rooms.precision"; ``CELL: KEY`` for a sweep summary's cell.
    direction : Direction
        How the metric gets better (see `Direction`).
    baseline : float, int, bool or None
        The baseline's value; None when its section or value is absent or null.
    current : float, int, bool or None
        The checked metrics' value; None likewise.
    delta : float, int or None
        Change of the compared quantity, current minus baseline: of the absolute values for
        "abs_lower"; None for booleans and when either side has no value.
    tolerance : float or None
        Absolute tolerance the change was judged with; None for booleans.
    status : Status
        "ok", "improved", "regressed", "missing", "new" or "skipped" (see `Status`).
    """

    key: str
    direction: Direction
    baseline: float | int | bool | None
    current: float | int | bool | None
    delta: float | int | None
    tolerance: float | None
    status: Status

    @property
    def failed(self) -> bool:
        """Whether this metric fails the check: it regressed or went missing."""
        return self.status in ("regressed", "missing")


@dataclass(frozen=True)
class CheckResult:
    """The outcome of `check`: one `MetricCheck` per key of `CHECKED`, in its order.

    Attributes
    ----------
    checks : tuple of MetricCheck
        Every checked metric, including those skipped for want of a baseline value.
    """

    checks: tuple[MetricCheck, ...]

    @property
    def regressed(self) -> list[MetricCheck]:
        """The checks that regressed or went missing."""
        return [c for c in self.checks if c.failed]

    @property
    def ok(self) -> bool:
        """Whether no metric regressed or went missing."""
        return not self.regressed

    def summary(self) -> str:
        """One line: how many metrics were compared and which failed."""
        compared = sum(c.status not in ("new", "skipped") for c in self.checks)
        if self.ok:
            return f"ok: {compared} metrics within tolerance of the baseline"
        bad = self.regressed
        return f"FAILED: {len(bad)} of {compared} metrics regressed: {', '.join(c.key for c in bad)}"

    def format_table(self) -> str:
        """A plain-text table, one row per metric: metric, baseline, current, delta, tolerance, status."""
        header = ("metric", "baseline", "current", "delta", "tolerance", "status")
        rows = [(c.key, _fmt(c.baseline), _fmt(c.current), _fmt(c.delta, signed=True), _fmt(c.tolerance),
                 c.status) for c in self.checks]
        # Names read best left-aligned, numbers right-aligned so their decimal points line up.
        return text_table(header, rows, right=(1, 2, 3, 4))

    def to_dict(self) -> dict:
        """A JSON-ready report: schema, ok, the regressed keys and every check's fields."""
        return {"schema": CHECK_SCHEMA, "ok": self.ok, "regressed": [c.key for c in self.regressed],
                "checks": [asdict(c) for c in self.checks]}

    def write_json(self, path: str | os.PathLike) -> None:
        """Write `to_dict` to `path` atomically (a reader never sees half a report)."""
        atomic_write(path, (json.dumps(self.to_dict(), indent=2) + "\n").encode())


def _fmt(value: float | bool | None, signed: bool = False) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return f"{value:+d}" if signed else str(value)
    return f"{value:+.4f}" if signed else f"{value:.4f}"


#: Why `_value` found no value: the whole section is absent or null (a layer not scored), or the
#: section is there and the key is absent or null.
_NO_SECTION, _NO_KEY, _NULL = "no section", "no key", "null"


def _value(doc: dict, key: str, side: str) -> tuple[float | int | bool | None, str | None]:
    """(value at dotted `key` of `doc`, None; or None and why there is none: `_NO_SECTION`, ...)."""
    section, name = key.split(".", 1)
    part = doc.get(section)
    if part is None:
        return None, _NO_SECTION
    if not isinstance(part, dict):
        raise UsageError(f"{side} section {section!r} is {type(part).__name__} {part!r}: must be an object or null")
    if name not in part:
        return None, _NO_KEY
    value = part[name]
    if value is None:
        return None, _NULL
    if CHECKED[key] == "stays_true":
        if not isinstance(value, bool):
            raise UsageError(f"{side} {key} = {value!r}: must be true, false or null")
        return value, None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UsageError(f"{side} {key} = {value!r}: must be a number or null")
    # json reads NaN and Infinity (what json.dumps writes for such floats); NaN compares false with
    # everything, so it would pass any check. The scorer writes neither: the file is damaged.
    if isinstance(value, float) and not math.isfinite(value):
        raise UsageError(f"{side} {key} = {value!r}: not a finite number, so the file is damaged; "
                         f"{'regenerate the baseline' if side == 'baseline' else 'score the graph again'}")
    lo, hi = RANGES.get(key, (0.0, 1.0))
    if not lo <= value <= hi:
        raise UsageError(f"{side} {key} = {value!r}: out of its range [{lo:g}, {hi:g}], so the file is damaged; "
                         f"{'regenerate the baseline' if side == 'baseline' else 'score the graph again'}")
    return value, None


def _judge(direction: Direction, baseline, current, tolerance: float | None) -> tuple[float | int | None, Status]:
    """(delta, status) of two present values."""
    if direction == "stays_true":
        return None, "regressed" if baseline and not current else "improved" if current and not baseline else "ok"
    if direction == "abs_lower":
        baseline, current = abs(baseline), abs(current)
    delta = current - baseline
    # Express the change as a gain, positive when better, so one rule judges every direction.
    gain = delta if direction == "higher" else -delta
    if gain < -tolerance - _EPS:
        return delta, "regressed"
    if gain > tolerance + _EPS:
        return delta, "improved"
    return delta, "ok"


def check(metrics: dict, baseline: dict, config: CheckConfig = CheckConfig()) -> CheckResult:
    """Compare `metrics` with `baseline` (both metrics.json documents) on every key of `CHECKED`.

    Raises `UsageError` when a section is not an object, a value has the wrong type or is not
    finite, or the baseline lacks a value it should have (see the module docstring).
    """
    checks = []
    unguarded = []
    for key, direction in CHECKED.items():
        (b, b_why), (c, _) = _value(baseline, key, "baseline"), _value(metrics, key, "metrics")
        tol = config.tolerance_of(key)
        if b is None and (b_why == _NO_KEY or (b_why == _NULL and c is not None)):
            unguarded.append(f"{key} ({'absent from its section' if b_why == _NO_KEY else 'null'}"
                             f"{'' if c is None else f', now {c!r}'})")
            continue
        if b is None:
            delta, status = None, "skipped" if c is None else "new"
        elif c is None:
            delta, status = None, "missing"
        else:
            delta, status = _judge(direction, b, c, tol)
        checks.append(MetricCheck(key, direction, b, c, delta, tol, status))
    if unguarded:
        raise UsageError(f"the baseline cannot guard {len(unguarded)} metric(s) it should: "
                         f"{'; '.join(unguarded)}. A damaged or outdated baseline: regenerate it from a "
                         f"good run (a layer the baseline never scored is absent or null as a whole section)")
    return CheckResult(tuple(checks))


def check_summary(summary: dict, baseline: dict, config: CheckConfig = CheckConfig()) -> CheckResult:
    """Compare two sweep summaries cell by cell: each cell's means with the same cell's in `baseline`.

    Keys read ``CELL: METRIC``. A baseline cell the summary lacks has every metric "missing" (a
    regression); a cell the baseline lacks is "new".
    """
    def cells(doc: dict, side: str) -> dict[str, dict]:
        got = doc.get("cells")
        if not isinstance(got, list) or not all(isinstance(c, dict) and "cell" in c for c in got):
            raise UsageError(f"{side} summary: 'cells' must be a list of objects with 'cell' and 'mean'")
        return {c["cell"]: c.get("mean") or {} for c in got}

    now, before = cells(summary, "checked"), cells(baseline, "baseline")
    checks = []
    for cell in [*before, *(c for c in now if c not in before)]:
        for c in check(now.get(cell, {}), before.get(cell, {}), config).checks:
            checks.append(MetricCheck(f"{cell}: {c.key}", c.direction, c.baseline, c.current, c.delta, c.tolerance,
                                      c.status))
    return CheckResult(tuple(checks))


def check_files(metrics: dict, baseline: dict, config: CheckConfig = CheckConfig()) -> CheckResult:
    """`check` two metrics.json, or `check_summary` two sweep summaries (`load_metrics` reads both)."""
    kinds = {metrics.get("schema"), baseline.get("schema")}
    if kinds == {SUMMARY_SCHEMA}:
        return check_summary(metrics, baseline, config)
    if SUMMARY_SCHEMA in kinds:
        raise UsageError("a sweep summary is checked against a sweep summary, a metrics.json against a "
                         "metrics.json; these are one of each")
    return check(metrics, baseline, config)


def load_metrics(path: str | os.PathLike) -> dict:
    """Read a metrics.json or a sweep's summary.json; raise `UsageError` naming `path` when it is
    missing, not JSON or neither."""
    path = Path(path)
    try:
        text = read_bounded(path)
    except FileNotFoundError:
        raise UsageError(f"no metrics file at {path}") from None
    except OSError as e:
        raise UsageError(f"cannot read metrics file {path}: {e.strerror or e}") from None
    try:
        doc = json.loads(text)
    except ValueError as e:  # JSONDecodeError, or UnicodeDecodeError for bytes that are not text
        raise UsageError(f"{path} is not JSON: {e}") from None
    if not isinstance(doc, dict):
        raise UsageError(f"{path} holds a JSON {type(doc).__name__}, not a metrics object "
                         f"(schema {METRICS_SCHEMA!r}, as simharness score writes)")
    if doc.get("schema") not in (METRICS_SCHEMA, SUMMARY_SCHEMA):
        raise UsageError(f"{path}: schema {doc.get('schema')!r} is not {METRICS_SCHEMA!r} "
                         f"(a metrics.json as simharness score writes) or {SUMMARY_SCHEMA!r} (a sweep's summary.json)")
    return doc


def parse_tolerance(text: str) -> float | tuple[str, float]:
    """Parse a command-line tolerance: "0.05" (every metric) or "rooms.precision=0.05" (one metric).

    Returns the float for the first form and (key, float) for the second; raises `UsageError`
    naming `text` and the valid forms otherwise, or when the key is not in `CHECKED`.
    """
    key, sep, number = text.partition("=")
    key = key.strip() if sep else None
    try:
        value = float(number if sep else text)
    except ValueError:
        raise UsageError(f"tolerance {text!r}: give {_TOLERANCE_FORMS}") from None
    if key == "":
        raise UsageError(f"tolerance {text!r} names no metric: give {_TOLERANCE_FORMS}")
    _check_tolerance(key, value)
    return value if key is None else (key, value)


def config_from_tolerances(texts: list[str] | tuple[str, ...]) -> CheckConfig:
    """A `CheckConfig` from repeated command-line tolerances (see `parse_tolerance`); later ones win."""
    tolerance, per_key = None, []
    for text in texts:
        parsed = parse_tolerance(text)
        if isinstance(parsed, tuple):
            per_key.append(parsed)
        else:
            tolerance = parsed
    return CheckConfig(tolerance=tolerance, tolerances=tuple(per_key))
