"""The `simharness` command line. Options are built from the config dataclasses, whose field
docstrings become the help text, so the CLI and the code never disagree."""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
import time
from pathlib import Path

from scenes.spec import PRESETS, ApartmentSpec
from simharness import __version__
from simharness.errors import ERRORS, UsageError


def field_help(cls: type) -> dict[str, str]:
    """Field name -> first sentence of its entry in the class docstring's ``Attributes`` section."""
    doc = cls.__doc__ or ""
    out: dict[str, str] = {}
    section = doc.split("Attributes", 1)[-1]
    for m in re.finditer(r"^\s{4}(\w+) : [^\n]+\n((?:\s{8}[^\n]*\n?)+)", section, re.M):
        text = " ".join(line.strip() for line in m.group(2).splitlines())
        out[m.group(1)] = text.replace("%", "%%")
    return out


def parse_seeds(text: str) -> list[int]:
    """``"7"``, ``"1-100"`` or ``"1,4,9-12"`` -> list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise UsageError(f"--seeds {text!r}: {part!r} is not N or N-M (e.g. 1-100 or 1,4,9-12)")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise UsageError(f"--seeds {text!r}: range {part!r} runs backwards")
        seeds += range(lo, hi + 1)
    return seeds


def _footprint(text: str) -> tuple[float, float]:
    m = re.fullmatch(r"\s*([\d.]+)\s*[xX,]\s*([\d.]+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxDEPTH in metres, e.g. 12x9")
    return float(m.group(1)), float(m.group(2))


def _program(text: str) -> tuple[str, ...]:
    # Empty entries are kept, for ApartmentSpec to refuse: ",,kitchen,," is a typo, not a kitchen.
    return tuple(p.strip() for p in text.split(","))


def _add_spec_options(p: argparse.ArgumentParser) -> None:
    helps = field_help(ApartmentSpec)
    g = p.add_argument_group("apartment spec (unset fields are drawn from the seed)")
    g.add_argument("--preset", choices=sorted(PRESETS), help="start from a named spec; other options override it")
    for f in dataclasses.fields(ApartmentSpec):
        if f.name == "seed":
            continue
        flag = "--" + f.name.replace("_", "-")
        kind = {"floors": int, "rooms": int, "program": _program, "footprint": _footprint}.get(f.name, float)
        metavar = {"program": "TYPE,TYPE,...", "footprint": "WxD"}.get(f.name)
        g.add_argument(flag, dest=f.name, type=kind, default=None, metavar=metavar, help=helps.get(f.name))


def _spec_from(args: argparse.Namespace, seed: int) -> ApartmentSpec:
    base = PRESETS[args.preset] if args.preset else ApartmentSpec()
    overrides = {f.name: getattr(args, f.name) for f in dataclasses.fields(ApartmentSpec)
                 if f.name != "seed" and getattr(args, f.name) is not None}
    if "program" in overrides and base.rooms is not None:
        overrides["rooms"] = None
    if "rooms" in overrides and base.program is not None:
        overrides["program"] = None
    return dataclasses.replace(base, seed=seed, **overrides)


def cmd_generate(args: argparse.Namespace) -> int:
    from scenes.apartment import generate
    from scenes.io import write_scene

    if args.stats:
        return _generate_stats(args)
    if args.seeds or args.stats_json:
        flag = "--seeds" if args.seeds else "--stats-json"
        raise UsageError(f"{flag} goes with --stats; to write one apartment give --seed N")
    spec = _spec_from(args, args.seed)
    out = Path(args.out or f"out/seed-{args.seed}")
    t0 = time.perf_counter()
    scene = generate(spec)
    elapsed = time.perf_counter() - t0
    paths = write_scene(scene, out)
    if not args.no_map:
        from scenes.topdown import write_map

        paths["map.png"] = out / "map.png"
        write_map(scene, paths["map.png"])
    floors = len(scene.floors)
    print(f"seed {spec.seed}: {floors} floor{'s' * (floors > 1)}, {len(scene.rooms)} rooms, "
          f"{len(scene.objects)} objects, {len(scene.doors)} doors (generated and verified in {elapsed:.2f} s)")
    for r in scene.rooms:
        n = sum(o.room == r.id for o in scene.objects)
        print(f"  {r.id:>4} {r.floor} {' + '.join(r.labels):<30} {r.area:5.1f} m^2  {n:2d} objects")
    for name, path in paths.items():
        print(f"wrote {path}")
    return 0


def _generate_stats(args: argparse.Namespace) -> int:
    from scenes.io import atomic_write
    from scenes.stats import format_realism, format_stats, gather, realism, realism_json

    seeds = parse_seeds(args.seeds or "1-100")
    if args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: must be 1 or more")
    out = Path(args.stats_json).absolute() if args.stats_json else None
    if out is not None and not out.parent.is_dir():
        raise UsageError(f"--stats-json {args.stats_json}: folder {out.parent} does not exist")
    specs = [_spec_from(args, seed) for seed in seeds]
    t0 = time.perf_counter()

    def progress(k: int, n: int) -> None:
        if k == n or k % 10 == 0:
            print(f"generated {k}/{n} apartments ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)

    stats = gather(specs, jobs=args.jobs, progress=progress)
    figures = realism(stats)
    print(format_stats(stats))
    print()
    print(format_realism(figures))
    if out is not None:
        atomic_write(out, (json.dumps(realism_json(stats, figures), indent=1) + "\n").encode())
        print(f"wrote {args.stats_json}")
    print(f"\n{len(seeds)} apartments in {time.perf_counter() - t0:.1f} s")
    return 0


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT in pixels, e.g. 320x240")
    return int(m.group(1)), int(m.group(2))


def cmd_render(args: argparse.Namespace) -> int:
    from scenes import generate, read_scene
    from sensors.camera import camera
    from simharness.cli.progress import stage
    from simharness.sim.render_dataset import RenderConfig, render_dataset
    from simharness.sim.robot import RobotConfig

    if (args.seed is None) == (args.scene is None):
        raise UsageError("give exactly one of --seed N (generate an apartment) or --scene DIR (a scene folder)")
    rrd = _rerun_path(args)
    scene = read_scene(args.scene) if args.scene else generate(_spec_from(args, args.seed))
    intrinsics = camera(args.camera, args.size)
    robot = _dataclass_from(args, RobotConfig, prefix="robot-")
    config = RenderConfig(renderer=args.renderer, noise=args.noise, seed=scene.seed, robot=robot)
    threads = {} if args.writer_threads is None else {"writer_threads": args.writer_threads}
    summary = render_dataset(scene, args.out, intrinsics, config, progress=None if args.quiet else stage,
                             force=args.force, **threads)
    print(f"rendered {summary.frames} frames of seed {scene.seed} with {summary.renderer} at "
          f"{intrinsics.width}x{intrinsics.height} ({intrinsics.name}), noise {args.noise}")
    for seg in summary.segments:
        print(f"  floor {seg['floor']}: frames {seg['first']}-{seg['first'] + seg['count'] - 1}, "
              f"rooms {', '.join(seg['rooms'])}")
    print(f"wrote {summary.out}")
    _record(rrd, scene=scene, dataset=summary.out)
    return 0


def _add_rerun_option(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--rerun", metavar="FILE.rrd",
                   help=f"also write a rerun recording of the frames, depth, poses, camera path and {what}; "
                        "view it with `rerun FILE.rrd` (needs the [rerun] extra)")


def _rerun_path(args: argparse.Namespace):
    """--rerun FILE.rrd checked (suffix, rerun SDK installed) before the work; None without it."""
    if not getattr(args, "rerun", None):
        return None
    from simharness.interop.recording import check_rrd_path

    return check_rrd_path(args.rerun)


def _record(rrd, **inputs) -> None:
    if rrd is None:
        return
    from simharness.interop.recording import write_recording

    rec = write_recording(rrd, **inputs)
    print(f"wrote {rec.path}: rerun recording of {rec.frames} frames and {len(rec.entities)} entities "
          f"(open it with: rerun {rec.path})")


def cmd_build(args: argparse.Namespace) -> int:
    from sg_pipeline.build import BuildConfig, build
    from simharness.llm.backends import LLMOptions, make_llm
    from simharness.outdir import writable_dir
    from simharness.cli.progress import stage

    from sg_pipeline.poses import PosesConfig
    from sg_pipeline.room_classification import RoomAnnotationConfig
    from sg_pipeline.rooms import RoomsConfig

    config = BuildConfig(segmenter=args.segmenter, descriptor=args.descriptor, frame_stride=args.frame_stride,
                         noisy=args.noisy, rooms=RoomsConfig(rule=args.rooms_rule),
                         annotation=RoomAnnotationConfig(method=args.room_method), poses=PosesConfig(mode=args.poses))
    llm = None
    if args.llm:
        if args.llm == "oracle":
            raise UsageError("the oracle mock needs the ground truth, which build never reads: use it with "
                             "`simharness run --llm oracle`, or --llm prior (or a real backend) here")
        from sg_pipeline.llm.cache import CachedLLM

        llm = CachedLLM(make_llm(args.llm, _dataclass_from(args, LLMOptions, prefix="llm-")), Path(args.out) / "cache")
    classes = tuple(c.strip() for c in args.classes.split(",")) if args.classes else None
    rrd = _rerun_path(args)
    writable_dir(args.out)
    result = build(args.dataset, args.out, config, llm, progress=None if args.quiet else stage, class_names=classes)
    per = {k: v / max(result.frames, 1) * 1000 for k, v in result.seconds.items()}
    print(f"built {result.objects} objects, {result.places} places, {result.rooms} rooms and {result.floors} floors "
          f"from {result.frames} frames; "
          + ", ".join(f"{k} {v:.1f} ms/frame" for k, v in per.items() if k in ("segmentation", "tsdf", "objects")))
    print(f"wrote {result.graph_path}")
    _record(rrd, dataset=args.dataset, graph=result.graph_path)
    return 0


def cmd_score(args: argparse.Namespace) -> int:
    from scenes import read_scene
    from scenes.io import atomic_write
    from simharness.outdir import writable_file
    from simharness.interop.imports import read_label_map, score_prediction
    from simharness.evaluation.scoring import NOT_SCORED_REASON, ScoreConfig

    if args.out:
        writable_file(args.out)  # before the work, not after it
    scene = read_scene(args.gt)
    metrics = score_prediction(scene, args.pred, args.pred_format, args.dataset, _dataclass_from(args, ScoreConfig),
                               read_label_map(args.label_map))
    text = json.dumps(metrics, indent=1) + "\n"
    if args.out:
        atomic_write(args.out, text.encode())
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
    _print_rooms(metrics)
    for layer in metrics["not_scored"]:
        print(f"{layer}: not scored ({metrics['prediction']['format']} prediction has {NOT_SCORED_REASON[layer]})")
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _fmt(v, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def _print_rooms(metrics: dict) -> None:
    r, f = metrics.get("rooms"), metrics.get("floors")
    if r:
        print(f"rooms: precision {r['precision']:.3f} recall {r['recall']:.3f} ({r['predicted']} predicted, "
              f"{r['ground_truth']} true); labels: polling accuracy {_fmt(r['label_accuracy'])} coverage "
              f"{_fmt(r['label_coverage'])}, direct accuracy {_fmt(r['direct_label_accuracy'])}; "
              f"object parents {_fmt(r['object_parent_accuracy'])}")
    if f:
        print(f"floors: {f['predicted']} predicted, {f['ground_truth']} true, accuracy {f['accuracy']:.3f}, rooms on "
              f"the right floor {_fmt(f['room_floor_accuracy'])}")


def cmd_run(args: argparse.Namespace) -> int:
    from simharness.llm.backends import LLMOptions
    from simharness.cli.progress import stage
    from simharness.run import RunConfig, run

    config = RunConfig(seed=args.seed, preset=args.preset, size=args.size, camera=args.camera, fps=args.fps,
                       renderer=args.renderer, noise=args.noise, llm=None if args.llm == "none" else args.llm,
                       segmenter=args.segmenter, rooms_rule=args.rooms_rule, room_method=args.room_method,
                       poses=args.poses, llm_options=_dataclass_from(args, LLMOptions, prefix="llm-"),
                       max_llm_failures=args.max_llm_failures, queries=args.queries)
    rrd = _rerun_path(args)
    result = run(config, args.out, resume=args.resume, force=args.force, progress=None if args.quiet else stage,
                 log=print)
    o = result.metrics["objects"]
    print(f"objects: precision {o['precision']:.3f} recall {o['recall']:.3f} ({o['matched']} of {o['ground_truth']})")
    _print_rooms(result.metrics)
    counts = result.metrics.get("llm") or {}
    if counts:
        print(f"LLM: {counts['calls']} calls, {counts['failed']} failed after retries")
    print("time per stage: " + ", ".join(f"{k} {v:.1f} s" for k, v in result.seconds.items())
          + f"; total {sum(result.seconds.values()):.1f} s")
    print(f"wrote {result.out / 'report.md'} and {result.out / 'metrics.json'}")
    if rrd is not None:
        from scenes import read_scene

        _record(rrd, scene=read_scene(result.out / "scene"), dataset=result.out / "dataset",
                graph=result.out / "graph" / "graph.json")
    if result.gate:
        print(f"simharness run: quality gate failed: {result.gate}", file=sys.stderr)
        return 1
    return 0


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


def cmd_export(args: argparse.Namespace) -> int:
    from sg_pipeline.graph import SceneGraph
    from sg_pipeline.spark_export import export_spark
    from simharness.outdir import writable_file

    writable_file(args.spark, "--spark")
    summary = export_spark(SceneGraph.read(args.graph), args.spark)
    print(f"wrote {summary.path}: {summary.places} places, {summary.objects} objects, {summary.rooms} rooms, "
          f"{summary.buildings} building, {summary.edges} edges (floors in metadata: {summary.floors})")
    return 0


def cmd_export_dataset(args: argparse.Namespace) -> int:
    from simharness.interop.datasets import export_dataset

    summary = export_dataset(args.dataset, args.format, args.out)
    print(f"wrote {summary.frames} frames in the {summary.format} layout to {summary.out} "
          f"({', '.join(summary.files)})")
    return 0


def cmd_export_gt(args: argparse.Namespace) -> int:
    from scenes import read_scene
    from simharness.interop.ground_truth import export_gt
    from simharness.outdir import writable_file

    writable_file(args.out)
    scene = read_scene(args.scene)  # a dataset folder holds its scene's copy, read like a scene folder
    paths = export_gt(scene, args.format, args.out)
    print(f"wrote {', '.join(str(p) for p in paths)}: {len(scene.rooms)} rooms, {len(scene.objects)} objects "
          f"on {len(scene.floors)} floors ({args.format})")
    return 0


def _add_dataclass_options(group, cls, prefix: str = "", skip: tuple[str, ...] = (), names: dict | None = None) -> None:
    """One option per field of a config dataclass, its help from the field's docstring."""
    helps = field_help(cls)
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        flag = (names or {}).get(f.name) or "--" + prefix + f.name.replace("_", "-")
        typ = str(f.type)
        kind = float if "float" in typ else int if "int" in typ else str
        if typ == "bool":
            group.add_argument(flag, dest=prefix.replace("-", "_") + f.name, action="store_true", help=helps.get(f.name))
        else:
            group.add_argument(flag, dest=prefix.replace("-", "_") + f.name, type=kind, default=None,
                               help=helps.get(f.name, "") + ("" if f.default is None else f" (default {f.default})"))


