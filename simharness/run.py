"""`run`: the whole loop for one seed: generate, render, build, score, report.

Layout of the output folder::

    scene/        scene.json, scene.glb, map.png (ground truth: generated, or copied from a scene folder)
    dataset/      the RGB-D dataset (docs/formats.md)
    graph/        graph.json, mesh.ply, objects/ (the pipeline's scene graph), timing.json
    cache/        LLM answers (a rerun asks nothing twice)
    metrics.json  every layer's scores (`simharness.evaluation.scoring`)
    report.md     metrics, room maps, confusion matrix, time per stage
    run.json      the settings, and the time and settings key of each finished stage

Every file is written atomically; run.json is written before the first stage and each stage records
itself in it when it is done. The folder is fresh (absent or empty), resumed (``resume``: it holds
run.json), or refused with a message (``force`` clears it); a lock keeps a second writer out. With ``resume`` a rerun skips
the finished stages whose settings key is unchanged and redoes the others from an emptied folder
(an interrupted render is rendered again, not continued: its frames are cheap next to a wrong
dataset). A stage's key is made of the configs the stage is handed (`stage_inputs`), each taken
whole from its dataclass, and of the key of the stage before it, so a setting that reaches a stage
is in its key without being listed anywhere.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from scenes.io import atomic_write
from scenes.model import Scene
from sensors.stream import DatasetStream, StreamError
from simharness.errors import UsageError
from simharness.run_config import _NO_OPTIONS, RUN_SCHEMA, RunConfig, objects_preset

STAGES = ("generate", "render", "build", "score", "report")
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
    total_seconds : float
        The stages' seconds with each moment counted once (a build alongside the render overlaps it).
    """

    out: Path
    metrics: dict
    seconds: dict[str, float]
    skipped: tuple[str, ...] = ()
    build_seconds: dict[str, float] = field(default_factory=dict)
    llm: dict = field(default_factory=dict)
    gate: str | None = None
    total_seconds: float = 0.0


