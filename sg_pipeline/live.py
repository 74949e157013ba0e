"""The pipeline on a robot that is still moving: frames fused as they are made, and what it has
built so far readable at any moment without changing what it will build.

`LiveBuild` is `sg_pipeline.build.segment_dataset` turned inside out. A build over a dataset
loops over frames whose poses are all known; a robot that explores decides where to go next from
what the pipeline has made of the frames so far, so the caller hands over one frame at a time (the
index of a frame put into a `sensors.stream.LiveStream`) and may ask in between for

- `LiveBuild.free_map`: the free/occupied/unknown grid of every floor found so far (what the build
  saves as ``free_space.npz`` at the end), to plan on;
- `LiveBuild.snapshot`: the scene graph segmented so far (places, objects, rooms, floors and the
  building, without what an LLM would add), to score or to pick goals from.

Neither changes what follows: the final graph is the same bytes with or without them
(`sg_pipeline.build.Pipeline.snapshot`). `LiveBuild.finish` ends it as `segment_dataset` ends:
trajectory.txt, mesh.ply, objects/ and free_space.npz written and the `SegmentedBuild` returned
that `sg_pipeline.build.annotate_dataset` completes, so graph.json is the one a build of the
finished dataset folder writes. The poses are the stream's (the odometry's where the build reads
noisy data): a pose correction needs every frame first and runs on the finished folder instead.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from sensors.dataset import atomic_write, tum_bytes
from sensors.stream import LiveStream
from sg_pipeline.build import BuildConfig, Pipeline, SegmentedBuild
from sg_pipeline.errors import ConfigError, PipelineError
from sg_pipeline.free_map import FloorGrid
from sg_pipeline.graph import SceneGraph
from sg_pipeline.objects import THREADS, node_boxes
from sg_pipeline.places import estimate_floors
from sg_pipeline.segmentation.registry import make_segmenter, segmenter_entry


class LiveBuild:
    """The pipeline fed frame by frame from a `LiveStream` (see the module docstring).

    Parameters
    ----------
    stream : LiveStream
        Opened by its producer; frame i is handed to `add` once it is put.
    out_dir : path
        Where `finish` writes (graph.json's folder).
    config : BuildConfig
        The pipeline's settings; its poses must not be corrected (`ConfigError` otherwise).
    threads : int
        The `Pipeline`'s threads (the graph does not depend on them).
    """

    def __init__(self, stream: LiveStream, out_dir: str | os.PathLike, config: BuildConfig, *,
                 class_names=None, threads: int = THREADS) -> None:
        if config.frame_stride < 1:
            raise ConfigError(f"frame_stride = {config.frame_stride!r}: must be >= 1")
        segmenter_entry(config.segmenter)
        odometry = config.noisy and stream.has("poses_noisy.txt")
        if config.poses.corrects(odometry):
            raise ConfigError(f"poses {config.poses.mode!r} correct the odometry from every frame first: a live "
                              f"build takes the poses as they come (give poses 'given'), and the finished dataset "
                              f"can be built with corrected ones")
        self.stream, self.out, self.config = stream, Path(out_dir), config
        self._odometry = odometry
        self.pipeline = Pipeline(stream.intrinsics, make_segmenter(config.segmenter, stream, class_names=class_names),
                                 config, threads=threads)
        self._used: list[int] = []

    @property
    def frames(self) -> int:
        """Frames fused so far (every `frame_stride`-th frame handed over)."""
        return len(self._used)

    def add(self, i: int) -> bool:
        """Fuse frame `i` of the stream (the next one); False where `frame_stride` skips it."""
        if i % self.config.frame_stride:
            return False
        t0 = time.perf_counter()
        frame = self.stream.frame(i, noisy=self.config.noisy)
        self.pipeline.seconds["read"] += time.perf_counter() - t0
        self.pipeline.add(frame)
        self._used.append(i)
        return True

    def free_map(self, camera_height: float | None = None) -> tuple[FloorGrid, ...]:
        """Every floor's free map of the frames fused so far (`Pipeline.free_map`: floors from the
        camera's `camera_height` above them, where given)."""
        return self.pipeline.free_map(camera_height=camera_height)

    def objects(self) -> list[tuple[str, np.ndarray, np.ndarray, int]]:
        """(label, lower corner, upper corner, frames seen in) of every object node so far
        (`sg_pipeline.objects.node_boxes`: not merged or pruned yet), at no cost: where things are
        that the free map may not show."""
        return node_boxes(self.pipeline.objects)

    def snapshot(self, camera_height: float | None = None) -> SceneGraph:
        """The graph of the frames fused so far, not annotated (`Pipeline.snapshot`)."""
        return self.pipeline.snapshot(camera_height=camera_height)

    def finish(self, camera_height: float | None = None) -> SegmentedBuild:
        """Layers 1 to 5 of every frame fused, written into `out_dir` as `segment_dataset` writes them.

        Floors are found as a build finds them, from the surface the voxels show below the cameras;
        where no camera stands over one (a short exploration with sparse depth), from `camera_height`
        (metres above the floor: the robot's mount) where it is given."""
        if not self._used:
            raise ConfigError("a live build was handed no frame to build on")
        stream = self.stream
        given = stream.noisy_poses() if self._odometry else stream.poses
        self.out.mkdir(parents=True, exist_ok=True)
        atomic_write(self.out / "trajectory.txt", tum_bytes(stream.timestamps[self._used], given[self._used]))
        meta = {"dataset": Path(os.path.relpath(stream.root, self.out)).as_posix(),
                "poses": {"mode": self.config.poses.mode, "used": "given"}}
        heights = None
        if camera_height is not None:
            try:
                estimate_floors(self.pipeline.tsdf.camera_poses, free_space=self.pipeline.tsdf.free_space())
            except PipelineError:
                heights = estimate_floors(self.pipeline.tsdf.camera_poses, camera_height)
        return SegmentedBuild(self.pipeline, self.pipeline.segment(self.out, heights), stream, len(self._used), meta)
