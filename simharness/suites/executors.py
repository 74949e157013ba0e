"""Executors: run one function over many items, on this machine's processes or on a Ray cluster.

An item's work is a picklable top-level function of one picklable argument; it must write its own
outputs (atomically) and return a small picklable summary. Executors stream `Outcome`s back as
items finish, in any order; the caller orders them by `index`. An item that raises becomes an
`Outcome` with ``error`` set, and the other items go on. Results never depend on the executor: the
function gets the same argument wherever it runs and takes every random number from its seed.

An item asked to run on one CPU must not spread its threads over every core, or items side by side
fight for the cores and N workers do not run N times as many items. So an item that is `Threaded`
(it says how to make itself with a thread count, as a sweep's runs and a suite's items do) is
handed to the function as ``item.with_threads(cpus)``, its CPU share in its own config; any other
item is handed over as it is, and its function picks its own threads.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from sensors.threads import MAX_THREADS
from simharness.errors import HarnessError, UsageError, check_range, unknown_name_error

#: How to get the optional Ray dependency, for the message of an executor that lacks it.
RAY_INSTALL = "pip install 'simharness[ray]'"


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


@runtime_checkable
class Executor(Protocol):
    """Runs ``fn(item)`` for every item and yields an `Outcome` per item as each finishes."""

    name: str

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], *, cpus: float = 1.0) -> Iterator[Outcome]:
        """`cpus`: what one item needs (Ray schedules by it; the local pool runs `workers` at once)."""
        ...


@runtime_checkable
class Threaded(Protocol):
    """An item whose work runs on a thread count it carries (in its config): an executor hands it its
    CPU share so."""

    def with_threads(self, threads: int) -> Any:
        """This item with every part of its work on `threads` threads at most (nothing else changed)."""
        ...


def share(item: Any, cpus: float) -> Any:
    """`item` as the function gets it on `cpus` CPUs: a `Threaded` one with that many threads (at
    least 1, at most `MAX_THREADS`), any other as it is."""
    if isinstance(item, Threaded):
        return item.with_threads(min(MAX_THREADS, max(1, int(cpus))))
    return item


def _call(fn: Callable[[Any], Any], item: Any, cpus: float = 1.0) -> tuple[Any, str | None]:
    """Runs one item in the worker on its share of `cpus` (`share`); an exception comes back as text
    (tracebacks do not pickle)."""
    try:
        return fn(share(item, cpus)), None
    except BaseException as exc:  # noqa: BLE001 - a failed item is reported, never fatal to the suite
        return None, f"{type(exc).__name__}: {exc}{_where(exc)}"


def _where(exc: BaseException) -> str:
    """`` (at module:line)`` of the innermost frame: a module name, not a path, so that the text (which
    manifests record) is the same wherever the package is installed."""
    tb = exc.__traceback__
    if tb is None:
        return ""
    while tb.tb_next is not None:
        tb = tb.tb_next
    return f" (at {tb.tb_frame.f_globals.get('__name__', '?')}:{tb.tb_lineno})"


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
                value, error = _call(fn, item, cpus)
                yield Outcome(i, value, error)
            return
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx) as pool:
            futures = {pool.submit(_call, fn, item, cpus): i for i, item in enumerate(items)}
            for fut in cf.as_completed(futures):
                try:
                    value, error = fut.result()
                except BaseException as exc:  # noqa: BLE001 - a worker that died (killed, out of memory)
                    value, error = None, f"{type(exc).__name__}: {exc}"
                yield Outcome(futures[fut], value, error)


class RayUnavailable(HarnessError):
    """The `ray` executor was asked for where Ray is not installed (or does not import)."""


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailable(f"the ray executor needs Ray, which does not import here ({exc}); install it with "
                             f"{RAY_INSTALL}, or use --executor local") from None
    return ray


@dataclass
class RayExecutor:
    """One Ray task per item, each asking for `cpus` CPUs, results streamed back as they finish.

    Attributes
    ----------
    address : str or None
        The cluster to join (``ray.init(address)``: "auto", "ray://HOST:10001", "HOST:6379"); None
        starts a Ray of `workers` CPUs on this machine. A Ray already initialised in this process
        (by a test or a notebook) is used as it is, and left running. On a cluster the items'
        output folders must lie on a file system that every node sees, with simharness installed
        on every node.
    workers : int or None
        CPUs of the Ray started here (None: all of this machine's); ignored with `address`.
    """

    address: str | None = None
    workers: int | None = None
    name: str = "ray"

    def __post_init__(self) -> None:
        _import_ray()  # fail before any work, with the install hint

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], *, cpus: float = 1.0) -> Iterator[Outcome]:
        ray = _import_ray()
        started = not ray.is_initialized()
        if started:
            # Ray starts its workers at niceness 15 (its daemons and the driver first): beside any other
            # work on the machine an item then gets a sliver of the core the local pool's workers get at
            # 0, and two workers do not run twice the items of one. A cluster joined keeps its own setting.
            local = {} if self.address else {"num_cpus": self.workers, "_system_config": {"worker_niceness": 0}}
            # The workers' output is not echoed: an item's error comes back in its Outcome.
            ray.init(address=self.address, include_dashboard=False, log_to_driver=False, configure_logging=False,
                     **local)
        try:
            # Retries are the caller's (they are counted and reported), so Ray makes none of its own.
            task = ray.remote(_call).options(num_cpus=cpus, max_retries=0)
            pending = {task.remote(fn, item, cpus): i for i, item in enumerate(items)}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    index = pending.pop(ref)
                    try:
                        value, error = ray.get(ref)
                    except Exception as exc:  # noqa: BLE001 - a worker or node that died
                        value, error = None, f"{type(exc).__name__}: {exc}"
                    yield Outcome(index, value, error)
        finally:
            if started:
                ray.shutdown()


def _local(workers: int | None, address: str | None) -> Executor:
    if address is not None:
        raise UsageError(f"--address {address}: an address goes with --executor ray; the local executor runs on "
                         f"this machine")
    return LocalExecutor(workers=workers or 1)


def _ray(workers: int | None, address: str | None) -> Executor:
    return RayExecutor(address=address, workers=workers)


#: Workers an executor takes at most (processes of the local pool, CPUs of a Ray started here).
MAX_WORKERS = 256

#: Executors by name: a factory of ``(workers, address)``; the CLI takes its choices from here.
EXECUTORS: dict[str, Callable[[int | None, str | None], Executor]] = {"local": _local, "ray": _ray}


def make_executor(name: str, *, workers: int | None = None, address: str | None = None) -> Executor:
    """The executor called `name` (see `EXECUTORS`).

    Raises
    ------
    UsageError
        For an unknown name (suggesting the closest), a worker count outside [1, `MAX_WORKERS`], or an
        address given to an executor that takes none.
    RayUnavailable
        For ``ray`` where Ray is not installed.
    """
    if name not in EXECUTORS:
        raise unknown_name_error("executor", name, EXECUTORS)
    if workers is not None:  # each local worker is a process with a run's memory
        check_range("--workers", workers, 1, MAX_WORKERS, integer=True)
    return EXECUTORS[name](workers, address)
