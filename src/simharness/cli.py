"""The `simharness` command line. Options are built from the config dataclasses, whose field
docstrings become the help text, so the CLI and the code never disagree."""

from __future__ import annotations

import argparse
import dataclasses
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
    return tuple(p.strip() for p in text.split(",") if p.strip())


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
        from scenes.stats import SceneStats, format_stats

        seeds = parse_seeds(args.seeds or "1-100")
        stats = SceneStats()
        t0 = time.perf_counter()
        for seed in seeds:
            stats.add(generate(_spec_from(args, seed)))
        print(format_stats(stats))
        print(f"\n{len(seeds)} apartments in {time.perf_counter() - t0:.1f} s")
        return 0
    if args.seeds:
        raise UsageError("--seeds goes with --stats; to write one apartment give --seed N")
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="simharness", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"simharness {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    g = sub.add_parser("generate", help="generate a furnished apartment: scene.json, scene.glb and map.png",
                       description="Generate a furnished apartment with exact ground truth, or (with --stats) "
                                   "print statistics over many seeds.")
    g.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    g.add_argument("--out", metavar="DIR", help="output folder (default out/seed-N)")
    g.add_argument("--no-map", action="store_true", help="skip the top-down PNG map")
    g.add_argument("--stats", action="store_true", help="print room and object statistics over --seeds instead")
    g.add_argument("--seeds", metavar="RANGE", help="seeds for --stats: N, N-M or a comma list (default 1-100)")
    _add_spec_options(g)
    g.set_defaults(func=cmd_generate)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ERRORS as e:
        print(f"simharness {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
