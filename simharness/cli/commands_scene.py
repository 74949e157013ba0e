"""The subcommands that make scenes and datasets: `generate` and `render`."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from simharness.cli.common import (QUIET, add_rerun_option, add_spec_options, out_parent, parse_seeds, record,
                                   rerun_path, sensor_parent, spec_from)
from simharness.cli.options import Naming, add_config_options, config_from, given, path
from simharness.errors import UsageError


def add_parsers(sub) -> None:
    _add_generate(sub)
    _add_render(sub)


def _add_generate(sub) -> None:
    g = sub.add_parser("generate", help="generate a furnished apartment: scene.json, scene.glb and map.png",
                       parents=[out_parent("output folder (default out/seed-N)", required=False)],
                       description="Generate a furnished apartment with exact ground truth, or (with --stats) "
                                   "print statistics over many seeds and how they compare with real homes.")
    g.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    g.add_argument("--no-map", action="store_true", help="skip the top-down PNG map")
    g.add_argument("--stats", action="store_true",
                   help="instead: generate --seeds (unverified) and print their statistics and the realism table "
                        "against the Stanford 3D Scene Graph homes, each figure beside its target")
    g.add_argument("--seeds", metavar="RANGE", help="seeds for --stats: N, N-M or a comma list (default 1-100)")
    g.add_argument("--stats-json", type=path, metavar="FILE", help="with --stats: also write the realism table as JSON")
    g.add_argument("--jobs", type=int, default=1, help="with --stats: worker processes (default 1)")
    add_spec_options(g)
    g.set_defaults(func=cmd_generate)


def cmd_generate(args: argparse.Namespace) -> int:
    from scenes.apartment import generate
    from scenes.io import write_scene

    if args.stats:
        return _generate_stats(args)
    if args.seeds or args.stats_json:
        flag = "--seeds" if args.seeds else "--stats-json"
        raise UsageError(f"{flag} goes with --stats; to write one apartment give --seed N")
    spec = spec_from(args, args.seed)
    out = Path(args.out or f"out/seed-{args.seed}")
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
    for name, path in paths.items():
        print(f"wrote {path}")
    return 0


def _generate_stats(args: argparse.Namespace) -> int:
    from scenes.io import atomic_write
    from scenes.stats import format_realism, format_stats, gather, realism, realism_json
    from simharness.cli.progress import stage

    seeds = parse_seeds(args.seeds or "1-100")
    if args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: must be 1 or more")
    out = Path(args.stats_json).absolute() if args.stats_json else None
    if out is not None and not out.parent.is_dir():
        raise UsageError(f"--stats-json {args.stats_json}: folder {out.parent} does not exist")
    specs = [spec_from(args, seed) for seed in seeds]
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


#: The render options of `render` and `benchmark`: the robot's as ``--robot-*`` (the sensor parent
#: declares the renderer and the noise; each dataset takes its seed from its scene).
RENDER_NAMING = Naming(prefixes={"render": "", "render.robot": "robot-"},
                       skip=("render.seed", "render.renderer", "render.noise"))
#: --size's help where a command's default is the camera's own size.
RESIZE_HELP = "resize the camera, e.g. 320x240 (field of view kept; default the preset's own size)"


def add_render_options(p: argparse.ArgumentParser) -> None:
    """The robot options of a `RenderConfig` (``--robot-*``), as a group."""
    from simharness.sim.render_dataset import RenderConfig

    add_config_options(p, RenderConfig, RenderConfig(), RENDER_NAMING, "robot", "render.")


def render_inputs(args: argparse.Namespace, seed: int):
    """(intrinsics, `RenderConfig` seeded with `seed`) from the sensor and render options, checked."""
    from sensors.camera import camera
    from sensors.noise import noise_preset
    from simharness.sim.render_dataset import RenderConfig

    top = given(args)
    intrinsics = camera(top.get("camera", "femto-bolt"), top.get("size"))
    config = config_from(args, RenderConfig(seed=seed), "render.")
    noise_preset(config.noise)  # a bad preset or spec item is named here, not after the scene is made
    return intrinsics, config


def _add_render(sub) -> None:
    from simharness.run import RunConfig

    r = sub.add_parser("render", help="render RGB-D along the robot's tours into a dataset folder",
                       parents=[out_parent("the dataset folder to write", metavar="DATASET"),
                                sensor_parent(RunConfig(), RESIZE_HELP), QUIET],
                       description="Render an apartment (generated from --seed, or read from --scene) along one "
                                   "collision-free tour per floor into a dataset folder: rgb, depth, semantic, "
                                   "instance, poses.txt, intrinsics.json, and noisy variants when --noise asks.")
    r.add_argument("--seed", type=int, help="generate the apartment of this seed")
    r.add_argument("--scene", metavar="DIR", help="or read a scene folder (scene.json + scene.glb)")
    r.add_argument("--writer-threads", type=int, metavar="N",
                   help="threads that compress and write the PNGs while the next frame renders (default 2; 0 writes "
                        "in the render loop); the files are the same bytes whatever N")
    add_rerun_option(r, "scene mesh, objects and rooms")
    r.add_argument("--force", action="store_true",
                   help="clear DATASET first when it holds a dataset of other settings (or anything else)")
    add_render_options(r)
    add_spec_options(r)
    r.set_defaults(func=cmd_render)


def cmd_render(args: argparse.Namespace) -> int:
    from scenes import generate, read_scene
    from simharness.cli.progress import stage
    from simharness.sim.render_dataset import render_dataset

    if (args.seed is None) == (args.scene is None):
        raise UsageError("give exactly one of --seed N (generate an apartment) or --scene DIR (a scene folder)")
    rrd = rerun_path(args)
    intrinsics, config = render_inputs(args, 0)  # checked before the scene is generated or read
    scene = read_scene(args.scene) if args.scene else generate(spec_from(args, args.seed))
    config = dataclasses.replace(config, seed=scene.seed)
    threads = {} if args.writer_threads is None else {"writer_threads": args.writer_threads}
    summary = render_dataset(scene, args.out, intrinsics, config, progress=None if args.quiet else stage,
                             force=args.force, **threads)
    print(f"rendered {summary.frames} frames of seed {scene.seed} with {summary.renderer} at "
          f"{intrinsics.width}x{intrinsics.height} ({intrinsics.name}), noise {config.noise}")
    for seg in summary.segments:
        print(f"  floor {seg['floor']}: frames {seg['first']}-{seg['first'] + seg['count'] - 1}, "
              f"rooms {', '.join(seg['rooms'])}")
    print(f"wrote {summary.out}")
    record(rrd, scene=scene, dataset=summary.out)
    return 0
