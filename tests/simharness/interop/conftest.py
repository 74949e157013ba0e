"""One small run shared by the interop tests: a 3-room apartment rendered at 160x120 and built
with the prior mock (scene/, dataset/, graph/ as `simharness run` writes them)."""

import pytest

from scenes import generate
from scenes.errors import ScenesError
from scenes.spec import PRESETS, preset
from simharness.run import RunConfig, run
from simharness.scene_source import SceneSource

#: Tried in order: the interop tests need some tiny apartment, not one seed's, and a placement bug
#: of one seed belongs to the generator's tests, not to these.
SEEDS = (2, 3, 4, 5)


def _first_seed() -> int:
    for seed in SEEDS:
        try:
            generate(preset("tiny", seed=seed))
            return seed
        except ScenesError:
            continue
    raise AssertionError(f"no tiny apartment of seeds {SEEDS} generates")


@pytest.fixture(scope="session")
def tiny_run(shared):
    def make(out):
        run(RunConfig(seed=_first_seed(), scene=SceneSource(PRESETS["tiny"]), size=(160, 120), llm="prior"),
            out / "run")

    return shared.folder("interop-run", make) / "run"
