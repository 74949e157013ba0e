"""Executors cap the threads of each item, so that items side by side do not fight for the cores."""

import os

import pytest

from sensors.render import lighting
from simharness.suites.executors import LocalExecutor


def _threads(_item) -> str | None:
    return os.environ.get(lighting.THREADS_ENV)


def test_an_item_runs_with_its_cpus_as_thread_cap(monkeypatch):
    monkeypatch.delenv(lighting.THREADS_ENV, raising=False)
    outcomes = list(LocalExecutor(1).map(_threads, [0, 1], cpus=1.0))
    assert [o.value for o in outcomes] == ["1", "1"]
    assert os.environ.get(lighting.THREADS_ENV) is None  # restored after the items
    outcomes = list(LocalExecutor(1).map(_threads, [0], cpus=3.0))
    assert outcomes[0].value == "3"


@pytest.mark.parametrize("value, expected", [("1", 1), ("2", min(2, lighting.BAKE_THREADS)), ("0", None),
                                             ("x", None), ("", None)])
def test_the_bake_reads_the_thread_cap(monkeypatch, value, expected):
    monkeypatch.setenv(lighting.THREADS_ENV, value)
    assert lighting.bake_threads() == (lighting.BAKE_THREADS if expected is None else expected)
