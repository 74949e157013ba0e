"""Shared fixtures: scenes are generated once per test session, on every core, and reused.

Every module that needs generated apartments asks the session's `generated` cache for them, so a
seed that several modules look at (seeds 1-50 of the default spec: the layout, walkability, stats,
placement and tour tests) is generated once, not once per module; `rendered` does the same for
dataset folders that several modules render alike.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from scenes import ApartmentSpec, generate
from scenes.model import Scene

if TYPE_CHECKING:
    from simharness.sim.render_dataset import RenderConfig

SEEDS = range(1, 51)


class Generated:
    """Scenes by spec, generated on first request on a pool of processes, then kept for the session.

    A verified scene also answers a request for an unverified one: `generate(check=False)` builds
    the same scene and only skips `verify` (tests/scenes/test_generate.py checks it). The scenes
    are shared: a test that changes one works on a copy (`copy.deepcopy`).
    """

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self._scenes: dict[ApartmentSpec, Scene] = {}
        self._checked: set[ApartmentSpec] = set()

    def get(self, specs: Sequence[ApartmentSpec], *, check: bool = True) -> list[Scene]:
        """The scenes of `specs`, in their order; those not made yet are generated first."""
        missing = list(dict.fromkeys(s for s in specs if s not in (self._checked if check else self._scenes)))
        for spec, scene in zip(missing, self._generate(missing, check)):
            self._scenes[spec] = scene
            if check:
                self._checked.add(spec)
        return [self._scenes[s] for s in specs]

    def one(self, spec: ApartmentSpec, *, check: bool = True) -> Scene:
        return self.get([spec], check=check)[0]

    def seeds(self, seeds: Iterable[int], *, check: bool = True) -> list[Scene]:
        """The default spec's apartments of `seeds`."""
        return self.get([ApartmentSpec(seed=s) for s in seeds], check=check)

    def _generate(self, specs: list[ApartmentSpec], check: bool) -> list[Scene]:
        make = partial(generate, check=check)
        if len(specs) < 2 or self.jobs < 2:
            return [make(s) for s in specs]
        # Fresh interpreters (spawn), not forks of this one: a fork would inherit whatever threads and
        # GL or physics state earlier tests left behind; generate depends on its spec alone.
        with ProcessPoolExecutor(min(self.jobs, len(specs)), mp_context=multiprocessing.get_context("spawn")) as pool:
            return list(pool.map(make, specs))


class Rendered:
    """Dataset folders by (spec, image size, RenderConfig), rendered on first request into the session's
    temporary folder with the femto-bolt camera. Tests only read them."""

    def __init__(self, generated: Generated, root: Path) -> None:
        self._generated, self._root = generated, root
        self._folders: dict[tuple[ApartmentSpec, tuple[int, int], RenderConfig], Path] = {}

    def get(self, spec: ApartmentSpec, size: tuple[int, int], config: RenderConfig) -> Path:
        key = (spec, size, config)
        if key not in self._folders:
            from sensors.camera import camera
            from simharness.sim.render_dataset import render_dataset

            out = self._root / f"dataset{len(self._folders)}"
            render_dataset(self._generated.one(spec), out, camera("femto-bolt", size), config)
            self._folders[key] = out
        return self._folders[key]


@pytest.fixture(scope="session")
def generated() -> Generated:
    """The session's scene cache, generating on as many processes as this process may use cores."""
    return Generated(len(os.sched_getaffinity(0)))


@pytest.fixture(scope="session")
def scenes_1_50(generated):
    """The apartments of seeds 1..50 with the default spec (floors, rooms, program drawn from the seed)."""
    return generated.seeds(SEEDS)


@pytest.fixture(scope="session")
def two_floor(generated):
    """A furnished 2-floor, 12-room apartment."""
    return generated.one(ApartmentSpec(seed=3, floors=2, rooms=12))


@pytest.fixture(scope="session")
def rendered(generated, tmp_path_factory) -> Rendered:
    """The session's dataset folders (rendered once each)."""
    return Rendered(generated, tmp_path_factory.mktemp("rendered"))
