"""The query study over generated apartments, each rendered and built by `simharness.run.run` first
(into ``OUT/built/seed-N``, resumed where it was built before with the same settings), then
searched beside its ground-truth graph (`simharness.evaluation.queries.study`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from simharness.evaluation.queries.study import QueryStudyConfig, SceneCase, case_from_files


def built_cases(seeds: Sequence[int], out: str | os.PathLike, config: QueryStudyConfig, *, preset: str,
                size: tuple[int, int], build_llm: str | None,
                log: Callable[[str], None] | None = None) -> list[SceneCase]:
    """A case per seed with the graph a run builds of its apartment, searched under `config`."""
    from scenes.spec import PRESETS
    from simharness.run import RunConfig, run
    from simharness.scene_source import SceneSource

    cases = []
    for s in seeds:
        run_dir = Path(out) / "built" / f"seed-{s}"
        run(RunConfig(seed=s, scene=SceneSource(PRESETS[preset]), size=tuple(size), llm=build_llm), run_dir,
            resume=True, log=log)
        cases.append(case_from_files(run_dir / "scene", run_dir / "graph" / "graph.json", config))
    return cases
