"""The ``explore`` command: a policy explores an apartment on the pipeline's own map, and the graph
built on what it saw is scored like a run's, over time and at the end."""

from __future__ import annotations

import argparse
import json

from simharness.cli.common import (QUIET, RUN_READS, add_config_file_option, add_run_options, base_config, out_parent,
                                   run_config_from, sensor_parent)


def add_parsers(sub) -> None:
    from simharness.evaluation.exploration.loop import POLICY_NAMES, ExploreConfig
    from simharness.run import RunConfig

    base = RunConfig(frames="explore:frontier", explore=ExploreConfig(reference=True))
    ex = sub.add_parser("explore", help="a policy explores an apartment on the pipeline's own map: the graph built on "
                                        "it scored like run's, and coverage, objects and rooms over time",
                        parents=[out_parent("output folder"), sensor_parent(base), QUIET],
                        description="The closed loop: the robot starts where the ground-truth tour does and a policy "
                                    "chooses where it goes from the map and graph the pipeline builds of the frames "
                                    "so far; every frame is rendered where it stands and fused at once. OUT gets what "
                                    "`run` writes (the dataset it saw, the graph, metrics.json, report.md) and "
                                    "curves.json (coverage, free-space precision, objects seen and mapped, rooms "
                                    "discovered and segmented over actions, metres and seconds, beside the "
                                    "ground-truth tour's), curves.png and exploration.json (every command, collisions, "
                                    "floor changes). Every run option applies.")
    ex.add_argument("--policy", default="frontier", metavar="NAME",
                    help=f"the exploration policy: {', '.join(POLICY_NAMES)} (tour: the ground-truth tours replayed, "
                         "an oracle; MODULE:CLASS: your own, simharness.agents.exploration.ExplorationPolicy) "
                         "(default frontier)")
    ex.add_argument("--resume", action="store_true",
                    help="go on with the earlier exploration in OUT: skip the stages it finished with these settings")
    ex.add_argument("--force", action="store_true", help="clear OUT first, whatever it holds")
    add_config_file_option(ex, RUN_READS)
    add_run_options(ex, base, skip=("frames",))
    ex.set_defaults(func=cmd_explore)


def cmd_explore(args: argparse.Namespace) -> int:
    import sys
    from dataclasses import replace

    from simharness.cli.commands_pipeline import print_rooms
    from simharness.cli.progress import stage
    from simharness.evaluation.exploration.loop import ExploreConfig
    from simharness.evaluation.exploration.stage import CURVES_FILE
    from simharness.run import RunConfig, run

    # The tour's curves beside the policy's unless a config file says otherwise.
    base = base_config(args) if args.config else RunConfig(explore=ExploreConfig(reference=True))
    config = replace(run_config_from(args, base), frames=f"explore:{args.policy}")
    result = run(config, args.out, resume=args.resume, force=args.force, progress=None if args.quiet else stage,
                 log=print)
    curves = json.loads((result.out / CURVES_FILE).read_text())
    final, ref = curves["explored"]["final"], (curves.get("reference") or {}).get("final")
    print("final: " + ", ".join(f"{k} {_fmt(v)}" + (f" (tour {_fmt(ref[k])})" if ref else "")
                                for k, v in final.items()))
    print_rooms(result.metrics)
    print(f"wrote {result.out / 'report.md'}, {result.out / CURVES_FILE} and {result.out / 'metrics.json'}")
    if result.gate:
        print(f"simharness explore: quality gate failed: {result.gate}", file=sys.stderr)
        return 1
    return 0


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}"