def _dataclass_from(args: argparse.Namespace, cls, prefix: str = "", **fixed):
    values = {}
    for f in dataclasses.fields(cls):
        v = getattr(args, prefix.replace("-", "_") + f.name, None)
        if v is not None and f.name not in fixed:
            values[f.name] = v
    return cls(**values, **fixed)


def _eval_rooms(args: argparse.Namespace):
    from scenes.room_types import STANFORD_ROOM_TYPES
    from simharness.evaluation import polling_study as eval_polling

    if bool(args.seeds) == bool(args.stanford):
        raise UsageError("give exactly one of --seeds RANGE (generated apartments) or --stanford DIR")
    if args.stanford:
        rooms = eval_polling.rooms_from_stanford(args.stanford, trust_pickle=args.trust_pickle)
        return rooms, tuple(sorted(set(STANFORD_ROOM_TYPES) | {r.label for r in rooms}))
    return eval_polling.rooms_from_seeds(parse_seeds(args.seeds)), STANFORD_ROOM_TYPES


def cmd_eval_polling(args: argparse.Namespace) -> int:
    from sg_pipeline.llm.cache import CachedLLM
    from sg_pipeline.llm.counting import CountingLLM
    from simharness.evaluation import polling_study as eval_polling
    from simharness.llm.backends import LLMOptions, make_llm
    from simharness.llm.mocks import RecordingLLM
    from simharness.outdir import writable_dir
    from simharness.cli.progress import stage

    rooms, labels = _eval_rooms(args)
    typical = tuple(t.strip() for t in args.typical.split(",")) if args.typical else None
    config = _dataclass_from(args, eval_polling.EvalConfig, typical=typical)
    llm = make_llm(args.llm, _dataclass_from(args, LLMOptions, prefix="llm-"), truth=eval_polling.truth_table(rooms))
    out = writable_dir(args.out or f"out/eval-polling-{args.llm.split(':')[0].replace('/', '_')}")
    inner = RecordingLLM(llm, args.record) if args.record else llm
    cached = CachedLLM(inner, args.cache or out / "cache") if not args.no_cache else None
    t0 = time.perf_counter()
    counted = CountingLLM(cached or inner)
    result = eval_polling.run(counted, rooms, labels, config, progress=None if args.quiet else stage)
    calls = counted.counts()["calls"]
    result.llm = {"backend": llm.name, "calls": calls,
                  "cached": cached.stats.hits if cached else 0, "sent": cached.stats.misses if cached else calls,
                  "seconds": round(time.perf_counter() - t0, 3)}
    stats = getattr(llm, "stats", None)
    if stats is not None and hasattr(stats, "prompt_tokens"):
        result.llm.update(prompt_tokens=stats.prompt_tokens, completion_tokens=stats.completion_tokens)
    paths = eval_polling.write_report(result, out)
    for row in result.table():
        print(f"{row['method']:<18} accuracy {row['accuracy']:.4f}  rooms annotated {row['rooms_annotated']:>4} / "
              f"{row['rooms']}  coverage {row['coverage']:.1%}")
    mf = result.multifunctional()
    print(f"typical labels: {', '.join(result.typical)}; multi-functional rooms unlabeled: "
          f"{mf['unlabeled']} / {mf['rooms']}; failed calls: {result.failures()['failed_calls']}")
    print(f"LLM calls: {calls}, from cache: {result.llm['cached']}, sent: {result.llm['sent']}")
    for note in result.notes:
        print(f"note: {note}")
    for path in paths.values():
        print(f"wrote {path}")
    if hasattr(llm, "close"):
        llm.close()
    if result.gate():
        print(f"simharness eval-polling: quality gate failed: {result.gate()}", file=sys.stderr)
        return 1
    return 0


