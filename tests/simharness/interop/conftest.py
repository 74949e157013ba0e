"""One small run shared by the interop tests: a 3-room apartment rendered at 160x120 and built
with the prior mock (scene/, dataset/, graph/ as `simharness run` writes them)."""

import pytest

from simharness.run import RunConfig, run


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("interop") / "run"
    run(RunConfig(seed=3, preset="tiny", size=(160, 120), llm="prior"), out)
    return out
