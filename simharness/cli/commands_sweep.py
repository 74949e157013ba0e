"""The `sweep` subcommand: its options, and the table it prints."""

from __future__ import annotations

import argparse
import sys
import time

from simharness.cli.common import (QUIET, RUN_READS, add_config_file_option, add_run_options, base_config, out_parent,
                                   parse_seeds, run_config_from, sensor_parent)
from simharness.errors import UsageError
from simharness.suites.executors import EXECUTORS, make_executor
from simharness.suites.sweep import CONFIG_SCHEMA, GRIDS, RESULTS_SCHEMA, Axis, SweepConfig, sweep
from simharness.suites.sweep_axes import AXES, axis_kind, parse_value


def parse_vary(text: str) -> Axis:
    """``NAME=V1,V2,...`` -> an `Axis`; `UsageError` naming the bad part and what is valid."""
    name, eq, values = text.partition("=")
    name = name.strip()
    if not eq or not values.strip():
        raise UsageError(f"--vary {text!r}: give NAME=V1,V2,... (e.g. depth_sigma=0,0.005,0.01); "
                         f"axes: {', '.join(AXES)}")
    axis_kind(name)
    return Axis(name, tuple(parse_value(name, v) for v in values.split(",")))


def add_parser(subparsers) -> argparse.ArgumentParser:
    """The `sweep` subcommand, on the subparsers of the `simharness` parser."""
    from simharness.run import RunConfig

    base = RunConfig()
    axes = "; ".join(f"{k.name}: {k.takes}" for k in AXES.values())
    p = subparsers.add_parser(
        "sweep", help="metrics against a grid of controlled conditions (noise, drift, detector, size, fps)",
        parents=[out_parent("the sweep folder"), sensor_parent(base), QUIET],
        description="Run the loop (as `run` does) for every cell of a grid of conditions and every seed, into "
                    "DIR/cells/CELL/seed-N/, and write DIR/results.json (each run's conditions and key metrics), "
                    "DIR/summary.json (mean and std over seeds per cell; `simharness check` compares two), "
                    "DIR/report.md and DIR/sweep.png (metric against condition, a band over seeds). Exit 1 when "
                    f"a run failed (the others are still written). The base run takes every option of `run`; "
                    f"--noise is the base noise the axes change. Axes: {axes}.")
    p.add_argument("--vary", action="append", metavar="AXIS=V1,V2,...",
                   help=f"an axis and its values; repeat for more axes ({', '.join(AXES)}); required unless --config "
                        f"gives them")
    p.add_argument("--grid", choices=GRIDS,
                   help="product: every combination of the axes (default); each: one axis at a time, the others "
                        "as in the base run")
    p.add_argument("--seeds", metavar="RANGE", help="apartment seeds of every cell: N, N-M or a list (required "
                                                    "unless --config gives them)")
    p.add_argument("--executor", default="local", metavar="{" + ",".join(EXECUTORS) + "}",
                   help="where runs go: local (a process pool, the default) or ray (Ray tasks)")
    p.add_argument("--workers", type=int, help="local: worker processes (default 1: in this process); ray without "
                                               "--address: CPUs of the Ray started here (default all)")
    p.add_argument("--address", metavar="ADDR", help="ray: the cluster to join; its nodes must see DIR")
    p.add_argument("--resume", action="store_true", help="go on with the sweep in DIR: finished runs are kept")
    p.add_argument("--force", action="store_true", help="clear DIR first when it holds anything")
    add_config_file_option(p, "a sweep.json, results.json or summary.json (the sweep they record), or, as the "
                              "base run, " + RUN_READS)
    add_run_options(p, base, skip=("seed", "threads"))  # each run gets its CPU share from the executor
    p.set_defaults(func=cmd_sweep)
    return p


def sweep_config_from(args: argparse.Namespace) -> SweepConfig:
    """The sweep of the command line: a run's defaults as the base, then ``--config FILE`` (a sweep's record,
    or a run config for the base), then the options given (``--vary`` replaces the recorded axes)."""
    from simharness.configs import read_config_file
    from simharness.evaluation.check import SUMMARY_SCHEMA

    doc = read_config_file(args.config) if args.config else None
    if doc is not None and doc.get("schema") in (CONFIG_SCHEMA, RESULTS_SCHEMA, SUMMARY_SCHEMA):
        recorded = SweepConfig.from_dict(doc, args.config)
    else:
        recorded = None
    base = run_config_from(args, recorded.base if recorded else base_config(args, doc))
    axes = tuple(parse_vary(v) for v in args.vary) if args.vary else recorded.axes if recorded else ()
    seeds = tuple(dict.fromkeys(parse_seeds(args.seeds))) if args.seeds else recorded.seeds if recorded else ()
    if not seeds:
        raise UsageError("--seeds RANGE is required (or a --config FILE that records the sweep)")
    grid = args.grid or (recorded.grid if recorded else "product")
    return SweepConfig(axes, seeds, grid, base)


def cmd_sweep(args: argparse.Namespace) -> int:
    config = sweep_config_from(args)
    executor = make_executor(args.executor, workers=args.workers, address=args.address)
    t0 = time.perf_counter()
    result = sweep(config, args.out, executor, resume=args.resume, force=args.force,
                   log=None if args.quiet else print)
    print(summary_table(result.summary))
    print(f"sweep: {len(result.results['runs'])} runs, {result.ran} run now, {len(result.failed)} failed "
          f"({executor.name} executor, {time.perf_counter() - t0:.1f} s)")
    for line in result.failed:
        print(f"  failed {line}", file=sys.stderr)
    print(f"wrote {result.out / 'results.json'}, summary.json and report.md")
    return 1 if result.failed else 0


def summary_table(summary: dict) -> str:
    """Mean over seeds of the rooms and objects metrics, one line per cell."""
    keys = ("rooms.precision", "rooms.recall", "objects.precision", "objects.recall", "mesh.accuracy")
    header = ["cell", "seeds", *keys]
    rows = []
    for c in summary["cells"]:
        means = [(c["mean"].get(k.split(".")[0]) or {}).get(k.split(".")[1]) for k in keys]
        rows.append([c["cell"], str(len(c["seeds"])), *("-" if m is None else f"{m:.3f}" for m in means)])
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    return "\n".join("  ".join(v.ljust(w) if i == 0 else v.rjust(w) for i, (v, w) in enumerate(zip(r, widths)))
                     for r in [header, *rows])

