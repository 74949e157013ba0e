"""Fixtures the harness's tests share."""

import pytest

from simharness.cli import main


@pytest.fixture(scope="session")
def run64(shared):
    """A finished `run` of the 3-room apartment of seed 3 at 64x48, 0.5 frames/s, without an LLM (29
    frames). Made once per session (for all its workers); tests read it, or copy what they change."""
    def make(out):
        assert main(["run", "--seed", "3", "--preset", "tiny", "--size", "64x48", "--fps", "0.5", "--llm", "none",
                     "--quiet", "--out", str(out / "run")]) == 0

    return shared.folder("run64", make) / "run"
