"""`sweep`: the loop's metrics against a grid of controlled conditions, each cell over several seeds.

A cell is one combination of axis values (`simharness.suites.sweep_axes`); for each seed it is one
run of the loop (`simharness.run.run`) with the base `RunConfig` changed by those values. Layout of
the output folder::

    sweep.json                 the SweepConfig (schema simharness.sweep/1)
    cells/<cell>/seed-<n>/     one run of the loop (run.json, metrics.json, report.md, ...)
    results.json               per cell and seed: conditions, noise spec and key metrics
    summary.json               per cell: mean and std over seeds, as metrics.json sections (`check` reads it)
    report.md, sweep.png       a table and curves of metric against condition, a band over seeds

Resumable: a cell's run that finished with the same settings (its run.json records every stage and
the same config) is read back, not run; an unfinished one is resumed by `run`. results.json and
summary.json hold no timings and no paths, so the same config gives the same bytes whichever
executor ran the cells, and however many workers.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from scenes.io import atomic_write
from simharness.evaluation.check import CHECKED, SUMMARY_SCHEMA
from simharness.configs import replace_at
from simharness.errors import UsageError
from simharness.run import STAGES, RunConfig, llm_gate, run
from simharness.suites.executors import Executor
from simharness.suites.sweep_axes import AXES, Value, axis_kind, label, parse_value

#: How the axes combine: every combination, or one axis at a time with the others at the base.
GRIDS = ("product", "each")
RESULTS_SCHEMA = "simharness.sweep-results/1"
CONFIG_SCHEMA = "simharness.sweep/1"
#: Counts kept beside the checked metrics in results.json (they explain a rate, e.g. rooms found).
_COUNTS = ("objects.nodes", "objects.ground_truth", "rooms.predicted", "rooms.ground_truth", "places.places")


@dataclass(frozen=True)
class Axis:
    """One varied condition.

    Attributes
    ----------
    name : str
        A key of `sweep_axes.AXES` (depth_sigma, drift, miss_rate, confusion_rate, detector, size, fps).
    values : tuple of float or str
        Its values in sweep order (numbers, or names for detector and size).
    """

    name: str
    values: tuple[Value, ...]


@dataclass(frozen=True)
class Cell:
    """One combination of axis values.

    Attributes
    ----------
    id : str
        ``axis=value`` joined by ``+``, e.g. ``depth_sigma=0.01+drift=0``; its run folder's name.
    conditions : tuple of (str, float or str)
        (axis, value) in axis order.
    """

    id: str
    conditions: tuple[tuple[str, Value], ...]


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: a grid of conditions around a base run, each cell over the same seeds.

    Attributes
    ----------
    axes : tuple of Axis
        The varied conditions, each named once.
    seeds : tuple of int
        Apartment seeds; every cell runs each of them.
    grid : str
        product (every combination of the axes' values) or each (one axis at a time, the others
        as in `base`).
    base : RunConfig
        The run every cell changes; its seed is unused (the cell's seed replaces it).
    """

    axes: tuple[Axis, ...]
    seeds: tuple[int, ...]
    grid: str = "product"
    base: RunConfig = field(default_factory=RunConfig)

    def __post_init__(self) -> None:
        if not self.axes:
            raise UsageError(f"a sweep needs at least one axis (--vary NAME=V1,V2,...); axes: {', '.join(AXES)}")
        names = [a.name for a in self.axes]
        for a in self.axes:
            axis_kind(a.name)
            if names.count(a.name) > 1:
                raise UsageError(f"sweep axis {a.name} is given twice; give all its values in one --vary")
            if not a.values or len(set(a.values)) != len(a.values):
                raise UsageError(f"sweep axis {a.name}: values {list(a.values)!r} must be one or more, none repeated")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise UsageError(f"seeds {list(self.seeds)!r}: must be one or more, none repeated")
        if self.grid not in GRIDS:
            raise UsageError(f"grid = {self.grid!r}: valid are {', '.join(GRIDS)}")
        for cell in self.cells():
            self.run_config(cell, self.seeds[0])  # every cell's noise spec and run fields checked before any work

    def cells(self) -> list[Cell]:
        """The grid's cells in sweep order (the first axis varies slowest)."""
        if self.grid == "product":
            combos = itertools.product(*[[(a.name, v) for v in a.values] for a in self.axes])
        else:
            combos = [((a.name, v),) for a in self.axes for v in a.values]
        return [Cell("+".join(f"{n}={label(v)}" for n, v in c), tuple(c)) for c in combos]

    def run_config(self, cell: Cell, seed: int) -> RunConfig:
        """The base run with the cell's values and `seed`."""
        has_depth = self.base.render.noise_model.depth is not None
        fields: dict[str, object] = {"seed": seed}
        items: list[str] = []
        for name, value in cell.conditions:
            change = AXES[name].change(value, has_depth)
            fields.update(change.run)
            items += change.noise
        if items:
            # A whole model (detector=poor) before any field, so that a miss_rate axis crossed with a
            # detector axis changes the chosen detector rather than being replaced by it.
            items.sort(key=lambda item: "." in item.split("=", 1)[0])
            joiner = "," if ":" in self.base.render.noise else ":"
            fields["render.noise"] = self.base.render.noise + joiner + ",".join(items)
        config = self.base
        for path, value in fields.items():
            config = replace_at(config, path, value)
        return config

    @classmethod
    def from_dict(cls, doc: dict, where: str) -> SweepConfig:
        """The sweep that `to_dict` recorded (sweep.json, or the head of results.json and summary.json)."""
        from simharness.errors import ConfigError

        known = {"schema", "axes", "seeds", "grid", "base", "runs", "cells"}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise ConfigError(f"{where}: unknown key {unknown[0]!r} of a sweep; keys: {', '.join(sorted(known))}")
        axes = doc.get("axes")
        if not isinstance(axes, list) or not all(isinstance(a, dict) and set(a) == {"name", "values"}
                                                 and isinstance(a["values"], list) for a in axes):
            raise ConfigError(f"{where}: axes = {json.dumps(axes)}: must be a list of {{\"name\", \"values\"}} tables")
        seeds = doc.get("seeds")
        if not isinstance(seeds, list) or not all(type(s) is int for s in seeds):
            raise ConfigError(f"{where}: seeds = {json.dumps(seeds)}: must be a list of whole numbers")
        try:
            parsed = tuple(Axis(str(a["name"]), tuple(parse_value(str(a["name"]), str(v)) for v in a["values"]))
                           for a in axes)
        except UsageError as e:
            raise ConfigError(f"{where}: axes: {e}") from None
        base = RunConfig.from_dict(doc.get("base") or {}, where)
        try:
            return cls(parsed, tuple(seeds), doc.get("grid", "product"), base)
        except UsageError as e:
            raise ConfigError(f"{where}: {e}") from None

    def to_dict(self) -> dict:
        base = {k: v for k, v in self.base.recorded().items() if k != "seed"}
        base["render"].pop("seed")  # the run's seed, unused as the base's
        base["scene"]["spec"].pop("seed")
        return {"axes": [{"name": a.name, "values": list(a.values)} for a in self.axes], "seeds": list(self.seeds),
                "grid": self.grid, "base": base}


