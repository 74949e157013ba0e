"""The contract between the exploration loop and a policy: what it is built with, sees, and says.

An exploration policy is built once per exploration from an `ExploreSetup` (its robot, camera and
seed) and then asked, again and again, for its next command (`simharness.sim.motion`: turn, drive
to a point, follow poses, take the stairs, be carried to another floor, stop) given an
`Observation`: its odometry pose, the floor it counts itself on, what its last command did, and,
on request, the map and the scene graph the pipeline has built so far from the frames it took.
Every frame it sees goes into the pipeline as it is taken; the harness turns the commands into
poses at the robot's speed and frame rate and refuses the poses that collide. When it stops (or
the frame budget runs out) the harness asks for its `ExplorerReport`. Nothing of the ground truth
reaches a policy: no true pose, no room, no label image.

A class with the members of `ExplorationPolicy`, built as ``Class(setup)``, plugs in by its import
path (``simharness explore --policy mypackage.module:Class``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from scipy import ndimage

from sensors.camera import Intrinsics
from sg_pipeline.graph import SceneGraph
from simharness.agents.maps import FREE, OCCUPIED, UNKNOWN, AgentMap, FloorGrid
from simharness.sim.robot import RobotConfig


@dataclass(frozen=True)
class ExploreSetup:
    """What a policy is built with.

    Attributes
    ----------
    robot : RobotConfig
        Its body, camera mount, speed, turn rate and frame rate.
    intrinsics : Intrinsics
        Its camera.
    margin : float
        The world's collision margin (m): poses closer than this to an obstacle collide.
    seed : int
        Seed of its own random choices (a policy draws nothing from anywhere else).
    max_frames : int
        The frame budget: the harness stops the robot after this many frames.
    """

    robot: RobotConfig
    intrinsics: Intrinsics
    margin: float = 0.01
    seed: int = 0
    max_frames: int = 2000


@dataclass(frozen=True, eq=False)
class Observation:
    """What a policy knows when it chooses its next command.

    Attributes
    ----------
    pose : (3,) float64
        Its odometry's base pose (x, y, yaw), metres and radians (drifted where the noise drifts).
    camera_pose : (4, 4) float64
        Its odometry's ``T_world_camera`` (OpenCV camera axes).
    floor : int
        The floor it counts itself on: 0 where it started, one more per floor up.
    frames : int
        Frames taken so far (the budget is `ExploreSetup.max_frames`).
    status : str
        What its last command did (`simharness.sim.motion`: done, blocked, invalid, no_floor);
        ``"start"`` before the first.
    floor_change : str or None
        ``"stairs"`` or ``"carried"`` where the last command changed floors.
    """

    pose: np.ndarray
    camera_pose: np.ndarray
    floor: int
    frames: int
    status: str
    floor_change: str | None = None
    _map: Callable[[], AgentMap] | None = field(default=None, repr=False)
    _graph: Callable[[], SceneGraph] | None = field(default=None, repr=False)
    _objects: Callable[[], list] | None = field(default=None, repr=False)

    def map(self) -> AgentMap:
        """The free/occupied/unknown grid of every floor of the frames so far (source ``built``)."""
        if self._map is None:
            raise RuntimeError("this observation carries no map")
        return self._map()

    def floor_map(self, robot: RobotConfig) -> FloorGrid:
        """The grid of the floor the robot stands on: the one its camera's height above it matches."""
        return self.map().floor_at(float(self.camera_pose[2, 3]) - robot.camera_height)

    def objects(self) -> list[SeenObject]:
        """The pipeline's object nodes as they are now (not merged or pruned yet: duplicates and
        spurious ones among them), with their boxes: where things are that the free map may not
        show, such as a mat on the floor below its band of heights."""
        if self._objects is None:
            return []
        return [SeenObject(label, lo, hi, frames) for label, lo, hi, frames in self._objects()]

    def graph(self) -> SceneGraph:
        """The pipeline's latest graph snapshot (layers 1 to 5, not annotated): taken every few
        frames by the harness, so it may lag the map by some frames."""
        if self._graph is None:
            raise RuntimeError("this observation carries no graph")
        return self._graph()


@dataclass(frozen=True, eq=False)
class SeenObject:
    """An object node of the pipeline as it is now.

    Attributes
    ----------
    label : str
        Its class (the segmenter's vocabulary).
    lo, hi : (3,) float64
        Lower and upper corners of its points' box, metres, world (odometry) frame.
    frames : int
        Frames it was seen in (a detector's spurious detection is seen in few).
    """

    label: str
    lo: np.ndarray
    hi: np.ndarray
    frames: int = 1


@dataclass(frozen=True)
class ExplorerReport:
    """What a policy says of its exploration.

    Attributes
    ----------
    stopped : str
        Why it stopped, in its own words ("no frontier left on any floor it reached").
    counts : dict of str to int
        Its own tallies (goals chosen, frontiers blacklisted, replans, ...), for the report.
    """

    stopped: str
    counts: dict[str, int] = field(default_factory=dict)


@runtime_checkable
class ExplorationPolicy(Protocol):
    """A policy the exploration loop can run (see the module docstring)."""

    def act(self, observation: Observation):
        """The next command (one of `simharness.sim.motion.COMMANDS`); `Stop` ends the exploration."""
        ...

    def report(self) -> ExplorerReport:
        """What it did, once the exploration ended."""
        ...


