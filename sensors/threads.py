"""How many threads a part may use: the one place that reads the environment's cap.

A caller that runs several builds side by side (a benchmark suite's worker processes) caps the
threads of each part of each by setting `THREADS_ENV` to a positive integer; every part that runs
threads (the lighting bake, the objects layer, scoring) asks `capped` for its count, and its
results never depend on it.
"""

from __future__ import annotations

import os

#: The environment variable of the cap: a positive integer; unset, empty or anything else: no cap.
THREADS_ENV = "SIMHARNESS_THREADS"


def cap() -> int | None:
    """The environment's cap on threads, None where it sets none (or nothing valid)."""
    text = os.environ.get(THREADS_ENV, "")
    return int(text) if text.isdigit() and int(text) > 0 else None


def capped(wanted: int) -> int:
    """`wanted` threads, or fewer where the environment's cap asks for fewer (at least 1)."""
    limit = cap()
    return max(1, wanted if limit is None else min(wanted, limit))