def stage_inputs(config: RunConfig) -> dict[str, dict]:
    """Per stage, the configs it is handed, as plain data (built, and so checked, before any writing).

    Every setting of `config` reaches the stages only through these, so their keys cover it; `threads`
    is no setting (no output depends on it) and is handed to the stages beside them.
    """
    from simharness.evaluation.scoring import ScoreConfig

    llm = {"name": config.llm,
           "options": None if config.llm in _NO_OPTIONS else asdict(config.llm_options)}
    inputs = {"generate": config.scene.stage_input(),
              "render": {"intrinsics": asdict(config.intrinsics()), "render": asdict(config.render),
                         # Only where frames are explored: the keys of tour runs stay as they were.
                         **({"frames": config.frames, "explore": asdict(config.explore)} if config.policy else {})},
              "build": {"build": asdict(config.pipeline()), "llm": llm},
              "score": {"score": asdict(ScoreConfig()), **({"queries": True} if config.queries else {}),
                        **({"tasks": True} if config.tasks else {})},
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


def run(config: RunConfig, out: str | os.PathLike, *, resume: bool = False, force: bool = False,
        progress: Callable[[str, int], Callable[[int], None]] | None = None,
        log: Callable[[str], None] | None = None) -> RunResult:
    """Run every stage into `out` (see the module docstring) and return the metrics and timings.

    Raises `UsageError` before writing anything when a setting is invalid, the LLM backend cannot
    be made, or `out` cannot be used: not writable, another process writing into it, or holding
    an earlier run without `resume` (or anything else) without `force`.
    """
    from simharness.evaluation.scoring import Truth
    from simharness.llm.backends import make_llm
    from simharness.outdir import locked

    keys = _stage_keys(config)
    config.pipeline().check()  # across the pipeline's parts (a places resolution off the voxel grid)
    if config.scene.folder is not None and Path(config.scene.folder).resolve().is_relative_to(Path(out).resolve()):
        raise UsageError(f"--scene {config.scene.folder}: is inside --out {out}, which the run rewrites; copy the "
                         f"scene elsewhere first")
    # Made before anything is written, so a bad backend name or a missing key fails at once.
    backend = make_llm(config.llm, config.llm_options) if config.llm not in _NO_OPTIONS else None
    with locked(out) as folder:
        stages = _open_run(folder, config, keys, resume=resume, force=force, say=log or (lambda s: None))
        if not stages.done_before("render", *(folder / "dataset" / f for f in _RENDERED)):
            from sensors.render.registry import probe_ahead

            probe_ahead(config.render.renderer)  # the auto renderer's probe runs while the scene generates
        scene = _generate(stages)
        # Scoring's surface trees need the scene alone: made on the second core while render and build run
        # (unless a resumed run's score is done: then, should an earlier stage rerun, score makes them;
        # or the run has one thread: then score makes them when it needs them).
        scored = resume and stages.done.get("score", {}).get("key") == keys["score"]
        truth = Truth.of(scene, background=not scored and config.threads > 1)
        build_seconds, llm_info = _render_and_build(stages, scene, backend, progress)
        metrics = _score(stages, scene, llm_info, truth)
        gate = _report(stages, scene, metrics, build_seconds, llm_info)
        if config.policy is not None and not config.explore.keep_dataset:
            from simharness.outdir import clear

            clear(folder / "dataset")  # scored; not kept (a resumed run explores again)
    return RunResult(folder, metrics, stages.seconds, tuple(stages.skipped), build_seconds, llm_info, gate,
                     stages.total())


@dataclass
class _Stages:
    """A run folder's stage records as the run goes: which stages are done with which key, and their times."""

    out: Path
    config: RunConfig
    keys: dict[str, str]
    resume: bool
    done: dict
    say: Callable[[str], None]
    seconds: dict[str, float] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)

    def done_before(self, stage: str, *paths: Path) -> bool:
        """Whether `stage` is done before with the same key and its `paths` are there."""
        record = self.done.get(stage, {})
        return self.resume and record.get("key") == self.keys[stage] and all(p.exists() for p in paths)

    def fresh(self, stage: str, *paths: Path) -> bool:
        """`done_before`, and then the stage is skipped: its earlier time is taken and it says so."""
        ok = self.done_before(stage, *paths)
        if ok:
            self.skipped.append(stage)
            self.seconds[stage] = float(self.done[stage]["seconds"])
            self.say(f"{stage}: done before with the same settings, skipped")
        return ok

    def total(self) -> float:
        """Seconds of all stages so far, each moment counted once: a build alongside the render
        overlaps it by the seconds its record's ``overlap`` says."""
        return sum(self.seconds.values()) - sum(float(self.done.get(stage, {}).get("overlap", 0.0))
                                                for stage in self.seconds)

    def finish(self, stage: str, t0: float, **extra) -> None:
        """Record `stage` as done (begun at `t0`) in run.json."""
        self.seconds[stage] = time.perf_counter() - t0
        self.done[stage] = {"key": self.keys[stage], "seconds": round(self.seconds[stage], 3), **extra}
        # A later stage's record is stale once an earlier one reran.
        for later in STAGES[STAGES.index(stage) + 1:]:
            self.done.pop(later, None)
        _write_state(self.out / "run.json", self.config, self.done)


def _open_run(out: Path, config: RunConfig, keys: dict[str, str], *, resume: bool, force: bool,
              say: Callable[[str], None]) -> _Stages:
    """The stage records of `out`: fresh, resumed or cleared; `UsageError` for a folder that is none of these."""
    from simharness.outdir import clear, entries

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
    if not state_path.exists():
        # Before the first stage writes anything: a run stopped at any moment, even in its first
        # stage, leaves a folder that --resume knows as a run.
        _write_state(state_path, config, done)
    return _Stages(out, config, keys, resume, done, say)


