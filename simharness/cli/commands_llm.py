"""The subcommands of the LLM studies and mocks: `eval-polling`, `eval-queries`, `mock-llm serve` and
`mock-llm rates`."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from scenes.io import atomic_write
from scenes.spec import PRESETS
from simharness.cli.common import QUIET, add_config_file_option, add_llm_options, llm_options_from, out_parent, parse_seeds
from simharness.cli.options import Naming, add_config_options, choice, config_from, path, size
from simharness.errors import ConfigError, UsageError


def add_parsers(sub) -> None:
    _add_eval_polling(sub)
    _add_eval_queries(sub)
    _add_mock_llm(sub)


def _add_cache_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cache", type=path, metavar="DIR", help="response cache folder (default OUT/cache)")
    p.add_argument("--no-cache", action="store_true", help="send every request, store nothing")
    p.add_argument("--record", type=path, metavar="FILE", help="also record every answer into FILE, for --llm replay:FILE")


def _add_study_config(p: argparse.ArgumentParser) -> None:
    add_config_file_option(p, "the results.json of this study (its study settings), or a table of study, llm and "
                              "llm_options")


def _study_inputs(args: argparse.Namespace, base, schema: str):
    """(study config, LLM name, `LLMOptions`): `base` and the LLM defaults, then ``--config FILE`` (the
    results.json the study wrote, or a table of ``study``, ``llm`` and ``llm_options``), then the options given."""
    from simharness.configs import merge, read_config_file
    from simharness.llm.backends import LLMOptions

    doc = read_config_file(args.config) if args.config else {}
    where = args.config
    if doc.get("schema") == schema:
        doc = {"study": doc.get("config") or {}}
    unknown = sorted(set(doc) - {"study", "llm", "llm_options"})
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; keys: study, llm, llm_options")
    study = config_from(args, merge(base, doc.get("study", {}), where, "study."), "study.")
    options = llm_options_from(args, merge(LLMOptions(), doc.get("llm_options", {}), where, "llm_options."))
    llm = args.llm or doc.get("llm")
    if llm is not None and not isinstance(llm, str):
        raise ConfigError(f"{where}: llm = {llm!r}: must be a backend name")
    if not llm:
        raise UsageError("--llm NAME is required (or a --config FILE that names it)")
    return study, llm, options


def _add_room_source(p: argparse.ArgumentParser, split: bool = False) -> None:
    p.add_argument("--seeds", metavar="RANGE", help="generated apartments, e.g. 1-35")
    p.add_argument("--stanford", metavar="DIR", help="a Stanford 3D Scene Graph folder (.npz or .scn files)")
    p.add_argument("--trust-pickle", action="store_true",
                   help="allow loading .npz files, which are pickles and can run code: only for files you trust")
    if split:
        p.add_argument("--calibration-seeds", metavar="RANGE",
                       help="with --seeds: choose the typical labels on these other apartments (e.g. 1-35 for "
                            "--seeds 36-70), so the evaluated rooms are held out (default: on the evaluated rooms)")
        p.add_argument("--split-homes", action="store_true",
                       help="with --stanford: choose the typical labels on every other home by name (first, third, "
                            "...) and evaluate the others")


def _add_eval_polling(sub) -> None:
    from simharness.evaluation.polling_study import EvalConfig
    from simharness.llm.backends import LLM_NAMES

    e = sub.add_parser("eval-polling", help="the paper's room-polling study on rooms with known labels",
                       parents=[out_parent("output folder (default out/eval-polling-<backend>)", required=False),
                                QUIET],
                       description="Direct room classification and polling against known labels, with the "
                                   "paper's object-list prompt and with the rooms' structure cues (area, shape, doors, "
                                   "stairs, floor, neighbours) side by side: Table I, the accuracy-coverage curve, "
                                   "per-type and per-object accuracy, unlabeled rooms. Typical labels are chosen on "
                                   "a calibration split where one is given. Resumable: answers are cached in "
                                   "OUT/cache.")
    _add_room_source(e, split=True)
    e.add_argument("--llm", metavar="NAME",
                   help=f"the LLM backend: {', '.join(LLM_NAMES)} (an OpenAI-compatible endpoint); required")
    e.add_argument("--typical", metavar="TYPE,TYPE,...", help="fixed typical labels instead of selecting them")
    _add_cache_options(e)
    _add_study_config(e)
    add_config_options(e, EvalConfig, EvalConfig(), Naming(prefixes={"study": ""}, skip=("study.typical",)),
                       "study", "study.")
    add_llm_options(e)
    e.set_defaults(func=cmd_eval_polling)


def _eval_rooms(args: argparse.Namespace):
    from scenes.room_types import STANFORD_ROOM_TYPES
    from simharness.evaluation import polling_study as eval_polling

    if bool(args.seeds) == bool(args.stanford):
        raise UsageError("give exactly one of --seeds RANGE (generated apartments) or --stanford DIR")
    if args.stanford:
        rooms = eval_polling.rooms_from_stanford(args.stanford, trust_pickle=args.trust_pickle)
        return rooms, tuple(sorted(set(STANFORD_ROOM_TYPES) | {r.label for r in rooms}))
    return eval_polling.rooms_from_seeds(parse_seeds(args.seeds)), STANFORD_ROOM_TYPES


def _calibration_split(args: argparse.Namespace, rooms):
    """(evaluated rooms, calibration rooms or None, split) of the eval-polling options."""
    from simharness.evaluation import polling_study as eval_polling

    if args.split_homes and not args.stanford:
        raise UsageError("--split-homes goes with --stanford (generated apartments: --calibration-seeds RANGE)")
    if args.calibration_seeds and not args.seeds:
        raise UsageError("--calibration-seeds goes with --seeds (Stanford homes: --split-homes)")
    if args.split_homes:
        cal, evaluated, split = eval_polling.split_by_home(rooms)
        return evaluated, cal, split
    if not args.calibration_seeds:
        return rooms, None, None
    seeds, cal_seeds = parse_seeds(args.seeds), parse_seeds(args.calibration_seeds)
    both = sorted(set(seeds) & set(cal_seeds))
    if both:
        raise UsageError(f"--calibration-seeds {args.calibration_seeds} overlaps --seeds {args.seeds} (seeds "
                         f"{', '.join(map(str, both[:10]))}): calibration and evaluation must be disjoint")
    split = {"rule": f"generated apartments: calibration seeds {args.calibration_seeds}, evaluation seeds {args.seeds}",
             "calibration": list(cal_seeds), "evaluation": list(seeds)}
    return rooms, eval_polling.rooms_from_seeds(cal_seeds), split


def _llm_counts(llm, counted, cached) -> dict:
    calls = counted.counts()["calls"]
    info = {"backend": llm.name, "calls": calls, "cached": cached.stats.hits if cached else 0,
            "sent": cached.stats.misses if cached else calls}
    stats = getattr(llm, "stats", None)
    if stats is not None and hasattr(stats, "prompt_tokens"):
        info.update(prompt_tokens=stats.prompt_tokens, completion_tokens=stats.completion_tokens)
    return info


def cmd_eval_polling(args: argparse.Namespace) -> int:
    from sg_pipeline.llm.cache import CachedLLM
    from sg_pipeline.llm.counting import CountingLLM
    from simharness.cli.progress import stage
    from simharness.evaluation import polling_study as eval_polling
    from simharness.evaluation.polling_report import CUES_NAMES, write_report
    from simharness.llm.backends import make_llm
    from simharness.llm.mocks import RecordingLLM
    from simharness.outdir import writable_dir

    config, backend, options = _study_inputs(args, eval_polling.EvalConfig(), eval_polling.SCHEMA)
    if args.typical:  # the command line's over the file's
        config = dataclasses.replace(config, typical=tuple(t.strip() for t in args.typical.split(",")))
    rooms, labels = _eval_rooms(args)
    rooms, calibration, split = _calibration_split(args, rooms)
    llm = make_llm(backend, options, truth=eval_polling.truth_table([*rooms, *(calibration or [])]))
    out = writable_dir(args.out or f"out/eval-polling-{backend.split(':')[0].replace('/', '_')}")
    inner = RecordingLLM(llm, args.record) if args.record else llm
    cached = CachedLLM(inner, args.cache or out / "cache") if not args.no_cache else None
    t0 = time.perf_counter()
    counted = CountingLLM(cached or inner)
    result = eval_polling.run(counted, rooms, labels, config, calibration=calibration, split=split,
                              progress=None if args.quiet else stage)
    result.llm = _llm_counts(llm, counted, cached)
    paths = write_report(result, out)
    # Seconds in a file of their own: the same study gives the same results.json bytes.
    paths["timing.json"] = out / "timing.json"
    atomic_write(paths["timing.json"], (json.dumps({"seconds": round(time.perf_counter() - t0, 3)}) + "\n").encode())
    for cues in result.variants:
        for row in result.table(cues):
            print(f"{CUES_NAMES[cues]:<20} {row['method']:<14} accuracy {row['accuracy']:.4f}  rooms annotated "
                  f"{row['rooms_annotated']:>4} / {row['rooms']}  coverage {row['coverage']:.1%}")
        mf = result.multifunctional(cues)
        print(f"{CUES_NAMES[cues]:<20} typical labels: {', '.join(result.variants[cues].typical)}; multi-functional "
              f"rooms unlabeled: {mf['unlabeled']} / {mf['rooms']}")
    print(f"{'held-out' if result.split['held_out'] else 'no'} calibration split ({result.split['calibration_rooms']} "
          f"calibration rooms, {result.split['evaluation_rooms']} evaluated); failed calls: "
          f"{result.failures()['failed_calls']}")
    print(f"LLM calls: {result.llm['calls']}, from cache: {result.llm['cached']}, sent: {result.llm['sent']}")
    for note in result.notes:
        print(f"note: {note}")
    for written in paths.values():
        print(f"wrote {written}")
    if hasattr(llm, "close"):
        llm.close()
    if result.gate():
        print(f"simharness eval-polling: quality gate failed: {result.gate()}", file=sys.stderr)
        return 1
    return 0


def _add_eval_queries(sub) -> None:
    from simharness.evaluation.queries.study import VARIANTS, QueryStudyConfig
    from simharness.run import RunConfig

    run = RunConfig()

    eq = sub.add_parser("eval-queries", help="the paper's semantic-search study: task queries over the scene graph",
                        parents=[out_parent("output folder (default out/eval-queries-<backend>)", required=False),
                                 QUIET],
                        description="Query sets generated from ground truth (10 types: object, attribute, affordance, "
                                    "relation, hierarchical, count, none, task, room, plan), searched SayPlan-style "
                                    "over the ground-truth graph (and a built one) with and without object and room "
                                    "descriptions, scored: success per type, R@k, MRR, hierarchy levels, correct "
                                    "none, planning, LLM calls and tokens, stability. Writes results.json, "
                                    "report.md and plots. Resumable: answers are cached in OUT/cache.")
    eq.add_argument("--seeds", metavar="RANGE", help="generated apartments, e.g. 1-35")
    eq.add_argument("--scene", metavar="SCENE", help="or one scene.json (or its folder)")
    eq.add_argument("--graph", metavar="GRAPH", help="with --scene: a graph.json built from it, searched beside the "
                                                     "ground-truth graph")
    eq.add_argument("--preset", default="two-floor", type=choice(sorted(PRESETS)),
                    metavar="{" + ",".join(sorted(PRESETS)) + "}", help="apartment preset (default two-floor)")
    eq.add_argument("--build", action="store_true",
                    help="with --seeds: also render and build each apartment (simharness run into OUT/built) and "
                         "search the built graph beside the ground-truth one")
    eq.add_argument("--size", type=size, default=run.size, metavar="WxH",
                    help=f"image size of --build (default {run.size[0]}x{run.size[1]}, a run's)")
    eq.add_argument("--build-llm", default=run.llm, metavar="NAME",
                    help=f"LLM of the --build pipeline (object attributes, room labels), or none (default {run.llm}, "
                         f"a run's)")
    eq.add_argument("--llm", metavar="NAME",
                    help="the search model: oracle, prior, replay:PATH, openai:MODEL, or an OpenAI-compatible "
                         "endpoint URL; required")
    eq.add_argument("--variants", metavar="NAME,NAME,...", help=f"description variants (default all: {', '.join(VARIANTS)})")
    _add_cache_options(eq)
    _add_study_config(eq)
    add_config_options(eq, QueryStudyConfig, QueryStudyConfig(), Naming(prefixes={"study": ""},
                                                                        skip=("study.variants",)), "study", "study.")
    add_llm_options(eq)
    eq.set_defaults(func=cmd_eval_queries)


def _query_cases(args: argparse.Namespace, study, config, out: Path) -> list:
    if bool(args.seeds) == bool(args.scene):
        raise UsageError("give exactly one of --seeds RANGE (generated apartments) or --scene SCENE (a scene.json)")
    if args.graph and not args.scene:
        raise UsageError("--graph goes with --scene: the scene the graph was built from")
    if args.build and not args.seeds:
        raise UsageError("--build goes with --seeds: it renders and builds each generated apartment")
    if args.scene:
        return [study.case_from_files(args.scene, args.graph, config)]
    if args.build:
        from simharness.studies.queries import built_cases

        return built_cases(parse_seeds(args.seeds), out, config, preset=args.preset, size=args.size,
                           build_llm=None if args.build_llm == "none" else args.build_llm,
                           log=None if args.quiet else print)
    return study.cases_from_seeds(parse_seeds(args.seeds), config, PRESETS[args.preset])


def cmd_eval_queries(args: argparse.Namespace) -> int:
    from simharness.cli.progress import stage
    from simharness.evaluation.queries import study
    from simharness.evaluation.queries.report import effect_lines, write_report

    config, llm, options = _study_inputs(args, study.QueryStudyConfig(), study.SCHEMA)
    if args.variants:  # the command line's over the file's
        config = dataclasses.replace(config, variants=tuple(v.strip() for v in args.variants.split(",")))
    out = Path(args.out or f"out/eval-queries-{llm.split(':')[0].replace('/', '_')}")
    t0 = time.perf_counter()
    cases = _query_cases(args, study, config, out)
    backend = study.SearchBackend(llm, options, None if args.no_cache else (args.cache or out / "cache"), args.record)
    try:
        result = study.run_study(cases, backend, config, progress=None if args.quiet else stage)
    finally:
        backend.close()
    doc = result.to_dict()
    paths = write_report(doc, out)
    for g, per in doc["summary"].items():
        print(f"{g} graph: " + ", ".join(f"{v} {s['success']:.3f}" for v, s in per.items()))
    for line in effect_lines(doc["effects"]):
        print(line[2:])
    if doc["gap"]:
        print(f"built vs ground-truth graph: gap {doc['gap']['gap']:+.3f}")
    print(f"{doc['queries']} queries in {len(cases)} scenes, {time.perf_counter() - t0:.1f} s; LLM calls: "
          f"{result.llm['calls']}, from cache: {result.llm['cached']}, sent: {result.llm['sent']}, failed after "
          f"retries: {result.llm['failed']}")
    for written in paths.values():
        print(f"wrote {written}")
    if result.gate():
        print(f"simharness eval-queries: quality gate failed: {result.gate()}", file=sys.stderr)
        return 1
    return 0


def _add_mock_llm(sub) -> None:
    from simharness.llm.mock_server import FaultConfig

    m = sub.add_parser("mock-llm", help="LLM mocks as an OpenAI-compatible server on loopback")
    msub = m.add_subparsers(dest="mock_command", required=True, metavar="COMMAND")
    s = msub.add_parser("serve", help="serve a mock backend at http://HOST:PORT/v1 until Ctrl-C",
                        description="An OpenAI-compatible chat-completions server on loopback, backed by a mock, "
                                    "that can inject latency, 429s, 500s, timeouts and garbage.")
    s.add_argument("--backend", default="prior", metavar="NAME", help="oracle, prior or replay:PATH (default prior)")
    s.add_argument("--host", default="127.0.0.1", help="loopback address to listen on (default 127.0.0.1)")
    s.add_argument("--port", type=int, default=8000, help="port (default 8000; 0 picks a free one)")
    s.add_argument("--require-key-env", metavar="NAME",
                   help="require 'Authorization: Bearer' with the value of this environment variable")
    _add_room_source(s)
    add_config_options(s, FaultConfig, FaultConfig(), Naming(prefixes={"faults": "fault-"}), "fault injection",
                       "faults.")
    add_llm_options(s)
    s.set_defaults(func=cmd_mock_llm_serve)
    r = msub.add_parser("rates", help="measure a recorded model's invalid room answers, as prior mock options",
                        description="Reads a recording (--record FILE of eval-polling, run or build) and counts the "
                                    "room answers that are valid, hedges, off the offered list, hallucinated rooms "
                                    "and malformed; prints the --malformed-rate, --hallucination-rate and "
                                    "--hedge-rate that make the prior mock answer the same way.")
    r.add_argument("recording", metavar="FILE", help="a recording (JSON lines)")
    r.add_argument("--labels", metavar="TYPE,TYPE,...",
                   help="the room types direct classification offered, for recordings without prompts (default: the "
                        "19 home types)")
    r.set_defaults(func=cmd_mock_llm_rates)


def cmd_mock_llm_rates(args: argparse.Namespace) -> int:
    from sg_pipeline.room_classification import HOME_ROOM_TYPES
    from simharness.llm.mocks.rates import KINDS, measure_rates

    labels = tuple(t.strip() for t in args.labels.split(",")) if args.labels else HOME_ROOM_TYPES
    rates = measure_rates(args.recording, labels)
    print(f"recording of {rates.backend}: {rates.answers} room answers"
          + (f" ({rates.skipped} votes without their prompt skipped)" if rates.skipped else ""))
    for kind in KINDS:
        print(f"  {kind:<14} {rates.counts[kind]:>6}  {rates.share(kind):7.2%}")
    close = (f"over the {rates.close_answers} answers to close calls" if rates.close_answers
             else "over all answers (no prompts recorded to find close calls)")
    print(f"hedge rate {rates.hedge_rate:.2%} {close}")
    print("prior mock options: " + " ".join(rates.options()))
    return 0


def cmd_mock_llm_serve(args: argparse.Namespace) -> int:
    from simharness.llm.backends import make_llm
    from simharness.llm.mock_server import FaultConfig, MockLLMServer

    truth = None
    if args.seeds or args.stanford:
        from simharness.evaluation.polling_study import truth_table

        rooms, _ = _eval_rooms(args)
        truth = truth_table(rooms)
    backend = make_llm(args.backend, llm_options_from(args), truth=truth)
    faults = config_from(args, FaultConfig(), "faults.")
    server = MockLLMServer(backend, faults, host=args.host, port=args.port, api_key_env=args.require_key_env)
    print(f"serving {backend.name} at {server.url} (OpenAI-compatible; Ctrl-C stops)", flush=True)
    server.serve_forever()
    return 0
