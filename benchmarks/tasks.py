"""The task study on a graph already built: CPU and wall seconds of a two-floor apartment's study.

The graph is built first by `simharness run` (160x120, the prior LLM) into OUT/run-seedN, resumed
when it is there; only what follows is timed, as `eval-tasks --graph` would run it: reading the
graph, its free-space map and the scene (with the built graph's matching to ground truth), making
the episodes, every arm (ground-truth and built graph, ground-truth and built map, the prior search
model and the search oracle), and writing the outputs.

    .venv/bin/python benchmarks/tasks.py [--seed 3] [--out out/bench-tasks] [--run DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from simharness.evaluation.tasks import report  # noqa: E402
from simharness.evaluation.tasks.study import (ARMS, TaskStudyConfig, case_from_graph_dir, run_task_study,  # noqa: E402
                                              search_llms)
from scenes.spec import PRESETS  # noqa: E402
from simharness.run import RunConfig, run  # noqa: E402
from simharness.scene_source import SceneSource  # noqa: E402
from simharness.text_table import text_table  # noqa: E402

from cpu_time import self_cpu  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--out", default="out/bench-tasks")
    p.add_argument("--run", metavar="DIR", help="a run folder of the seed to use (default OUT/run-seedN)")
    args = p.parse_args()
    out = Path(args.out)
    run_dir = Path(args.run) if args.run else out / f"run-seed{args.seed}"
    run(RunConfig(seed=args.seed, scene=SceneSource(PRESETS["two-floor"]), size=(160, 120), llm="prior"), run_dir, resume=True)
    rows = []
    c0, w0 = self_cpu(), time.perf_counter()
    case = case_from_graph_dir(run_dir / "graph", run_dir / "scene")
    rows.append(["read graph, map and scene; match", self_cpu() - c0, time.perf_counter() - w0])
    c1, w1 = self_cpu(), time.perf_counter()
    llms, _ = search_llms("prior", cache=out / "cache")
    result = run_task_study([case], llms, TaskStudyConfig(arms=tuple(ARMS)))
    rows.append([f"episodes and {len(report.arms(result.rows))} arms", self_cpu() - c1, time.perf_counter() - w1])
    c2, w2 = self_cpu(), time.perf_counter()
    report.write(result, out / "study")
    rows.append(["episodes.jsonl, results.json, report.md, map", self_cpu() - c2, time.perf_counter() - w2])
    rows.append(["total", self_cpu() - c0, time.perf_counter() - w0])
    episodes = len(result.episode_sets[0].episodes)
    print(f"seed {args.seed}, two-floor: {episodes} episodes, {len(result.rows)} runs of them")
    print(text_table(["part", "CPU s", "wall s"], [[n, f"{c:.1f}", f"{w:.1f}"] for n, c, w in rows]))


if __name__ == "__main__":
    main()
