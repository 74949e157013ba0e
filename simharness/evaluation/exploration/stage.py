"""A run's exploration stage: the frames made by a policy exploring, and its record files.

`explore_run` explores the apartment of a run folder with its settings into ``dataset/`` (and the
pipeline's layers into ``graph/``), then writes beside them:

- ``curves.json`` (schema ``simharness.curves/1``): ``policy``, ``totals`` (true free cells,
  objects, rooms), ``explored`` (the policy's curves, `curves.CurveRecorder.doc`: ``axes``
  actions, metres, seconds; ``curves``; ``final``; ``final_map``) and ``reference`` (the same for
  the ground-truth tour, or null);
- ``exploration.json`` (schema ``simharness.exploration/1``): what the exploration did (frames,
  metres, seconds, collisions, floor changes and how, why it stopped, the policy's own report and
  every command with what became of it), and the reference's frames and metres.

Both hold no timings and no paths: the same seed and settings give the same bytes.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from scenes.io import atomic_write
from scenes.model import Scene
from sensors.camera import Intrinsics
from sensors.threads import DEFAULT_THREADS
from sg_pipeline.build import BuildConfig
from simharness.evaluation.exploration.curves import SCHEMA as CURVES_SCHEMA, totals
from simharness.evaluation.exploration.loop import Exploration, ExploreConfig, explore
from simharness.evaluation.exploration.truth import ExploreTruth
from simharness.sim.render_dataset import RenderConfig
from simharness.sim.trajectory import plan_tours
from simharness.sim.world import World

RECORD_SCHEMA = "simharness.exploration/1"
CURVES_FILE, RECORD_FILE = "curves.json", "exploration.json"


def explore_run(scene: Scene, out: str | os.PathLike, intrinsics: Intrinsics, render: RenderConfig,
                build: BuildConfig, policy: str, config: ExploreConfig, *, graph: bool = True,
                threads: int = DEFAULT_THREADS, progress=None) -> Exploration:
    """Explore `scene` with `policy` into the run folder `out` (see the module docstring).

    `graph`: build the pipeline's layers into ``out/graph`` on the fly (False where the build
    corrects the poses and so runs on the finished dataset). `threads`: `explore`'s. `progress`: a
    callable ticked once per frame.
    """
    out = Path(out)
    with World(scene) as world:
        tours = plan_tours(scene, world, render.robot, rng_or_seed=render.seed)
        truth = ExploreTruth(scene, world, render.robot)
        done = explore(scene, world, tours, out / "dataset", out / "graph" if graph else None, intrinsics, render,
                       build, policy, config, truth, threads=threads, progress=progress)
        reference = None
        if config.reference and policy != "tour":
            with tempfile.TemporaryDirectory(prefix="simharness-tour-") as tmp:
                reference = explore(scene, world, tours, Path(tmp) / "dataset", None, intrinsics, render, build,
                                    "tour", config, truth, keep=False, threads=threads)
        elif config.reference:
            reference = done
    curves = {"schema": CURVES_SCHEMA, "policy": policy, "totals": totals(truth), "explored": done.curves,
              "reference": None if reference is None else reference.curves}
    record = {"schema": RECORD_SCHEMA, **done.record(),
              "reference": None if reference is None else {"policy": "tour", "frames": reference.frames,
                                                           "metres": round(reference.metres, 6)}}
    atomic_write(out / CURVES_FILE, _dumps(curves))
    atomic_write(out / RECORD_FILE, _dumps(record))
    return done


def _dumps(doc: dict) -> bytes:
    return (json.dumps(doc, indent=1) + "\n").encode()
