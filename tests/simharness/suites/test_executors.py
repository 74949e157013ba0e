"""Executors hand each item its CPU share through the item's own config, so that items side by side do
not fight for the cores; the environment is left alone."""

import os
from dataclasses import dataclass, replace

import pytest

from sensors import threads
from simharness.run import RunConfig
from simharness.suites.benchmark import SuiteItem
from simharness.suites.executors import LocalExecutor, Threaded, share
from simharness.suites.sweep import CellRun


@dataclass(frozen=True)
class _Item:
    threads: int = 7

    def with_threads(self, n: int) -> "_Item":
        return replace(self, threads=n)


def _seen(item) -> tuple:
    """What the item function sees: the item's thread count (None for a plain item) and the environment's."""
    return getattr(item, "threads", None), os.environ.get(threads.THREADS_ENV)


def test_an_item_runs_with_its_cpus_as_its_thread_count_and_the_environment_untouched(monkeypatch):
    monkeypatch.setenv(threads.THREADS_ENV, "5")
    outcomes = list(LocalExecutor(1).map(_seen, [_Item(), _Item(), 3], cpus=1.0))
    assert [o.value for o in outcomes] == [(1, "5"), (1, "5"), (None, "5")]
    assert list(LocalExecutor(1).map(_seen, [_Item()], cpus=3.0))[0].value == (3, "5")
    assert os.environ[threads.THREADS_ENV] == "5"


def test_the_share_is_clamped_and_the_items_of_a_sweep_and_a_suite_take_it():
    assert share(_Item(), 0.5).threads == 1 and share(_Item(), 500.0).threads == threads.MAX_THREADS
    assert share("plain", 2.0) == "plain"
    cell = CellRun("c", 1, RunConfig(threads=2), "/tmp/x")
    assert isinstance(cell, Threaded) and share(cell, 1.0).config.threads == 1
    assert share(cell, 1.0).config.recorded() == cell.config.recorded()  # nothing but the threads changed
    item = SuiteItem(1, RunConfig().spec(), RunConfig().intrinsics(), RunConfig().render, "/tmp/x")
    assert item.threads == threads.DEFAULT_THREADS and share(item, 1.0) == replace(item, threads=1)


def test_a_pool_of_workers_hands_each_item_its_share():
    # Spawned processes: the item reaches the worker pickled, and its share is set there.
    outcomes = sorted(LocalExecutor(2).map(_seen, [_Item(), _Item()], cpus=1.0), key=lambda o: o.index)
    assert [(o.error, o.value[0]) for o in outcomes] == [(None, 1), (None, 1)]


def test_ray_items_run_at_the_niceness_of_local_pool_items():
    # Ray's default worker niceness, 15, let anything else on the machine starve its items (the benchmark's
    # scaling: 2 Ray workers ran fewer than twice the items of 1 where the local pool ran 1.7 times).
    # Ray calls the items through the pool's `_call`, whose share the test above sees in spawned workers.
    ray = pytest.importorskip("ray")
    from simharness.suites.executors import RayExecutor

    # os.nice(0) is the item: it returns the worker's niceness (and imports in every worker, as a test's
    # own function would not).
    outcomes = list(RayExecutor(workers=1).map(os.nice, [0, 0], cpus=1.0))
    assert not ray.is_initialized()
    assert [(o.error, o.value) for o in outcomes] == [(None, os.nice(0))] * 2
