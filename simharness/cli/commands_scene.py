"""The subcommands that make scenes and datasets: `generate` and `render`."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from simharness.cli.common import (QUIET, RUN_READS, add_config_file_option, add_rerun_option, add_scene_options,
                                   base_config, out_parent, parse_seeds, record, rerun_path, run_config_from,
                                   sensor_parent)
from simharness.cli.options import Naming, add_config_options, given, path, whole
from simharness.errors import UsageError, check_range


def add_parsers(sub) -> None:
    _add_generate(sub)
    _add_render(sub)


def _add_seed(p: argparse.ArgumentParser, what: str) -> None:
    """``--seed``: the run config's seed (one default for every command)."""
    from simharness.run import RunConfig

    p.add_argument("--seed", dest="cfg:seed", type=whole, default=argparse.SUPPRESS, metavar="N",
                   help=f"{what} (default {RunConfig().seed})")


def _add_generate(sub) -> None:
    g = sub.add_parser("generate", help="generate a furnished apartment: scene.json, scene.glb and map.png",
                       parents=[out_parent("output folder (default out/seed-N)", required=False)],
                       description="Generate a furnished apartment with exact ground truth, or (with --stats) "
                                   "print statistics over many seeds and how they compare with real homes.")
    _add_seed(g, "seed of every random choice")
    g.add_argument("--no-map", action="store_true", help="skip the top-down PNG map")
    g.add_argument("--stats", action="store_true",
                   help="instead: generate --seeds (unverified) and print their statistics and the realism table "
                        "against the Stanford 3D Scene Graph homes, each figure beside its target")
    g.add_argument("--seeds", metavar="RANGE", help="seeds for --stats: N, N-M or a comma list (default 1-100)")
    g.add_argument("--stats-json", type=path, metavar="FILE", help="with --stats: also write the realism table as JSON")
    g.add_argument("--jobs", type=int, default=1, help="with --stats: worker processes (default 1)")
    add_config_file_option(g, "a run.json or a scene.json (their seed and apartment spec)")
    add_scene_options(g, folder=False)
    g.set_defaults(func=cmd_generate)


def cmd_generate(args: argparse.Namespace) -> int:
    from scenes.apartment import generate
    from scenes.io import write_scene

    if args.stats:
        return _generate_stats(args)
    if args.seeds or args.stats_json:
        flag = "--seeds" if args.seeds else "--stats-json"
        raise UsageError(f"{flag} goes with --stats; to write one apartment give --seed N")
    spec = run_config_from(args, base_config(args)).spec()
    out = Path(args.out or f"out/seed-{spec.seed}")
    t0 = time.perf_counter()
    scene = generate(spec)
    elapsed = time.perf_counter() - t0
    paths = write_scene(scene, out)
    if args.no_map:
        (out / "map.png").unlink(missing_ok=True)  # an earlier scene's map must not lie beside this one
    else:
        from scenes.topdown import write_map

        paths["map.png"] = out / "map.png"
        write_map(scene, paths["map.png"])
    floors = len(scene.floors)
    print(f"seed {spec.seed}: {floors} floor{'s' * (floors > 1)}, {len(scene.rooms)} rooms, "
          f"{len(scene.objects)} objects, {len(scene.doors)} doors (generated and verified in {elapsed:.2f} s)")
    for r in scene.rooms:
        n = sum(o.room == r.id for o in scene.objects)
        print(f"  {r.id:>4} {r.floor} {' + '.join(r.labels):<30} {r.area:5.1f} m^2  {n:2d} objects")
    for written in paths.values():
        print(f"wrote {written}")
    return 0


def _generate_stats(args: argparse.Namespace) -> int:
    from scenes.io import atomic_write
    from scenes.stats import format_realism, format_stats, gather, realism, realism_json
    from simharness.cli.progress import stage

    seeds = parse_seeds(args.seeds or "1-100")
    check_range("--jobs", args.jobs, 1, 256, integer=True)  # worker processes
    out = Path(args.stats_json).absolute() if args.stats_json else None
    if out is not None and not out.parent.is_dir():
        raise UsageError(f"--stats-json {args.stats_json}: folder {out.parent} does not exist")
    spec = run_config_from(args, base_config(args)).spec()
    specs = [spec.with_seed(seed) for seed in seeds]
    t0 = time.perf_counter()

    tick = stage("generate", len(specs))

    def progress(k: int, n: int) -> None:
        tick(k - tick.done)
        if k == n:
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


