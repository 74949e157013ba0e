"""A small progress bar on stderr: redrawn in place on a terminal, a few plain lines otherwise."""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


class Progress:
    """Counts finished steps of one stage; thread-safe, as LLM workers advance it."""

    def __init__(self, label: str, total: int, stream: TextIO | None = None) -> None:
        self.label, self.total, self.done = label, max(total, 1), 0
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self._lock = threading.Lock()
        self._last = 0.0
        self._quarter = -1

    def __call__(self, n: int = 1) -> None:
        with self._lock:
            self.done = min(self.total, self.done + n)
            now = time.monotonic()
            if self.tty:
                if now - self._last > 0.1 or self.done == self.total:
                    self._last = now
                    filled = int(30 * self.done / self.total)
                    end = "\n" if self.done == self.total else ""
                    self.stream.write(f"\r{self.label:<8} [{'#' * filled}{'.' * (30 - filled)}] "
                                      f"{self.done}/{self.total}{end}")
                    self.stream.flush()
            else:
                quarter = 4 * self.done // self.total
                if quarter > self._quarter:
                    self._quarter = quarter
                    self.stream.write(f"{self.label}: {self.done}/{self.total}\n")
                    self.stream.flush()


def stage(label: str, total: int) -> Progress:
    """The callback factory that `eval_polling.run` takes."""
    return Progress(label, total)
