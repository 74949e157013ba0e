"""`render`: a scene rendered along the robot's tours into a dataset folder (docs/formats.md).

One tour per floor, frames numbered on across floors (the robot is carried between floors; the
`segments` of render.json say which frames belong to which floor). Clean ground truth is always
written; the noise preset adds its noisy variants beside it. The exact settings of the run go to
render.json (with the sha256 of the scene rendered, `simharness.sim.scene_hash`, which scoring
checks), the label map of the semantic images to categories.json, and scene.json is copied in for
scoring with its scene.glb (pipelines must not read them).

A folder is written whole for one scene and one setting: rendering into a folder that holds a
dataset of other settings (or anything else) is refused unless `force` clears it, and one of the
same settings is rendered again from scratch, so no frame of an earlier, longer or noisier render
is left behind. A lock keeps a second writer out while frames are written.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from scenes.io import atomic_write, dumps, glb_bytes
from scenes.model import Scene
from sensors.camera import Intrinsics
from sensors.dataset import DatasetWriter
from sensors.files import read_bounded
from sensors.detector import detect
from sensors.frame import Frame
from sensors.noise import NoiseConfig, noise_preset
from sensors.render.lighting import BAKE_THREADS
from sensors.render.registry import make_renderer
from sensors.stream import DatasetStream
from simharness.errors import UsageError
from simharness.outdir import clear, locked, prepare
from simharness.sim.robot import RobotConfig
from simharness.sim.scene_hash import scene_sha256
from simharness.sim.scene_render import render_meshes, room_lights
from simharness.sim.trajectory import plan_tours
from simharness.sim.world import World


@dataclass(frozen=True)
class RenderConfig:
    """How a dataset is rendered.

    Attributes
    ----------
    renderer : str
        Backend: auto, egl, osmesa or tiny.
    noise : str
        Noise preset (sensors.noise.NOISE_PRESETS); "none" writes clean data only.
    seed : int
        Seed of the tours and of every noise model.
    robot : RobotConfig
        The robot and its camera mount.
    """

    renderer: str = "auto"
    noise: str = "none"
    seed: int = 0
    robot: RobotConfig = field(default_factory=RobotConfig)

    @cached_property
    def noise_model(self) -> NoiseConfig:
        """`noise` parsed, once per config: the model of each channel. The setting stays text (a
        preset or spec is what users write and what render.json records); everything that needs the
        models asks here. `NoiseError` names a bad preset or spec item."""
        return noise_preset(self.noise)


@dataclass
class RenderSummary:
    out: Path
    renderer: str
    frames: int
    segments: list[dict]


#: Written first and removed last: a folder holding it is a render that did not finish, of these settings.
PARTIAL_NAME = ".render-partial.json"


def render_settings(scene: Scene, intrinsics: Intrinsics, config: RenderConfig) -> dict:
    """Everything a dataset's bytes depend on: the scene's sha256, the camera and `config`."""
    doc = {"scene_sha256": scene_sha256(scene), "intrinsics": asdict(intrinsics), "renderer": config.renderer,
           "noise": config.noise, "seed": config.seed, "robot": asdict(config.robot)}
    return json.loads(json.dumps(doc))  # as render.json holds them, to compare with one read back


def _recorded_settings(out: Path) -> dict | None:
    """The settings of the dataset in `out` (finished or not), None when it records none."""
    for name, key in (("render.json", "settings"), (PARTIAL_NAME, None)):
        try:
            doc = json.loads(read_bounded(out / name))
        except (OSError, ValueError):
            continue
        got = doc.get(key) if key and isinstance(doc, dict) else doc
        if isinstance(got, dict):
            return got
    return None


#: Most frames a dataset holds (its file names have six digits).
MAX_FRAMES = 999_999
#: Threads that compress and write the PNGs beside the render loop (`sensors.dataset.DatasetWriter`):
#: two keep up with the renderer on a 2-core machine (benchmarks/rendering.py --write).
WRITER_THREADS = 2
#: More writer threads than this only add memory and contention.
MAX_WRITER_THREADS = 64


def writer_threads_for(threads: int) -> int:
    """The PNG writer threads of a render given `threads` (a run's ``threads``): none beside the loop
    for one (the render loop writes), else `threads`."""
    return 0 if threads <= 1 else min(threads, MAX_WRITER_THREADS)


def render_dataset(scene: Scene, out: str | os.PathLike, intrinsics: Intrinsics, config: RenderConfig = RenderConfig(),
                   *, progress: Callable[[str, int], Callable[[int], None]] | None = None,
                   force: bool = False, writer_threads: int = WRITER_THREADS, bake_threads: int = BAKE_THREADS,
                   stream: DatasetStream | None = None) -> RenderSummary:
    """Render `scene` into the dataset folder `out` and return what was written.

    `writer_threads` compress and write the images while the next frame renders (0: in the render
    loop), `bake_threads` light the lamps of the renderer's bake; the dataset's bytes depend on
    neither, so they are no settings of the dataset. A `stream`
    is opened once the tours are planned, handed every frame as it is written and closed when the
    folder is complete, so a pipeline can read the dataset while it renders; on a failure it is
    failed, so its reader stops waiting.

    Raises `UsageError` when `out` holds something other than a dataset of these settings and
    `force` is not set, another process is writing into it, `writer_threads` is not an integer
    in [0, MAX_WRITER_THREADS] or `bake_threads` not one >= 1.
    """
    try:
        if isinstance(writer_threads, bool) or not isinstance(writer_threads, int) \
                or not 0 <= writer_threads <= MAX_WRITER_THREADS:
            raise UsageError(f"writer threads = {writer_threads!r}: must be an integer from 0 (write in the render "
                             f"loop) to {MAX_WRITER_THREADS}")
        if isinstance(bake_threads, bool) or not isinstance(bake_threads, int) or bake_threads < 1:
            raise UsageError(f"bake threads = {bake_threads!r}: must be an integer >= 1")
        noise = config.noise_model
        settings = render_settings(scene, intrinsics, config)
        with locked(out) as folder:
            recorded = _recorded_settings(folder)
            # An unfinished render (its marker, no render.json) is rendered again whatever its settings
            # were: no frame of it is kept either way, and nothing else was in the folder.
            unfinished = (folder / PARTIAL_NAME).exists() and not (folder / "render.json").exists()
            if recorded is None and (folder / "render.json").exists() and not force:
                raise UsageError(f"--out {folder}: its render.json is damaged (not a render record), so what the "
                                 f"folder holds is unknown; give --force to clear it and render again")
            prepare(folder, records="render.json", force=force,
                    same=True if unfinished else None if recorded is None else recorded == settings)
            clear(folder)  # a dataset of the same settings is rendered again whole: no stale frame survives
            atomic_write(folder / PARTIAL_NAME, (json.dumps(settings, indent=1) + "\n").encode())
            summary = _render(scene, folder, intrinsics, config, noise, settings, progress,
                              (writer_threads, bake_threads), stream)
            (folder / PARTIAL_NAME).unlink()
    except BaseException as e:
        if stream is not None:
            stream.fail(e)
        raise
    if stream is not None:
        stream.close()
    return summary


@dataclass
class _Schedule:
    """Every frame of a render before the first is drawn: its pose, timestamp and floor segment."""

    poses: np.ndarray
    stamps: np.ndarray
    segments: list[dict]
    noisy_poses: np.ndarray | None


def _schedule(tours, robot: RobotConfig, noise, seed: int) -> _Schedule:
    """The tours' frames numbered on across floors, each tour starting a frame period after the last."""
    poses, stamps, segments = [], [], []
    t0 = 0.0
    for tour in tours:
        segments.append({"floor": tour.floor_index, "first": len(poses), "count": len(tour.poses),
                         "rooms": list(tour.rooms_visited)})
        poses.extend(tour.poses)
        stamps.extend(t0 + float(t) for t in tour.timestamps)
        t0 = stamps[-1] + 1.0 / robot.fps if stamps else t0
    poses_arr = np.array(poses).reshape(-1, 4, 4)
    # Drift is one stream over the whole trajectory, independent of the frames' own noise.
    noisy = noise.odometry.apply(poses_arr, odometry_rng(seed)) if noise.odometry is not None else None
    return _Schedule(poses_arr, np.array(stamps, np.float64), segments, noisy)


def stream_parts(noise) -> tuple[str, ...]:
    """The folders beyond rgb/ and depth/ a dataset rendered with `noise` has."""
    return ("semantic", "instance", *(("depth_noisy",) if noise.depth is not None else ()),
            *(("rgb_noisy",) if noise.rgb is not None else ()), *(("detections",) if noise.detector is not None else ()))


def _render(scene: Scene, out: Path, intrinsics: Intrinsics, config: RenderConfig, noise, settings: dict,
            progress, threads: tuple[int, int], stream: DatasetStream | None) -> RenderSummary:
    with World(scene) as world:
        tours = plan_tours(scene, world, config.robot, rng_or_seed=config.seed)
    plan = _schedule(tours, config.robot, noise, config.seed)
    if len(plan.poses) > MAX_FRAMES:
        raise UsageError(f"the tours of this scene at robot speed {config.robot.speed:g} m/s and {config.robot.fps:g} "
                         f"frames per second give {len(plan.poses)} frames, more than a dataset holds "
                         f"({MAX_FRAMES}); lower the fps or raise the speed")
    shooter = FrameShooter(scene, out, intrinsics, config, threads[0], bake_threads=threads[1])
    tick = progress("render", len(plan.poses)) if progress else None
    try:
        # The writer's threads end with the block: on a failure the frames queued are dropped, the
        # ones being written finish (atomically), and the failure is raised, not one of theirs.
        with shooter.writer:
            if stream is not None:
                stream.open(out, intrinsics, plan.stamps, plan.poses, noisy_poses=plan.noisy_poses,
                            parts=stream_parts(noise), depth_scale=shooter.writer.depth_scale)
            for index, (T, stamp) in enumerate(zip(plan.poses, plan.stamps)):
                shot = shooter.shoot(index, float(stamp), T)
                if stream is not None:
                    stream.put(shot.frame, rgb_noisy=shot.rgb_noisy, depth_noisy=shot.depth_noisy,
                               detections=shot.detections)
                if tick:
                    tick(1)
            shooter.writer.close(plan.poses, plan.stamps, noisy_poses=plan.noisy_poses)
    finally:
        shooter.close()
    write_render_record(scene, out, intrinsics, config, settings, shooter.renderer_name, len(plan.poses),
                        plan.segments)
    return RenderSummary(out, shooter.renderer_name, len(plan.poses), plan.segments)


def write_render_record(scene: Scene, out: Path, intrinsics: Intrinsics, config: RenderConfig, settings: dict,
                        renderer: str, frames: int, segments: list[dict]) -> None:
    """The files a finished render writes last: scene.json and scene.glb (for scoring, never for a
    pipeline) and render.json (its settings, `render_settings`, and floor segments)."""
    atomic_write(out / "scene.json", dumps(scene))
    atomic_write(out / "scene.glb", glb_bytes(scene))
    meta = {"schema": "simharness.render/1", "renderer": renderer, "camera": intrinsics.name,
            "size": [intrinsics.width, intrinsics.height], "noise": config.noise, "seed": config.seed,
            "robot": asdict(config.robot), "frames": frames, "segments": segments,
            "scene_sha256": settings["scene_sha256"], "settings": settings}
    atomic_write(out / "render.json", (json.dumps(meta, indent=1) + "\n").encode())


@dataclass(frozen=True)
class Shot:
    """One rendered frame as a dataset holds it and a pipeline reads it.

    Attributes
    ----------
    frame : Frame
        The clean images, the label images (ground truth), the true pose and K.
    rgb_noisy : (H, W, 3) uint8 or None
        With the noise's colour noise.
    depth_noisy : (H, W) float32 or None
        With its depth noise, metres.
    detections : list of Detection or None
        The simulated detector's, where the noise has one.
    """

    frame: Frame
    rgb_noisy: np.ndarray | None
    depth_noisy: np.ndarray | None
    detections: list | None


class FrameShooter:
    """Frames of `scene` rendered one at a time at any pose and written into the dataset folder `out`.

    The render command shoots its tours' poses with it, and an exploring robot the poses it chooses,
    so both write the same files for the same pose and frame index: categories.json and the
    detector's classes first (ground truth and the detector's vocabulary), then per frame the clean
    images and labels, the noisy images from the frame's own noise streams (depth ``[seed, 1, i]``,
    colour ``[seed, 2, i]``, detector ``[seed, 3, i]``) and the detections. `writer` is the folder's
    `DatasetWriter` (poses.txt is written by its `close`); `close` frees the renderer. With
    ``frames=False`` only the label map and the detector's classes are written, and the frames are
    only handed back (a pass that measures what a robot sees and keeps nothing of it).
    `writer_threads` and `bake_threads` are `render_dataset`'s.
    """

    def __init__(self, scene: Scene, out: Path, intrinsics: Intrinsics, config: RenderConfig,
                 writer_threads: int = WRITER_THREADS, *, frames: bool = True, bake_threads: int = BAKE_THREADS
                 ) -> None:
        self.intrinsics, self.config, self.noise = intrinsics, config, config.noise_model
        self.frames = frames
        # The label map of the semantic images: ground truth, for scoring and the gt oracle (first, so
        # that a stream's reader has it with the first frame).
        labels = {"categories": [{"id": c.id, "name": c.name, "kind": c.kind} for c in scene.categories]}
        atomic_write(out / "categories.json", (json.dumps(labels, indent=1) + "\n").encode())
        self._structure = [c.id for c in scene.categories if c.kind == "structure"]
        self._objects = [c.id for c in scene.categories if c.kind == "object"]
        self.writer = DatasetWriter(out, intrinsics, threads=writer_threads)
        if self.noise.detector is not None:
            # The detector's own vocabulary, for pipelines: categories.json is ground truth.
            self.writer.write_detector_classes({c.id: c.name for c in scene.categories if c.kind == "object"})
        self._renderer = make_renderer(config.renderer, render_meshes(scene), intrinsics, room_lights(scene),
                                       threads=bake_threads)
        self.renderer_name = self._renderer.name

    def shoot(self, index: int, timestamp: float, T: np.ndarray) -> Shot:
        """Render frame `index` at pose `T` ((4, 4) `T_world_camera`) and hand its files to the writer."""
        noise, seed, intrinsics = self.noise, self.config.seed, self.intrinsics
        out_img = self._renderer.render(T)
        frame = Frame(index, timestamp, out_img.rgb, out_img.depth, out_img.semantic, out_img.instance, T,
                      intrinsics.K)
        if self.frames:
            self.writer.write(frame)
        # Noise streams are per frame and per model, so a frame's noise never depends on others.
        depth = noise.depth.apply(out_img.depth, intrinsics, _rng(seed, 1, index)) if noise.depth is not None else None
        rgb = noise.rgb.apply(out_img.rgb, _rng(seed, 2, index)) if noise.rgb is not None else None
        if self.frames and (depth is not None or rgb is not None):
            self.writer.write_noisy(index, depth=depth, rgb=rgb)
        dets = None
        if noise.detector is not None:
            dets = detect(out_img.semantic, out_img.instance, noise.detector, _rng(seed, 3, index),
                          categories=self._objects, ignore=self._structure)
            if self.frames:
                self.writer.write_detections(index, dets)
        return Shot(frame, rgb, depth, dets)

    def close(self) -> None:
        self._renderer.close()


def odometry_rng(seed: int) -> np.random.Generator:
    """The generator of a render's odometry drift: one stream over every frame of every floor."""
    return _rng(seed, 4, 0)


def _rng(seed: int, stream: int, index: int) -> np.random.Generator:
    return np.random.default_rng([seed, stream, index])
