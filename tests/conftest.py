"""Shared fixtures: scenes are generated once per test session and reused."""

from __future__ import annotations

import pytest

from scenes import ApartmentSpec, generate

SEEDS = range(1, 51)


@pytest.fixture(scope="session")
def scenes_1_50():
    """The apartments of seeds 1..50 with the default spec (floors, rooms, program drawn from the seed)."""
    return [generate(ApartmentSpec(seed=s)) for s in SEEDS]


@pytest.fixture(scope="session")
def two_floor():
    """A furnished 2-floor, 12-room apartment."""
    return generate(ApartmentSpec(seed=3, floors=2, rooms=12))
