"""The subcommands of the loop itself: `build`, `score`, `run` and `check`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from simharness.cli.common import (QUIET, RUN_READS, add_config_file_option, add_llm_options, add_rerun_option,
                                   add_run_options, base_config, build_config_from, llm_name, llm_options_from,
                                   out_parent, record, rerun_path, run_config_from, run_naming, segmenter_help,
                                   sensor_parent)
from simharness.cli.options import Naming, add_config_options, choice, config_from, share
from simharness.errors import UsageError


def add_parsers(sub) -> None:
    _add_build(sub)
    _add_score(sub)
    _add_run(sub)
    _add_check(sub)


def _add_build(sub) -> None:
    from sg_pipeline.build import BuildConfig
    from simharness.llm.backends import LLM_NAMES
    from simharness.run import RunConfig

    b = sub.add_parser("build", help="build the scene graph (all five layers) of a dataset folder",
                       parents=[out_parent("output folder"), QUIET],
                       description="Run the pipeline over a dataset folder: semantic TSDF mesh, places, objects, "
                                   "rooms, floors and the building (with object attributes, room labels by polling "
                                   "and floor descriptions through the LLM, unless --llm none); writes graph.json, "
                                   "free_space.npz, mesh.ply, objects/*.ply and build.json (its settings) into a new "
                                   "or empty OUT (--resume, --force for an earlier build there). Every field of the "
                                   "pipeline's config is an option: the mesh, "
                                   "places, objects, rooms, floors, annotation and poses configs as dotted "
                                   "options (--objects.min-detection-rate 0.2).")
    b.add_argument("dataset", metavar="DATASET", help="a dataset folder (simharness render, or your robot's)")
    b.add_argument("--classes", metavar="NAME,NAME,...", help="class names of an ONNX model without metadata")
    b.add_argument("--llm", metavar="NAME", type=llm_name, default=argparse.SUPPRESS,
                   help="LLM for object attributes, room labels and floor descriptions: "
                        + ", ".join(n for n in LLM_NAMES if n != "oracle") + " (the oracle needs the ground truth "
                        f"of a run), or none (default {RunConfig().llm}, as a run's)")
    b.add_argument("--resume", action="store_true",
                   help="build the earlier build in OUT again (same settings only: its build.json), its LLM answers "
                        "taken from OUT/cache")
    b.add_argument("--force", action="store_true", help="clear OUT first, whatever it holds")
    b.add_argument("--max-llm-failures", type=share, default=argparse.SUPPRESS, metavar="SHARE",
                   help="the quality gate: exit 1 when more than this share of the LLM calls failed after retries "
                        f"(the graph is still written; default {RunConfig().max_llm_failures:g}, as a run's)")
    add_config_file_option(b, "a run.json (the pipeline the run built with, its LLM and LLM options) or a "
                              "graph.json (the pipeline config it records)")
    add_rerun_option(b, "mesh, objects, rooms and graph edges")
    add_config_options(b, BuildConfig, None, run_naming(helps={"build.segmenter": "required (unless --config names it): " + segmenter_help()}),
                       "pipeline", "build.", depth=1)
    add_llm_options(b)
    b.set_defaults(func=cmd_build)


def cmd_build(args: argparse.Namespace) -> int:
    from sensors.threads import default_threads
    from sg_pipeline.build import build
    from simharness.cli.build_folder import build_folder, build_settings
    from simharness.cli.progress import stage
    from simharness.llm.backends import make_llm
    from simharness.run import llm_gate

    config, backend, llm_options, max_failures = _build_inputs(args)
    config.check()  # before the folder is touched: a places resolution off the voxel grid, a typo
    if backend == "oracle":
        raise UsageError("the oracle mock needs the ground truth, which build never reads: use it with "
                         "`simharness run --llm oracle`, or --llm prior (or a real backend) here")
    made = make_llm(backend, llm_options) if backend else None  # a bad name or a missing key before any work
    classes = tuple(c.strip() for c in args.classes.split(",")) if args.classes else None
    rrd = rerun_path(args)
    settings = build_settings(args.dataset, config, backend, llm_options, classes)
    with build_folder(args.out, settings, resume=args.resume, force=args.force) as out:
        llm = _counted(made, out / "cache")
        result = build(args.dataset, out, config, llm, progress=None if args.quiet else stage, class_names=classes,
                       threads=default_threads())
    per = {k: v / max(result.frames, 1) * 1000 for k, v in result.seconds.items()}
    print(f"built {result.objects} objects, {result.places} places, {result.rooms} rooms and {result.floors} floors "
          f"from {result.frames} frames; "
          + ", ".join(f"{k} {v:.1f} ms/frame" for k, v in per.items() if k in ("segmentation", "tsdf", "objects")))
    if result.skipped:
        print(f"skipped {len(result.skipped)} of {result.frames} frames without depth in range: "
              f"{', '.join(map(str, result.skipped[:10]))}{' ...' if len(result.skipped) > 10 else ''}")
    counts = llm.counts() if llm is not None else None
    if counts and counts["calls"]:
        print(f"LLM: {counts['calls']} calls, {counts['failed']} failed after retries")
    print(f"wrote {result.graph_path}")
    record(rrd, dataset=args.dataset, graph=result.graph_path)
    gate = llm_gate(counts, max_failures)
    if gate:
        print(f"simharness build: quality gate failed: {gate}", file=sys.stderr)
        return 1
    return 0


def _counted(backend, cache: Path):
    """`backend` behind the build folder's answer cache, its calls and failures counted; None without one."""
    if backend is None:
        return None
    from sg_pipeline.llm.cache import CachedLLM
    from sg_pipeline.llm.counting import CountingLLM

    return CountingLLM(CachedLLM(backend, cache))


