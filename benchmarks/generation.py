"""Generation time per apartment size, on one core.

Prints a table: for each size, the mean and worst wall time per apartment of `generate` with its
checks (floorplan, structure, furnishing and the exact collision check; the PNG map excluded), the
mean without them (``check=False``) and of the checks alone (`verify`: generate with its checks is the
two one after the other), and the time to write scene.json and scene.glb.

    .venv/bin/python benchmarks/generation.py [--seeds N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from scenes import ApartmentSpec, generate, write_scene
from scenes.collision import verify

SIZES = [(1, 3), (1, 6), (1, 9), (2, 12), (3, 18), (3, 24)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10, help="apartments per size (default 10)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core, as the acceptance asks
    generate(ApartmentSpec(seed=0, floors=1, rooms=3))  # warm imports and caches
    print(f"{'floors':>6} {'rooms':>5} {'objects':>8} {'with checks':>12} {'worst':>8} {'no checks':>10} "
          f"{'checks':>8} {'write json+glb':>15}")
    with tempfile.TemporaryDirectory() as tmp:
        for floors, rooms in SIZES:
            bare, checks, writes, objects = [], [], [], []
            for seed in range(1, args.seeds + 1):
                spec = ApartmentSpec(seed=seed, floors=floors, rooms=rooms)
                t0 = time.perf_counter()
                scene = generate(spec, check=False)
                bare.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                if verify(scene, spec.wall_thickness):
                    raise SystemExit(f"seed {seed}, {floors} floors, {rooms} rooms: verify found problems")
                checks.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                write_scene(scene, tmp)
                writes.append(time.perf_counter() - t0)
                objects.append(len(scene.objects))
            full = np.add(bare, checks)
            print(f"{floors:>6} {rooms:>5} {np.mean(objects):>8.1f} {np.mean(full) * 1e3:>9.0f} ms "
                  f"{full.max() * 1e3:>5.0f} ms {np.mean(bare) * 1e3:>7.0f} ms {np.mean(checks) * 1e3:>5.0f} ms "
                  f"{np.mean(writes) * 1e3:>12.0f} ms")


if __name__ == "__main__":
    main()
