"""The task study over seeds: each apartment rendered and built by `simharness.run.run` (into
``OUT/built/seed-N``, resumed where it was built before with the same settings), then every episode
run in every arm on its ground-truth and built graphs and maps (`simharness.evaluation.tasks.study`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path

from scenes.spec import ApartmentSpec
from simharness.evaluation.tasks.study import TaskCase, case_from_graph_dir, case_from_scene


def built_cases(seeds: Sequence[int], out: str | os.PathLike, *, spec: ApartmentSpec, size: tuple[int, int],
                build_llm: str | None, log: Callable[[str], None] | None = None) -> list[TaskCase]:
    """A case per seed with the graph and free-space map a run builds of its apartment (`spec`, its
    seed replaced by each)."""
    from simharness.run import RunConfig, run
    from simharness.scene_source import SceneSource

    cases = []
    for s in seeds:
        run_dir = Path(out) / "built" / f"seed-{s}"
        config = RunConfig(seed=s, scene=SceneSource(spec), size=tuple(size), llm=build_llm)
        run(config, run_dir, resume=True, log=log)
        cases.append(case_from_graph_dir(run_dir / "graph", run_dir / "scene"))
    return cases


def generated_cases(seeds: Sequence[int], spec: ApartmentSpec) -> list[TaskCase]:
    """A case per seed with the ground-truth graph only (no build): for the arms on the ground truth."""
    from scenes import generate
    from scenes.io import dumps

    cases = []
    for s in seeds:
        scene = generate(spec.with_seed(s))
        cases.append(case_from_scene(f"seed{s}", scene, json.loads(dumps(scene))))
    return cases