def _build_inputs(args: argparse.Namespace):
    """(`BuildConfig`, LLM name, `LLMOptions`, the LLM gate's share): a run's defaults, then --config FILE,
    then the options given. A run.json gives the pipeline its build used (its ``auto`` segmenter resolved by its noise)."""
    from sg_pipeline.build import BuildConfig
    from simharness.configs import merge, read_config_file
    from simharness.run import RunConfig

    doc = read_config_file(args.config) if args.config else None
    graph = doc.get("graph") if doc is not None else None  # graph.json is node-link JSON, its own record inside
    if isinstance(graph, dict) and graph.get("schema") == "sg_pipeline.graph/1":
        recorded = graph.get("config") or {}
        base = merge(BuildConfig(segmenter=str(recorded.get("segmenter"))), recorded, args.config, "graph.config.")
        run = RunConfig()
    else:
        run = base_config(args, doc)
        base = run.pipeline() if doc is not None else None
    llm = getattr(args, "llm", run.llm)
    return (build_config_from(args, base), llm, llm_options_from(args, run.llm_options),
            getattr(args, "max_llm_failures", run.max_llm_failures))


def _add_score(sub) -> None:
    from simharness.evaluation.scoring import ScoreConfig
    from simharness.interop.imports import PRED_FORMATS

    sc = sub.add_parser("score", help="score a graph.json against the ground truth",
                        parents=[out_parent("write metrics.json here", required=False, metavar="FILE")],
                        description="Score any pipeline's graph.json against scene.json, every layer it has: "
                                    "objects precision, recall, F1, splits, label accuracy, point-cloud error; mesh "
                                    "accuracy and completeness; places in free space; room segmentation precision "
                                    "and recall (Hydra's), room count, label accuracy and coverage (polling and "
                                    "direct), object-to-room parents; floors.")
    sc.add_argument("--gt", required=True, metavar="SCENE", help="scene.json (or its folder, with scene.glb)")
    sc.add_argument("--pred", required=True, metavar="FILE",
                    help="the prediction: graph.json, a Spark-DSG JSON (Hydra's) or an objects JSON")
    sc.add_argument("--pred-format", type=choice(PRED_FORMATS), metavar="{" + ",".join(PRED_FORMATS) + "}",
                    help="format of --pred (default: told from its content): " + "; ".join(
                        f"{f.name}: {f.description}" for f in PRED_FORMATS.values()).replace("%", "%%"))
    sc.add_argument("--label-map", metavar="FILE.json",
                    help="JSON object {their label: our category} applied to imported object and room labels")
    sc.add_argument("--dataset", metavar="DIR", help="the dataset the graph was built from (which objects were seen)")
    add_config_options(sc, ScoreConfig, ScoreConfig(), Naming(prefixes={"score": ""}), "matching", "score.")
    sc.set_defaults(func=cmd_score)