def _generate(stages: _Stages) -> Scene:
    from scenes import generate, read_scene
    from scenes.io import write_scene
    from scenes.topdown import write_map
    from simharness.outdir import clear

    scene_dir = stages.out / "scene"
    if stages.fresh("generate", scene_dir / "scene.json", scene_dir / "scene.glb"):
        return read_scene(scene_dir)
    t0 = time.perf_counter()
    clear(scene_dir)
    source = stages.config.scene
    if source.folder is not None:
        # The files copied as they are: their bytes are what the stage's key hashed.
        scene_dir.mkdir(parents=True, exist_ok=True)
        for path in source.files():
            atomic_write(scene_dir / path.name, path.read_bytes())
        scene = read_scene(scene_dir)
        write_map(scene, scene_dir / "map.png")
    else:
        scene = generate(source.spec)
        write_scene(scene, scene_dir)
        write_map(scene, scene_dir / "map.png")
        # Go on with the scene as written (float32 meshes in scene.glb): render and score see the same
        # truth as `simharness score --gt scene.json` and a resumed run, so their metrics are the same.
        scene = read_scene(scene_dir)
    stages.finish("generate", t0)
    stages.say(f"generate: {len(scene.floors)} floors, {len(scene.rooms)} rooms, {len(scene.objects)} objects "
               f"({stages.seconds['generate']:.1f} s)")
    return scene


#: The files a finished render and build leave (a resumed run skips a stage only where they are there).
_RENDERED = ("render.json", "poses.txt")
_BUILT = "graph.json"


def _render_and_build(stages: _Stages, scene: Scene, backend, progress) -> tuple[dict[str, float], dict]:
    """Render, then build; or both at once, the build fusing each frame as it is rendered.

    Both at once where the build's poses are known before the frames (it corrects none) and both
    stages are to run: the build reads the dataset through a `sensors.stream.DatasetStream`, which
    gives the very arrays the finished folder would, so the graph's bytes are the same as a build
    after the render. The build's progress is not drawn then (the render's bar counts the frames).
    """
    config = stages.config
    pipeline = config.pipeline()
    odometry = pipeline.noisy and config.render.noise_model.odometry is not None
    data_dir = stages.out / "dataset"
    if config.policy is not None:
        return _explore_and_build(stages, scene, backend, progress, corrects=pipeline.poses.corrects(odometry))
    if pipeline.poses.corrects(odometry) or stages.done_before("render", *(data_dir / f for f in _RENDERED)):
        _render(stages, scene, progress)
        return _build(stages, scene, backend, progress)
    stream = DatasetStream()
    # One worker thread: the render's draw calls and PNG writers hold the GIL little, so the build's
    # numpy and Open3D work takes the time the render leaves.
    pool, wait = ThreadPoolExecutor(1, thread_name_prefix="build"), True
    try:
        segmenting = pool.submit(_segment, stages, stream)
        try:
            _render(stages, scene, progress, stream=stream)
        except Exception:
            failure = segmenting.exception()  # the stream was failed: the build ends at its next frame
            if failure is not None and not isinstance(failure, StreamError):
                raise failure from None  # the build failed first, and so stopped the render
            raise
        state, t0 = segmenting.result()
    except KeyboardInterrupt:
        wait = False  # stopped (Ctrl-C): the build is redone on resume, so its thread is not waited for
        raise
    finally:
        pool.shutdown(wait=wait)
    # The render began after the build's thread did (which waited for it), and ended before the build.
    overlap = min(stages.seconds["render"], time.perf_counter() - t0)
    return _annotate(stages, scene, backend, state, t0, progress, overlap=overlap)


def _explore_and_build(stages: _Stages, scene: Scene, backend, progress, *, corrects: bool
                       ) -> tuple[dict[str, float], dict]:
    """The exploration makes the frames, its pipeline fusing each as it is shot, then the build ends
    on that pipeline; where the build corrects the poses (it needs every frame first) the robot's
    map is built on its odometry as it goes, and the graph by a build of the finished dataset."""
    from simharness.evaluation.exploration.stage import CURVES_FILE, RECORD_FILE, explore_run
    from simharness.outdir import clear

    config, out = stages.config, stages.out
    if stages.fresh("render", *(out / "dataset" / f for f in _RENDERED), out / CURVES_FILE, out / RECORD_FILE):
        return _build(stages, scene, backend, progress)
    t0 = time.perf_counter()
    for folder in ("dataset", "graph"):
        clear(out / folder)
    pipeline = config.pipeline()
    live = replace(pipeline, poses=replace(pipeline.poses, mode="given")) if corrects else pipeline
    tick = progress("explore", config.explore.max_frames) if progress else None
    done = explore_run(scene, out, config.intrinsics(), config.render, live, config.policy, config.explore,
                       graph=not corrects, threads=config.threads, progress=tick)
    stages.finish("render", t0, frames=done.frames, policy=config.policy)
    changes = ", ".join(f"{c['how']} to floor {c['to']}" for c in done.floor_changes) or "no floor change"
    stages.say(f"explore: {config.policy}, {done.frames} frames, {done.metres:.1f} m, {done.collisions} collisions, "
               f"{changes}; stopped: {done.stopped} ({stages.seconds['render']:.1f} s)")
    if corrects:
        return _build(stages, scene, backend, progress)
    return _annotate(stages, scene, backend, done.build, t0, progress, overlap=stages.seconds["render"])