@dataclass(frozen=True)
class CellRun:
    """One run of a sweep, as handed to an executor (picklable, no open state).

    Attributes
    ----------
    cell : str
        The cell's id.
    seed : int
    config : RunConfig
    out : str
        The run folder.
    """

    cell: str
    seed: int
    config: RunConfig
    out: str

    def with_threads(self, threads: int) -> CellRun:
        """This run with `threads` threads (`simharness.suites.executors.Threaded`: its CPU share)."""
        return replace(self, config=replace(self.config, threads=threads))


def _numbers(doc: dict, prefix: str) -> dict[str, float | int]:
    """Every number of `doc` and of the objects in it, by dotted key under `prefix`."""
    out: dict[str, float | int] = {}
    for k, v in doc.items():
        if isinstance(v, dict):
            out.update(_numbers(v, f"{prefix}.{k}"))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[f"{prefix}.{k}"] = v
    return out


def flat_metrics(metrics: dict) -> dict[str, float | int | bool | None]:
    """The key metrics of a metrics.json by dotted key: every checked one, a few counts, and every
    number of its ``trajectory`` section where it has one (``trajectory.used.ate_rmse_m``: the ATE of
    the poses the build used; ``trajectory.odometry.*``: of the odometry it was given). Keys it lacks
    are left out."""
    out: dict[str, float | int | bool | None] = {}
    for key in (*CHECKED, *_COUNTS):
        section, name = key.split(".", 1)
        part = metrics.get(section)
        if isinstance(part, dict) and name in part:
            out[key] = part[name]
    if isinstance(metrics.get("trajectory"), dict):
        out.update(_numbers(metrics["trajectory"], "trajectory"))
    return out


