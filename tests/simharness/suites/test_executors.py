"""Executors cap the threads of each item, so that items side by side do not fight for the cores."""

import os

import pytest

from sensors import threads
from sensors.render import lighting
from simharness.suites.executors import LocalExecutor


def _threads(_item) -> str | None:
    return os.environ.get(threads.THREADS_ENV)


def test_an_item_runs_with_its_cpus_as_thread_cap(monkeypatch):
    monkeypatch.delenv(threads.THREADS_ENV, raising=False)
    outcomes = list(LocalExecutor(1).map(_threads, [0, 1], cpus=1.0))
    assert [o.value for o in outcomes] == ["1", "1"]
    assert os.environ.get(threads.THREADS_ENV) is None  # restored after the items
    outcomes = list(LocalExecutor(1).map(_threads, [0], cpus=3.0))
    assert outcomes[0].value == "3"


@pytest.mark.parametrize("value, expected", [("1", 1), ("2", min(2, lighting.BAKE_THREADS)), ("0", None),
                                             ("x", None), ("", None)])
def test_the_bake_reads_the_thread_cap(monkeypatch, value, expected):
    monkeypatch.setenv(threads.THREADS_ENV, value)
    assert lighting.bake_threads() == (lighting.BAKE_THREADS if expected is None else expected)


def test_ray_items_run_at_the_niceness_of_local_pool_items():
    # Ray's default worker niceness, 15, let anything else on the machine starve its items (the benchmark's
    # scaling: 2 Ray workers ran fewer than twice the items of 1 where the local pool ran 1.7 times).
    ray = pytest.importorskip("ray")
    from simharness.suites.executors import RayExecutor

    # os.nice(0) is the item: it returns the worker's niceness (and imports in every worker, as a test's
    # own function would not).
    outcomes = list(RayExecutor(workers=1).map(os.nice, [0, 0], cpus=1.0))
    assert not ray.is_initialized()
    assert [(o.error, o.value) for o in outcomes] == [(None, os.nice(0))] * 2
