"""Progress bars on stderr through rich: drawn in place on a terminal, nothing at all otherwise.

A log (CI, a file, a pipe) gets no bar and no progress lines: what a command prints when it is
done says what it did. Under ``--quiet`` the commands pass no progress callback at all.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, TaskProgressColumn, TextColumn, TimeElapsedColumn
from rich.progress import Progress as RichProgress

#: Seconds between redraws: LLM workers advance a stage hundreds of times a second.
REDRAW_S = 0.1


class Progress:
    """Counts finished steps of one stage; thread-safe, as LLM workers advance it.

    Parameters
    ----------
    label : str
        The stage's name, shown before its bar ("render", "polling").
    total : int
        Steps in the stage (at least 1 is counted).
    stream : text stream, optional
        Where the bar goes (default stderr); a stream that is not a terminal gets nothing.
    """

    def __init__(self, label: str, total: int, stream: TextIO | None = None) -> None:
        self.label, self.total, self.done = label, max(total, 1), 0
        stream = stream or sys.stderr
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._lock = threading.Lock()
        self._last = 0.0
        self._bar: RichProgress | None = None
        if self.tty:
            # Our own terminal test decides, not rich's environment variables (FORCE_COLOR in CI);
            # no auto-refresh thread and no redirected stdout, so an unfinished bar leaves nothing running.
            console = Console(file=stream, force_terminal=True, stderr=stream is sys.stderr)
            self._bar = RichProgress(TextColumn(f"{label:<8}"), BarColumn(), MofNCompleteColumn(),
                                     TaskProgressColumn(), TimeElapsedColumn(), console=console,
                                     auto_refresh=False, redirect_stdout=False, redirect_stderr=False)
            self._task = self._bar.add_task(label, total=self.total)
            self._bar.start()

    def __call__(self, n: int = 1) -> None:
        with self._lock:
            self.done = min(self.total, self.done + n)
            if self._bar is None:
                return
            self._bar.update(self._task, completed=self.done)
            now = time.monotonic()
            if self.done == self.total:
                self._bar.refresh()
                self._bar.stop()  # the finished bar stays on its own line
                self._bar = None
            elif now - self._last > REDRAW_S:
                self._last = now
                self._bar.refresh()


def stage(label: str, total: int) -> Progress:
    """The callback factory that the long-running commands take: ``stage(label, total)(n)``."""
    return Progress(label, total)