def exploration_metrics(out: Path) -> dict[str, float | int | None]:
    """An explored run's own measures by dotted key (``exploration.coverage``, ``exploration.metres``,
    ...: every final curve and the record's counts); none for a run of tours."""
    try:
        final = json.loads((out / "curves.json").read_text())["explored"]["final"]
        record = json.loads((out / "exploration.json").read_text())
    except (OSError, ValueError, KeyError):
        return {}
    counts = {k: record[k] for k in ("frames", "metres", "collisions") if k in record}
    return {f"exploration.{k}": v for k, v in {**final, **counts}.items()}


def run_cell(item: CellRun) -> dict:
    """Run (or resume) one cell's run; its flat metrics and quality gate. The executors' item function."""
    out = Path(item.out)
    resume = (out / "run.json").exists()
    # A folder without run.json is a run of ours killed before its first stage finished: start it over.
    result = run(item.config, out, resume=resume, force=not resume)
    return {"metrics": {**flat_metrics(result.metrics), **exploration_metrics(out)}, "gate": result.gate}


def finished(item: CellRun) -> dict | None:
    """What `run_cell` would return, read from a run that finished with these settings; None otherwise."""
    out = Path(item.out)
    try:
        state = json.loads((out / "run.json").read_text())
        metrics = json.loads((out / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    same = state.get("config") == item.config.recorded()
    if not same or set(state.get("stages", {})) != set(STAGES):
        return None
    return {"metrics": {**flat_metrics(metrics), **exploration_metrics(out)},
            "gate": llm_gate(metrics.get("llm"), item.config.max_llm_failures)}


@dataclass(frozen=True)
class SweepResult:
    """What a sweep wrote.

    Attributes
    ----------
    out : Path
    results : dict
        results.json.
    summary : dict
        summary.json.
    ran : int
        Runs computed by this call; the others were read back from finished runs.
    failed : tuple of str
        ``cell seed N: error`` of every run that raised.
    """

    out: Path
    results: dict
    summary: dict
    ran: int
    failed: tuple[str, ...]


def sweep(config: SweepConfig, out: str | os.PathLike, executor: Executor, *, resume: bool = False,
          force: bool = False, log: Callable[[str], None] | None = None) -> SweepResult:
    """Run every cell of `config` for every seed into `out` (see the module docstring).

    Raises `UsageError` before any run when `out` holds an earlier sweep without `resume` (or
    anything else) without `force`, or another process is writing into it.
    """
    from simharness.outdir import clear, entries, locked
    from simharness.suites.sweep_report import write_report

    say = log or (lambda s: None)
    with locked(out) as out:
        if force:
            clear(out)
        elif (out / "sweep.json").exists():
            if not resume:
                raise UsageError(f"--out {out}: holds an earlier sweep (sweep.json); give --resume to go on with it "
                                 f"(finished runs are kept) or --force to clear it")
        elif entries(out):
            raise UsageError(f"--out {out}: the folder is not empty and holds no sweep.json, so it is no earlier "
                             f"sweep; choose an empty or new folder, or give --force to clear it")
        atomic_write(out / "sweep.json", _dumps({"schema": CONFIG_SCHEMA, **config.to_dict()}))
        cells = config.cells()
        items = [CellRun(c.id, s, config.run_config(c, s), str(out / "cells" / c.id / f"seed-{s}"))
                 for c in cells for s in config.seeds]
        values: list[dict | None] = [finished(it) for it in items]
        errors: dict[int, str] = {}
        todo = [i for i, v in enumerate(values) if v is None]
        say(f"sweep: {len(cells)} cells x {len(config.seeds)} seeds = {len(items)} runs, "
            f"{len(items) - len(todo)} finished before, {len(todo)} to run on {executor.name}")
        for n, outcome in enumerate(executor.map(run_cell, [items[i] for i in todo]), 1):
            i = todo[outcome.index]
            values[i] = outcome.value
            if outcome.error is not None:
                errors[i] = outcome.error
            say(f"[{n}/{len(todo)}] {items[i].cell} seed {items[i].seed}: "
                f"{'failed: ' + outcome.error if outcome.error else 'done'}")
        results = results_doc(config, cells, items, values, errors)
        summary = summary_doc(config, cells, results)
        atomic_write(out / "results.json", _dumps(results))
        atomic_write(out / "summary.json", _dumps(summary))
        write_report(out, results, summary)
    failed = tuple(f"{items[i].cell} seed {items[i].seed}: {e}" for i, e in sorted(errors.items()))
    return SweepResult(out, results, summary, len(todo), failed)


def _dumps(doc: dict) -> bytes:
    return (json.dumps(doc, indent=1) + "\n").encode()


def results_doc(config: SweepConfig, cells: list[Cell], items: list[CellRun], values: list[dict | None],
                errors: dict[int, str]) -> dict:
    """results.json: the sweep's config and one entry per cell and seed, in sweep order."""
    conditions = {c.id: dict(c.conditions) for c in cells}
    runs = []
    for i, (item, value) in enumerate(zip(items, values)):
        entry = {"cell": item.cell, "conditions": conditions[item.cell], "seed": item.seed,
                 "noise": item.config.render.noise}
        if i in errors:
            entry.update(status="failed", error=errors[i])
        else:
            entry.update(status="ok", gate=value["gate"], metrics=value["metrics"])
        runs.append(entry)
    return {"schema": RESULTS_SCHEMA, **config.to_dict(), "runs": runs}


def _mean_std(key: str, values: list) -> tuple[object, object]:
    """Mean and sample standard deviation (0 for one value) of one metric over seeds; booleans: all().
    A signed error (rooms.count_error) is averaged as its size, so that errors of both signs never cancel."""
    present = [abs(v) if CHECKED.get(key) == "abs_lower" else v for v in values if v is not None]
    if not present:
        return None, None
    if all(isinstance(v, bool) for v in present):
        return all(present), None
    mean = math.fsum(present) / len(present)
    var = math.fsum((v - mean) ** 2 for v in present) / (len(present) - 1) if len(present) > 1 else 0.0
    return mean, math.sqrt(var)


def summary_doc(config: SweepConfig, cells: list[Cell], results: dict) -> dict:
    """summary.json: per cell, the mean and std over its finished seeds of every metric, nested by
    section as in metrics.json so that `simharness check` compares a cell's mean with a baseline's."""
    out = []
    for cell in cells:
        runs = [r for r in results["runs"] if r["cell"] == cell.id and r["status"] == "ok"]
        keys = list(dict.fromkeys(k for r in runs for k in r["metrics"]))
        mean: dict[str, dict] = {}
        std: dict[str, dict] = {}
        for key in keys:
            m, s = _mean_std(key, [r["metrics"].get(key) for r in runs])
            section, name = key.split(".", 1)
            mean.setdefault(section, {})[name] = m
            std.setdefault(section, {})[name] = s
        out.append({"cell": cell.id, "conditions": dict(cell.conditions), "seeds": [r["seed"] for r in runs],
                    "mean": mean, "std": std})
    return {"schema": SUMMARY_SCHEMA, **config.to_dict(), "cells": out}
