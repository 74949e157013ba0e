"""The ``tour`` policy: the render's ground-truth tours replayed through the exploration loop.

An oracle: the tours are planned on the true map of every floor (`simharness.sim.trajectory`), so
it is the reference exploration, built by the harness and named as one. It follows each floor's
tour pose by pose in the world frame and has the harness carry it to the next tour's first pose,
which is exactly the render's schedule: the same poses, frames, noise and so the same dataset and
graph as `render` (and `run`) on the same seed and settings.
"""

from __future__ import annotations

from simharness.agents.exploration import ExplorerReport
from simharness.sim.commands import Carry, Follow, Stop
from simharness.sim.trajectory import Trajectory


class TourOracle:
    """Replays `tours` (one per floor, in floor order, as `plan_tours` gives them); starts at the first's first pose."""

    def __init__(self, tours: list[Trajectory]) -> None:
        self._plan: list = []
        for before, tour in zip([None, *tours], tours):
            if before is not None:
                x, y, yaw = (float(v) for v in tour.base[0])
                self._plan.append(Carry(up=tour.floor_index > before.floor_index, to=(x, y, yaw)))
            self._plan.append(Follow(tour.base[1:], world=True))
        self._plan.append(Stop())
        self._rooms = sum(len(t.rooms_visited) for t in tours)

    def act(self, observation):
        return self._plan.pop(0) if self._plan else Stop()

    def report(self) -> ExplorerReport:
        return ExplorerReport("the ground-truth tours replayed to their end", {"rooms_scanned": self._rooms})