def cmd_score(args: argparse.Namespace) -> int:
    from scenes import read_scene
    from scenes.io import atomic_write
    from simharness.evaluation.scoring import NOT_SCORED_REASON, ScoreConfig
    from simharness.interop.imports import read_label_map, score_prediction
    from simharness.outdir import writable_file

    if args.out:
        writable_file(args.out)  # before the work, not after it
    scene = read_scene(args.gt)
    metrics = score_prediction(scene, args.pred, args.pred_format, args.dataset,
                               config_from(args, ScoreConfig(), "score."), read_label_map(args.label_map))
    text = json.dumps(metrics, indent=1) + "\n"
    if args.out:
        atomic_write(args.out, text.encode())
    _print_layers(metrics)
    print_rooms(metrics)
    for layer in metrics["not_scored"]:
        print(f"{layer}: not scored ({metrics['prediction']['format']} prediction has {NOT_SCORED_REASON[layer]})")
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _print_layers(metrics: dict) -> None:
    o = metrics["objects"]
    err = o["pointcloud_mean_error"]
    err_text = "-" if err is None else f"{err * 100:.2f} cm"
    print(f"objects: precision {o['precision']:.3f} recall {o['recall']:.3f} F1 {o['f1']:.3f} "
          f"({o['matched']} of {o['ground_truth']} seen, {o['nodes']} nodes), splits {o['splits']}, "
          f"label accuracy {o['label_accuracy']:.3f}, point-cloud error {err_text}")
    if metrics["mesh"]:
        m = metrics["mesh"]
        comp = "-" if m["completeness"] is None else f"{m['completeness']:.3f}"
        print(f"mesh: accuracy {m['accuracy']:.3f} completeness {comp} ({m['vertices']} vertices)")
    if metrics["places"]:
        p = metrics["places"]
        print(f"places: {p['places']}, in free space {p['in_free_space']:.3f}, connected per floor "
              f"{p['connected_per_floor']}")
    if o.get("room_label_accuracy") is not None:
        print(f"objects' room labels: accuracy {o['room_label_accuracy']:.3f}")


