"""The closed loop: a policy explores on the pipeline's own map, frame by frame, scored over time.

Per command of the policy (`simharness.agents.exploration`): the harness turns it into poses
(`simharness.sim.motion.Mover`: the robot's speed and frame rate, the world's exact collision
test), shoots a frame at each (`simharness.sim.live.LiveCamera`: the render's files and noise
streams, odometry drifted step by step), hands it to the pipeline as it is shot
(`sg_pipeline.live.LiveBuild`) and counts the objects in its label image. Every `sample_every`
frames it measures the pipeline's free map against the truth, every `snapshot_every` frames it
scores a graph snapshot (`curves.CurveRecorder`); the policy reads the same map and the latest
snapshot through its `Observation`, never the truth. The loop ends when the policy stops, when
the frame budget is spent, or when it gives `STUCK_COMMANDS` commands in a row that move nothing.
Its frames are a dataset folder like a render's, and the pipeline's graph of them is the one a
build of that folder gives.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from scenes.model import Scene
from sensors.camera import Intrinsics
from sensors.threads import DEFAULT_THREADS
from sg_pipeline.build import BuildConfig, SegmentedBuild
from sg_pipeline.live import LiveBuild
from simharness.agents.exploration import ExplorerReport, ExploreSetup, Observation
from simharness.agents.explorers import EXPLORERS, make_explorer
from simharness.agents.maps import AgentMap
from simharness.errors import UsageError
from simharness.evaluation.exploration.curves import CurveRecorder, CurvesConfig
from simharness.evaluation.exploration.tour_oracle import TourOracle
from simharness.evaluation.exploration.truth import ExploreTruth
from simharness.sim.live import LiveCamera
from simharness.sim.commands import BLOCKED, Follow, Stop
from simharness.sim.motion import Mover
from simharness.sim.render_dataset import RenderConfig, writer_threads_for
from simharness.sim.trajectory import Trajectory
from simharness.sim.world import World

#: Oracle policies the harness builds itself (from the ground truth): not in `EXPLORERS`.
ORACLES = ("tour",)
#: Every name `ExploreConfig` and ``--policy`` take, as help and errors show them.
POLICY_NAMES = (*EXPLORERS, *ORACLES, "MODULE:CLASS")
#: Commands in a row that move the robot nowhere after which the loop gives up on the policy.
STUCK_COMMANDS = 50


@dataclass(frozen=True)
class ExploreConfig:
    """How an exploration runs and is scored over time.

    Attributes
    ----------
    max_frames : int
        The frame budget: the robot is stopped after this many frames.
    sample_every : int
        Frames between two measures of the robot's map against the truth (coverage, precision,
        rooms discovered): the curves' sample points.
    snapshot_every : int
        Frames between two graph snapshots (objects mapped, rooms segmented, and the graph a
        policy reads); 0 takes one at the end only.
    curves : CurvesConfig
        What counts as an object seen and a room discovered.
    reference : bool
        Also measure the ground-truth tour's curves (a second pass of the tour oracle that keeps
        nothing but its curves), to draw beside the policy's.
    keep_dataset : bool
        Keep the frames the robot saw as a dataset folder (False: removed once scored).
    """

    max_frames: int = 1500
    sample_every: int = 10
    snapshot_every: int = 60
    curves: CurvesConfig = field(default_factory=CurvesConfig)
    reference: bool = False
    keep_dataset: bool = True

    def __post_init__(self) -> None:
        for name, lo in (("max_frames", 1), ("sample_every", 1), ("snapshot_every", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise UsageError(f"explore {name} = {v!r}: must be an integer >= {lo}")


@dataclass
class Exploration:
    """What an exploration did.

    Attributes
    ----------
    policy : str
    frames : int
    metres : float
        Driven on floors (true), metres.
    seconds : float
        Simulated: the last frame's timestamp.
    collisions : int
        Moves the world refused (a pose that would have collided; the robot stopped before it).
    floor_changes : list of dict
        ``{"frame", "from", "to", "how"}`` per floor change: ``"stairs"`` or ``"carried"``.
    commands : list of dict
        Every command, with what became of it and the frames it took (the action sequence).
    stopped : str
        Why it ended: the policy's reason, ``"budget"`` or ``"stuck"``.
    report : ExplorerReport
    curves : dict
        The curves (`CurveRecorder.doc`).
    build : SegmentedBuild or None
        The pipeline's layers 1 to 5 of every frame (where asked for).
    """

    policy: str
    frames: int
    metres: float
    seconds: float
    collisions: int
    floor_changes: list[dict]
    commands: list[dict]
    stopped: str
    report: ExplorerReport
    curves: dict
    build: SegmentedBuild | None = None

    def record(self) -> dict:
        """Everything but the curves and the build, as plain data (exploration.json)."""
        return {"policy": self.policy, "frames": self.frames, "actions": max(self.frames - 1, 0),
                "metres": round(self.metres, 6), "seconds": round(self.seconds, 6), "collisions": self.collisions,
                "floor_changes": self.floor_changes, "stopped": self.stopped, "policy_report": asdict(self.report),
                "commands": self.commands}


#: A frames setting that explores: ``explore:POLICY`` (the other is ``tour``, the render's tours).
EXPLORE_PREFIX = "explore:"


def check_frames(frames: str) -> str | None:
    """The policy of a frames setting (None for ``tour``); `UsageError` unless it is ``tour`` or
    ``explore:POLICY`` with POLICY a policy (`check_policy`)."""
    if frames == "tour":
        return None
    if not isinstance(frames, str) or not frames.startswith(EXPLORE_PREFIX) or frames == EXPLORE_PREFIX:
        raise UsageError(f"frames {frames!r}: must be tour or explore:POLICY, a policy of {', '.join(POLICY_NAMES)}")
    policy = frames[len(EXPLORE_PREFIX):]
    check_policy(policy)
    return policy


def check_policy(name: str) -> None:
    """`UsageError` unless `name` is a policy (a registered one, an oracle, or ``module:Class`` importing one)."""
    from simharness.agents.explorers import explorer_factory

    if name not in ORACLES:
        explorer_factory(name, ORACLES)


def explore(scene: Scene, world: World, tours: list[Trajectory], dataset: str | os.PathLike,
            graph_dir: str | os.PathLike | None, intrinsics: Intrinsics, render: RenderConfig, build: BuildConfig,
            policy: str, config: ExploreConfig, truth: ExploreTruth, *, keep: bool = True,
            threads: int = DEFAULT_THREADS, progress: Callable[[int], None] | None = None) -> Exploration:
    """Explore `scene` with `policy` from the first tour's first pose (see the module docstring).

    `tours` are the render's ground-truth tours (`plan_tours` with the render's seed): where every
    policy starts, and what the ``tour`` oracle replays. The frames go to the folder `dataset`
    (with `keep`; else only what a segmenter reads there), the pipeline's layers into `graph_dir`
    (None: not built, curves only). `threads`: of every part that runs threads (the PNG writers,
    the renderer's bake, the objects layer); the frames and layers do not depend on it.
    """
    check_policy(policy)
    camera = LiveCamera(scene, dataset, intrinsics, render, f"explore:{policy}", writer_threads_for(threads),
                        keep=keep, bake_threads=threads)
    try:
        live = LiveBuild(camera.stream, graph_dir or dataset, build, threads=threads)
        loop = _Loop(scene, world, camera, live, render, tours, config, truth, progress)
        setup = ExploreSetup(render.robot, intrinsics, world.margin, render.seed, config.max_frames)
        agent = TourOracle(tours) if policy == "tour" else make_explorer(policy, setup, ORACLES)
        stopped = loop.run(agent)
        loop.finish_curves()
        camera.close()
    except BaseException as e:
        camera.abort(e)
        raise
    segmented = loop.live.finish(render.robot.camera_height) if graph_dir is not None else None
    return Exploration(policy, camera.frames, loop.metres, loop.seconds, loop.collisions, loop.floor_changes,
                       loop.commands, stopped, agent.report(), loop.curves.doc(), segmented)


class _Loop:
    """One exploration's state: the robot, its frames, the pipeline and the curves."""

    def __init__(self, scene: Scene, world: World, camera: LiveCamera, live: LiveBuild, render: RenderConfig,
                 tours: list[Trajectory], config: ExploreConfig, truth: ExploreTruth, progress) -> None:
        self.camera, self.live, self.config, self.progress = camera, live, config, progress
        self.robot = render.robot
        drift = camera.noise.odometry is not None
        start = (tours[0].floor_index, *(float(v) for v in tours[0].base[0]))
        self.mover = Mover(scene, world, self.robot, start, odometry=camera.odometry if drift else None)
        self.curves = CurveRecorder(truth, config.curves)
        self.metres = self.seconds = 0.0
        self.collisions = 0
        self.floor_changes: list[dict] = []
        self.commands: list[dict] = []
        self._last: tuple[int, float, float, float] | None = None
        self._map: tuple[int, AgentMap] | None = None
        self._graph = None
        self._snapped = -1

    # -- frames -------------------------------------------------------------------------------

    def take(self, pose: tuple[int, float, float, float]) -> None:
        k, x, y, yaw = pose
        if self._last is not None and self._last[0] == k:
            self.metres += math.hypot(x - self._last[1], y - self._last[2])
        self._last = pose
        shot = self.camera.shoot(k, x, y, yaw)
        self.seconds = float(shot.frame.timestamp)
        self.live.add(shot.frame.index)
        self.curves.frame(shot.frame.instance)
        i = shot.frame.index
        if self.config.snapshot_every and i and i % self.config.snapshot_every == 0:
            self._snapshot()
        if i % self.config.sample_every == 0:
            self._sample()
        if self.progress:
            self.progress(1)

    def agent_map(self) -> AgentMap:
        """The pipeline's map of the frames so far (made once per frame count)."""
        frames = self.camera.frames
        if self._map is None or self._map[0] != frames:
            self._map = (frames, AgentMap(self.live.free_map(self.robot.camera_height), "built"))
        return self._map[1]

    def _sample(self) -> None:
        self.curves.map(self.agent_map().floors)
        self.curves.point(self.camera.frames - 1, self.metres, self.seconds)

    def _snapshot(self) -> None:
        self._graph, self._snapped = self.live.snapshot(self.robot.camera_height), self.camera.frames
        self.curves.snapshot(self._graph)

    def latest_graph(self):
        """The latest snapshot (one is taken now where none was yet)."""
        if self._graph is None:
            self._snapshot()
        return self._graph

    def finish_curves(self) -> None:
        """The last snapshot and sample, at the last frame (a sample taken there already is taken again,
        after the snapshot)."""
        if self._snapped != self.camera.frames:
            self._snapshot()
        if self.curves.rows and self.curves.rows[-1]["actions"] == self.camera.frames - 1:
            self.curves.rows.pop()
        self._sample()

    # -- the policy ---------------------------------------------------------------------------

    def observation(self, status: str, change: str | None) -> Observation:
        T = np.array(self.camera.odometry_pose, np.float64)
        odo = self.camera.odometry()
        pose = np.array(odo if odo is not None else self.mover.pose[1:], np.float64)
        return Observation(pose, T, self._floor_count, self.camera.frames, status, change, self.agent_map,
                           self.latest_graph, self.live.objects)

    def run(self, agent) -> str:
        """Ask `agent` for commands until it stops or the budget is spent; why it ended."""
        self._floor_count = 0
        self.take(self.mover.pose)
        status, change, idle = "start", None, 0
        while True:
            if self.camera.frames >= self.config.max_frames:
                return "budget"
            command = agent.act(self.observation(status, change))
            if isinstance(command, Stop):
                self.commands.append({"command": "Stop"})
                return agent.report().stopped
            moved = self.mover.execute(command)
            budget = self.config.max_frames - self.camera.frames
            for pose in moved.poses[:budget]:
                self.take(pose)
            self.commands.append({**_describe(command), "status": moved.status, "frames": len(moved.poses)})
            self.collisions += moved.status == BLOCKED
            if moved.floor_change is not None:
                before = self._floor_count
                self._floor_count += 1 if getattr(command, "up", True) else -1
                self.floor_changes.append({"frame": self.camera.frames - 1, "from": before, "to": self._floor_count,
                                           "how": moved.floor_change})
            status, change = moved.status, moved.floor_change
            idle = 0 if moved.poses else idle + 1
            if idle >= STUCK_COMMANDS:
                return "stuck"


def _describe(command) -> dict:
    """A command as plain data for the record (a `Follow` by its number of poses)."""
    if isinstance(command, Follow):
        return {"command": "Follow", "poses": int(len(command.poses)), "world": command.world}
    fields = {k: (round(float(v), 6) if isinstance(v, float) else v) for k, v in vars(command).items()}
    if "to" in fields and fields["to"] is not None:
        fields["to"] = [round(float(v), 6) for v in fields["to"]]
    return {"command": type(command).__name__, **fields}
