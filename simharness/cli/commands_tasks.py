"""The `eval-tasks` subcommand: the queries executed by the robot in the simulator, scored by success and SPL."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

from scenes.spec import PRESETS
from simharness.cli.common import (QUIET, RUN_READS, add_config_file_option, add_llm_options, add_scene_options,
                                   base_config, llm_options_from, out_parent, parse_seeds, scene_from)
from simharness.cli.options import Naming, add_config_options, choice, config_from, names, path, size
from simharness.errors import ConfigError, UsageError
from simharness.scene_source import SceneSource

#: The record an eval-tasks folder holds of its settings (written first: a rerun with the same goes on).
RECORD = "eval-tasks.json"
#: The schema of the settings (the record, and results.json's ``settings``).
SETTINGS_SCHEMA = "simharness.eval-tasks-settings/2"
#: The apartment preset of --seeds unless the apartment options or --config say otherwise.
_PRESET = "two-floor"
#: The defaults of the plain settings (the study's, the apartment's and the LLM options' are their configs').
_DEFAULTS = {"seeds": None, "graph": None, "graph_format": "graph", "scene": None, "build_size": [160, 120],
             "build_llm": "prior", "llm": "prior"}
#: The keys of a settings table (`--config`).
_KEYS = (*_DEFAULTS, "apartment", "study", "llm_options")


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
    p.add_argument("--graph-format", type=choice(_formats()), metavar="{" + ",".join(_formats()) + "}",
                   help="with --graph: what it is; graph: our graph.json (or its folder); the others are imported "
                        "(simharness.interop.imports) into OUT/imported, with a free_space.npz beside the file if "
                        "there is one (default graph)")
    p.add_argument("--scene", metavar="SCENE", help="with --graph: the scene.json (or its folder, with scene.glb) it "
                                                    "was built from (default: the dataset graph.json names)")
    p.add_argument("--build-size", type=size, metavar="WxH",
                   help=f"image size of the runs that build --seeds (default {_DEFAULTS['build_size'][0]}x"
                        f"{_DEFAULTS['build_size'][1]})")
    p.add_argument("--build-llm", metavar="NAME",
                   help="LLM of the pipeline that builds --seeds (object attributes, room labels), or none (default "
                        f"{_DEFAULTS['build_llm']})")
    p.add_argument("--llm", metavar="NAME",
                   help="the search model: oracle, prior, replay:PATH, openai:MODEL, or an endpoint URL "
                        f"(default {_DEFAULTS['llm']})")
    p.add_argument("--cache", type=path, metavar="DIR", help="response cache folder (default OUT/cache)")
    p.add_argument("--force", action="store_true", help="clear OUT first, whatever it holds")
    add_config_options(p, TaskStudyConfig, TaskStudyConfig(),
                       Naming(prefixes={"study": "", "study.episodes": ""},
                              types={"study.episodes.size": size, "study.arms": names},
                              metavars={"study.arms": ",".join(ARMS)}), "study", "study.")
    add_llm_options(p)
    add_config_file_option(p, "the results.json or eval-tasks.json of an eval-tasks run, whose settings it "
                              "repeats; a run.json (its apartment, image size and LLM as the build's) or scene.json "
                              "(its apartment); or a table of the keys " + ", ".join(_KEYS))
    add_scene_options(p, SceneSource(PRESETS[_PRESET]), folder=False)
    p.set_defaults(func=cmd_eval_tasks)


def _formats() -> tuple[str, ...]:
    from simharness.interop.imports import PRED_FORMATS

    return tuple(PRED_FORMATS)


def _graph_dir(graph: str, graph_format: str, out: Path) -> Path:
    """The folder of the graph.json to act on: ours as given, another pipeline's imported first."""
    import shutil

    from sg_pipeline.free_map import FILE_NAME
    from simharness.interop.imports import PRED_FORMATS
    from simharness.outdir import clear

    given = Path(graph)
    if graph_format == "graph":
        return given.parent if given.name == "graph.json" else given
    if not given.is_file():
        raise UsageError(f"--graph {given}: no {graph_format} file there")
    work = out / "imported"
    work.mkdir(exist_ok=True)
    clear(work)
    PRED_FORMATS[graph_format].graph_json(given, work, {})
    if (given.parent / FILE_NAME).exists():
        shutil.copyfile(given.parent / FILE_NAME, work / FILE_NAME)
    return work


def _cases(settings: dict, config, apartment: SceneSource, out: Path, quiet: bool) -> list:
    from simharness.evaluation.tasks.study import ARMS, case_from_graph_dir
    from simharness.studies import tasks as studies

    seeds, graph, scene = settings["seeds"], settings["graph"], settings["scene"]
    if bool(seeds) == bool(graph):
        raise UsageError("give exactly one of --seeds RANGE (generated apartments) or --graph DIR (a built graph)")
    if scene and not graph:
        raise UsageError("--scene goes with --graph: the scene the graph was built from")
    if graph:
        return [case_from_graph_dir(_graph_dir(graph, settings["graph_format"], out), scene)]
    numbers = parse_seeds(seeds)
    if all(ARMS[a][0] == "gt" and ARMS[a][1] == "oracle" for a in config.arms):
        return studies.generated_cases(numbers, apartment.spec)  # nothing built is needed
    return studies.built_cases(numbers, out, spec=apartment.spec, size=tuple(settings["build_size"]),
                               build_llm=None if settings["build_llm"] == "none" else settings["build_llm"],
                               log=None if quiet else print)