def _render(stages: _Stages, scene: Scene, progress, stream=None) -> None:
    from simharness.outdir import clear
    from simharness.sim.render_dataset import render_dataset, writer_threads_for

    data_dir = stages.out / "dataset"
    if stages.fresh("render", *(data_dir / f for f in _RENDERED)):
        return
    t0 = time.perf_counter()
    clear(data_dir)  # frames of an earlier, longer or noisier render must not survive
    intr = stages.config.intrinsics()
    threads = stages.config.threads
    summary = render_dataset(scene, data_dir, intr, stages.config.render, progress=progress, stream=stream,
                             writer_threads=writer_threads_for(threads), bake_threads=threads)
    stages.finish("render", t0)
    stages.say(f"render: {summary.frames} frames with {summary.renderer} at {intr.width}x{intr.height} "
               f"({stages.seconds['render']:.1f} s)")


def _build(stages: _Stages, scene: Scene, backend, progress) -> tuple[dict[str, float], dict]:
    """(seconds per build step, the build's LLM counts): those recorded when the stage is skipped."""
    graph_dir = stages.out / "graph"
    if stages.fresh("build", graph_dir / _BUILT):
        timing = graph_dir / "timing.json"
        recorded = json.loads(timing.read_text()).get("seconds", {}) if timing.exists() else {}
        return recorded, dict(stages.done["build"].get("llm") or {})
    state, t0 = _segment(stages, stages.out / "dataset", progress)
    return _annotate(stages, scene, backend, state, t0, progress)


def _segment(stages: _Stages, dataset, progress=None):
    """(the build's first phase on `dataset`, a folder or a stream: layers 1-5, the time it began)."""
    from sg_pipeline.build import segment_dataset
    from simharness.outdir import clear

    t0 = time.perf_counter()
    graph_dir = stages.out / "graph"
    clear(graph_dir)
    try:
        return segment_dataset(dataset, graph_dir, stages.config.pipeline(), progress=progress,
                               threads=stages.config.threads), t0
    except BaseException as e:
        if isinstance(dataset, DatasetStream):
            dataset.fail(e)  # its renderer stops at its next frame
        raise


def _annotate(stages: _Stages, scene: Scene, backend, state, t0: float, progress, overlap: float | None = None
              ) -> tuple[dict[str, float], dict]:
    """The build's second phase (what the LLM says) and its record: (seconds per build step, LLM counts).

    `overlap`: the seconds the build ran alongside the render (None: after it)."""
    from sg_pipeline.build import annotate_dataset
    from sg_pipeline.llm.cache import CachedLLM
    from sg_pipeline.llm.counting import CountingLLM
    from sg_pipeline.segmentation.registry import is_oracle
    from simharness.evaluation.scoring import room_overlap
    from simharness.llm.mocks import oracle_for_graph

    out, config = stages.out, stages.config
    llm = counted = None
    if config.llm == "oracle":
        # Built from the segmented rooms between the two phases: which true room each one is.
        llm = oracle_for_graph(scene, room_overlap(scene, state.graph).best_gt())
    elif backend is not None:
        cached = CachedLLM(backend, out / "cache")
        llm = counted = CountingLLM(cached)
    result = annotate_dataset(state, llm, progress=progress)
    llm_info = {}
    if counted is not None:
        llm_info = {"backend": counted.name, **counted.counts(), "cached": cached.stats.hits,
                    "sent": cached.stats.misses}
    pipeline = config.pipeline()
    segmenter = pipeline.segmenter + (" (oracle)" if is_oracle(pipeline.segmenter) else "")
    extra = {} if overlap is None else {"alongside": "render", "overlap": round(overlap, 3)}
    stages.finish("build", t0, llm=llm_info, segmenter=segmenter, skipped_frames=len(result.skipped), **extra)
    after = "" if overlap is None else f", {stages.seconds['build'] - overlap:.1f} s after the render it ran alongside"
    skipped = f", {len(result.skipped)} skipped without depth" if result.skipped else ""
    stages.say(f"build: {result.objects} objects, {result.places} places, {result.rooms} rooms, {result.floors} "
               f"floors from {result.frames} frames{skipped} ({stages.seconds['build']:.1f} s{after})")
    return {k: round(v, 3) for k, v in result.seconds.items()}, llm_info


