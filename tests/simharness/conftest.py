"""Fixtures the harness's tests share."""

import pytest

from simharness.cli import main


@pytest.fixture(scope="session")
def run64(tmp_path_factory):
    """A finished `run` of the 3-room apartment of seed 3 at 64x48, 0.5 frames/s, without an LLM (29
    frames). Made once per session; tests read it, or copy what they change."""
    out = tmp_path_factory.mktemp("run64") / "run"
    assert main(["run", "--seed", "3", "--preset", "tiny", "--size", "64x48", "--fps", "0.5", "--llm", "none",
                 "--quiet", "--out", str(out)]) == 0
    return out