def with_trace(grid: FloorGrid, path: np.ndarray, radius: float) -> FloorGrid:
    """`grid` with its unknown cells within `radius` metres of the robot's own `path` ((k, 2) odometry
    xy, straight between points) taken as free.

    The robot knows the ground it drove over is free, and its camera, pitched down, does not see the
    floor under and just around itself: without this the spot it starts from (and each landing after
    a floor change) is unknown on its own map, and no plan could leave it."""
    path = np.asarray(path, np.float64).reshape(-1, 2)
    if not len(path):
        return grid
    steps = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / grid.resolution)))
        steps.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    points = np.vstack(steps)
    rows, cols = grid.cells(points)
    ok = grid.inside(rows, cols)
    mask = np.zeros(grid.shape, bool)
    mask[rows[ok], cols[ok]] = True
    if not mask.any():
        return grid
    near = ndimage.distance_transform_edt(~mask) * grid.resolution <= radius
    states = np.where(near & (grid.states == UNKNOWN), np.int8(FREE), grid.states).astype(np.int8)
    return FloorGrid(grid.index, grid.elevation, grid.origin, grid.resolution, states, grid.band)


#: Metres above its floor an object's lowest point seen may be for it to count as standing there.
_STANDING = 0.6


def despeckle(grid: FloorGrid, cells: int = 2) -> FloorGrid:
    """`grid` with occupied specks of at most `cells` cells amid free space (every cell around them
    free) taken as free: depth noise leaves such specks where nothing stands, and a speck in a
    doorway would close it."""
    occupied = grid.states == OCCUPIED
    labels, n = ndimage.label(occupied, structure=np.ones((3, 3), bool))
    if not n:
        return grid
    size = np.bincount(labels.ravel(), minlength=n + 1)
    small = np.where(occupied & (size[labels] <= cells), labels, 0)
    # A speck touching anything but free space (a wall it belongs to, unknown space) is kept.
    touched = ndimage.grey_dilation(small, size=(3, 3))
    kept = np.unique(touched[(touched > 0) & (small == 0) & (grid.states != FREE)])
    speck = (small > 0) & ~np.isin(small, kept)
    if not speck.any():
        return grid
    states = np.where(speck, np.int8(FREE), grid.states).astype(np.int8)
    return FloorGrid(grid.index, grid.elevation, grid.origin, grid.resolution, states, grid.band)


def with_objects(grid: FloorGrid, objects: list[SeenObject], *, margin: float = 0.1, small: float = 0.8,
                 min_frames: int = 2, min_occupied: float = 0.25) -> FloorGrid:
    """`grid` with the boxes of `objects` marked occupied where the map may not show what the robot
    would hit: an object on its floor below the map's band of heights (a mat: the band begins above
    it, so its cells look free), and a small one in the band (footprint at most `small` metres a side),
    grown by `margin` metres: a pot or a bin is round, and the box the world's collision test checks
    sticks out past what the camera saw of it. Only objects seen in `min_frames` frames count (a
    detector's spurious detections are seen in few), and a small one only where the map shows at
    least `min_occupied` of its box as occupied."""
    floor, low = grid.elevation, grid.band[0]
    states = grid.states
    for o in (o for o in objects if o.frames >= min_frames):
        flat = floor - low <= o.lo[2] and o.hi[2] <= floor + low + grid.resolution
        size = float(max(o.hi[0] - o.lo[0], o.hi[1] - o.lo[1]))
        # Small and standing on the floor, though often seen only by its top (the pot below hidden);
        # not a picture on a wall, whose box lies on the wall beside a door.
        if not flat and not (size <= small and o.lo[2] <= floor + _STANDING and o.hi[2] >= floor + low):
            continue
        (r0, r1), (c0, c1) = grid.cells(np.array([o.lo[:2], o.hi[:2]]))
        box = (slice(max(int(r0), 0), max(int(r1) + 1, 0)), slice(max(int(c0), 0), max(int(c1) + 1, 0)))
        # A small object's box must hold what the map shows as occupied: a detector's spurious mask on
        # the far side of a doorway makes a box of cells the map has seen free.
        held = grid.states[box] == OCCUPIED
        if not flat and not (held.size and held.mean() >= min_occupied):
            continue
        grow = 0.0 if flat else margin
        (r0, r1), (c0, c1) = grid.cells(np.array([o.lo[:2] - grow, o.hi[:2] + grow]))
        r0, c0 = max(int(r0), 0), max(int(c0), 0)
        if states is grid.states:
            states = grid.states.copy()
        states[r0:max(int(r1) + 1, r0), c0:max(int(c1) + 1, c0)] = OCCUPIED
    if states is grid.states:
        return grid
    return FloorGrid(grid.index, grid.elevation, grid.origin, grid.resolution, states, grid.band)


def own_map(obs: Observation, robot: RobotConfig, path: np.ndarray, blind_radius: float) -> FloorGrid:
    """The map of the floor the robot stands on as the built-in policies plan on it: specks of depth
    noise taken as free (`despeckle`), the ground within `blind_radius` of its own `path` too
    (`with_trace`), and the objects the map may not show whole as obstacles (`with_objects`)."""
    return with_objects(with_trace(despeckle(obs.floor_map(robot)), path, blind_radius), obs.objects())
