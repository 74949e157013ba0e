"""`simharness run` end to end: time per stage for whole apartments, with their room and floor scores.

For each seed: a furnished 2-floor, 12-room apartment rendered at 320x240 (1 frame a second, as the
demo), built with the given LLM backend, scored and reported, in a fresh folder (no cache), by the
command a user types (`python -m simharness.cli run ... --quiet`, in a fresh process: imports and
the renderer's probe count). Prints one row per seed with the seconds of every stage and inside
build (from the run's run.json and graph/timing.json), the wall and CPU seconds of the whole
command (CPU: every thread and child process), and the room metrics. Where the build ran alongside
the render, `overlap` is the seconds the two shared (counted in both) and build step `wait` the
seconds the build waited for frames. On a busy machine `--repeat R` runs every seed R times and
shows its fastest run (the metrics are the same each time).

`--before DIR` also runs every seed with the code of another source tree (a git worktree of an
earlier commit), alternating with this one run by run, so that both see the same machine load; a
row per tree, and whether the two wrote the same metrics.json and graph.json bytes.

    .venv/bin/python benchmarks/run.py                       # seeds 1-3, prior mock
    .venv/bin/python benchmarks/run.py --seeds 1 --repeat 3  # the 2-floor demo, best of 3
    git worktree add /tmp/old b531b2e && .venv/bin/python benchmarks/run.py --seeds 1 --repeat 3 --before /tmp/old
    .venv/bin/python benchmarks/run.py --seeds 1-5 --llm oracle --rooms-rule plateau
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from cpu_time import children_cpu

HERE = Path(__file__).resolve().parents[1]
STAGES = ("generate", "render", "build", "overlap", "score", "report")
INNER = ("wait", "read", "segmentation", "tsdf", "objects", "mesh", "places", "rooms", "attributes", "room_labels")


@dataclass
class Timed:
    """One run of the command: wall and CPU seconds, its stage and build-step seconds, what it wrote."""

    wall: float
    cpu: float
    stages: dict[str, float]
    inner: dict[str, float]
    metrics: dict
    metrics_bytes: bytes
    graph_bytes: bytes


def _timed_run(tree: Path, seed: int, args: argparse.Namespace) -> Timed:
    """Run the demo command with the code of `tree` into a fresh folder."""
    with tempfile.TemporaryDirectory(prefix="bench-run-") as tmp:
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "simharness.cli", "run", "--seed", str(seed), "--preset", args.preset,
               "--size", args.size, "--fps", f"{args.fps:g}", "--llm", args.llm, "--noise", args.noise,
               "--rooms-rule", args.rooms_rule, "--out", str(out), "--quiet"]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tree), *filter(None, [os.environ.get("PYTHONPATH")])]))
        t0, c0 = time.perf_counter(), children_cpu()
        done = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        wall, cpu = time.perf_counter() - t0, children_cpu() - c0
        if done.returncode not in (0, 1):  # 1: a quality gate, the timings still stand
            sys.exit(f"{' '.join(cmd)} with the code of {tree} exited {done.returncode}:\n{done.stderr[-3000:]}")
        state = json.loads((out / "run.json").read_text())["stages"]
        timing = json.loads((out / "graph" / "timing.json").read_text())["seconds"]
        metrics_bytes = (out / "metrics.json").read_bytes()
        stages = {s: float(state[s]["seconds"]) for s in state} | {"overlap": float(state["build"].get("overlap", 0))}
        return Timed(wall, cpu, stages, timing, json.loads(metrics_bytes),
                     metrics_bytes, (out / "graph" / "graph.json").read_bytes())


def _row(label: str, seed: int, t: Timed) -> str:
    r, f = t.metrics["rooms"], t.metrics["floors"]

    def fmt(v):
        return "   -" if v is None else f"{v:.2f}"

    return (f"{label:<6} {seed:>4} " + " ".join(f"{t.stages.get(s, 0):>8.1f}" for s in STAGES)
            + f" {t.wall:>7.1f} {t.cpu:>6.1f} | " + " ".join(f"{t.inner.get(s, 0):>7.2f}" for s in INNER)
            + f" | {r['precision']:.3f} {r['recall']:.3f} {r['predicted']:>3}/{r['ground_truth']:<3} "
              f"{fmt(r['label_accuracy'])}  {fmt(r['direct_label_accuracy'])}   {f['accuracy']:.2f}")


def main() -> None:
    from simharness.cli import parse_seeds

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1-3")
    p.add_argument("--preset", default="two-floor")
    p.add_argument("--size", default="320x240")
    p.add_argument("--fps", type=float, default=1.0)
    p.add_argument("--llm", default="prior")
    p.add_argument("--noise", default="none")
    p.add_argument("--rooms-rule", default="persistence")
    p.add_argument("--repeat", type=int, default=1, help="runs per seed; the fastest is shown")
    p.add_argument("--before", type=Path, metavar="DIR",
                   help="a source tree (git worktree) of earlier code to time beside this one")
    args = p.parse_args()
    if args.repeat < 1:
        p.error(f"--repeat {args.repeat}: must be at least 1")
    if args.before is not None and not (args.before / "simharness" / "cli").is_dir():
        p.error(f"--before {args.before}: holds no simharness/cli; give a source tree of this repository "
                f"(git worktree add DIR COMMIT)")
    trees = {"after": HERE} if args.before is None else {"before": args.before.resolve(), "after": HERE}
    print(f"{args.preset} at {args.size}, {args.fps:g} frames/s, LLM {args.llm}, noise {args.noise}, rooms by "
          f"{args.rooms_rule}; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} before")
    for label, tree in trees.items():
        print(f"  {label}: {tree}")
    print(f"{'tree':<6} {'seed':>4} " + " ".join(f"{s:>8}" for s in STAGES) + f" {'total':>7} {'cpu':>6} | "
          + " ".join(f"{s[:7]:>7}" for s in INNER) + " | rooms P    R  pred/gt  poll  direct floors")
    walls: dict[str, list[float]] = {label: [] for label in trees}
    for seed in parse_seeds(args.seeds):
        runs: dict[str, list[Timed]] = {label: [] for label in trees}
        for _ in range(args.repeat):
            for label, tree in trees.items():  # alternated, so a change of load hits both alike
                runs[label].append(_timed_run(tree, seed, args))
        best = {label: min(rs, key=lambda t: t.wall) for label, rs in runs.items()}
        for label, t in best.items():
            walls[label].append(t.wall)
            print(_row(label, seed, t), flush=True)
        if len(best) == 2:
            a, b = best["before"], best["after"]
            print(f"       seed {seed}: metrics.json {'identical' if a.metrics_bytes == b.metrics_bytes else 'DIFFER'}, "
                  f"graph.json {'identical' if a.graph_bytes == b.graph_bytes else 'DIFFER'}")
    for label, ws in walls.items():
        print(f"{label}: mean wall time per apartment {sum(ws) / len(ws):.1f} s (worst {max(ws):.1f} s)")
    print(f"load average {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
