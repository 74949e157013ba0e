"""`run`: the whole loop for one seed: generate, render, build, score, report.

Layout of the output folder::

    scene/        scene.json, scene.glb, map.png (ground truth)
    dataset/      the RGB-D dataset (DESIGN.md format)
    graph/        graph.json, mesh.ply, objects/ (the pipeline's scene graph), timing.json
    cache/        LLM answers (a rerun asks nothing twice)
    metrics.json  every layer's scores (`simharness.evaluation.scoring`)
    report.md     metrics, room maps, confusion matrix, time per stage
    run.json      the settings, and the time and settings key of each finished stage

Every file is written atomically and each stage records itself in run.json when it is done. The
folder is fresh (absent or empty), resumed (``resume``: it holds run.json), or refused with a
message (``force`` clears it); a lock keeps a second writer out. With ``resume`` a rerun skips
the finished stages whose settings key is unchanged and redoes the others from an emptied folder
(an interrupted render is rendered again, not continued: its frames are cheap next to a wrong
dataset). A stage's key is made of the configs the stage is handed (`stage_inputs`), each taken
whole from its dataclass, and of the key of the stage before it, so a setting that reaches a stage
is in its key without being listed anywhere.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from scenes.io import atomic_write
from scenes.model import Scene
from simharness.errors import UsageError
from simharness.llm.backends import LLMOptions

STAGES = ("generate", "render", "build", "score", "report")
#: The render backends a run may name (`sensors.render.registry`, or auto: the first that works).
RENDERERS = ("auto", "egl", "osmesa", "tiny")
#: LLM names that need no `LLMOptions`: none, and the oracle, which the harness builds from the truth.
_NO_OPTIONS = (None, "oracle")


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
        Noise preset, or a noise spec (a preset with field overrides, `sensors.noise.noise_preset`);
        depth, colour and odometry noise feed the pipeline its noisy variants, a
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
    poses : str
        given, corrected or auto (`sg_pipeline.poses.POSE_MODES`): whether the build trusts the
        dataset's poses or corrects them; auto corrects the odometry of a noisy run.
    llm_options : LLMOptions
        Settings of the `llm` backend (mock rates, endpoint, model, key variable, timeouts, retries).
    max_llm_failures : float
        The quality gate on the LLM: a run whose share of LLM calls that failed after retries is
        above this, in [0, 1], exits 1 (its outputs are still written).
    queries : bool
        Also run the query study (`simharness.evaluation.queries`) on the built graph beside the ground-truth
        graph, searched by the `llm` backend's search model: metrics.json ``queries``, a section of
        report.md.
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
    poses: str = "auto"
    llm_options: LLMOptions = field(default_factory=LLMOptions)
    max_llm_failures: float = 0.1
    queries: bool = False

    def __post_init__(self) -> None:
        from scenes.spec import PRESETS
        from sensors.camera import PRESETS as CAMERAS
        from sensors.noise import noise_preset
        from sg_pipeline.poses import POSE_MODES
        from sg_pipeline.room_classification import METHODS
        from sg_pipeline.rooms import RULES

        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise UsageError(f"seed = {self.seed!r}: must be an integer >= 0")
        for name, value, valid in (("preset", self.preset, PRESETS), ("camera", self.camera, CAMERAS),
                                   ("renderer", self.renderer, RENDERERS),
                                   ("rooms_rule", self.rooms_rule, RULES), ("room_method", self.room_method, METHODS),
                                   ("poses", self.poses, POSE_MODES)):
            if value not in valid:
                raise UsageError(f"{name} = {value!r}: valid are {', '.join(sorted(valid))}")
        noise_preset(self.noise)  # a bad preset or spec item fails here, named, before any work
        size = tuple(self.size) if isinstance(self.size, (tuple, list)) else ()
        if len(size) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size):
            raise UsageError(f"size = {self.size!r}: must be (width, height), two whole numbers of pixels > 0")
        object.__setattr__(self, "size", size)
        if isinstance(self.fps, bool) or not isinstance(self.fps, (int, float)) or not math.isfinite(self.fps) \
                or self.fps <= 0:
            raise UsageError(f"fps = {self.fps!r}: must be a number of frames per second > 0")
        if self.segmenter is not None and self.segmenter not in ("gt", "detector") \
                and not (self.segmenter.startswith("onnx:") and len(self.segmenter) > 5):
            raise UsageError(f"segmenter = {self.segmenter!r}: valid are gt, detector and onnx:PATH")
        if not isinstance(self.llm_options, LLMOptions):
            raise UsageError(f"llm_options = {self.llm_options!r}: must be an LLMOptions")
        share = self.max_llm_failures
        if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
            raise UsageError(f"max_llm_failures = {share!r}: must be a share in [0, 1]")


@dataclass
class RunResult:
    """What a run wrote and measured.

    Attributes
    ----------
    out : Path
    metrics : dict
        metrics.json, with the run's LLM calls and failures under ``llm``.
    seconds : dict of str to float
        Wall time per stage (an earlier run's for the stages skipped).
    skipped : tuple of str
        Stages done before with the same settings.
    build_seconds : dict of str to float
        Time per step inside build.
    llm : dict
        LLM calls of the build: backend, calls, failed, failed_share, cached, sent.
    gate : str or None
        Why the run failed its quality gate (too many failed LLM calls); None when it passed.
    """

    out: Path
    metrics: dict
    seconds: dict[str, float]
    skipped: tuple[str, ...] = ()
    build_seconds: dict[str, float] = field(default_factory=dict)
    llm: dict = field(default_factory=dict)
    gate: str | None = None


def stage_inputs(config: RunConfig) -> dict[str, dict]:
    """Per stage, the configs it is handed, as plain data (built, and so checked, before any writing).

    Every setting of `config` reaches the stages only through these, so their keys cover it.
    """
    from scenes.spec import preset
    from sensors.camera import camera
    from simharness.sim.render_dataset import RenderConfig
    from simharness.sim.robot import RobotConfig
    from simharness.evaluation.scoring import ScoreConfig

    spec = preset(config.preset, seed=config.seed)
    intrinsics = camera(config.camera, tuple(config.size))
    render = RenderConfig(renderer=config.renderer, noise=config.noise, seed=config.seed,
                          robot=RobotConfig(fps=config.fps))
    llm = {"name": config.llm,
           "options": None if config.llm in _NO_OPTIONS else asdict(config.llm_options)}
    inputs = {"generate": {"spec": asdict(spec)},
              "render": {"intrinsics": asdict(intrinsics), "render": asdict(render)},
              "build": {"build": asdict(build_config_for(config)), "llm": llm},
              "score": {"score": asdict(ScoreConfig()), **({"queries": True} if config.queries else {})},
              "report": {"max_llm_failures": config.max_llm_failures}}
    return json.loads(json.dumps(inputs, default=str))


def _stage_keys(config: RunConfig) -> dict[str, str]:
    """Per stage, its settings key: its own inputs and the key of the stage before (its input data)."""
    keys: dict[str, str] = {}
    before = ""
    for stage, inputs in stage_inputs(config).items():
        doc = json.dumps({"after": before, stage: inputs}, sort_keys=True)
        before = keys[stage] = hashlib.sha256(doc.encode()).hexdigest()
    return keys


def build_config_for(config: RunConfig):
    """The pipeline settings a run uses."""
    from sensors.noise import noise_preset
    from sg_pipeline.build import BuildConfig
    from sg_pipeline.poses import PosesConfig
    from sg_pipeline.room_classification import RoomAnnotationConfig
    from sg_pipeline.rooms import RoomsConfig

    noise = noise_preset(config.noise)
    segmenter = config.segmenter or ("detector" if noise.detector is not None else "gt")
    noisy = any(x is not None for x in (noise.depth, noise.rgb, noise.odometry))
    return BuildConfig(segmenter=segmenter, noisy=noisy, rooms=RoomsConfig(rule=config.rooms_rule),
                       annotation=RoomAnnotationConfig(method=config.room_method), poses=PosesConfig(mode=config.poses))


def oracle_factory(scene: Scene):
    """The `oracle` mock for rooms: each predicted room answers as the true room it overlaps most."""
    from simharness.llm.mocks import OracleLLM, RoomTruth
    from simharness.evaluation.scoring import room_overlap

    gt = {r.id: r for r in scene.rooms}

    def make(graph):
        truth = {}
        for pred_id, gt_id in room_overlap(scene, graph).best_gt().items():
            if gt_id is not None:
                r = gt[gt_id]
                truth[pred_id] = RoomTruth(r.label, r.description or f"A {r.label.replace('_', ' ')}.")
        return OracleLLM(truth)

    return make


def run(config: RunConfig, out: str | os.PathLike, *, resume: bool = False, force: bool = False,
        progress: Callable[[str, int], Callable[[int], None]] | None = None,
        log: Callable[[str], None] | None = None) -> RunResult:
    """Run every stage into `out` (see the module docstring) and return the metrics and timings.

    Raises `UsageError` before writing anything when a setting is invalid, the LLM backend cannot
    be made, or `out` cannot be used: not writable, another process writing into it, or holding
    an earlier run without `resume` (or anything else) without `force`.
    """
    from scenes import generate, read_scene
    from scenes.io import write_scene
    from scenes.spec import preset
    from scenes.topdown import write_map
    from sensors.camera import camera
    from sg_pipeline.build import annotate_dataset, segment_dataset
    from sg_pipeline.segmentation.registry import is_oracle
    from simharness.llm.mocks import oracle_for_graph
    from sg_pipeline.llm.cache import CachedLLM
    from sg_pipeline.llm.counting import CountingLLM
    from simharness.llm.backends import make_llm
    from simharness.outdir import clear, entries, locked
    from simharness.sim.render_dataset import RenderConfig, render_dataset
    from simharness.sim.robot import RobotConfig
    from simharness.evaluation.run_report import write_report
    from simharness.evaluation.scoring import score

    say = log or (lambda s: None)
    keys = _stage_keys(config)
    # Made before anything is written, so a bad backend name or a missing key fails at once.
    backend = make_llm(config.llm, config.llm_options) if config.llm not in _NO_OPTIONS else None
    with locked(out) as out:
        state_path = out / "run.json"
        if force:
            clear(out)
        elif state_path.exists():
            if not resume:
                raise UsageError(f"--out {out}: holds an earlier run (run.json); give --resume to go on with it "
                                 f"(the stages whose settings changed are redone) or --force to clear it")
        elif entries(out):
            raise UsageError(f"--out {out}: the folder is not empty and holds no run.json, so it is no earlier run; "
                             f"choose an empty or new folder, or give --force to clear it")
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

        def finish(stage: str, t0: float, **extra) -> None:
            seconds[stage] = time.perf_counter() - t0
            done[stage] = {"key": keys[stage], "seconds": round(seconds[stage], 3), **extra}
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
            clear(scene_dir)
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
            clear(data_dir)  # frames of an earlier, longer or noisier render must not survive
            intr = camera(config.camera, tuple(config.size))
            rc = RenderConfig(renderer=config.renderer, noise=config.noise, seed=config.seed,
                              robot=RobotConfig(fps=config.fps))
            summary = render_dataset(scene, data_dir, intr, rc, progress=progress)
            finish("render", t0)
            say(f"render: {summary.frames} frames with {summary.renderer} at {intr.width}x{intr.height} "
                f"({seconds['render']:.1f} s)")
        bc = build_config_for(config)
        llm_info: dict = dict(done.get("build", {}).get("llm") or {})
        build_seconds = {}
        if not fresh("build", graph_dir / "graph.json"):
            t0 = time.perf_counter()
            clear(graph_dir)
            state = segment_dataset(data_dir, graph_dir, bc, progress=progress)
            llm = counted = None
            if config.llm == "oracle":
                llm = oracle_for_graph(scene, state.graph)
            elif backend is not None:
                cached = CachedLLM(backend, out / "cache")
                llm = counted = CountingLLM(cached)
            result = annotate_dataset(state, llm, progress=progress)
            build_seconds = {k: round(v, 3) for k, v in result.seconds.items()}
            llm_info = {}
            if counted is not None:
                llm_info = {"backend": counted.name, **counted.counts(), "cached": cached.stats.hits,
                            "sent": cached.stats.misses}
            finish("build", t0, llm=llm_info, segmenter=bc.segmenter + (" (oracle)" if is_oracle(bc.segmenter) else ""))
            say(f"build: {result.objects} objects, {result.places} places, {result.rooms} rooms, {result.floors} "
                f"floors from {result.frames} frames ({seconds['build']:.1f} s)")
        t0 = time.perf_counter()
        if fresh("score", out / "metrics.json"):
            metrics = json.loads((out / "metrics.json").read_text())
        else:
            metrics = score(scene, graph_dir / "graph.json", data_dir)
            # The one count of the run's LLM calls and failures: report.md and the gate read it from here.
            metrics["llm"] = {k: v for k, v in llm_info.items() if k not in ("cached", "sent")} or None
            if config.queries:
                from simharness.evaluation.queries.study import study_for_run

                metrics["queries"] = study_for_run(scene_dir, graph_dir / "graph.json", config.llm,
                                                   config.llm_options, out / "cache")
            atomic_write(out / "metrics.json", (json.dumps(metrics, indent=1) + "\n").encode())
            finish("score", t0)
        if not build_seconds:
            timing = graph_dir / "timing.json"
            build_seconds = json.loads(timing.read_text()).get("seconds", {}) if timing.exists() else {}
        gate = llm_gate(metrics.get("llm"), config.max_llm_failures)
        t0 = time.perf_counter()
        # The report is always rewritten: it shows this run's timings (its own is in run.json); plots a
        # graph without rooms does not get are removed, not left from an earlier run.
        for stale in ("rooms.png", "confusion.png"):
            (out / stale).unlink(missing_ok=True)
        write_report(out, scene, graph_dir / "graph.json", metrics, config, dict(seconds), build_seconds, llm_info,
                     tuple(skipped), gate=gate)
        finish("report", t0)
    return RunResult(out, metrics, seconds, tuple(skipped), build_seconds, llm_info, gate)


def llm_gate(llm: dict | None, max_failures: float) -> str | None:
    """Why a run with these LLM counts (metrics.json ``llm``) fails the gate, None when it passes."""
    if not llm or not llm.get("calls"):
        return None
    failed, calls = int(llm.get("failed", 0)), int(llm["calls"])
    if failed / calls <= max_failures:
        return None
    return (f"{failed} of {calls} LLM calls failed after retries ({failed / calls:.0%}), more than "
            f"max_llm_failures {max_failures:g}")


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