def _score(stages: _Stages, scene: Scene, llm_info: dict, truth) -> dict:
    from simharness.evaluation.scoring import score

    out, config = stages.out, stages.config
    t0 = time.perf_counter()
    if stages.fresh("score", out / "metrics.json"):
        return json.loads((out / "metrics.json").read_text())
    metrics = score(scene, out / "graph" / "graph.json", out / "dataset", truth=truth, threads=config.threads)
    # The one count of the run's LLM calls and failures: report.md and the gate read it from here.
    metrics["llm"] = {k: v for k, v in llm_info.items() if k not in ("cached", "sent")} or None
    if config.queries:
        from simharness.evaluation.queries.study import study_for_run

        metrics["queries"] = study_for_run(out / "scene", out / "graph" / "graph.json", config.llm,
                                           config.llm_options, out / "cache")
    if config.tasks:
        from simharness.evaluation.tasks.for_run import tasks_for_run

        metrics["tasks"] = tasks_for_run(out / "scene", out / "graph", config.llm, config.llm_options, out / "cache")
    atomic_write(out / "metrics.json", (json.dumps(metrics, indent=1) + "\n").encode())
    stages.finish("score", t0)
    return metrics


def _report(stages: _Stages, scene: Scene, metrics: dict, build_seconds: dict[str, float],
            llm_info: dict) -> str | None:
    """Write report.md (always: it shows this run's timings); the quality gate's verdict."""
    from simharness.evaluation.run_report import write_report

    out = stages.out
    gate = llm_gate(metrics.get("llm"), stages.config.max_llm_failures)
    t0 = time.perf_counter()
    # Plots a graph without rooms does not get are removed, not left from an earlier run.
    for stale in ("rooms.png", "confusion.png"):
        (out / stale).unlink(missing_ok=True)
    write_report(out, scene, out / "graph" / "graph.json", metrics, stages.config, dict(stages.seconds),
                 build_seconds, llm_info, tuple(stages.skipped), gate=gate, total=stages.total())
    stages.finish("report", t0)
    return gate


def llm_gate(llm: dict | None, max_failures: float) -> str | None:
    """Why a run (or a build) with these LLM counts (metrics.json ``llm``, `CountingLLM.counts`) fails the
    gate, None when it passes (`sg_pipeline.llm.counting.failure_gate`)."""
    from sg_pipeline.llm.counting import failure_gate

    return failure_gate(int((llm or {}).get("calls") or 0), int((llm or {}).get("failed") or 0), max_failures)


def _read_state(path: Path) -> dict:
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise UsageError(f"{path} is not JSON ({e}): remove it or run without --resume") from None
    if doc.get("schema") != RUN_SCHEMA:
        raise UsageError(f"{path}: schema {doc.get('schema')!r} is not {RUN_SCHEMA!r}; remove it or run "
                         f"without --resume")
    return doc


def _write_state(path: Path, config: RunConfig, done: dict) -> None:
    doc = {"schema": RUN_SCHEMA, "config": config.recorded(), "stages": done}
    atomic_write(path, (json.dumps(doc, indent=1) + "\n").encode())


#: What callers import from here: the run, and its settings (`simharness.run_config`) beside it.
__all__ = ["RUN_SCHEMA", "STAGES", "RunConfig", "RunResult", "llm_gate", "objects_preset", "run", "stage_inputs"]
