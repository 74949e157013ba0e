"""Time per frame per stage of layers 1 and 2, and peak memory.

Renders a furnished 2-floor apartment (seed 3, 12 rooms) at 320x240, 2 frames a second along its
tours, then runs `sg_pipeline.build` with ground-truth masks and with the simulated yolov8-like
detector, and prints milliseconds per frame for reading the frame, segmentation, TSDF fusion and
the object layer, the one-off mesh and places times, and the peak resident memory.

    .venv/bin/python benchmarks/pipeline.py
"""

from __future__ import annotations

import resource
import tempfile
from pathlib import Path

from scenes import ApartmentSpec, generate
from sensors.camera import camera
from sg_pipeline.build import BuildConfig, build
from simharness.sim.render_dataset import RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig


def main() -> None:
    scene = generate(ApartmentSpec(seed=3, floors=2, rooms=12))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(tmp) / "ds"
        render_dataset(scene, ds, camera("femto-bolt", (320, 240)),
                       RenderConfig(renderer="egl", noise="yolov8-like", robot=RobotConfig(fps=2.0)))
        for seg in ("gt", "detector"):
            r = build(ds, Path(tmp) / seg, BuildConfig(segmenter=seg))
            per = {k: v / r.frames * 1000 for k, v in r.seconds.items()}
            loop = sum(per.get(k, 0.0) for k in ("read", "segmentation", "tsdf", "objects"))
            rows.append((seg, r.frames, per, loop, r.seconds))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{'segmenter':<10} {'frames':>6} {'read':>7} {'segment':>8} {'tsdf':>7} {'objects':>8} {'per frame':>10} "
          f"{'fps':>6} {'mesh s':>7} {'places s':>9}")
    for seg, n, per, loop, sec in rows:
        print(f"{seg:<10} {n:>6} {per.get('read', 0):>7.1f} {per.get('segmentation', 0):>8.1f} {per.get('tsdf', 0):>7.1f} "
              f"{per.get('objects', 0):>8.1f} {loop:>8.1f}ms {1000 / loop:>6.1f} {sec.get('mesh', 0):>7.2f} "
              f"{sec.get('places', 0):>9.2f}")
    print(f"(ms per frame at 320x240; read = PNG decoding of the dataset; peak resident memory {peak:.0f} MiB)")


if __name__ == "__main__":
    main()
