"""Options many subcommands share, each declared once: ``--out``, ``--quiet``, the camera and render
options, the apartment spec, the LLM backend options, ``--rerun``, seed ranges; and the naming of
a run's config on the command line (`RUN_NAMING`)."""

from __future__ import annotations

import argparse
import dataclasses
import re
from typing import Any

from scenes.spec import PRESETS, ApartmentSpec
from simharness.cli.options import Naming, add_config_options, choice, config_from, given, path, size
from simharness.configs import replace_at
from simharness.errors import UsageError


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


def out_parent(what: str, *, required: bool = True, metavar: str = "DIR") -> argparse.ArgumentParser:
    """A parent parser holding ``--out`` (what the command writes there: `what`)."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--out", type=path, required=required, metavar=metavar, help=what)
    return p


def _quiet_parent() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--quiet", action="store_true", help="no progress bars or per-item lines")
    return p


#: The parent parser holding ``--quiet``.
QUIET = _quiet_parent()


def _renderers() -> tuple[str, ...]:
    from sensors.render.registry import RENDERER_NAMES

    return RENDERER_NAMES


def sensor_parent(base: Any, size_help: str | None = None) -> argparse.ArgumentParser:
    """A parent parser holding ``--camera``, ``--size``, ``--renderer`` and ``--noise``: the paths
    camera, size, render.renderer and render.noise of a run's config, with `base`'s as defaults
    (`size_help` where the size has another default than `base`'s)."""
    from sensors.camera import PRESETS as CAMERAS
    from sensors.noise import NOISE_PRESETS, NOISE_SPEC_FORM

    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("camera and rendering")
    w, h = base.size
    g.add_argument("--camera", dest="cfg:camera", type=choice(sorted(CAMERAS)), default=argparse.SUPPRESS,
                   metavar="{" + ",".join(sorted(CAMERAS)) + "}", help=f"camera preset (default {base.camera})")
    g.add_argument("--size", dest="cfg:size", type=size, default=argparse.SUPPRESS, metavar="WxH",
                   help=size_help or f"image size, the camera's field of view kept (default {w}x{h})")
    g.add_argument("--renderer", dest="cfg:render.renderer", type=choice(_renderers()), default=argparse.SUPPRESS,
                   metavar="{" + ",".join(_renderers()) + "}",
                   help=f"render backend; auto: the first that works, in that order (default {base.render.renderer})")
    # A noise spec is checked where its config is made (RunConfig; `render_inputs`), before any work.
    g.add_argument("--noise", dest="cfg:render.noise", default=argparse.SUPPRESS, metavar="SPEC",
                   help=f"noise preset ({', '.join(sorted(NOISE_PRESETS))}) or spec: {NOISE_SPEC_FORM} "
                        f"(default {base.render.noise})")
    return p


#: Paths the sensor parent declares: the generated options skip them.
SENSOR_PATHS = ("camera", "size", "render.renderer", "render.noise")


def _llm_name(text: str) -> str | None:
    return None if text == "none" else text


def run_naming(skip: tuple[str, ...] = (), helps: dict[str, str] | None = None) -> Naming:
    """How a run's config (`simharness.run.RunConfig`) is named on the command line: its fields flat, the
    render's and the build's flat (the robot's as ``--robot-*``, the LLM options' as ``--llm-*``), the
    build's parts dotted (``--objects.min-detection-rate``), and the older names of a few fields kept."""
    from sg_pipeline.poses import POSE_MODES
    from sg_pipeline.room_classification import METHODS
    from sg_pipeline.rooms import RULES

    return Naming(
        prefixes={"": "", "render": "", "render.robot": "robot-", "build": "", "llm_options": "llm-"},
        flags={"render.robot.fps": "--fps", "build.rooms.rule": "--rooms-rule",
               "build.annotation.method": "--room-method", "build.poses.mode": "--poses",
               "llm_options.hallucination_rate": "--hallucination-rate",
               "llm_options.malformed_rate": "--malformed-rate"},
        skip=(*SENSOR_PATHS, "render.seed", *skip),
        types={"preset": choice(sorted(PRESETS)), "llm": _llm_name, "build.rooms.rule": choice(RULES),
               "build.annotation.method": choice(METHODS), "build.poses.mode": choice(POSE_MODES)},
        metavars={"llm": "NAME", "build.segmenter": "NAME", "build.descriptor": "NAME", "max_llm_failures": "SHARE"},
        helps=helps or {})


def add_run_options(p: argparse.ArgumentParser, base: Any, skip: tuple[str, ...] = ()) -> None:
    """Every option of a run's config but the sensor parent's, defaults from `base`."""
    from simharness.run import RunConfig

    segmenter = ("auto (the default): the detector where the noise simulates detections, else the gt oracle; "
                 "or one of: " + segmenter_help())
    add_config_options(p, RunConfig, base, run_naming(("build.noisy", *skip), {"build.segmenter": segmenter}))


def objects_preset(segmenter: str):
    """The objects config a build with `segmenter` uses when it names none (`sg_pipeline.build.Pipeline`)."""
    from sg_pipeline.objects import OBJECTS_PRESETS

    return OBJECTS_PRESETS["gt" if segmenter == "gt" else "detector"]


def run_config_from(args: argparse.Namespace, base: Any) -> Any:
    """`base` (a `RunConfig`) with every run option given. ``--objects.*`` start from the objects preset
    of the segmenter the run uses, so the other fields of that preset stay as they are."""
    config = base
    for path, value in given(args).items():
        if not path.startswith("build.objects."):
            config = replace_at(config, path, value)
    segmenter = config.pipeline().segmenter
    return config_from(args, config, "build.objects.", lambda parent, name: objects_preset(segmenter),
                       at="build.objects.")


def segmenter_help() -> str:
    from sg_pipeline.segmentation.registry import SEGMENTERS

    return "; ".join(f"{e.spec} ({e.help})" for e in SEGMENTERS.values())


def build_config_from(args: argparse.Namespace) -> Any:
    """The `BuildConfig` of the ``build.*`` options given, ``--objects.*`` as in `run_config_from`."""
    from sg_pipeline.build import BuildConfig

    paths = given(args, "build.")
    if "segmenter" not in paths:
        # No default: the one backend that works on every simulated dataset is the ground-truth oracle,
        # and a build that uses an oracle must say so.
        raise UsageError(f"--segmenter is required, one of: {segmenter_help()}")
    config = BuildConfig(segmenter=paths.pop("segmenter"))
    for path, value in paths.items():
        if not path.startswith("objects."):
            config = replace_at(config, path, value)
    return config_from(args, config, "build.objects.", lambda parent, name: objects_preset(parent.segmenter),
                       at="objects.")


def add_llm_options(p: argparse.ArgumentParser) -> None:
    """The `simharness.llm.backends.LLMOptions` options (``--llm-*``), as a group."""
    from simharness.llm.backends import LLMOptions

    add_config_options(p, LLMOptions, LLMOptions(), run_naming(), "LLM backend options", "llm_options.")


def llm_options_from(args: argparse.Namespace):
    from simharness.llm.backends import LLMOptions

    return config_from(args, LLMOptions(), "llm_options.")


def _footprint(text: str) -> tuple[float, float]:
    m = re.fullmatch(r"\s*([\d.]+)\s*[xX,]\s*([\d.]+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxDEPTH in metres, e.g. 12x9")
    return float(m.group(1)), float(m.group(2))


def add_spec_options(p: argparse.ArgumentParser) -> None:
    """``--preset`` and one option per `ApartmentSpec` field but the seed."""
    naming = Naming(prefixes={"spec": ""}, skip=("spec.seed",), types={"spec.footprint": _footprint},
                    metavars={"spec.program": "TYPE,TYPE,...", "spec.footprint": "WxD"})
    g = p.add_argument_group("apartment spec (unset fields are drawn from the seed)")
    g.add_argument("--preset", type=choice(sorted(PRESETS)), metavar="{" + ",".join(sorted(PRESETS)) + "}",
                   help="start from a named spec; other options override it")
    add_config_options(g, ApartmentSpec, ApartmentSpec(), naming, root="spec.")


def spec_from(args: argparse.Namespace, seed: int) -> ApartmentSpec:
    """The spec of `seed`: the preset (or the default spec) with the spec options given."""
    base = PRESETS[args.preset] if args.preset else ApartmentSpec()
    overrides = given(args, "spec.")
    # Empty program entries are kept, for ApartmentSpec to refuse: ",,kitchen,," is a typo, not a kitchen.
    if "program" in overrides and base.rooms is not None:
        overrides["rooms"] = None
    if "rooms" in overrides and base.program is not None:
        overrides["program"] = None
    return dataclasses.replace(base, seed=seed, **overrides)


def add_rerun_option(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--rerun", type=path, metavar="FILE.rrd",
                   help=f"also write a rerun recording of the frames, depth, poses, camera path and {what}; "
                        "view it with `rerun FILE.rrd` (needs the [rerun] extra)")


def rerun_path(args: argparse.Namespace):
    """--rerun FILE.rrd checked (suffix, rerun SDK installed) before the work; None without it."""
    if not getattr(args, "rerun", None):
        return None
    from simharness.interop.recording import check_rrd_path

    return check_rrd_path(args.rerun)


def record(rrd, **inputs) -> None:
    if rrd is None:
        return
    from simharness.interop.recording import write_recording

    rec = write_recording(rrd, **inputs)
    print(f"wrote {rec.path}: rerun recording of {rec.frames} frames and {len(rec.entities)} entities "
          f"(open it with: rerun {rec.path})")


__all__ = ["QUIET", "SENSOR_PATHS", "add_llm_options", "add_rerun_option", "add_run_options", "add_spec_options",
           "build_config_from", "llm_options_from", "objects_preset", "out_parent", "parse_seeds", "record", "rerun_path", "run_config_from",
           "run_naming", "sensor_parent", "spec_from"]
