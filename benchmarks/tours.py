"""Tour planning time per apartment size, on one core.

Prints a table: for each size, the mean CPU time of building the pybullet `World` of an apartment
and of planning its tours (`plan_tours`: the planning grids, the view tests by ray casting, the
paths and the collision check of every pose), and the mean number of poses planned. Scenes are
generated before the clock starts.

    .venv/bin/python benchmarks/tours.py [--seeds N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from scenes import ApartmentSpec, generate
from simharness.sim.trajectory import plan_tours
from simharness.sim.world import World

SIZES = [(1, 3), (1, 6), (1, 9), (2, 12), (3, 24)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=8, help="apartments per size (default 8)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core: CPU time is wall time
    print(f"{'floors':>6} {'rooms':>5} {'world':>9} {'tours':>9} {'poses':>7}")
    for floors, rooms in SIZES:
        scenes = [generate(ApartmentSpec(seed=s, floors=floors, rooms=rooms), check=False)
                  for s in range(1, args.seeds + 1)]
        worlds, tours, poses = [], [], []
        for scene in scenes:
            t0 = time.process_time()
            world = World(scene)
            t1 = time.process_time()
            planned = plan_tours(scene, world, rng_or_seed=scene.seed)
            t2 = time.process_time()
            world.close()
            worlds.append(t1 - t0)
            tours.append(t2 - t1)
            poses.append(sum(len(t.base) for t in planned))
        print(f"{floors:>6} {rooms:>5} {np.mean(worlds) * 1e3:>6.0f} ms {np.mean(tours) * 1e3:>6.0f} ms "
              f"{np.mean(poses):>7.0f}")


if __name__ == "__main__":
    main()
