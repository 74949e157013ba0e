"""Ctrl-C (SIGINT) and SIGTERM: how a command stops when it is asked to.

The CLI installs `handlers` for the length of a command: the first of these signals raises
`Interrupted` (a `KeyboardInterrupt`) in the main thread, so every ``finally`` on the way out runs
(locks are released, a stage that did not finish is not recorded as done: the folder resumes), and
the CLI exits 128 + the signal's number (130 for Ctrl-C, 143 for SIGTERM) with a one-line message
instead of a traceback. Further signals while it unwinds are only noted. The signal is remembered
(`received`): a library that swallows the exception (trimesh's optional imports catch every
exception) or turns it into another (Open3D's module start-up gives ImportError) cannot hide it.
`held` keeps the signals pending while the command's modules load, for the same reason.

This module imports nothing but the standard library, so the CLI can install it before anything else.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: The signals a command stops on.
STOPS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """The command was asked to stop by the signal `signum`."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


_received: list[int] = []


def _stop(signum: int, frame) -> None:
    first = not _received
    _received.append(signum)
    if first:
        raise Interrupted(signum)


def received() -> int | None:
    """The first stop signal received while `handlers` were installed, None when none was."""
    return _received[0] if _received else None


def exit_code(signum: int) -> int:
    """The exit status of a command stopped by `signum`: 128 + its number, as a shell reports it."""
    return 128 + int(signum)


@contextmanager
def handlers() -> Iterator[None]:
    """`STOPS` raise `Interrupted` for the ``with`` block (in the main thread; elsewhere nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received.clear()
    old = {s: signal.signal(s, _stop) for s in STOPS}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


@contextmanager
def held() -> Iterator[None]:
    """`STOPS` held pending for the ``with`` block and delivered as it ends: code that cannot be
    interrupted cleanly (module imports) runs whole, and the interruption comes right after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOPS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
