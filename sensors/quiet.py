"""pybullet without its build banner.

pybullet's C code prints ``pybullet build time: ...`` when the module is first imported, straight to
the process's standard output or error (file descriptors 1 and 2, past Python's `sys.stdout`), so
every command that loads the simulator printed it. `import_pybullet` imports the module with both
descriptors pointed at /dev/null for the moment of the import; every module of ours that uses
pybullet takes it from here.
"""

from __future__ import annotations

import ctypes
import os
import sys
from types import ModuleType


def import_pybullet() -> ModuleType:
    """The pybullet module, its banner kept off the terminal (`ImportError` where it is not installed)."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            stream.flush()  # what Python wrote before goes out before the descriptors move
    saved = [os.dup(fd) for fd in (1, 2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in (1, 2):
            os.dup2(null, fd)
        import pybullet

        ctypes.CDLL(None).fflush(None)  # a banner buffered in C's stdio goes to /dev/null, not later
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(null)
    return pybullet
