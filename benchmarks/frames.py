"""What the robot's camera sees along the default tours: the share of frames that show no object.

For each seed, the default apartment (``ApartmentSpec(seed=s)``) is toured as `simharness render`
tours it (one tour per floor, every room entered and scanned) and every frame's instance image is
rendered; a frame "shows no object" when none of its pixels belongs to an object instance, and
"shows little" when objects cover less than 1% of it. The table gives per seed the frames, the
rooms, and both shares; the last line is over all seeds (the target: at most 10% empty).

    .venv/bin/python benchmarks/frames.py [--seeds 1-10] [--size 160x120] [--renderer egl]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from scenes import ApartmentSpec, generate
from sensors.camera import camera
from sensors.render.registry import make_renderer
from simharness.sim.robot import RobotConfig
from simharness.sim.scene_render import render_meshes, room_lights
from simharness.sim.trajectory import plan_tours
from simharness.sim.world import World


def seed_range(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--size", default="160x120")
    ap.add_argument("--renderer", default="auto")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    intr = camera("femto-bolt", (w, h))
    print(f"{'seed':>5} {'floors':>6} {'rooms':>5} {'frames':>6} {'no object':>10} {'< 1% object':>12} {'s':>6}")
    total = empty = little = 0
    for seed in seed_range(args.seeds):
        t0 = time.perf_counter()
        scene = generate(ApartmentSpec(seed=seed))
        with World(scene) as world:
            tours = plan_tours(scene, world, RobotConfig(), rng_or_seed=seed)
        renderer = make_renderer(args.renderer, render_meshes(scene), intr, room_lights(scene))
        n = e = s = 0
        try:
            for tour in tours:
                for T in tour.poses:
                    inst = renderer.render(T).instance
                    share = float(np.count_nonzero(inst)) / inst.size
                    n += 1
                    e += share == 0.0
                    s += share < 0.01
        finally:
            renderer.close()
        total, empty, little = total + n, empty + e, little + s
        print(f"{seed:>5} {len(scene.floors):>6} {len(scene.rooms):>5} {n:>6} {e / n:>10.1%} {s / n:>12.1%} "
              f"{time.perf_counter() - t0:>6.1f}")
    print(f"{'all':>5} {'':>6} {'':>5} {total:>6} {empty / total:>10.1%} {little / total:>12.1%}")


if __name__ == "__main__":
    main()
