"""The robot's camera while it explores: one frame at a time, at the poses it chooses, written as
`render` writes its tours.

`LiveCamera` is the render command with the tours taken away: it shoots each pose it is given
with the render's `FrameShooter` (the same files, the same per-frame noise streams), numbers and
timestamps the frames as a render's schedule does (one frame period apart; a floor change starts a
new floor segment one period after the last frame), drifts the odometry one motion at a time
(`sensors.noise.OdometryStepper` on the render's stream, so the drift of a replayed tour is the
render's bit for bit) and hands every frame to a `sensors.stream.LiveStream`, which a pipeline
reads as the frames come. `close` writes poses.txt (and poses_noisy.txt), scene.json, scene.glb
and render.json: the folder is then a dataset like any other, which any pipeline can be run on.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon

from scenes.io import atomic_write
from scenes.model import Scene
from sensors.camera import Intrinsics
from sensors.render.lighting import BAKE_THREADS
from sensors.stream import LiveStream
from simharness.sim.render_dataset import (PARTIAL_NAME, WRITER_THREADS, FrameShooter, RenderConfig, Shot,
                                           odometry_rng, render_settings, stream_parts, write_render_record)
from simharness.sim.robot import T_world_camera, base_from_camera


class LiveCamera:
    """Frames of `scene` shot at the poses an exploring robot takes, into the dataset folder `out`.

    Parameters
    ----------
    scene : Scene
    out : path
        An empty folder (the caller clears it).
    intrinsics : Intrinsics
    config : RenderConfig
        Renderer, noise, seed and robot, as for a render.
    frames : str
        How the poses are chosen (``explore:POLICY``), recorded in render.json's settings: the
        dataset depends on it.
    writer_threads : int
        Threads writing the PNGs beside the loop (as `render_dataset`'s).
    keep : bool
        Write the frames (False: only the label map and the detector's classes, which a segmenter
        reads; the frames are measured and dropped, and `close` leaves no dataset).
    bake_threads : int
        Threads of the renderer's lighting bake (as `render_dataset`'s).
    """

    def __init__(self, scene: Scene, out: str | Path, intrinsics: Intrinsics, config: RenderConfig, frames: str,
                 writer_threads: int = WRITER_THREADS, *, keep: bool = True, bake_threads: int = BAKE_THREADS
                 ) -> None:
        self.scene, self.out, self.intrinsics, self.config = scene, Path(out), intrinsics, config
        self.settings = {**render_settings(scene, intrinsics, config), "frames": frames}
        self.out.mkdir(parents=True, exist_ok=True)
        atomic_write(self.out / PARTIAL_NAME, (json.dumps(self.settings, indent=1) + "\n").encode())
        self._elevation = {f.index: f.elevation for f in scene.floors}
        self._rooms = [(r.id, next(f.index for f in scene.floors if f.id == r.floor), Polygon(r.polygon))
                       for r in scene.rooms]
        self.keep = keep
        self._shooter = FrameShooter(scene, self.out, intrinsics, config, writer_threads, frames=keep,
                                     bake_threads=bake_threads)
        self.noise = self._shooter.noise
        self.stream = LiveStream()
        self.stream.open(self.out, intrinsics, parts=stream_parts(self.noise),
                         depth_scale=self._shooter.writer.depth_scale, odometry=self.noise.odometry is not None)
        self._stepper = None
        #: (4, 4) float64: the odometry's `T_world_camera` of the latest frame (the true one without drift).
        self.odometry_pose: np.ndarray | None = None
        self._poses: list[np.ndarray] = []
        self._stamps: list[float] = []
        self._noisy: list[np.ndarray] = []
        self.segments: list[dict] = []
        self._t0 = 0.0
        self._closed = False

    @property
    def frames(self) -> int:
        """Frames shot so far."""
        return len(self._poses)

    def shoot(self, k: int, x: float, y: float, yaw: float) -> Shot:
        """Shoot the next frame with the robot at the true (x, y, yaw) on floor `k`.

        A frame on another floor than the last starts a new floor segment, one frame period after
        the last frame (the render's carry between floors)."""
        fps = self.config.robot.fps
        T = T_world_camera(x, y, yaw, self._elevation[k], self.config.robot)
        i = len(self._poses)
        if not self.segments or self.segments[-1]["floor"] != k:
            if self._stamps:
                self._t0 = self._stamps[-1] + 1.0 / fps
            self.segments.append({"floor": k, "first": i, "count": 0, "rooms": []})
        seg = self.segments[-1]
        stamp = self._t0 + float(seg["count"] / fps)
        noisy = None
        self.odometry_pose = T
        if self.noise.odometry is not None:
            if self._stepper is None:
                self._stepper = self.noise.odometry.stepper(T, odometry_rng(self.config.seed))
                noisy = self._stepper.pose
            else:
                noisy = self._stepper.step(T)
            self._noisy.append(noisy)
            self.odometry_pose = noisy
        shot = self._shooter.shoot(i, stamp, T)
        self._poses.append(T)
        self._stamps.append(stamp)
        seg["count"] += 1
        room = next((rid for rid, floor, poly in self._rooms if floor == k and poly.covers(shapely.Point(x, y))), None)
        if room is not None and room not in seg["rooms"]:
            seg["rooms"].append(room)
        self.stream.put(shot.frame, noisy_pose=noisy, rgb_noisy=shot.rgb_noisy, depth_noisy=shot.depth_noisy,
                        detections=shot.detections)
        return shot

    def odometry(self) -> tuple[float, float, float] | None:
        """The odometry's (x, y, yaw) of the latest frame's base (None before the first, or without drift)."""
        if self._stepper is None:
            return None
        return base_from_camera(self._stepper.pose, self.config.robot)[:3]

    def close(self) -> None:
        """Finish the folder (poses, scene, render.json) and close the stream: its frames are read
        from the folder from now on."""
        if self._closed:
            return
        try:
            writer = self._shooter.writer
            with writer:
                if self.keep:
                    writer.close(np.array(self._poses).reshape(-1, 4, 4), np.array(self._stamps, np.float64),
                                 noisy_poses=np.array(self._noisy).reshape(-1, 4, 4) if self._stepper else None)
        finally:
            self._shooter.close()
        if self.keep:
            write_render_record(self.scene, self.out, self.intrinsics, self.config, self.settings,
                                self._shooter.renderer_name, len(self._poses), self.segments)
        (self.out / PARTIAL_NAME).unlink()
        self._closed = True
        self.stream.close()

    def abort(self, error: BaseException) -> None:
        """End after a failure: the renderer freed, the writer's queued images dropped, the stream failed."""
        if self._closed:
            return
        self._closed = True
        self._shooter.writer.__exit__(type(error), error, None)
        self._shooter.close()
        self.stream.fail(error)
