"""The `benchmark` subcommand: its options, the suite they compose, and what it prints."""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import TYPE_CHECKING

from simharness.cli.commands_scene import add_render_options
from simharness.cli.common import (QUIET, RUN_READS, add_config_file_option, add_scene_options, base_config,
                                   out_parent, parse_seeds, run_config_from, sensor_parent)
from simharness.cli.options import given
from simharness.configs import merge, read_config_file
from simharness.errors import ConfigError, UsageError

if TYPE_CHECKING:
    from simharness.suites.benchmark import SuiteConfig

# The suite, the run and the executors are imported where a command runs, not to build the parser.


def add_parser(subparsers) -> argparse.ArgumentParser:
    """The `benchmark` subcommand, on the subparsers of the `simharness` parser."""
    from simharness.run import RunConfig
    from simharness.suites.executors import EXECUTORS

    p = subparsers.add_parser(
        "benchmark", help="a suite of apartments with datasets and ground truth, one folder per seed, and a manifest",
        parents=[out_parent("the suite folder"), sensor_parent(RunConfig()), QUIET],
        description="Generate and render one item per seed (scene/ with scene.json and scene.glb, dataset/ as "
                    "`render` writes it, SHA256SUMS) into DIR/seed-NNNN/, with DIR/manifest.jsonl (one line per item: "
                    "spec, settings, tree hash, sizes, status and error), DIR/suite.json (the settings and seeds) and "
                    "DIR/timings.json. Items are built on a local process pool or as Ray tasks; the bytes are the "
                    "same either way. Name a --renderer for a suite built on several machines, so that each renders "
                    "with the same. Exit 1 when an item failed after its retries (the others are still built).")
    p.add_argument("--seeds", metavar="RANGE", help="one item per seed: N, N-M or a comma list (required unless "
                                                    "--config gives them)")
    p.add_argument("--executor", default="local", metavar="{" + ",".join(EXECUTORS) + "}",
                   help="where items run: local (a process pool, the default) or ray (Ray tasks; needs "
                        "pip install 'simharness[ray]')")
    p.add_argument("--workers", type=int, help="local: worker processes (default 1: in this process); ray without "
                                               "--address: CPUs of the Ray started here (default all)")
    p.add_argument("--address", metavar="ADDR", help="ray: the cluster to join (e.g. auto or ray://HOST:10001); its "
                                                     "nodes must see DIR and have simharness installed")
    p.add_argument("--retries", type=int, default=1, help="tries more for an item that failed (default 1)")
    p.add_argument("--resume", action="store_true", help="finish a suite in DIR: skip items done and unaltered")
    p.add_argument("--force", action="store_true", help="clear DIR first when it holds anything")
    add_config_file_option(p, "a suite.json (its spec, settings and seeds), or " + RUN_READS)
    add_render_options(p)
    add_scene_options(p, RunConfig().scene, folder=False)
    p.set_defaults(func=cmd_benchmark)
    return p


def suite_config_from(args: argparse.Namespace) -> SuiteConfig:
    """The suite of the command line: a run's defaults, then ``--config FILE`` (a suite.json, or what
    `simharness.cli.common.base_config` reads), then the options given."""
    from simharness.run import RunConfig
    from simharness.suites.benchmark import SCHEMA, SuiteConfig

    doc = read_config_file(args.config) if args.config else None
    seeds, intrinsics = None, None
    if doc is not None and doc.get("schema") == SCHEMA:
        settings = doc.get("settings") if isinstance(doc.get("settings"), dict) else {}
        cam = settings.get("camera") if isinstance(settings.get("camera"), dict) else {}
        size = [cam.get("width"), cam.get("height")]
        base = RunConfig.from_dict({"scene": {"spec": doc.get("spec", {})}, "camera": cam.get("name"), "size": size,
                                    "render": {k: settings.get(k) for k in ("renderer", "noise", "robot")}},
                                   args.config)
        intrinsics = merge(base.intrinsics(), cam, args.config, "settings.camera.")
        seeds = doc.get("seeds")
        if seeds is not None and (not isinstance(seeds, list) or not all(type(s) is int and s >= 0 for s in seeds)):
            raise ConfigError(f"{args.config}: seeds = {json.dumps(seeds)}: must be a list of whole numbers >= 0")
    else:
        base = base_config(args, doc)
    config = run_config_from(args, base)
    if args.seeds:
        seeds = parse_seeds(args.seeds)
    if not seeds:
        raise UsageError("--seeds RANGE is required (or a --config suite.json that records them)")
    if intrinsics is None or {"camera", "size"} & set(given(args)):
        intrinsics = config.intrinsics()
    # Each item's seed replaces the spec's and the render's (`SuiteConfig.item`).
    return SuiteConfig(config.spec(), tuple(sorted(set(seeds))), intrinsics, config.render)


def cmd_benchmark(args: argparse.Namespace) -> int:
    from simharness.cli.progress import stage
    from simharness.suites.benchmark import item_name, run_benchmark
    from simharness.suites.executors import make_executor

    config = suite_config_from(args)
    seeds = config.seeds
    executor = make_executor(args.executor, workers=args.workers, address=args.address)
    t0 = time.perf_counter()
    summary = run_benchmark(config, args.out, executor, resume=args.resume, force=args.force, retries=args.retries,
                            progress=None if args.quiet else stage)
    print(f"benchmark: {len(seeds)} items, {len(summary.built)} built, {len(summary.skipped)} already done, "
          f"{len(summary.failed)} failed ({executor.name} executor, {time.perf_counter() - t0:.1f} s)")
    for seed, error in sorted(summary.failed.items()):
        print(f"  failed {item_name(seed)}: {error}", file=sys.stderr)
    print(f"wrote {summary.out / 'manifest.jsonl'}")
    return 1 if summary.failed else 0
