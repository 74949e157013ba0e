"""The commands an exploration policy gives the robot, and the words for what became of them.

A policy imports these only (`simharness.sim.motion.Mover`, which carries them out in the world,
is the harness's): `Turn` in place, `DriveTo` a point (turning the short way to face it first),
`Follow` base poses one after another, `Stairs` (take the flight of the staircase room it stands
in), `Carry` (be carried to the floor above or below) and `Stop`. `Turn`, `DriveTo` and `Follow`
are in the robot's odometry frame; ``world=True`` gives true world poses, which only an oracle knows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: What became of a command (`simharness.sim.motion.Moved.status`, `Observation.status`).
DONE, BLOCKED, INVALID, NO_FLOOR = "done", "blocked", "invalid", "no_floor"


@dataclass(frozen=True)
class Turn:
    """Turn in place by `angle` radians (positive counter-clockwise), any size."""

    angle: float


@dataclass(frozen=True)
class DriveTo:
    """Turn the short way to face (`x`, `y`) (metres, odometry frame; world with `world`), then drive there."""

    x: float
    y: float
    world: bool = False


@dataclass(frozen=True, eq=False)
class Follow:
    """Take `poses` ((k, 3) rows of x, y, yaw: metres, radians) one after another, each within the
    step limits of the one before (the first of the robot's pose); odometry frame, or world with `world`."""

    poses: np.ndarray
    world: bool = False


@dataclass(frozen=True)
class Stairs:
    """Take the flight of the staircase room the robot stands in: up, or down."""

    up: bool = True


@dataclass(frozen=True)
class Carry:
    """Be carried by the harness one floor up or down: to the stairs' landing there, or to `to`
    ((x, y, yaw) in the world frame: an oracle's, which knows where it wants to be)."""

    up: bool = True
    to: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Stop:
    """End the exploration."""


#: Every command a policy may give.
COMMANDS = (Turn, DriveTo, Follow, Stairs, Carry, Stop)
