"""How many threads a run's parts use: its bounds, and the one place that reads the environment's default.

A run's thread count is a field of its config (``RunConfig.threads``, ``--threads``), handed
explicitly to every part that runs threads (the lighting bake, the PNG writers, the objects layer,
scoring); those parts take it as an argument with a default of their own, and read no environment.
The results never depend on it. `THREADS_ENV` only sets the default of that field, here and
nowhere else, so that a machine (a CI runner, a shared box) can lower it for every command at once.
"""

from __future__ import annotations

import os

#: The environment variable of the default thread count: an integer in [1, `MAX_THREADS`].
THREADS_ENV = "SIMHARNESS_THREADS"
#: The thread count where the environment sets none (or nothing valid): two keep a 2-core machine busy.
DEFAULT_THREADS = 2
#: More threads per part than this only add memory and contention.
MAX_THREADS = 64


def default_threads() -> int:
    """`THREADS_ENV` where it holds an integer in [1, `MAX_THREADS`], else `DEFAULT_THREADS`."""
    text = os.environ.get(THREADS_ENV, "").strip()
    return int(text) if text.isdigit() and 1 <= int(text) <= MAX_THREADS else DEFAULT_THREADS
