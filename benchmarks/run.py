"""`simharness run` end to end: time per stage for whole apartments, with their room and floor scores.

For each seed: a furnished 2-floor, 12-room apartment rendered at 320x240 (1 frame a second, as the
demo), built with the given LLM backend, scored and reported, in a fresh folder (no cache). Prints
one row per seed with the seconds of every stage and inside build, the wall and CPU seconds of the
whole run (CPU: every thread of the process, the renderer's included), and the room metrics. On a
busy machine `--repeat R` runs every seed R times and shows its fastest run (the metrics are the
same each time).

    .venv/bin/python benchmarks/run.py                       # seeds 1-3, prior mock
    .venv/bin/python benchmarks/run.py --seeds 1 --repeat 3  # the 2-floor demo, best of 3
    .venv/bin/python benchmarks/run.py --seeds 1-5 --llm oracle --rooms-rule plateau
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from simharness.cli import parse_seeds
from simharness.run import RunConfig, run


def _timed_run(cfg: RunConfig):
    """(wall s, CPU s, RunResult) of one run into a fresh folder."""
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        res = run(cfg, Path(tmp) / "run")
        return time.perf_counter() - t0, time.process_time() - c0, res


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1-3")
    p.add_argument("--preset", default="two-floor")
    p.add_argument("--size", default="320x240")
    p.add_argument("--fps", type=float, default=1.0)
    p.add_argument("--llm", default="prior")
    p.add_argument("--noise", default="none")
    p.add_argument("--rooms-rule", default="persistence")
    p.add_argument("--repeat", type=int, default=1, help="runs per seed; the fastest is shown")
    args = p.parse_args()
    if args.repeat < 1:
        p.error(f"--repeat {args.repeat}: must be at least 1")
    w, h = (int(v) for v in args.size.split("x"))
    stages = ("generate", "render", "build", "score", "report")
    inner = ("read", "segmentation", "tsdf", "objects", "mesh", "places", "rooms", "attributes", "room_labels")
    print(f"{args.preset} at {w}x{h}, {args.fps:g} frames/s, LLM {args.llm}, noise {args.noise}, "
          f"rooms by {args.rooms_rule}")
    print(f"{'seed':>4} " + " ".join(f"{s:>8}" for s in stages) + f" {'total':>7} {'cpu':>6} | "
          + " ".join(f"{s[:7]:>7}" for s in inner) + " | rooms P    R  pred/gt  poll  direct floors")
    totals = []
    for seed in parse_seeds(args.seeds):
        cfg = RunConfig(seed=seed, preset=args.preset, size=(w, h), fps=args.fps, llm=args.llm,
                        noise=args.noise, rooms_rule=args.rooms_rule)
        wall, cpu, res = min((_timed_run(cfg) for _ in range(args.repeat)), key=lambda r: r[0])
        totals.append(wall)
        r, f = res.metrics["rooms"], res.metrics["floors"]

        def fmt(v):
            return "   -" if v is None else f"{v:.2f}"

        print(f"{seed:>4} " + " ".join(f"{res.seconds.get(s, 0):>8.1f}" for s in stages)
              + f" {wall:>7.1f} {cpu:>6.1f} | " + " ".join(f"{res.build_seconds.get(s, 0):>7.2f}" for s in inner)
              + f" | {r['precision']:.3f} {r['recall']:.3f} {r['predicted']:>3}/{r['ground_truth']:<3} "
                f"{fmt(r['label_accuracy'])}  {fmt(r['direct_label_accuracy'])}   {f['accuracy']:.2f}")
    print(f"mean wall time per apartment: {sum(totals) / len(totals):.1f} s (worst {max(totals):.1f} s)")


if __name__ == "__main__":
    main()
