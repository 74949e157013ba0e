"""The `eval-tasks` subcommand: the queries executed by the robot in the simulator, scored by success and SPL."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

from scenes.spec import PRESETS
from simharness.cli.common import QUIET, add_llm_options, llm_options_from, out_parent, parse_seeds
from simharness.cli.options import Naming, add_config_options, choice, config_from, names, path, size
from simharness.errors import UsageError

#: The record an eval-tasks folder holds of its settings (written first: a rerun with the same goes on).
RECORD = "eval-tasks.json"


def add_parsers(sub) -> None:
    from simharness.evaluation.tasks.study import ARMS, TaskStudyConfig

    p = sub.add_parser("eval-tasks", help="the queries executed by the robot in the simulator: success and SPL",
                       parents=[out_parent("output folder: episodes.jsonl, results.json, report.md, paths-*.png"),
                                QUIET],
                       description="Episodes made from the query study's queries (object, attribute, affordance, "
                                   "relation, hierarchical, task, room, plan, proximity), each started in a room that "
                                   "holds no answer, run by an agent that searches the scene graph through the LLM "
                                   "and drives there with STOP, forward and turn actions and the stairs, in arms side "
                                   "by side: ground-truth graph on ground-truth map, ground-truth graph on built map, "
                                   "built graph on built map, each with --llm and with the search oracle. Scored "
                                   "against exact ground truth: success (stop within 1 m of a target, in view), SPL "
                                   "with the exact geodesic, SoftSPL, failure classes. With --seeds each apartment is "
                                   "rendered and built by a run into OUT/built first (resumed); --graph acts on a "
                                   "graph built before.")
    p.add_argument("--seeds", metavar="RANGE", help="generated apartments, e.g. 1-10 (built by runs into OUT/built)")
    p.add_argument("--graph", metavar="DIR", help="or a built graph's folder (graph.json, free_space.npz), ours or "
                                                  "imported (a folder without free_space.npz gets no built-map arms)")
    p.add_argument("--graph-format", default="graph", type=choice(_formats()), metavar="{" + ",".join(_formats()) + "}",
                   help="with --graph: what it is; graph: our graph.json (or its folder); the others are imported "
                        "(simharness.interop.imports) into OUT/imported, with a free_space.npz beside the file if "
                        "there is one (default graph)")
    p.add_argument("--scene", metavar="SCENE", help="with --graph: the scene.json (or its folder, with scene.glb) it "
                                                    "was built from (default: the dataset graph.json names)")
    p.add_argument("--preset", default="two-floor", type=choice(sorted(PRESETS)),
                   metavar="{" + ",".join(sorted(PRESETS)) + "}",
                   help="apartment preset of --seeds (default two-floor)")
    p.add_argument("--build-size", type=size, default=(160, 120), metavar="WxH",
                   help="image size of the runs that build --seeds (default 160x120)")
    p.add_argument("--build-llm", default="prior", metavar="NAME",
                   help="LLM of the pipeline that builds --seeds (object attributes, room labels), or none (default "
                        "prior)")
    p.add_argument("--llm", default="prior", metavar="NAME",
                   help="the search model: oracle, prior, replay:PATH, openai:MODEL, or an endpoint URL "
                        "(default prior)")
    p.add_argument("--cache", type=path, metavar="DIR", help="response cache folder (default OUT/cache)")
    p.add_argument("--force", action="store_true", help="clear OUT first, whatever it holds")
    add_config_options(p, TaskStudyConfig, TaskStudyConfig(),
                       Naming(prefixes={"study": "", "study.episodes": ""},
                              types={"study.episodes.size": size, "study.arms": names},
                              metavars={"study.arms": ",".join(ARMS)}), "study", "study.")
    add_llm_options(p)
    p.set_defaults(func=cmd_eval_tasks)


def _formats() -> tuple[str, ...]:
    from simharness.interop.imports import PRED_FORMATS

    return tuple(PRED_FORMATS)


def _graph_dir(args: argparse.Namespace, out: Path) -> Path:
    """The folder of the graph.json to act on: ours as given, another pipeline's imported first."""
    import shutil

    from sg_pipeline.free_map import FILE_NAME
    from simharness.interop.imports import PRED_FORMATS
    from simharness.outdir import clear

    given = Path(args.graph)
    if args.graph_format == "graph":
        return given.parent if given.name == "graph.json" else given
    if not given.is_file():
        raise UsageError(f"--graph {given}: no {args.graph_format} file there")
    work = out / "imported"
    work.mkdir(exist_ok=True)
    clear(work)
    PRED_FORMATS[args.graph_format].graph_json(given, work, {})
    if (given.parent / FILE_NAME).exists():
        shutil.copyfile(given.parent / FILE_NAME, work / FILE_NAME)
    return work


