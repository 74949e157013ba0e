"""Options many subcommands share, each declared once: ``--out``, ``--quiet``, ``--config``, the camera
and render options, the apartment (`add_scene_options`), the LLM backend options, ``--rerun``, seed
ranges; and the naming of a run's config on the command line (`run_naming`).

Every command that takes a part of a run's config composes it the same way (`run_config_from`):
the defaults of `simharness.run.RunConfig` (one default per setting, whatever the command), then the
settings of ``--config FILE``, then the options given on the command line.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from typing import Any

from scenes.spec import PRESETS, ApartmentSpec
from simharness.cli.options import Naming, add_config_options, choice, config_from, given, path, size
from simharness.configs import merge, nest, read_config_file
from simharness.errors import ConfigError, UsageError


#: Seeds one option may name: each is an apartment generated (and often rendered and built).
MAX_SEEDS = 100_000


def parse_seeds(text: str) -> list[int]:
    """``"7"``, ``"1-100"`` or ``"1,4,9-12"`` -> list of seeds (at most `MAX_SEEDS`)."""
    seeds: list[int] = []
    for part in text.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise UsageError(f"--seeds {text!r}: {part!r} is not N or N-M (e.g. 1-100 or 1,4,9-12)")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise UsageError(f"--seeds {text!r}: range {part!r} runs backwards")
        if len(seeds) + hi - lo + 1 > MAX_SEEDS:
            raise UsageError(f"--seeds {text!r}: more than {MAX_SEEDS} seeds")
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


def sensor_parent(base: Any) -> argparse.ArgumentParser:
    """A parent parser holding ``--camera``, ``--size``, ``--renderer`` and ``--noise``: the paths
    camera, size, render.renderer and render.noise of a run's config, with `base`'s as defaults."""
    from sensors.camera import PRESETS as CAMERAS
    from sensors.noise import NOISE_PRESETS, NOISE_SPEC_FORM

    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("camera and rendering")
    w, h = base.size
    g.add_argument("--camera", dest="cfg:camera", type=choice(sorted(CAMERAS)), default=argparse.SUPPRESS,
                   metavar="{" + ",".join(sorted(CAMERAS)) + "}", help=f"camera preset (default {base.camera})")
    g.add_argument("--size", dest="cfg:size", type=size, default=argparse.SUPPRESS, metavar="WxH",
                   help=f"image size, the camera's field of view kept (default {w}x{h})")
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


def llm_name(text: str) -> str | None:
    """An ``--llm`` value: a backend name, or ``none`` for no LLM."""
    return None if text == "none" else text


def run_naming(skip: tuple[str, ...] = (), helps: dict[str, str] | None = None) -> Naming:
    """How a run's config (`simharness.run.RunConfig`) is named on the command line: its fields flat, the
    render's and the build's flat (the robot's as ``--robot-*``, the LLM options' as ``--llm-*``), the
    build's parts dotted (``--objects.min-detection-rate``, ``--floors.gap``: the apartment's fields,
    `add_scene_options`, are plain ``--floors`` and ``--rooms``), and the older names of a few fields kept."""
    from sg_pipeline.poses import POSE_MODES
    from sg_pipeline.room_classification import CUES, METHODS
    from sg_pipeline.rooms import RULES

    return Naming(
        prefixes={"": "", "render": "", "render.robot": "robot-", "build": "", "llm_options": "llm-"},
        flags={"render.robot.fps": "--fps", "build.rooms.rule": "--rooms-rule", "explore.max_frames": "--max-frames",
               "explore.reference": "--reference", "explore.keep_dataset": "--keep-dataset",
               "build.annotation.method": "--room-method", "build.poses.mode": "--poses",
               "llm_options.hallucination_rate": "--hallucination-rate",
               "llm_options.malformed_rate": "--malformed-rate", "llm_options.hedge_rate": "--hedge-rate"},
        skip=(*SENSOR_PATHS, "render.seed", "scene", *skip),
        types={"llm": llm_name, "build.rooms.rule": choice(RULES),
               "build.annotation.method": choice(METHODS), "build.annotation.cues": choice(CUES),
               "build.poses.mode": choice(POSE_MODES)},
        metavars={"llm": "NAME", "build.segmenter": "NAME", "build.descriptor": "NAME", "max_llm_failures": "SHARE",
                  "frames": "tour|explore:POLICY"},
        helps=helps or {})


def add_run_options(p: argparse.ArgumentParser, base: Any, skip: tuple[str, ...] = (),
                    hidden: tuple[str, ...] = ()) -> None:
    """Every option of a run's config but the sensor parent's, defaults from `base`: the apartment's
    (`add_scene_options`) unless `skip` names ``scene``; those of the nested configs `hidden` names
    under ``--help-all`` only."""
    from simharness.run import RunConfig

    segmenter = ("auto (the default): the detector where the noise simulates detections, else the gt oracle; "
                 "or one of: " + segmenter_help())
    naming = dataclasses.replace(run_naming(("build.noisy", *skip), {"build.segmenter": segmenter}), hidden=hidden)
    add_config_options(p, RunConfig, base, naming)
    if "scene" not in skip:
        add_scene_options(p, base.scene)


def run_config_from(args: argparse.Namespace, base: Any) -> Any:
    """`base` (a `RunConfig`: the defaults, or `base_config`'s) with every run option given. The apartment
    options make its `SceneSource` (`scene_from`); a ``--scene`` folder given without ``--seed`` runs with
    the seed the scene was generated from. ``--objects.*`` start from the objects preset of the
    segmenter the run uses, so the other fields of that preset stay as they are."""
    from dataclasses import replace

    from simharness.run import objects_preset

    options = given(args)
    # All at once, each level replaced once: fields checked together (a robot's height and its camera's)
    # are checked as given, whatever their order on the command line.
    config = merge(base, nest({p: v for p, v in options.items() if not p.startswith(("build.objects.", "scene."))}), "")
    if hasattr(args, _PRESET):  # the command has the apartment options
        config = replace(config, scene=scene_from(args, config.scene))
        if "scene.folder" in options and "seed" not in options:
            config = replace(config, seed=config.scene.folder_seed())
    segmenter = config.pipeline().segmenter
    return config_from(args, config, "build.objects.", lambda parent, name: objects_preset(segmenter),
                       at="build.objects.")


def add_config_file_option(p: argparse.ArgumentParser, reads: str) -> None:
    """``--config FILE``: the settings to start from, which the options given apply on top of."""
    p.add_argument("--config", metavar="FILE",
                   help=f"start from the settings of FILE ({reads}, or a JSON or TOML table of settings: "
                        "docs/configuration.md); the options given apply on top")


#: What `base_config` reads, by a file's ``schema``: a run's config, or the parts of it a file records.
RUN_READS = "a run.json, scene.json or a dataset's render.json"


def base_config(args: argparse.Namespace, doc: dict | None = None) -> Any:
    """The `RunConfig` to apply the command line to: the defaults, with the settings of ``--config FILE``
    (`doc`: the file's table, where the command read it already) as `RUN_READS` says."""
    from simharness.run import RUN_SCHEMA, RunConfig

    if not getattr(args, "config", None):
        return RunConfig()
    doc = read_config_file(args.config) if doc is None else doc
    schema = doc.get("schema")
    if schema == "simharness.scene/1":
        doc = {"seed": doc.get("seed"), "scene": {"spec": doc.get("spec")}}
    elif schema == "simharness.render/1":
        doc = {"seed": doc.get("seed"), "camera": doc.get("camera"), "size": doc.get("size"),
               "render": {k: doc.get(k) for k in ("renderer", "noise", "robot")}}
    elif schema not in (None, RUN_SCHEMA):
        raise ConfigError(f"--config {args.config}: schema {schema!r} is not a file this command reads: {RUN_READS}")
    return RunConfig.from_dict(doc, args.config)


def segmenter_help() -> str:
    from sg_pipeline.segmentation.registry import SEGMENTERS

    return "; ".join(f"{e.spec} ({e.help})" for e in SEGMENTERS.values())


def build_config_from(args: argparse.Namespace, base: Any = None) -> Any:
    """`base` (a `BuildConfig`; None: none given) with the ``build.*`` options given, ``--objects.*`` as in
    `run_config_from`."""
    from sg_pipeline.build import BuildConfig
    from simharness.run import objects_preset

    paths = given(args, "build.")
    if base is None:
        if "segmenter" not in paths:
            # No default: the one backend that works on every simulated dataset is the ground-truth oracle,
            # and a build that uses an oracle must say so.
            raise UsageError(f"--segmenter is required, one of: {segmenter_help()}")
        base = BuildConfig(segmenter=paths["segmenter"])
    config = merge(base, nest({p: v for p, v in paths.items() if not p.startswith("objects.")}), "")
    return config_from(args, config, "build.objects.", lambda parent, name: objects_preset(parent.segmenter),
                       at="objects.")


def add_llm_options(p: argparse.ArgumentParser) -> None:
    """The `simharness.llm.backends.LLMOptions` options (``--llm-*``), as a group."""
    from simharness.llm.backends import LLMOptions

    add_config_options(p, LLMOptions, LLMOptions(), run_naming(), "LLM backend options", "llm_options.")


def llm_options_from(args: argparse.Namespace, base: Any = None):
    """`base` (`LLMOptions`; None: the defaults) with the ``--llm-*`` options given."""
    from simharness.llm.backends import LLMOptions

    return config_from(args, base or LLMOptions(), "llm_options.")


def _footprint(text: str) -> tuple[float, float]:
    m = re.fullmatch(r"\s*([\d.]+)\s*[xX,]\s*([\d.]+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxDEPTH in metres, e.g. 12x9")
    return float(m.group(1)), float(m.group(2))


#: The namespace key of ``--preset`` (the apartment options' own, apart from a study's ``--preset``).
_PRESET = "scene:preset"
#: The apartment's options: its spec's fields plain (``--floors``, ``--rooms``), its folder ``--scene``.
SCENE_NAMING = Naming(prefixes={"scene": "", "scene.spec": ""}, flags={"scene.folder": "--scene"},
                      skip=("scene.spec.seed",), types={"scene.spec.footprint": _footprint},
                      metavars={"scene.spec.program": "TYPE,TYPE,...", "scene.spec.footprint": "WxD",
                                "scene.folder": "DIR"})


def add_scene_options(p: argparse.ArgumentParser, base: Any = None, *, folder: bool = True) -> None:
    """The apartment's options, as one group: ``--preset``, one option per `ApartmentSpec` field but the
    seed, and (with `folder`) ``--scene DIR``, a scene made before; defaults from `base` (a
    `simharness.scene_source.SceneSource`). `scene_from` (or `run_config_from`) reads them."""
    from simharness.scene_source import SceneSource

    base = base or SceneSource()
    g = p.add_argument_group("apartment (spec fields left unset are drawn from the seed)")
    g.add_argument("--preset", dest=_PRESET, type=choice(sorted(PRESETS)), metavar="{" + ",".join(sorted(PRESETS)) + "}",
                   help="start from a named spec; the spec options override it")
    add_config_options(g, ApartmentSpec, base.spec, SCENE_NAMING, root="scene.spec.")
    if folder:
        add_config_options(g, SceneSource, base, Naming(
            SCENE_NAMING.prefixes, SCENE_NAMING.flags, ("scene.spec",), metavars=SCENE_NAMING.metavars, helps={
                "scene.folder": "or run on a scene made before: a folder written by `simharness generate` (or a "
                                "dataset folder); its seed is the run's unless --seed is given"}), root="scene.")


def scene_from(args: argparse.Namespace, base: Any) -> Any:
    """`base` (a `SceneSource`) with the apartment options given: ``--scene`` a folder, or ``--preset`` (else
    `base`'s spec) with the spec options on top. Giving rooms drops a program the base has, and the
    other way round; a folder takes no spec options."""
    from simharness.scene_source import SceneSource

    preset = getattr(args, _PRESET)
    overrides = given(args, "scene.spec.")
    folder = given(args, "scene.").get("folder")
    if folder is not None:
        if preset or overrides:
            spec_flags = [SCENE_NAMING.flag("scene.spec." + k) for k in overrides] + ["--preset"] * bool(preset)
            raise UsageError(f"--scene {folder} is a scene made before: {', '.join(spec_flags)} cannot change it "
                             f"(generate the apartment you want with those, or run without --scene)")
        return SceneSource(base.spec, folder)
    if not preset and not overrides:
        return base
    spec = PRESETS[preset].with_seed(base.spec.seed) if preset else base.spec
    # Empty program entries are kept, for ApartmentSpec to refuse: ",,kitchen,," is a typo, not a kitchen.
    if "program" in overrides and "rooms" not in overrides and spec.rooms is not None:
        overrides["rooms"] = None
    if "rooms" in overrides and "program" not in overrides and spec.program is not None:
        overrides["program"] = None
    return SceneSource(dataclasses.replace(spec, **overrides), None)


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


__all__ = ["QUIET", "RUN_READS", "SCENE_NAMING", "SENSOR_PATHS", "add_config_file_option", "add_llm_options",
           "add_rerun_option", "add_run_options", "add_scene_options", "base_config", "build_config_from", "llm_name",
           "llm_options_from", "out_parent", "parse_seeds", "record", "rerun_path", "run_config_from", "run_naming",
           "scene_from", "sensor_parent"]
