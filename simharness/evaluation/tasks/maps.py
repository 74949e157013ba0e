"""The maps the task study hands its agents: the pipeline's own, or the ground truth as an oracle."""

from __future__ import annotations

import os

import numpy as np

from sg_pipeline.free_map import FILE_NAME, FloorGrid
from simharness.agents.maps import FREE, OCCUPIED, AgentMap
from simharness.sim.robot import RobotConfig
from simharness.sim.world import World

#: Cell edge of the oracle map (m), the pipeline's voxel size.
ORACLE_RESOLUTION = 0.05
#: Farthest obstacle distance the oracle map records (m): beyond any robot's reach plus clearance.
_GAP_CAP = 1.0


def oracle_map(world: World, robot: RobotConfig = RobotConfig(), resolution: float = ORACLE_RESOLUTION) -> AgentMap:
    """The ground-truth occupancy of every floor as an agent's map (source ``oracle``).

    A cell is occupied where its centre lies in the footprint of an obstacle box that overlaps the
    robot's height band (`World.occupancy`), free elsewhere; nothing is unknown. The map also holds
    each cell centre's exact distance to those footprints (`World.clearance`, `AgentMap.gaps`), so
    that a planner's robot may stand at a cell exactly where the world's collision test lets it (a
    map that is the truth needs no margin for its own errors). Ground truth: the upper bound of what
    a map can give an agent, named as such wherever it is used.
    """
    floors, gaps = [], []
    for f in sorted(world.scene.floors, key=lambda f: f.index):
        occupied, origin = world.occupancy(f.index, resolution, 0.0, robot=robot)
        states = np.where(occupied, OCCUPIED, FREE).astype(np.int8)
        floors.append(FloorGrid(f.index, float(f.elevation), origin, resolution, states, (0.0, robot.height)))
        gaps.append(world.clearance(f.index, resolution, _GAP_CAP, robot=robot)[0])
    return AgentMap(tuple(floors), "oracle", tuple(gaps))


def built_map(graph_dir: str | os.PathLike) -> AgentMap:
    """The pipeline's free space saved beside a graph.json (``free_space.npz``), source ``built``."""
    return AgentMap.read(os.path.join(graph_dir, FILE_NAME))