def _cases(args: argparse.Namespace, config, out: Path) -> list:
    from simharness.evaluation.tasks.study import ARMS, case_from_graph_dir
    from simharness.studies import tasks as studies

    if bool(args.seeds) == bool(args.graph):
        raise UsageError("give exactly one of --seeds RANGE (generated apartments) or --graph DIR (a built graph)")
    if args.scene and not args.graph:
        raise UsageError("--scene goes with --graph: the scene the graph was built from")
    if args.graph:
        return [case_from_graph_dir(_graph_dir(args, out), args.scene)]
    seeds = parse_seeds(args.seeds)
    if all(ARMS[a][0] == "gt" and ARMS[a][1] == "oracle" for a in config.arms):
        return studies.generated_cases(seeds, args.preset)  # nothing built is needed
    return studies.built_cases(seeds, out, preset=args.preset, size=args.build_size,
                               build_llm=None if args.build_llm == "none" else args.build_llm,
                               log=None if args.quiet else print)


def _settings(args: argparse.Namespace, config) -> dict:
    """What an eval-tasks folder's outputs depend on (its record)."""
    return json.loads(json.dumps({"schema": "simharness.eval-tasks-settings/1", "study": asdict(config),
                                  "seeds": args.seeds, "graph": args.graph, "graph_format": args.graph_format,
                                  "scene": args.scene,
                                  "preset": args.preset, "build_size": list(args.build_size),
                                  "build_llm": args.build_llm, "llm": args.llm,
                                  "llm_options": asdict(llm_options_from(args))}, default=str))


def cmd_eval_tasks(args: argparse.Namespace) -> int:
    from scenes.io import atomic_write
    from simharness.evaluation.tasks import report
    from simharness.evaluation.tasks.study import TaskStudyConfig, run_task_study, search_llms
    from simharness.outdir import locked, prepare

    config = config_from(args, TaskStudyConfig(), "study.")
    settings = _settings(args, config)
    t0 = time.perf_counter()
    with locked(args.out) as out:
        try:
            recorded = json.loads((out / RECORD).read_text())
        except (OSError, ValueError):
            recorded = None
        prepare(out, records=RECORD, same=None if recorded is None else recorded == settings, force=args.force,
                resume_hint="the same command goes on with it")
        # The search model before the record: a bad name or a missing key fails before anything is written.
        llms, stats = search_llms(args.llm, llm_options_from(args), args.cache or out / "cache", oracle=config.oracle)
        atomic_write(out / RECORD, (json.dumps(settings, indent=1) + "\n").encode())
        cases = _cases(args, config, out)
        result = run_task_study(cases, llms, config, log=None if args.quiet else print)
        result.llm = stats()
        paths = report.write(result, out)
    doc = report.results(result)
    for arm, s in doc["arms"].items():
        print(f"{arm}: success {s['success']:.3f}, SPL {s['spl']:.3f}, SoftSPL {s['soft_spl']:.3f} "
              f"({s['episodes']} episodes)")
    left = sum(doc["infeasible"].values())
    print(f"{doc['episodes']} episodes in {len(cases)} scenes, {left} left out as infeasible; "
          f"{time.perf_counter() - t0:.1f} s")
    for path in paths.values():
        print(f"wrote {path}")
    sys.stdout.flush()
    return 0
