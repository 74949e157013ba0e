"""Time of the room-polling study: 35 generated apartments, the `prior` mock, L = 5, both prompt
variants (objects, objects + structure).

Prints a table: the whole `simharness eval-polling` command (a fresh process, as a user runs it)
with an empty cache and again with the cache it filled, then the stages of a cold in-process run.

    .venv/bin/python benchmarks/eval_polling.py [--seeds 1-35] [--rounds 5] [--cues objects,structure]

`--cues objects` times the paper's prompt alone (the study before the structure prompt joined it).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from scenes.room_types import STANFORD_ROOM_TYPES
from sg_pipeline.llm.cache import CachedLLM
from simharness.evaluation import polling_study as ev
from simharness.evaluation.polling_report import write_report
from simharness.cli import parse_seeds
from simharness.llm.mocks import PriorLLM


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1-35")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cues", default="objects,structure", help="prompt variants (default objects,structure)")
    args = ap.parse_args()
    cues = tuple(c.strip() for c in args.cues.split(","))
    exe = Path(sys.executable).with_name("simharness")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(exe), "eval-polling", "--seeds", args.seeds, "--llm", "prior", "--rounds", str(args.rounds),
               "--cues", ",".join(cues), "--out", tmp, "--quiet"]
        for label in ("command, empty cache", "command, warm cache"):
            t0 = time.perf_counter()
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            sent = next(line for line in out.splitlines() if line.startswith("LLM calls"))
            rows.append((label, time.perf_counter() - t0, sent))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rooms = ev.rooms_from_seeds(parse_seeds(args.seeds))
        rows.append((f"  generate {len(rooms)} rooms' apartments", time.perf_counter() - t0, ""))
        llm = CachedLLM(PriorLLM(), tmp)
        t0 = time.perf_counter()
        result = ev.run(llm, rooms, STANFORD_ROOM_TYPES, ev.EvalConfig(rounds=args.rounds, cues=cues))
        rows.append((f"  direct + polling + descriptions ({', '.join(result.variants)})", time.perf_counter() - t0,
                     f"{llm.stats.misses} requests"))
        t0 = time.perf_counter()
        write_report(result, tmp)
        rows.append((f"  report (Markdown, JSON, {2 + len(result.variants)} PNG)", time.perf_counter() - t0, ""))
    print(f"{'stage':<40} {'seconds':>8}  notes")
    for label, sec, note in rows:
        print(f"{label:<40} {sec:>8.2f}  {note}")


if __name__ == "__main__":
    main()
