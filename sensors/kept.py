"""Results kept for the same inputs, per process: the last few of an expensive pure computation (the
lighting bake, scoring's surface trees), found again by a digest of everything it reads.

A digest covers each array's dtype, shape and bytes, so two inputs that differ anywhere, even below
the precision a repr or a JSON file rounds to, never share a result.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Hashable
from typing import Generic, TypeVar

import numpy as np

T = TypeVar("T")


class Digest:
    """A running digest of arrays and names (blake2b, 20 bytes)."""

    def __init__(self) -> None:
        self._h = hashlib.blake2b(digest_size=20)

    def array(self, array) -> Digest:
        """Adds `array`'s dtype, shape and bytes."""
        a = np.ascontiguousarray(array)
        self._h.update(f"{a.dtype.str}{a.shape}".encode())
        self._h.update(a.data)
        return self

    def text(self, text: str) -> Digest:
        """Adds `text`, ended so that no two sequences of texts run together the same."""
        self._h.update(text.encode() + b"\0")
        return self

    def digest(self) -> bytes:
        return self._h.digest()


class Kept(Generic[T]):
    """The last `size` values put, by key, for any thread; a value got moves to the newest."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._values: OrderedDict[Hashable, T] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable) -> T | None:
        with self._lock:
            value = self._values.get(key)
            if value is not None:
                self._values.move_to_end(key)
            return value

    def put(self, key: Hashable, value: T) -> None:
        with self._lock:
            self._values[key] = value
            self._values.move_to_end(key)
            while len(self._values) > self.size:
                self._values.popitem(last=False)
