"""CPU seconds, the measure every benchmark table reports beside wall time (scripts import it as a
sibling: they run as ``python benchmarks/NAME.py``)."""

from __future__ import annotations

import resource


def self_cpu() -> float:
    """CPU seconds of this process, every thread (Open3D's and pybullet's included)."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def children_cpu() -> float:
    """CPU seconds of this process's finished child processes (a command run through subprocess)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime
