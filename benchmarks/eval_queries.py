"""Time of the query study: 35 generated apartments, the simulated search model (`prior`), all four
description variants, with an empty response cache and again with the cache it filled.

Prints the time table (wall and CPU seconds, requests sent and answered from the cache), then
success per query type and variant and the effect of object and room descriptions, from the
same run.

    .venv/bin/python benchmarks/eval_queries.py [--seeds 1-35] [--preset two-floor]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from scenes.spec import PRESETS
from simharness.cli import parse_seeds
from simharness.evaluation.queries import study
from simharness.evaluation.queries.report import effect_lines, write_report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1-35")
    ap.add_argument("--preset", default="two-floor", choices=sorted(PRESETS))
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    config = study.QueryStudyConfig()
    rows, doc = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for label in ("empty cache", "warm cache"):
            t0, c0 = time.perf_counter(), time.process_time()
            cases = study.cases_from_seeds(seeds, config, PRESETS[args.preset])
            t1 = time.perf_counter()
            backend = study.SearchBackend("prior", cache=Path(tmp) / "cache")
            result = study.run_study(cases, backend, config)
            doc = result.to_dict()
            write_report(doc, Path(tmp) / "out")
            rows.append((label, len(cases), doc["queries"], result.llm, t1 - t0, time.perf_counter() - t1,
                         time.perf_counter() - t0, time.process_time() - c0))
    print(f"query study: {len(seeds)} {args.preset} apartments, variants {', '.join(config.variants)}, "
          f"R = {config.repeats}, simulated search model\n")
    print(f"{'run':<12} {'scenes':>6} {'queries':>7} {'calls':>7} {'sent':>7} {'cached':>7} {'generate s':>10} "
          f"{'search s':>9} {'total s':>8} {'CPU s':>6}")
    for label, n, q, llm, gen, search, total, cpu in rows:
        print(f"{label:<12} {n:>6} {q:>7} {llm['calls']:>7} {llm['sent']:>7} {llm['cached']:>7} {gen:>10.1f} "
              f"{search:>9.1f} {total:>8.1f} {cpu:>6.1f}")
    per = doc["summary"]["gt"]
    variants = list(per)
    print(f"\n{'success':<14}" + "".join(f"{v:>24}" for v in variants))
    for t in per[variants[0]]["per_type"]:
        print(f"{t:<14}" + "".join(f"{per[v]['per_type'][t]:>24.3f}" for v in variants))
    print(f"{'all':<14}" + "".join(f"{per[v]['success']:>24.3f}" for v in variants))
    print()
    for line in effect_lines(doc["effects"]):
        print(line[2:])


if __name__ == "__main__":
    main()
