"""Rooms, objects and trajectory under realistic sensors, beside clean data.

Per seed: the 2-floor apartment rendered at 320x240, 1 frame a second, under the `realistic` noise
preset (the clean images, poses and masks are written beside the noisy ones); built twice, as
`simharness run --noise realistic` builds it (simulated detector, noisy depth and colour, odometry
corrected) and as a clean run does (ground-truth masks, exact poses); each scored against the
scene. Rooms are built with the open-plan split (`sg_pipeline.rooms.split_by_function`) on, off,
or both. Prints per seed and build: true and predicted rooms, room precision and recall, object
precision and recall, the ATE of the poses built on and of the raw odometry; then per build the
seeds whose room count is right and the means.

    .venv/bin/python benchmarks/robust.py [--seeds 1 2 3 4 5] [--split on|off|both] [--work DIR]

`--work DIR` keeps the datasets and builds (DIR/sN/dataset, as `simharness run --out DIR/sN` lays
them out, so a run's dataset is reused); without it they go to a temporary folder.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from scenes import generate
from scenes.spec import preset
from sensors.camera import camera
from sg_pipeline.build import BuildConfig, build
from sg_pipeline.rooms import RoomsConfig
from simharness.evaluation.scoring import score
from simharness.sim.render_dataset import RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig

BUILDS = {"realistic": BuildConfig(segmenter="detector", noisy=True), "clean": BuildConfig(segmenter="gt")}


def _row(seed: int, work: Path, name: str, split: bool) -> dict:
    scene = generate(preset("two-floor", seed=seed))
    ds = work / f"s{seed}" / "dataset"
    render_dataset(scene, ds, camera("femto-bolt", (320, 240)),
                   RenderConfig(noise="realistic", seed=seed, robot=RobotConfig(fps=1.0)))
    config = BUILDS[name]
    out = work / f"s{seed}" / f"bench-{name}-split-{'on' if split else 'off'}"
    build(ds, out, replace(config, rooms=RoomsConfig(split_open_plan=split)))
    m = score(scene, out / "graph.json", ds)
    traj = m.get("trajectory") or {}
    odo = traj.get("odometry") or {}
    return {"seed": seed, "build": name, "split": split, "gt": m["rooms"]["ground_truth"],
            "pred": m["rooms"]["predicted"], "rooms_p": m["rooms"]["precision"], "rooms_r": m["rooms"]["recall"],
            "obj_p": m["objects"]["precision"], "obj_r": m["objects"]["recall"],
            "ate": (traj.get("used") or {}).get("ate_rmse_m"), "ate_odo": odo.get("ate_rmse_m")}


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--split", choices=("on", "off", "both"), default="both")
    ap.add_argument("--work", type=Path, default=None)
    args = ap.parse_args()
    splits = {"on": (True,), "off": (False,), "both": (False, True)}[args.split]
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        rows = [_row(s, work, name, split) for s in args.seeds for name in BUILDS for split in splits]
    print(f"{'seed':>4} {'build':<9} {'split':<5} {'GT':>3} {'pred':>4} {'rooms P':>7} {'rooms R':>7} "
          f"{'obj P':>6} {'obj R':>6} {'ATE m':>7} {'odom m':>7}")
    for r in rows:
        print(f"{r['seed']:>4} {r['build']:<9} {'on' if r['split'] else 'off':<5} {r['gt']:>3} {r['pred']:>4} "
              f"{r['rooms_p']:>7.3f} {r['rooms_r']:>7.3f} {r['obj_p']:>6.3f} {r['obj_r']:>6.3f} "
              f"{_fmt(r['ate'], '7.3f')} {_fmt(r['ate_odo'], '7.3f')}")
    print()
    for name in BUILDS:
        for split in splits:
            sel = [r for r in rows if r["build"] == name and r["split"] == split]
            right = sum(r["pred"] == r["gt"] for r in sel)
            mean = {k: float(np.mean([r[k] for r in sel])) for k in ("rooms_p", "rooms_r", "obj_p", "obj_r")}
            print(f"{name:<9} split {'on' if split else 'off':<3}: room count right on {right} of {len(sel)}; "
                  f"means rooms P {mean['rooms_p']:.3f} R {mean['rooms_r']:.3f}, "
                  f"objects P {mean['obj_p']:.3f} R {mean['obj_r']:.3f}")


if __name__ == "__main__":
    main()