def cmd_eval_queries(args: argparse.Namespace) -> int:
    from simharness.llm.backends import LLMOptions
    from simharness.cli.progress import stage
    from simharness.evaluation.queries import study
    from simharness.evaluation.queries.report import effect_lines, write_report

    variants = tuple(v.strip() for v in args.variants.split(",")) if args.variants else tuple(study.VARIANTS)
    config = _dataclass_from(args, study.QueryStudyConfig, variants=variants)
    if bool(args.seeds) == bool(args.scene):
        raise UsageError("give exactly one of --seeds RANGE (generated apartments) or --scene SCENE (a scene.json)")
    if args.graph and not args.scene:
        raise UsageError("--graph goes with --scene: the scene the graph was built from")
    if args.build and not args.seeds:
        raise UsageError("--build goes with --seeds: it renders and builds each generated apartment")
    out = Path(args.out or f"out/eval-queries-{args.llm.split(':')[0].replace('/', '_')}")
    options = _dataclass_from(args, LLMOptions, prefix="llm-")
    t0 = time.perf_counter()
    if args.scene:
        cases = [study.case_from_files(args.scene, args.graph, config)]
    elif args.build:
        cases = study.built_cases(parse_seeds(args.seeds), out, config, preset=args.preset, size=args.size,
                                  build_llm=None if args.build_llm == "none" else args.build_llm,
                                  log=None if args.quiet else print)
    else:
        cases = study.cases_from_seeds(parse_seeds(args.seeds), config, PRESETS[args.preset])
    backend = study.SearchBackend(args.llm, options, None if args.no_cache else (args.cache or out / "cache"),
                                  args.record)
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
          f"{result.llm['calls']}, from cache: {result.llm['cached']}, sent: {result.llm['sent']}")
    for path in paths.values():
        print(f"wrote {path}")
    return 0


