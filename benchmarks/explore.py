"""`simharness explore` end to end: the CPU an exploration and its graph cost, and what it reached.

For each seed and noise setting: the command a user types (`python -m simharness.cli explore ...
--quiet` in a fresh process, in a fresh folder: imports, the renderer's start, generate, the
exploration with the pipeline fused frame by frame, the build's end, scoring and report), its wall
and CPU seconds (CPU: every thread and child process), the seconds of its stages (run.json) and
what the exploration did and reached (exploration.json, curves.json): frames, metres driven, the
moves the world refused, how it changed floors, final coverage, free-space precision, objects seen
and mapped, rooms discovered and segmented. With ``--reference`` the ground-truth tour is measured
beside it (a second pass: its CPU is in the row), and the path ratio to the tour's is shown.

    .venv/bin/python benchmarks/explore.py                                   # seed 1, 160x120, frontier
    .venv/bin/python benchmarks/explore.py --seeds 1-10 --size 320x240 --noise none,realistic --reference
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cpu_time import children_cpu

HERE = Path(__file__).resolve().parents[1]
CURVES = ("coverage", "precision", "objects_seen", "objects_mapped", "rooms_discovered", "rooms_segmented")


def timed_explore(seed: int, noise: str, args: argparse.Namespace) -> dict:
    """One `simharness explore` in a fresh folder: its times and what it wrote."""
    with tempfile.TemporaryDirectory(prefix="bench-explore-") as tmp:
        out = Path(tmp) / "explore"
        cmd = [sys.executable, "-m", "simharness.cli", "explore", "--seed", str(seed), "--preset", args.preset,
               "--size", args.size, "--policy", args.policy, "--noise", noise, "--llm", args.llm,
               "--fps", f"{args.fps:g}", "--mesh.integrate-stride", str(args.integrate_stride),
               "--reference" if args.reference else "--no-reference", "--out", str(out), "--quiet"]
        t0, c0 = time.perf_counter(), children_cpu()
        done = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
        wall, cpu = time.perf_counter() - t0, children_cpu() - c0
        if done.returncode not in (0, 1):
            sys.exit(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr[-3000:]}")
        stages = {s: float(v["seconds"]) for s, v in json.loads((out / "run.json").read_text())["stages"].items()}
        record = json.loads((out / "exploration.json").read_text())
        curves = json.loads((out / "curves.json").read_text())
        return {"wall": wall, "cpu": cpu, "stages": stages, "record": record, "curves": curves}


def _row(seed: int, noise: str, t: dict) -> str:
    rec, final = t["record"], t["curves"]["explored"]["final"]
    ref = rec.get("reference")
    ratio = f"{rec['metres'] / ref['metres']:5.2f}" if ref and ref["metres"] else "    -"
    how = ",".join(c["how"] for c in rec["floor_changes"]) or "-"
    # Why it ended: by itself (the policy's Stop), the frame budget, or stuck.
    end = "self" if rec["stopped"] not in ("budget", "stuck") else rec["stopped"]
    return (f"{seed:>4} {noise:<10} {t['cpu']:>6.1f} {t['wall']:>6.1f} {t['stages'].get('render', 0):>7.1f} "
            f"{t['stages'].get('build', 0):>6.1f} | {rec['frames']:>5} {rec['metres']:>6.1f} {ratio} "
            f"{rec['collisions']:>4} {how:<8} {end:<6} | " + " ".join(f"{final[c]:.3f}" if final[c] is not None else "  -  "
                                                              for c in CURVES))


def main() -> None:
    from simharness.cli import parse_seeds

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1")
    p.add_argument("--preset", default="two-floor")
    p.add_argument("--size", default="160x120")
    p.add_argument("--fps", type=float, default=1.0)
    p.add_argument("--policy", default="frontier")
    p.add_argument("--noise", default="none", help="noise settings, comma separated: a row each")
    p.add_argument("--llm", default="prior")
    p.add_argument("--integrate-stride", type=int, default=1)
    p.add_argument("--reference", action="store_true", help="measure the ground-truth tour beside (costs a pass)")
    args = p.parse_args()
    print(f"{args.policy} on {args.preset} at {args.size}, {args.fps:g} frames/s, integrate stride "
          f"{args.integrate_stride}, LLM {args.llm}, reference {'on' if args.reference else 'off'}; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} before")
    print(f"{'seed':>4} {'noise':<10} {'cpu':>6} {'wall':>6} {'explore':>7} {'build':>6} | {'frames':>5} "
          f"{'metres':>6} {'x tour':>5} {'coll':>4} {'floors':<8} {'ended':<6} | " + " ".join(c[:5] for c in CURVES))
    sums: dict[str, list[dict]] = {}
    for seed in parse_seeds(args.seeds):
        for noise in args.noise.split(","):
            t = timed_explore(seed, noise, args)
            sums.setdefault(noise, []).append(t)
            print(_row(seed, noise, t), flush=True)
    for noise, ts in sums.items():
        mean = {c: sum(t["curves"]["explored"]["final"][c] or 0 for t in ts) / len(ts) for c in CURVES}
        ratios = [t["record"]["metres"] / t["record"]["reference"]["metres"] for t in ts if t["record"].get("reference")]
        print(f"mean {noise:<10} cpu {sum(t['cpu'] for t in ts) / len(ts):.1f} s (worst {max(t['cpu'] for t in ts):.1f}), "
              f"collisions {sum(t['record']['collisions'] for t in ts)}, " + ", ".join(f"{c} {v:.3f}" for c, v in mean.items())
              + (f", path x tour {sum(ratios) / len(ratios):.2f} (worst {max(ratios):.2f})" if ratios else ""))
    print(f"load average {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
