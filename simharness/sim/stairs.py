"""Where a robot may stand on a floor, and where taking the stairs puts it: shared by the
navigation environment and the geodesic, which must agree on both.

The floor change of `simharness.sim.nav_env` is valid inside a staircase room with a flight that
way, and puts the robot at the flight's landing on the other floor: the free cell of the arrival
staircase room nearest the point just beyond the flight's foot (flights rise from the north end
of their box, ``aabb`` max y; the staircase rooms of two floors stand over each other).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from scenes.model import Scene
from simharness.errors import HarnessError
from simharness.sim.actions import FLOOR_DOWN, FLOOR_UP
from simharness.sim.robot import RobotConfig
from simharness.sim.world import World

#: Free cells keep this much farther from obstacles than the collision test needs, so a cell centre
#: rasterised as free is a collision-free pose.
START_SLACK = 0.005
#: Cell edge of the free-cell grids (m).
CELL = 0.05
#: A flight's landing is looked for this far beyond its foot (m).
LANDING_REACH = 0.6


def free_cells(world: World, k: int, robot: RobotConfig) -> np.ndarray:
    """(n, 2) float64 world xy (m) of the centres of the cells of floor `k` where the robot stands free."""
    occupied, origin = world.occupancy(k, CELL, robot.radius + world.margin + START_SLACK, robot=robot)
    i, j = np.nonzero(~occupied)
    return np.stack([origin[0] + (j + 0.5) * CELL, origin[1] + (i + 0.5) * CELL], axis=1)


def landings(scene: Scene, cells: dict[int, np.ndarray]) -> dict[tuple[str, int], tuple[int, float, float]]:
    """(staircase room id, `FLOOR_UP` or `FLOOR_DOWN`) -> (floor index, x, y) where that action arrives.

    `cells` holds each floor's `free_cells`."""
    floor_of = {f.id: f.index for f in scene.floors}
    out = {}
    for s in scene.stairs:
        (x0, _, _), (x1, y1, _) = s.aabb
        foot = np.array([(x0 + x1) / 2, y1 + LANDING_REACH])
        for here, there, action in ((s.rooms[0], s.rooms[1], FLOOR_UP), (s.rooms[1], s.rooms[0], FLOOR_DOWN)):
            room = scene.room(there)
            k = floor_of[room.floor]
            xy = cells[k][shapely.contains_xy(Polygon(room.polygon), cells[k][:, 0], cells[k][:, 1])]
            if not len(xy):
                raise HarnessError(f"stairs {s.id}: the staircase room {there} has no free spot for a robot to "
                                   "arrive at")
            x, y = xy[int(np.argmin(np.hypot(*(xy - foot).T)))]
            out[(here, action)] = (k, float(x), float(y))
    return out