def cmd_mock_llm_serve(args: argparse.Namespace) -> int:
    from simharness.llm.backends import LLMOptions, make_llm
    from simharness.llm.mock_server import FaultConfig, MockLLMServer

    truth = None
    if args.seeds or args.stanford:
        from simharness.evaluation.polling_study import truth_table

        rooms, _ = _eval_rooms(args)
        truth = truth_table(rooms)
    backend = make_llm(args.backend, _dataclass_from(args, LLMOptions, prefix="llm-"), truth=truth)
    faults = _dataclass_from(args, FaultConfig, prefix="fault-")
    server = MockLLMServer(backend, faults, host=args.host, port=args.port, api_key_env=args.require_key_env)
    print(f"serving {backend.name} at {server.url} (OpenAI-compatible; Ctrl-C stops)", flush=True)
    server.serve_forever()
    return 0


def _add_llm_options(p: argparse.ArgumentParser) -> None:
    from simharness.llm.backends import LLMOptions

    g = p.add_argument_group("LLM backend options")
    _add_dataclass_options(g, LLMOptions, prefix="llm-",
                           names={"hallucination_rate": "--hallucination-rate", "malformed_rate": "--malformed-rate"})


def _add_room_options(p: argparse.ArgumentParser) -> None:
    from sg_pipeline.room_classification import METHODS
    from sg_pipeline.rooms import RULES

    p.add_argument("--rooms-rule", default=RULES[0], choices=RULES,
                   help="room selection of the filtration: persistence (each room at its own scale) or plateau "
                        "(Hydra: one threshold per floor) (default persistence)")
    p.add_argument("--room-method", default=METHODS[0], choices=METHODS,
                   help="which method labels a room; the other is kept beside it (default polling)")