#: The render options of `render` and `benchmark`: the robot's as ``--robot-*`` and its frame rate ``--fps``,
#: as `run` names them (the sensor parent declares the renderer and the noise; the seed is the run's).
RENDER_NAMING = Naming(prefixes={"render": "", "render.robot": "robot-"}, flags={"render.robot.fps": "--fps"},
                       skip=("render.seed", "render.renderer", "render.noise"))


def add_render_options(p: argparse.ArgumentParser) -> None:
    """The robot options of a run's `RenderConfig` (``--robot-*``, ``--fps``), as a group."""
    from simharness.run import RunConfig
    from simharness.sim.render_dataset import RenderConfig

    add_config_options(p, RenderConfig, RunConfig().render, RENDER_NAMING, "robot", "render.")


def _add_render(sub) -> None:
    from simharness.run import RunConfig

    r = sub.add_parser("render", help="render RGB-D along the robot's tours into a dataset folder",
                       parents=[out_parent("the dataset folder to write", metavar="DATASET"),
                                sensor_parent(RunConfig()), QUIET],
                       description="Render an apartment (generated from --seed, or read from --scene) along one "
                                   "collision-free tour per floor into a dataset folder: rgb, depth, semantic, "
                                   "instance, poses.txt, intrinsics.json, and noisy variants when --noise asks. "
                                   "The defaults are a run's: this is the dataset `run` renders with the same "
                                   "options.")
    _add_seed(r, "seed of the apartment (unless --scene gives one), the tours and the noise")
    r.add_argument("--writer-threads", type=int, metavar="N",
                   help="threads that compress and write the PNGs while the next frame renders (default: a run's "
                        "thread count, 2 unless SIMHARNESS_THREADS sets it; 0 writes in the render loop); the files "
                        "are the same bytes whatever N")
    add_rerun_option(r, "scene mesh, objects and rooms")
    r.add_argument("--force", action="store_true",
                   help="clear DATASET first when it holds a dataset of other settings (or anything else)")
    add_config_file_option(r, RUN_READS)
    add_render_options(r)
    add_scene_options(r, RunConfig().scene)
    r.set_defaults(func=cmd_render)


def cmd_render(args: argparse.Namespace) -> int:
    from scenes import generate, read_scene
    from simharness.cli.progress import stage
    from simharness.sim.render_dataset import render_dataset, writer_threads_for

    if not args.config and not {"seed", "scene.folder"} & set(given(args)):
        raise UsageError("give --seed N (generate an apartment), --scene DIR (a scene folder) or --config FILE")
    rrd = rerun_path(args)
    config = run_config_from(args, base_config(args))  # checked before the scene is generated or read
    scene = read_scene(config.scene.folder) if config.scene.folder else generate(config.spec())
    intrinsics = config.intrinsics()
    # The thread count of a run with these settings (SIMHARNESS_THREADS sets its default), unless given.
    writers = writer_threads_for(config.threads) if args.writer_threads is None else args.writer_threads
    summary = render_dataset(scene, args.out, intrinsics, config.render, progress=None if args.quiet else stage,
                             force=args.force, writer_threads=writers, bake_threads=config.threads)
    print(f"rendered {summary.frames} frames of seed {scene.seed} with {summary.renderer} at "
          f"{intrinsics.width}x{intrinsics.height} ({intrinsics.name}), noise {config.render.noise}")
    for seg in summary.segments:
        print(f"  floor {seg['floor']}: frames {seg['first']}-{seg['first'] + seg['count'] - 1}, "
              f"rooms {', '.join(seg['rooms'])}")
    print(f"wrote {summary.out}")
    record(rrd, scene=scene, dataset=summary.out)
    return 0
