"""The `sweep` subcommand: its options, and the table it prints."""

from __future__ import annotations

import argparse
import sys
import time

from simharness.errors import UsageError
from simharness.suites.executors import EXECUTORS, make_executor
from simharness.suites.sweep import GRIDS, Axis, SweepConfig, sweep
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
    from scenes.spec import PRESETS
    from sensors.camera import PRESETS as CAMERAS
    from sg_pipeline.poses import POSE_MODES
    from simharness import cli

    axes = "; ".join(f"{k.name}: {k.takes}" for k in AXES.values())
    p = subparsers.add_parser(
        "sweep", help="metrics against a grid of controlled conditions (noise, drift, detector, size, fps)",
        description="Run the loop (as `run` does) for every cell of a grid of conditions and every seed, into "
                    "DIR/cells/CELL/seed-N/, and write DIR/results.json (each run's conditions and key metrics), "
                    "DIR/summary.json (mean and std over seeds per cell; `simharness check` compares two), "
                    "DIR/report.md and DIR/sweep.png (metric against condition, a band over seeds). Exit 1 when "
                    f"a run failed (the others are still written). Axes: {axes}.")
    p.add_argument("--vary", action="append", required=True, metavar="AXIS=V1,V2,...",
                   help=f"an axis and its values; repeat for more axes ({', '.join(AXES)})")
    p.add_argument("--grid", default="product", choices=GRIDS,
                   help="product: every combination of the axes (default); each: one axis at a time, the others "
                        "as in the base run")
    p.add_argument("--seeds", required=True, metavar="RANGE", help="apartment seeds of every cell: N, N-M or a list")
    p.add_argument("--out", required=True, metavar="DIR", help="the sweep folder")
    p.add_argument("--preset", default="small", choices=sorted(PRESETS), help="apartment preset (default small)")
    p.add_argument("--size", type=cli._size, default=(160, 120), metavar="WxH", help="image size (default 160x120)")
    p.add_argument("--fps", type=float, default=1.0, help="frames per second (default 1)")
    p.add_argument("--camera", default="femto-bolt", choices=sorted(CAMERAS), help="camera preset (default femto-bolt)")
    p.add_argument("--renderer", default="auto", choices=["auto", "egl", "osmesa", "tiny"],
                   help="render backend (default auto)")
    p.add_argument("--noise", default="none", metavar="PRESET[:ITEMS]",
                   help="the base noise the axes change: a preset or a noise spec (default none)")
    p.add_argument("--poses", default="auto", choices=POSE_MODES,
                   help="how the build takes its poses: given (trusted), corrected (RGB-D odometry, loop closures, "
                        "a pose graph) or auto (corrected where the run is noisy; default)")
    p.add_argument("--llm", default="prior", metavar="NAME",
                   help="oracle, prior, replay:PATH, openai:MODEL, an endpoint URL, or none (default prior)")
    p.add_argument("--executor", default="local", metavar="{" + ",".join(EXECUTORS) + "}",
                   help="where runs go: local (a process pool, the default) or ray (Ray tasks)")
    p.add_argument("--workers", type=int, help="local: worker processes (default 1: in this process); ray without "
                                               "--address: CPUs of the Ray started here (default all)")
    p.add_argument("--address", metavar="ADDR", help="ray: the cluster to join; its nodes must see DIR")
    p.add_argument("--resume", action="store_true", help="go on with the sweep in DIR: finished runs are kept")
    p.add_argument("--force", action="store_true", help="clear DIR first when it holds anything")
    p.add_argument("--quiet", action="store_true", help="no line per finished run")
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args: argparse.Namespace) -> int:
    from simharness import cli
    from simharness.run import RunConfig

    base = RunConfig(preset=args.preset, size=args.size, fps=args.fps, camera=args.camera, renderer=args.renderer,
                     noise=args.noise, poses=args.poses, llm=None if args.llm == "none" else args.llm)
    seeds = tuple(dict.fromkeys(cli.parse_seeds(args.seeds)))
    config = SweepConfig(tuple(parse_vary(v) for v in args.vary), seeds, args.grid, base)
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

