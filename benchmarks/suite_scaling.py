"""`simharness benchmark` scaling: items per minute with 1 and 2 workers, on the local pool and on Ray.

Each item is a small-preset apartment generated, rendered at 160x120 and 1 frame/s (about 190
frames) and sealed: a few seconds of work, so that the start of a pool or of Ray does not dominate.
Every run builds the same seeds into a fresh folder; its wall time includes the executor's start
(spawning the pool, starting a local Ray of `workers` CPUs), as a user's run does. The last column
is the speed-up over 1 worker of the same executor (the target: at least 1.7 for 2).

    .venv/bin/python benchmarks/suite_scaling.py                      # seeds 1-6, both executors
    .venv/bin/python benchmarks/suite_scaling.py --seeds 1-10 --executors local --workers 1,2
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from scenes.spec import PRESETS
from sensors.camera import camera
from simharness.cli import parse_seeds
from simharness.sim.render_dataset import RenderConfig
from simharness.sim.robot import RobotConfig
from simharness.suites.benchmark import SuiteConfig, run_benchmark
from simharness.suites.executors import make_executor


def _measure(config: SuiteConfig, executor: str, workers: int) -> tuple[float, int]:
    """Wall seconds of one fresh suite, and how many of its items failed."""
    with tempfile.TemporaryDirectory(prefix="suite-scaling-") as tmp:
        t0 = time.perf_counter()
        summary = run_benchmark(config, Path(tmp) / "suite", make_executor(executor, workers=workers))
        return time.perf_counter() - t0, len(summary.failed)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1-6")
    p.add_argument("--preset", default="small", choices=sorted(PRESETS))
    p.add_argument("--size", default="160x120")
    p.add_argument("--fps", type=float, default=1.0)
    p.add_argument("--executors", default="local,ray")
    p.add_argument("--workers", default="1,2")
    args = p.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    seeds = tuple(parse_seeds(args.seeds))
    config = SuiteConfig(PRESETS[args.preset], seeds, camera("femto-bolt", (w, h)),
                         RenderConfig(robot=RobotConfig(fps=args.fps)))
    # Speed-ups mean something only on an otherwise idle machine: say how busy it was.
    print(f"{len(seeds)} items: {args.preset} preset, {w}x{h}, {args.fps:g} frames/s; {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f} before")
    print(f"{'executor':<8} {'workers':>7} {'wall s':>8} {'items/min':>9} {'failed':>6} {'speed-up':>8}")
    for executor in args.executors.split(","):
        base = None
        for workers in (int(v) for v in args.workers.split(",")):
            wall, failed = _measure(config, executor, workers)
            rate = 60 * len(seeds) / wall
            base = base or rate
            print(f"{executor:<8} {workers:>7} {wall:>8.1f} {rate:>9.2f} {failed:>6} {rate / base:>8.2f}", flush=True)
    print(f"load average {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
