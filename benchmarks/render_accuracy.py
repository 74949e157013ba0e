"""Geometric accuracy of a rendered dataset against the simulator's ground truth.

For a furnished 2-floor apartment rendered along its tours: the share of each visible object's
instance pixels that back-project inside its ground-truth box (inflated by 2 cm), and the share of
pixels whose depth agrees within 1 cm with pybullet ray casts (rayTestBatch) from the same pose.

    .venv/bin/python benchmarks/render_accuracy.py [--renderer egl] [--size 320x240] [--fps 1]
"""

from __future__ import annotations

import argparse
import tempfile

import numpy as np

from scenes import ApartmentSpec, generate
from sensors.camera import camera
from sensors.dataset import DatasetReader
from simharness.sim.render_dataset import RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig
from simharness.sim.world import World


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--renderer", default="egl")
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--fps", type=float, default=1.0)
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    scene = generate(ApartmentSpec(seed=3, floors=2, rooms=12))
    boxes = {o.instance_id: o.aabb for o in scene.objects}
    with tempfile.TemporaryDirectory() as tmp:
        render_dataset(scene, tmp, camera("femto-bolt", (w, h)),
                       RenderConfig(renderer=args.renderer, robot=RobotConfig(fps=args.fps)))
        ds = DatasetReader(tmp)
        shares, agree = [], []
        with World(scene) as world:
            for i in range(len(ds)):
                f, instance = ds.frame(i), ds.labels(i).instance
                v, u = np.mgrid[0:h, 0:w]
                z = f.depth
                p = np.stack([(u - f.K[0, 2]) * z / f.K[0, 0], (v - f.K[1, 2]) * z / f.K[1, 1], z], -1)
                p = p @ f.T_world_camera[:3, :3].T + f.T_world_camera[:3, 3]
                for inst in np.unique(instance):
                    sel = (instance == inst) & (z > 0)
                    if inst == 0 or sel.sum() < 20:
                        continue
                    lo, hi = boxes[int(inst)]
                    shares.append(np.all((p[sel] >= lo - 0.02) & (p[sel] <= hi + 0.02), axis=1).mean())
                if i % 10 == 0:
                    rays = world.ray_depth(f.T_world_camera, ds.intrinsics, stride=2)
                    ours = z[::2, ::2]
                    valid = (rays > 0) | (ours > 0)
                    agree.append(np.mean(np.abs(rays[valid] - ours[valid]) < 0.01))
    shares, agree = np.array(shares), np.array(agree)
    print(f"{len(ds)} frames at {w}x{h} with {args.renderer}")
    print(f"{'measure':<58} {'min':>7} {'mean':>7} {'n':>6}")
    print(f"{'share of instance pixels inside their box + 2 cm':<58} {shares.min():>7.4f} {shares.mean():>7.4f} "
          f"{len(shares):>6}")
    print(f"{'share of pixels with depth within 1 cm of ray casts':<58} {agree.min():>7.4f} {agree.mean():>7.4f} "
          f"{len(agree):>6}")


if __name__ == "__main__":
    main()
