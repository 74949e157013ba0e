"""Shared fixtures: scenes are generated once per test session, on every core, and reused.

Every module that needs generated apartments asks the session's `generated` cache for them, so a
seed that several modules look at (seeds 1-50 of the default spec: the layout, walkability, stats,
placement and tour tests) is generated once, not once per module; `rendered` does the same for
dataset folders that several modules render alike.

The suite runs on several worker processes (pytest-xdist, ``-n``: scripts/test.sh gives one per
core). A session's workers share what these caches make through `Shared`: the first worker that
asks makes it, under a lock, and the others read it, so no apartment is generated or rendered twice.
"""

from __future__ import annotations

import fcntl
import hashlib
import multiprocessing
import os
import pickle
import shutil
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack, contextmanager
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from scenes import ApartmentSpec, generate
from scenes.model import Scene
from sensors.threads import default_threads

if TYPE_CHECKING:
    from simharness.sim.render_dataset import RenderConfig

SEEDS = range(1, 51)

#: The thread pools a worker process's code may start: this project's (`SIMHARNESS_THREADS`: the bake,
#: PNG writers, objects layer, scoring), OpenMP's (Open3D), OpenBLAS's (numpy) and llvmpipe's (Mesa).
THREAD_POOLS = ("SIMHARNESS_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "LP_NUM_THREADS")


def pytest_collection_modifyitems(config, items):
    """Modules marked ``heavy`` (20 s of work or more) first, each kept whole and in its order: the
    workers take test files in this order (scripts/test.sh turns off xdist's own reordering, which
    puts the files of the most tests first), and a heavy file taken last would leave the other
    workers idle until it ends."""
    items.sort(key=lambda item: item.get_closest_marker("heavy") is None)


def pytest_configure(config):
    """On several worker processes (``-n N``), give each worker's thread pools its share of the cores.

    Every worker already keeps a core busy; a test that starts a pool of one thread per core beside it
    oversubscribes the machine, and spinning, switching threads cost a fifth of the suite's CPU
    time (measured on 2 cores: 622 s against 510 s). The workers inherit the setting, since they
    start after this hook; a variable already set is kept, and one process (``-n 0``) keeps every core.
    The bytes tests compare do not depend on thread counts (tests/simharness/test_threads.py).
    """
    workers = getattr(config.option, "numprocesses", None)
    if isinstance(workers, int) and workers > 1 and not os.environ.get("PYTEST_XDIST_WORKER"):
        share = str(max(1, len(os.sched_getaffinity(0)) // workers))
        for name in THREAD_POOLS:
            os.environ.setdefault(name, share)


class Shared:
    """What a test session makes once for all its worker processes, in a folder they share.

    `folder(key, make)` is the folder of `key`, made by ``make(path)`` by the first worker that asks
    for it while the others wait on its lock; a folder whose make failed (its marker missing) is made
    again. Keys are hashed, so any repr-stable value serves (specs, sizes, frozen configs).
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        root.mkdir(parents=True, exist_ok=True)

    @staticmethod
    def name(key: object) -> str:
        return hashlib.sha256(repr(key).encode()).hexdigest()[:20]

    @contextmanager
    def lock(self, name: str, *, wait: bool = True) -> Iterator[bool]:
        """Hold the lock `name`; yields whether this process holds it (always, when it waits)."""
        with open(self.root / f"{name}.lock", "w") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                yield False
                return
            try:
                yield True
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def folder(self, key: object, make: Callable[[Path], None]) -> Path:
        name = self.name(key)
        out, made = self.root / name, self.root / f"{name}.made"
        with self.lock(name):
            if not made.exists():
                shutil.rmtree(out, ignore_errors=True)
                make(out)
                made.touch()
        return out


class Generated:
    """Scenes by spec, generated on first request on a pool of processes, then kept for the session.

    A verified scene also answers a request for an unverified one: `generate(check=False)` builds
    the same scene and only skips `verify` (tests/scenes/test_generate.py checks it). The scenes
    are shared: a test that changes one works on a copy (`copy.deepcopy`).
    """

    def __init__(self, jobs: int, shared: Shared) -> None:
        self.jobs, self.shared = jobs, shared
        self._scenes: dict[ApartmentSpec, Scene] = {}
        self._checked: set[ApartmentSpec] = set()

    def get(self, specs: Sequence[ApartmentSpec], *, check: bool = True) -> list[Scene]:
        """The scenes of `specs`, in their order; those not made yet are read from what another worker
        made, or generated (and left for the others)."""
        missing = list(dict.fromkeys(s for s in specs if s not in (self._checked if check else self._scenes)))
        if missing:
            for spec, (scene, checked) in zip(missing, self._made(missing, check)):
                self._scenes[spec] = scene
                if checked:
                    self._checked.add(spec)
        return [self._scenes[s] for s in specs]

    def _made(self, specs: list[ApartmentSpec], check: bool) -> list[tuple[Scene, bool]]:
        """(scene, verified) of each of `specs`, from the shared folder or generated into it.

        Each scene has a lock of its own: a worker generates the scenes no other worker is making,
        then waits for the rest, so two workers asking for the same fifty seeds split them.
        """
        folder = self.shared.root / "scenes"
        folder.mkdir(exist_ok=True)
        files = {(s, c): folder / f"{self.shared.name((s, c))}.pickle" for s in specs for c in (True, False)}

        def found(spec: ApartmentSpec) -> bool | None:
            # A verified scene also answers a request for an unverified one.
            return next((c for c in ((True,) if check else (True, False)) if files[spec, c].exists()), None)

        todo = [s for s in specs if found(s) is None]
        # First the scenes nobody is making yet: one at a time on one core (so that a worker asking for
        # the same ones meanwhile takes the next), all at once on a pool of several.
        for batch in ([todo] if self.jobs > 1 else [[s] for s in todo]):
            with ExitStack() as held:
                mine = [s for s in batch
                        if held.enter_context(self.shared.lock(f"scene-{self.shared.name(s)}", wait=False))
                        and found(s) is None]
                for spec, scene in zip(mine, self._generate(mine, check)):
                    self._write(files[spec, check], scene)
        for spec in todo:  # then wait for those another worker was making
            with self.shared.lock(f"scene-{self.shared.name(spec)}"):
                if found(spec) is None:
                    self._write(files[spec, check], self._generate([spec], check)[0])
        return [(pickle.loads(files[s, c].read_bytes()), c) for s in specs for c in [found(s)]]

    @staticmethod
    def _write(path: Path, scene: Scene) -> None:
        tmp = path.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(scene, protocol=pickle.HIGHEST_PROTOCOL))
        tmp.replace(path)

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

    def __init__(self, generated: Generated) -> None:
        self._generated = generated
        self._folders: dict[tuple[ApartmentSpec, tuple[int, int], RenderConfig], Path] = {}

    def get(self, spec: ApartmentSpec, size: tuple[int, int], config: RenderConfig) -> Path:
        key = (spec, size, config)
        if key not in self._folders:
            from sensors.camera import camera
            from simharness.sim.render_dataset import render_dataset

            def make(out: Path) -> None:
                render_dataset(self._generated.one(spec), out, camera("femto-bolt", size), config)

            self._folders[key] = self._generated.shared.folder(("rendered", key), make)
        return self._folders[key]


@pytest.fixture(scope="session")
def shared(tmp_path_factory) -> Shared:
    """The folder this session's workers share: beside each worker's own temporary folder (in that
    folder where the session runs on one process)."""
    base = tmp_path_factory.getbasetemp()
    return Shared((base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared")


@pytest.fixture(scope="session")
def generated(shared) -> Generated:
    """The session's scene cache, generating on as many processes as this process has cores to itself."""
    return Generated(_own_cores(), shared)


def _own_cores() -> int:
    """The cores this process has to itself: all of them on one process, a worker's share (set by
    `pytest_configure`) on a worker beside others."""
    cores = len(os.sched_getaffinity(0))
    return min(cores, default_threads()) if os.environ.get("PYTEST_XDIST_WORKER") else cores


@pytest.fixture(scope="session")
def scenes_1_50(generated):
    """The apartments of seeds 1..50 with the default spec (floors, rooms, program drawn from the seed)."""
    return generated.seeds(SEEDS)


@pytest.fixture(scope="session")
def two_floor(generated):
    """A furnished 2-floor, 12-room apartment."""
    return generated.one(ApartmentSpec(seed=3, floors=2, rooms=12))


@pytest.fixture(scope="session")
def rendered(generated) -> Rendered:
    """The session's dataset folders (rendered once each)."""
    return Rendered(generated)
