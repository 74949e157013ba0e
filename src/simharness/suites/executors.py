"""Executors: run one function over many items, on this machine's processes or on a Ray cluster.

An item's work is a picklable top-level function of one picklable argument; it must write its own
outputs (atomically) and return a small picklable summary. Executors stream `Outcome`s back as
items finish, in any order; the caller orders them by `index`. An item that raises becomes an
`Outcome` with ``error`` set, and the other items go on. Results never depend on the executor: the
function gets the same argument wherever it runs and takes every random number from its seed.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol


@dataclass(frozen=True)
class Outcome:
    """What one item gave: its position in the input, its return value, or the error it raised.

    Attributes
    ----------
    index : int
        Position of the item in the sequence handed to `Executor.map`.
    value : Any
        The function's return value (None where it failed).
    error : str or None
        ``"ExceptionType: message"`` where the item raised; None where it succeeded.
    """

    index: int
    value: Any = None
    error: str | None = None


class Executor(Protocol):
    """Runs ``fn(item)`` for every item and yields an `Outcome` per item as each finishes."""

    name: str

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], *, cpus: float = 1.0) -> Iterator[Outcome]:
        """`cpus`: what one item needs (Ray schedules by it; the local pool runs `workers` at once)."""
        ...


def _call(fn: Callable[[Any], Any], item: Any) -> tuple[Any, str | None]:
    """Runs one item in the worker; an exception comes back as text (tracebacks do not pickle)."""
    try:
        return fn(item), None
    except BaseException as exc:  # noqa: BLE001 - a failed item is reported, never fatal to the suite
        last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        where = f" (at {last[0].filename}:{last[0].lineno})" if last else ""
        return None, f"{type(exc).__name__}: {exc}{where}"


@dataclass
class LocalExecutor:
    """A pool of `workers` processes on this machine (``workers=1`` runs in this process: no pool,
    simplest to debug). Workers are spawned, not forked: a forked EGL or Open3D context is unsafe.
    """

    workers: int = 1
    name: str = "local"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], *, cpus: float = 1.0) -> Iterator[Outcome]:
        if self.workers <= 1:
            for i, item in enumerate(items):
                value, error = _call(fn, item)
                yield Outcome(i, value, error)
            return
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx) as pool:
            futures = {pool.submit(_call, fn, item): i for i, item in enumerate(items)}
            for fut in cf.as_completed(futures):
                try:
                    value, error = fut.result()
                except BaseException as exc:  # noqa: BLE001 - a worker that died (killed, out of memory)
                    value, error = None, f"{type(exc).__name__}: {exc}"
                yield Outcome(futures[fut], value, error)