def _inputs(args: argparse.Namespace):
    """(settings, study config, apartment, `LLMOptions`): the defaults, then ``--config FILE``, then the
    options given. `settings` is what the outputs depend on (the record; results.json's ``settings``,
    from which ``--config`` repeats the study)."""
    from simharness.configs import merge, read_config_file
    from simharness.evaluation.tasks.report import SCHEMA
    from simharness.evaluation.tasks.study import TaskStudyConfig
    from simharness.llm.backends import LLMOptions

    where = args.config
    doc = _table(read_config_file(where), where, SCHEMA, args) if where else {}
    plain = {k: doc.get(k, v) for k, v in _DEFAULTS.items()}
    given = {"seeds": args.seeds, "graph": args.graph, "graph_format": args.graph_format, "scene": args.scene,
             "build_size": None if args.build_size is None else list(args.build_size), "build_llm": args.build_llm,
             "llm": args.llm}
    plain.update({k: v for k, v in given.items() if v is not None})
    for key in ("seeds", "graph", "graph_format", "scene", "build_llm", "llm"):
        if plain[key] is not None and not isinstance(plain[key], str):
            raise ConfigError(f"{where}: {key} = {plain[key]!r}: must be a string")
    study = config_from(args, merge(TaskStudyConfig(), doc.get("study", {}), where, "study."), "study.")
    base = doc.get("apartment", SceneSource(PRESETS[_PRESET]))
    if isinstance(base, dict):
        base = merge(SceneSource(PRESETS[_PRESET]), base, where, "apartment.")
    apartment = scene_from(args, base)
    options = llm_options_from(args, merge(LLMOptions(), doc.get("llm_options", {}), where, "llm_options."))
    # The thread count is how it runs, not what it gives: the bytes do not depend on it.
    study_doc = {k: v for k, v in asdict(study).items() if k != "threads"}
    settings = json.loads(json.dumps({"schema": SETTINGS_SCHEMA, **plain, "apartment": asdict(apartment),
                                      "study": study_doc, "llm_options": asdict(options)}, default=str))
    return settings, study, apartment, options


def _table(doc: dict, where: str, schema: str, args: argparse.Namespace) -> dict:
    """The settings table of a ``--config`` file: an eval-tasks results.json's or record's, a run's
    (its apartment, and its size and LLM as the build's), a scene's (its apartment), or a table."""
    kind = doc.get("schema")
    if kind == schema:
        if "settings" not in doc:
            raise ConfigError(f"--config {where}: this results.json records no settings (written by an older "
                              "version, or by a run's task study); give its eval-tasks.json")
        doc = doc["settings"]
        kind = doc.get("schema")
    if kind == SETTINGS_SCHEMA:
        return {k: v for k, v in doc.items() if k != "schema"}
    if kind is not None:
        try:
            run = base_config(args, doc)
        except ConfigError as e:
            raise ConfigError(f"{e}, or an eval-tasks results.json or eval-tasks.json") from None
        out = {"apartment": run.scene}
        if kind != "simharness.scene/1":
            out.update(build_size=list(run.size), build_llm="none" if run.llm is None else run.llm)
        return out
    unknown = sorted(set(doc) - set(_KEYS))
    if unknown:
        raise ConfigError(f"--config {where}: unknown key {unknown[0]!r}; keys: {', '.join(_KEYS)} (or give a "
                          f"results.json, eval-tasks.json, {RUN_READS})")
    return doc


def cmd_eval_tasks(args: argparse.Namespace) -> int:
    from scenes.io import atomic_write
    from simharness.evaluation.tasks import report
    from simharness.evaluation.tasks.study import run_task_study, search_llms
    from simharness.outdir import locked, prepare

    settings, config, apartment, options = _inputs(args)
    t0 = time.perf_counter()
    with locked(args.out) as out:
        try:
            recorded = json.loads((out / RECORD).read_text())
        except (OSError, ValueError):
            recorded = None
        prepare(out, records=RECORD, same=None if recorded is None else recorded == settings, force=args.force,
                resume_hint="the same command goes on with it")
        # The search model before the record: a bad name or a missing key fails before anything is written.
        llms, stats = search_llms(settings["llm"], options, args.cache or out / "cache", oracle=config.oracle)
        atomic_write(out / RECORD, (json.dumps(settings, indent=1) + "\n").encode())
        cases = _cases(settings, config, apartment, out, args.quiet)
        result = run_task_study(cases, llms, config, log=None if args.quiet else print)
        result.llm = stats()
        paths = report.write(result, out, settings)
    doc = report.results(result, settings)
    for arm, s in doc["arms"].items():
        print(f"{arm}: success {s['success']:.3f}, SPL {s['spl']:.3f}, SoftSPL {s['soft_spl']:.3f} "
              f"({s['episodes']} episodes)")
    left = sum(doc["infeasible"].values())
    print(f"{doc['episodes']} episodes in {len(cases)} scenes, {left} left out as infeasible; "
          f"{time.perf_counter() - t0:.1f} s")
    for written in paths.values():
        print(f"wrote {written}")
    sys.stdout.flush()
    return 0