def _add_poses_option(p: argparse.ArgumentParser) -> None:
    from sg_pipeline.poses import POSE_MODES

    p.add_argument("--poses", default="auto", choices=POSE_MODES,
                   help="given: trust the dataset's poses; corrected: RGB-D odometry fused with them, loop closures "
                        "and a pose graph; auto: correct the odometry of a noisy build, trust clean poses "
                        "(default auto)")


def _add_room_source(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", metavar="RANGE", help="generated apartments, e.g. 1-35")
    p.add_argument("--stanford", metavar="DIR", help="a Stanford 3D Scene Graph folder (.npz or .scn files)")
    p.add_argument("--trust-pickle", action="store_true",
                   help="allow loading .npz files, which are pickles and can run code: only for files you trust")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="simharness", description="A simulation-in-the-loop test harness for "
                                     "hierarchical 3D scene graph pipelines: generate apartments, render RGB-D "
                                     "datasets, build and score scene graphs, run the whole loop and check it "
                                     "against a baseline, evaluate LLM room polling.")
    parser.add_argument("--version", action="version", version=f"simharness {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    g = sub.add_parser("generate", help="generate a furnished apartment: scene.json, scene.glb and map.png",
                       description="Generate a furnished apartment with exact ground truth, or (with --stats) "
                                   "print statistics over many seeds and how they compare with real homes.")
    g.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    g.add_argument("--out", metavar="DIR", help="output folder (default out/seed-N)")
    g.add_argument("--no-map", action="store_true", help="skip the top-down PNG map")
    g.add_argument("--stats", action="store_true",
                   help="instead: generate --seeds (unverified) and print their statistics and the realism table "
                        "against the Stanford 3D Scene Graph homes, each figure beside its target")
    g.add_argument("--seeds", metavar="RANGE", help="seeds for --stats: N, N-M or a comma list (default 1-100)")
    g.add_argument("--stats-json", metavar="FILE", help="with --stats: also write the realism table as JSON")
    g.add_argument("--jobs", type=int, default=1, help="with --stats: worker processes (default 1)")
    _add_spec_options(g)
    g.set_defaults(func=cmd_generate)

    from sensors.camera import PRESETS as CAMERAS
    from sensors.noise import NOISE_PRESETS
    from simharness.sim.robot import RobotConfig

    r = sub.add_parser("render", help="render RGB-D along the robot's tours into a dataset folder",
                       description="Render an apartment (generated from --seed, or read from --scene) along one "
                                   "collision-free tour per floor into a dataset folder: rgb, depth, semantic, "
                                   "instance, poses.txt, intrinsics.json, and noisy variants when --noise asks.")
    r.add_argument("--seed", type=int, help="generate the apartment of this seed")
    r.add_argument("--scene", metavar="DIR", help="or read a scene folder (scene.json + scene.glb)")
    r.add_argument("--out", required=True, metavar="DATASET", help="the dataset folder to write")
    r.add_argument("--camera", default="femto-bolt", choices=sorted(CAMERAS), help="camera preset (default femto-bolt)")
    r.add_argument("--size", type=_size, metavar="WxH", help="resize the camera, e.g. 320x240 (field of view kept)")
    r.add_argument("--renderer", default="auto", choices=["auto", "egl", "osmesa", "tiny"],
                   help="render backend (default auto: the first that works, in that order)")
    r.add_argument("--noise", default="none", choices=sorted(NOISE_PRESETS), help="noise preset (default none)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--writer-threads", type=int, metavar="N",
                   help="threads that compress and write the PNGs while the next frame renders (default 2; 0 writes "
                        "in the render loop); the files are the same bytes whatever N")
    _add_rerun_option(r, "scene mesh, objects and rooms")
    r.add_argument("--force", action="store_true",
                   help="clear DATASET first when it holds a dataset of other settings (or anything else)")
    _add_dataclass_options(r.add_argument_group("robot"), RobotConfig, prefix="robot-")
    _add_spec_options(r)
    r.set_defaults(func=cmd_render)

    b = sub.add_parser("build", help="build the scene graph (all five layers) of a dataset folder",
                       description="Run the pipeline over a dataset folder: semantic TSDF mesh, places, objects, "
                                   "rooms, floors and the building (with object attributes, room labels by polling "
                                   "and floor descriptions when --llm is given); writes graph.json, mesh.ply and "
                                   "objects/*.ply.")
    b.add_argument("dataset", metavar="DATASET", help="a dataset folder (simharness render, or your robot's)")
    b.add_argument("--out", required=True, metavar="DIR", help="output folder")
    b.add_argument("--segmenter", metavar="NAME",
                   help="required (no default: a build names the oracle when it uses it): gt (oracle: the dataset's "
                        "ground-truth instance masks), detector (its simulated detections) or onnx:PATH")
    b.add_argument("--classes", metavar="NAME,NAME,...", help="class names of an ONNX model without metadata")
    b.add_argument("--descriptor", default="builtin", metavar="NAME", help="builtin or onnx:PATH (default builtin)")
    b.add_argument("--frame-stride", type=int, default=1, help="use every k-th frame (default 1)")
    b.add_argument("--noisy", action="store_true",
                   help="read the noisy variants (depth_noisy/, rgb_noisy/, poses_noisy.txt) where present")
    _add_room_options(b)
    _add_poses_option(b)
    b.add_argument("--llm", metavar="NAME",
                   help="LLM for object attributes, room labels and floor descriptions: prior, replay:PATH, "
                        "openai:MODEL, URL")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_rerun_option(b, "mesh, objects, rooms and graph edges")
    _add_llm_options(b)
    b.set_defaults(func=cmd_build)

    from simharness.evaluation.scoring import ScoreConfig

    sc = sub.add_parser("score", help="score a graph.json against the ground truth",
                        description="Score any pipeline's graph.json against scene.json, every layer it has: "
                                    "objects precision, recall, F1, splits, label accuracy, point-cloud error; mesh "
                                    "accuracy and completeness; places in free space; room segmentation precision "
                                    "and recall (Hydra's), room count, label accuracy and coverage (polling and "
                                    "direct), object-to-room parents; floors.")
    sc.add_argument("--gt", required=True, metavar="SCENE", help="scene.json (or its folder, with scene.glb)")
    sc.add_argument("--pred", required=True, metavar="FILE",
                    help="the prediction: graph.json, a Spark-DSG JSON (Hydra's) or an objects JSON")
    from simharness.interop.imports import PRED_FORMATS

    sc.add_argument("--pred-format", choices=list(PRED_FORMATS),
                    help="format of --pred (default: told from its content): " + "; ".join(
                        f"{f.name}: {f.description}" for f in PRED_FORMATS.values()).replace("%", "%%"))
    sc.add_argument("--label-map", metavar="FILE.json",
                    help="JSON object {their label: our category} applied to imported object and room labels")
    sc.add_argument("--dataset", metavar="DIR", help="the dataset the graph was built from (which objects were seen)")
    sc.add_argument("--out", metavar="FILE", help="write metrics.json here")
    _add_dataclass_options(sc.add_argument_group("matching"), ScoreConfig)
    sc.set_defaults(func=cmd_score)

    from simharness.run import RunConfig

    defaults = RunConfig()
    rn = sub.add_parser("run", help="the whole loop for one seed: generate, render, build, score, report",
                        description="Generate an apartment, render it, build its scene graph, score every layer and "
                                    "write OUT/report.md (metrics, room maps, confusion matrix, time per stage) and "
                                    "OUT/metrics.json, which `simharness check` compares with a baseline.")
    rn.add_argument("--seed", type=int, default=defaults.seed, help=f"apartment seed (default {defaults.seed})")
    rn.add_argument("--out", required=True, metavar="DIR", help="output folder")
    rn.add_argument("--preset", default=defaults.preset, choices=sorted(PRESETS),
                    help=f"apartment preset (default {defaults.preset})")
    rn.add_argument("--size", type=_size, default=defaults.size, metavar="WxH",
                    help="image size (default 320x240)")
    rn.add_argument("--camera", default=defaults.camera, choices=sorted(CAMERAS),
                    help=f"camera preset (default {defaults.camera})")
    rn.add_argument("--fps", type=float, default=defaults.fps, help=f"frames per second (default {defaults.fps:g})")
    rn.add_argument("--renderer", default="auto", choices=["auto", "egl", "osmesa", "tiny"],
                    help="render backend (default auto)")
    rn.add_argument("--noise", default="none", choices=sorted(NOISE_PRESETS), help="noise preset (default none)")
    rn.add_argument("--llm", default=defaults.llm, metavar="NAME",
                    help="oracle, prior, replay:PATH, openai:MODEL, an endpoint URL, or none (default prior)")
    rn.add_argument("--segmenter", metavar="NAME", help="override the segmenter (gt, detector, onnx:PATH)")
    _add_room_options(rn)
    _add_poses_option(rn)
    rn.add_argument("--resume", action="store_true",
                    help="go on with the earlier run in OUT: skip the stages it finished with these settings, redo "
                         "the others")
    rn.add_argument("--force", action="store_true", help="clear OUT first, whatever it holds")
    rn.add_argument("--max-llm-failures", type=float, default=defaults.max_llm_failures, metavar="SHARE",
                    help="exit 1 when more than this share of LLM calls failed after retries "
                         f"(default {defaults.max_llm_failures:g})")
    rn.add_argument("--queries", action="store_true",
                    help="also run the query study (semantic search and task queries, see eval-queries) on the "
                         "built graph beside the ground-truth graph: metrics.json queries, a section of report.md")
    rn.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_rerun_option(rn, "mesh, objects, rooms and graph edges")
    _add_llm_options(rn)
    rn.set_defaults(func=cmd_run)

    from simharness.suites import benchmark

    benchmark.add_parser(sub)

    from simharness.suites import sweep_cli

    sweep_cli.add_parser(sub)

    ck = sub.add_parser("check", help="compare metrics.json with a baseline; non-zero exit on regression",
                        description="Compare a metrics.json with a baseline metrics.json (or a sweep's summary.json "
                                    "with a baseline summary.json, cell by cell). Exits 1 and names every "
                                    "metric that got worse beyond its tolerance (or went missing), 0 otherwise.")
    ck.add_argument("metrics", metavar="METRICS", help="metrics.json of this run, or a sweep's summary.json")
    ck.add_argument("--baseline", required=True, metavar="FILE", help="the baseline metrics.json")
    ck.add_argument("--tolerance", action="append", metavar="X|KEY=X",
                    help="absolute tolerance for every metric (0.05) or one metric (rooms.precision=0.05); repeatable")
    ck.add_argument("--out", metavar="FILE", help="also write the comparison as JSON")
    ck.set_defaults(func=cmd_check)

    ex = sub.add_parser("export", help="export a graph.json to the Spark-DSG JSON format (Hydra's tools)",
                        description="Export graph.json to Spark-DSG JSON (needs the spark-dsg package). Floors, "
                                    "which Spark-DSG has no layer for, go into room and building metadata.")
    ex.add_argument("graph", metavar="GRAPH", help="graph.json")
    ex.add_argument("--spark", required=True, metavar="FILE.json", help="the Spark-DSG file to write")
    ex.set_defaults(func=cmd_export)

    from simharness.interop.datasets import DATASET_FORMATS
    from simharness.interop.ground_truth import GT_FORMATS

    ed = sub.add_parser("export-dataset", help="a dataset folder in the layout another pipeline reads",
                        description="Copy a dataset folder (simharness render) into the layout of another "
                                    "pipeline's loader, with its axis conventions and camera config: "
                                    + "; ".join(f"{f.name}: {f.description}" for f in DATASET_FORMATS.values()))
    ed.add_argument("dataset", metavar="DATASET", help="a dataset folder written by simharness render")
    ed.add_argument("--format", required=True, choices=list(DATASET_FORMATS), help="the layout to write")
    ed.add_argument("--out", required=True, metavar="DIR", help="a new (or empty) folder")
    ed.set_defaults(func=cmd_export_dataset)

    eg = sub.add_parser("export-gt", help="ground truth in the format of another tool's evaluator",
                        description="Write a scene's ground truth for another evaluator: "
                                    + "; ".join(f"{f.name}: {f.description}" for f in GT_FORMATS.values()))
    eg.add_argument("scene", metavar="SCENE_OR_DATASET", help="scene.json, its folder, or a dataset folder")
    eg.add_argument("--format", required=True, choices=list(GT_FORMATS), help="the evaluator's format")
    eg.add_argument("--out", required=True, metavar="FILE", help="the file to write (rooms.yaml, scene_info.json)")
    eg.set_defaults(func=cmd_export_gt)

    from simharness.evaluation.polling_study import EvalConfig

    e = sub.add_parser("eval-polling", help="the paper's room-polling study on rooms with known labels",
                       description="Direct room classification and polling against known labels: Table I, the "
                                   "accuracy-coverage curve, per-type and per-object accuracy, unlabeled rooms. "
                                   "Resumable: answers are cached in OUT/cache.")
    _add_room_source(e)
    e.add_argument("--llm", required=True, metavar="NAME",
                   help="oracle, prior, replay:PATH, openai:MODEL, or an OpenAI-compatible endpoint URL")
    e.add_argument("--out", metavar="DIR", help="output folder (default out/eval-polling-<backend>)")
    e.add_argument("--typical", metavar="TYPE,TYPE,...", help="fixed typical labels instead of selecting them")
    e.add_argument("--cache", metavar="DIR", help="response cache folder (default OUT/cache)")
    e.add_argument("--no-cache", action="store_true", help="send every request, store nothing")
    e.add_argument("--record", metavar="FILE", help="also record every answer into FILE, for --llm replay:FILE")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_dataclass_options(e.add_argument_group("study"), EvalConfig, skip=("typical",))
    _add_llm_options(e)
    e.set_defaults(func=cmd_eval_polling)

    from simharness.evaluation.queries.study import VARIANTS, QueryStudyConfig

    eq = sub.add_parser("eval-queries", help="the paper's semantic-search study: task queries over the scene graph",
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
    eq.add_argument("--preset", default="two-floor", choices=sorted(PRESETS), help="apartment preset (default two-floor)")
    eq.add_argument("--build", action="store_true",
                    help="with --seeds: also render and build each apartment (simharness run into OUT/built) and "
                         "search the built graph beside the ground-truth one")
    eq.add_argument("--size", type=_size, default=(160, 120), metavar="WxH", help="image size of --build (default 160x120)")
    eq.add_argument("--build-llm", default="prior", metavar="NAME",
                    help="LLM of the --build pipeline (object attributes, room labels), or none (default prior)")
    eq.add_argument("--llm", required=True, metavar="NAME",
                    help="the search model: oracle, prior, replay:PATH, openai:MODEL, or an OpenAI-compatible "
                         "endpoint URL")
    eq.add_argument("--variants", metavar="NAME,NAME,...", help=f"description variants (default all: {', '.join(VARIANTS)})")
    eq.add_argument("--out", metavar="DIR", help="output folder (default out/eval-queries-<backend>)")
    eq.add_argument("--cache", metavar="DIR", help="response cache folder (default OUT/cache)")
    eq.add_argument("--no-cache", action="store_true", help="send every request, store nothing")
    eq.add_argument("--record", metavar="FILE", help="also record every answer into FILE, for --llm replay:FILE")
    eq.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_dataclass_options(eq.add_argument_group("study"), QueryStudyConfig, skip=("variants",))
    _add_llm_options(eq)
    eq.set_defaults(func=cmd_eval_queries)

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
    _add_dataclass_options(s.add_argument_group("fault injection"), FaultConfig, prefix="fault-")
    _add_llm_options(s)
    s.set_defaults(func=cmd_mock_llm_serve)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ERRORS as e:
        print(f"simharness {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        # A path the user gave that cannot be read or written (a file where a folder goes, no
        # permission, a full disk): bad input, named, never 1, which says "regression".
        where = f" {e.filename}" if e.filename else ""
        print(f"simharness {args.command}: error:{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except Exception:
        # A bug of ours: its traceback helps the report, and 3 keeps it apart from 1 (a regression).
        import traceback

        traceback.print_exc()
        print(f"simharness {args.command}: internal error (a bug: please report it with the traceback above)",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
