"""`run`: the whole loop for one seed: generate, render, build, score, report.

Layout of the output folder::

    scene/        scene.json, scene.glb, map.png (ground truth)
    dataset/      the RGB-D dataset (DESIGN.md format)
    graph/        graph.json, mesh.ply, objects/ (the pipeline's scene graph), timing.json
    cache/        LLM answers (a rerun asks nothing twice)
    metrics.json  every layer's scores (`simharness.scoring`)
    report.md     metrics, room maps, confusion matrix, time per stage
    run.json      the settings, and the time and settings key of each finished stage

Every file is written atomically and each stage records itself in run.json when it is done, so
with ``resume`` a rerun skips the finished stages whose settings have not changed (an interrupted
render is rendered again, not continued: its frames are cheap next to a wrong dataset).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from scenes.io import atomic_write
from scenes.model import Scene
from simharness.errors import UsageError
from simharness.llm_backends import LLMOptions

STAGES = ("generate", "render", "build", "score", "report")


@dataclass(frozen=True)
class RunConfig:
    """One run of the loop.

    Attributes
    ----------
    seed : int
        Seed of the apartment, the tours, the noise and the LLM mocks.
    preset : str
        Apartment spec preset: tiny, small, two-floor or large.
    size : (int, int)
        Image width and height in pixels.
    camera : str
        Camera preset (intrinsics scaled to `size`).
    fps : float
        Frames per second along the robot's tours.
    renderer : str
        auto, egl, osmesa or tiny.
    noise : str
        Noise preset; depth, colour and odometry noise feed the pipeline its noisy variants, a
        detector preset makes it segment with the simulated detections.
    llm : str or None
        LLM backend for object attributes, room labels and floor descriptions: oracle, prior,
        replay:PATH, openai:MODEL or an endpoint URL; None runs without an LLM.
    segmenter : str or None
        Overrides the segmenter the noise preset implies (gt, detector, onnx:PATH).
    rooms_rule : str
        persistence or plateau (`sg_pipeline.rooms.RoomsConfig.rule`).
    room_method : str
        polling or direct: which labels a room (the other is kept beside it).
    """

    seed: int = 1
    preset: str = "two-floor"
    size: tuple[int, int] = (320, 240)
    camera: str = "femto-bolt"
    fps: float = 1.0
    renderer: str = "auto"
    noise: str = "none"
    llm: str | None = "prior"
    segmenter: str | None = None
    rooms_rule: str = "persistence"
    room_method: str = "polling"


@dataclass
class RunResult:
    out: Path
    metrics: dict
    seconds: dict[str, float]
    skipped: tuple[str, ...] = ()
    build_seconds: dict[str, float] = field(default_factory=dict)
    llm: dict = field(default_factory=dict)


def _stage_keys(config: RunConfig) -> dict[str, str]:
    """Per stage, the settings its output depends on (a stage's key includes its inputs' keys)."""
    gen = {"seed": config.seed, "preset": config.preset}
    ren = {**gen, "size": list(config.size), "camera": config.camera, "fps": config.fps, "renderer": config.renderer,
           "noise": config.noise}
    bld = {**ren, "llm": config.llm, "segmenter": config.segmenter, "rooms_rule": config.rooms_rule,
           "room_method": config.room_method}
    keys = {"generate": gen, "render": ren, "build": bld, "score": bld, "report": bld}
    return {k: json.dumps(v, sort_keys=True) for k, v in keys.items()}


def build_config_for(config: RunConfig):
    """The pipeline settings a run uses."""
    from sensors.noise import noise_preset
    from sg_pipeline.build import BuildConfig
    from sg_pipeline.room_classification import RoomAnnotationConfig
    from sg_pipeline.rooms import RoomsConfig

    noise = noise_preset(config.noise)
    segmenter = config.segmenter or ("detector" if noise.detector is not None else "gt")
    noisy = any(x is not None for x in (noise.depth, noise.rgb, noise.odometry))
    return BuildConfig(segmenter=segmenter, noisy=noisy, rooms=RoomsConfig(rule=config.rooms_rule),
                       annotation=RoomAnnotationConfig(method=config.room_method))


def oracle_factory(scene: Scene):
    """The `oracle` mock for rooms: each predicted room answers as the true room it overlaps most."""
    from simharness.mocks import OracleLLM, RoomTruth
    from simharness.scoring import room_overlap

    gt = {r.id: r for r in scene.rooms}

    def make(graph):
        truth = {}
        for pred_id, gt_id in room_overlap(scene, graph).best_gt().items():
            if gt_id is not None:
                r = gt[gt_id]
                truth[pred_id] = RoomTruth(r.label, r.description or f"A {r.label.replace('_', ' ')}.")
        return OracleLLM(truth)

    return make


def run(config: RunConfig, out: str | os.PathLike, *, resume: bool = False, llm_options: LLMOptions = LLMOptions(),
        progress: Callable[[str, int], Callable[[int], None]] | None = None,
        log: Callable[[str], None] | None = None) -> RunResult:
    """Run every stage into `out` (see the module docstring) and return the metrics and timings."""
    from scenes import generate, read_scene
    from scenes.io import write_scene
    from scenes.spec import preset
    from scenes.topdown import write_map
    from sensors.camera import camera
    from sg_pipeline.build import build
    from sg_pipeline.llm.cache import CachedLLM
    from simharness.llm_backends import make_llm
    from simharness.render_dataset import RenderConfig, render_dataset
    from simharness.robot import RobotConfig
    from simharness.run_report import write_report
    from simharness.scoring import score

    say = log or (lambda s: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = _stage_keys(config)
    state_path = out / "run.json"
    done = _read_state(state_path).get("stages", {}) if resume else {}
    seconds: dict[str, float] = {}
    skipped = []

    def fresh(stage: str, *paths: Path) -> bool:
        ok = resume and done.get(stage, {}).get("key") == keys[stage] and all(p.exists() for p in paths)
        if ok:
            skipped.append(stage)
            seconds[stage] = float(done[stage]["seconds"])
            say(f"{stage}: done before with the same settings, skipped")
        return ok

    def finish(stage: str, t0: float) -> None:
        seconds[stage] = time.perf_counter() - t0
        done[stage] = {"key": keys[stage], "seconds": round(seconds[stage], 3)}
        # A later stage's record is stale once an earlier one reran.
        for later in STAGES[STAGES.index(stage) + 1:]:
            done.pop(later, None)
        _write_state(state_path, config, done)

    scene_dir, data_dir, graph_dir = out / "scene", out / "dataset", out / "graph"
    spec = preset(config.preset, seed=config.seed)
    if fresh("generate", scene_dir / "scene.json", scene_dir / "scene.glb"):
        scene = read_scene(scene_dir)
    else:
        t0 = time.perf_counter()
        scene = generate(spec)
        write_scene(scene, scene_dir)
        write_map(scene, scene_dir / "map.png")
        # Go on with the scene as written (float32 meshes in scene.glb): render and score see the same
        # truth as `simharness score --gt scene.json` and a resumed run, so their metrics are the same.
        scene = read_scene(scene_dir)
        finish("generate", t0)
        say(f"generate: {len(scene.floors)} floors, {len(scene.rooms)} rooms, {len(scene.objects)} objects "
            f"({seconds['generate']:.1f} s)")
    if not fresh("render", data_dir / "render.json", data_dir / "poses.txt"):
        t0 = time.perf_counter()
        intr = camera(config.camera, tuple(config.size))
        rc = RenderConfig(renderer=config.renderer, noise=config.noise, seed=config.seed,
                          robot=RobotConfig(fps=config.fps))
        summary = render_dataset(scene, data_dir, intr, rc, progress=progress)
        finish("render", t0)
        say(f"render: {summary.frames} frames with {summary.renderer} at {intr.width}x{intr.height} "
            f"({seconds['render']:.1f} s)")
    bc = build_config_for(config)
    llm_info: dict = {}
    build_seconds = {}
    if not fresh("build", graph_dir / "graph.json"):
        t0 = time.perf_counter()
        llm = room_llm = cached = None
        if config.llm == "oracle":
            room_llm = oracle_factory(scene)
        elif config.llm:
            cached = CachedLLM(make_llm(config.llm, llm_options), out / "cache")
            llm = cached
        result = build(data_dir, graph_dir, bc, llm, room_llm=room_llm, progress=progress)
        build_seconds = {k: round(v, 3) for k, v in result.seconds.items()}
        if cached is not None:
            llm_info = {"backend": cached.name, "cached": cached.stats.hits, "sent": cached.stats.misses}
        finish("build", t0)
        say(f"build: {result.objects} objects, {result.places} places, {result.rooms} rooms, {result.floors} "
            f"floors from {result.frames} frames ({seconds['build']:.1f} s)")
    t0 = time.perf_counter()
    if fresh("score", out / "metrics.json"):
        metrics = json.loads((out / "metrics.json").read_text())
    else:
        metrics = score(scene, graph_dir / "graph.json", data_dir)
        atomic_write(out / "metrics.json", (json.dumps(metrics, indent=1) + "\n").encode())
        finish("score", t0)
    if not build_seconds:
        timing = graph_dir / "timing.json"
        build_seconds = json.loads(timing.read_text()).get("seconds", {}) if timing.exists() else {}
    t0 = time.perf_counter()
    # The report is always rewritten: it shows this run's timings (its own is in run.json).
    write_report(out, scene, graph_dir / "graph.json", metrics, config, dict(seconds), build_seconds, llm_info,
                 tuple(skipped))
    finish("report", t0)
    return RunResult(out, metrics, seconds, tuple(skipped), build_seconds, llm_info)


def _read_state(path: Path) -> dict:
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise UsageError(f"{path} is not JSON ({e}): remove it or run without --resume") from None
    if doc.get("schema") != "simharness.run/1":
        raise UsageError(f"{path}: schema {doc.get('schema')!r} is not 'simharness.run/1'; remove it or run "
                         f"without --resume")
    return doc


def _write_state(path: Path, config: RunConfig, done: dict) -> None:
    doc = {"schema": "simharness.run/1", "config": asdict(config), "stages": done}
    atomic_write(path, (json.dumps(doc, indent=1) + "\n").encode())