def _fmt(v, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def print_rooms(metrics: dict) -> None:
    r, f = metrics.get("rooms"), metrics.get("floors")
    if r:
        print(f"rooms: precision {r['precision']:.3f} recall {r['recall']:.3f} ({r['predicted']} predicted, "
              f"{r['ground_truth']} true); labels: polling accuracy {_fmt(r['label_accuracy'])} coverage "
              f"{_fmt(r['label_coverage'])}, direct accuracy {_fmt(r['direct_label_accuracy'])}; "
              f"object parents {_fmt(r['object_parent_accuracy'])}")
        for cues, m in (r.get("by_cues") or {}).items():
            print(f"  {'objects only' if cues == 'objects' else 'objects + structure'} prompt: polling accuracy "
                  f"{_fmt(m['label_accuracy'])} coverage {_fmt(m['label_coverage'])}, direct accuracy "
                  f"{_fmt(m['direct_label_accuracy'])}")
    if f:
        print(f"floors: {f['predicted']} predicted, {f['ground_truth']} true, accuracy {f['accuracy']:.3f}, rooms on "
              f"the right floor {_fmt(f['room_floor_accuracy'])}")


def _add_run(sub) -> None:
    from simharness.run import RunConfig

    base = RunConfig()
    rn = sub.add_parser("run", help="the whole loop for one seed: generate, render, build, score, report",
                        parents=[out_parent("output folder"), sensor_parent(base), QUIET],
                        # The options are listed below, in groups: a usage line of all of them would be
                        # a screen of its own.
                        usage="%(prog)s --out DIR [--seed N] [--preset NAME] [--llm NAME] [--config FILE] [options]",
                        description="Generate an apartment, render it, build its scene graph, score every layer and "
                                    "write OUT/report.md (metrics, room maps, confusion matrix, time per stage) and "
                                    "OUT/metrics.json, which `simharness check` compares with a baseline. Every "
                                    "field of the run's config (`simharness.run.RunConfig`: the render's, the "
                                    "pipeline's and the LLM's) is an option; the pipeline's parts are dotted "
                                    "(--objects.min-detection-rate 0.2, --mesh.voxel-size 0.04) and listed "
                                    "by --help-all.")
    rn.add_argument("--resume", action="store_true",
                    help="go on with the earlier run in OUT: skip the stages it finished with these settings, redo "
                         "the others")
    rn.add_argument("--force", action="store_true", help="clear OUT first, whatever it holds")
    add_config_file_option(rn, RUN_READS)
    add_rerun_option(rn, "mesh, objects, rooms and graph edges")
    add_run_options(rn, base, hidden=("explore",))  # the exploration's settings: --help-all
    rn.set_defaults(func=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    from simharness.cli.progress import stage
    from simharness.run import run

    config = run_config_from(args, base_config(args))
    rrd = rerun_path(args)
    result = run(config, args.out, resume=args.resume, force=args.force, progress=None if args.quiet else stage,
                 log=print)
    o = result.metrics["objects"]
    print(f"objects: precision {o['precision']:.3f} recall {o['recall']:.3f} ({o['matched']} of {o['ground_truth']})")
    print_rooms(result.metrics)
    counts = result.metrics.get("llm") or {}
    if counts:
        print(f"LLM: {counts['calls']} calls, {counts['failed']} failed after retries")
    print("time per stage: " + ", ".join(f"{k} {v:.1f} s" for k, v in result.seconds.items())
          + f"; total {result.total_seconds:.1f} s")
    print(f"wrote {result.out / 'report.md'} and {result.out / 'metrics.json'}")
    if rrd is not None:
        from scenes import read_scene

        record(rrd, scene=read_scene(result.out / "scene"), dataset=result.out / "dataset",
               graph=result.out / "graph" / "graph.json")
    if result.gate:
        print(f"simharness run: quality gate failed: {result.gate}", file=sys.stderr)
        return 1
    return 0


def _add_check(sub) -> None:
    ck = sub.add_parser("check", help="compare metrics.json with a baseline; non-zero exit on regression",
                        parents=[out_parent("also write the comparison as JSON", required=False, metavar="FILE")],
                        description="Compare a metrics.json with a baseline metrics.json (or a sweep's summary.json "
                                    "with a baseline summary.json, cell by cell). Exits 1 and names every "
                                    "metric that got worse beyond its tolerance (or went missing), 0 otherwise.")
    ck.add_argument("metrics", metavar="METRICS", help="metrics.json of this run, or a sweep's summary.json")
    ck.add_argument("--baseline", required=True, metavar="FILE", help="the baseline metrics.json")
    ck.add_argument("--tolerance", action="append", metavar="X|KEY=X",
                    help="absolute tolerance for every metric (0.05) or one metric (rooms.precision=0.05); repeatable")
    ck.set_defaults(func=cmd_check)


def cmd_check(args: argparse.Namespace) -> int:
    from simharness.evaluation.check import check_files, config_from_tolerances, load_metrics
    from simharness.outdir import writable_file

    if args.out:
        writable_file(args.out)
    result = check_files(load_metrics(args.metrics), load_metrics(args.baseline),
                         config_from_tolerances(args.tolerance or []))
    print(result.format_table())
    print(result.summary())
    if args.out:
        result.write_json(args.out)
    return 0 if result.ok else 1
