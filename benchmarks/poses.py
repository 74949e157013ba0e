"""Frames per second of layers 1 and 2 with and without pose correction, and the pose pass's cost.

Renders the 2-floor apartment of seed 1 at 320x240, 1 frame a second, under the `realistic` noise
preset (or takes a dataset folder rendered so), builds it with the simulated detector with
`--poses given` and `--poses corrected`, and prints per mode: milliseconds per frame of reading,
segmentation, TSDF fusion and the object layer; the pose pass's RGB-D odometry (per frame, with its
second read of the frames), loop closure and pose-graph optimisation (seconds, once per build);
layers 1-2 frames per second (pose pass included); and the ATE of the poses built on.

    .venv/bin/python benchmarks/poses.py [DATASET]
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from scenes import generate
from scenes.spec import preset
from sensors.camera import camera
from sensors.dataset import DatasetReader
from sg_pipeline.build import BuildConfig, build
from sg_pipeline.poses import PosesConfig
from simharness.sim.render_dataset import RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig
from simharness.evaluation.trajectory_metrics import score_trajectory

LAYER_STEPS = ("read", "segmentation", "tsdf", "objects")


def _dataset(tmp: Path) -> Path:
    if len(sys.argv) > 1:
        return Path(sys.argv[1])
    ds = tmp / "ds"
    render_dataset(generate(preset("two-floor", seed=1)), ds, camera("femto-bolt", (320, 240)),
                   RenderConfig(noise="realistic", seed=1, robot=RobotConfig(fps=1.0)))
    return ds


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        ds = _dataset(Path(tmp))
        reader = DatasetReader(ds)
        for mode in ("given", "corrected"):
            out = Path(tmp) / mode
            r = build(ds, out, BuildConfig(segmenter="detector", noisy=True, poses=PosesConfig(mode=mode)))
            traj = score_trajectory(out / "trajectory.txt", reader)
            rows.append((mode, r.frames, r.seconds, traj["used"]["ate_rmse_m"]))
    print(f"{'poses':<10} {'frames':>6} {'read':>6} {'segment':>8} {'tsdf':>6} {'objects':>8} {'odometry':>9} "
          f"{'loops s':>8} {'optim s':>8} {'layers 1-2':>11} {'fps':>6} {'ATE m':>7}")
    for mode, n, sec, ate in rows:
        per = {k: v / n * 1000 for k, v in sec.items()}
        pose_s = sum(sec.get(f"poses_{k}", 0.0) for k in ("odometry", "loop_closure", "optimisation"))
        total_ms = sum(per.get(k, 0.0) for k in LAYER_STEPS) + pose_s / n * 1000
        print(f"{mode:<10} {n:>6} {per.get('read', 0):>6.1f} {per.get('segmentation', 0):>8.1f} "
              f"{per.get('tsdf', 0):>6.1f} {per.get('objects', 0):>8.1f} {per.get('poses_odometry', 0):>9.1f} "
              f"{sec.get('poses_loop_closure', 0):>8.2f} {sec.get('poses_optimisation', 0):>8.2f} "
              f"{total_ms:>9.1f}ms {1000 / total_ms:>6.1f} {ate:>7.3f}")
    print(f"(ms per frame at 320x240 unless marked s; layers 1-2 = read + segment + tsdf + objects + the whole "
          f"pose pass per frame; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the end)")


if __name__ == "__main__":
    main()
