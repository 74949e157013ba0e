"""An on-disk response cache in front of any LLM: a rerun sends nothing and repeats exactly.

One JSON file per request, named by `ChatRequest.key` and sharded by its first two hex digits.
Files hold the answer and the template name only: no headers, no credentials. Writes are atomic,
so a run killed half-way leaves a cache that the next run resumes from; an entry that is not whole
(cut short, overwritten, not a regular file) is a miss: the request is sent again and stored anew.
"""

from __future__ import annotations

import json
import os
import threading
from dataclasses import dataclass
from pathlib import Path

from sensors.dataset import atomic_write
from sensors.files import read_bounded
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Usage


@dataclass
class CacheStats:
    hits: int = 0
    misses: int = 0


class CachedLLM:
    """Wraps `inner`; answers from `directory` when it can, else asks `inner` and stores the answer."""

    def __init__(self, inner: LLM, directory: str | os.PathLike) -> None:
        self.inner = inner
        self.directory = Path(directory)
        self.stats = CacheStats()
        self._lock = threading.Lock()
        # Requests being sent, by entry: the pipeline asks on several threads, and a second caller of
        # the same request waits for the first's answer instead of paying for it again (the counts are
        # then the same whatever the threads' timing).
        self._sending: dict[Path, threading.Event] = {}

    @property
    def name(self) -> str:
        return self.inner.name

    def path(self, request: ChatRequest) -> Path:
        key = request.key(self.inner.name)
        return self.directory / key[:2] / f"{key}.json"

    def chat(self, request: ChatRequest) -> ChatResponse:
        path = self.path(request)
        while True:
            cached = _entry(path)
            if cached is not None:
                with self._lock:
                    self.stats.hits += 1
                return cached
            with self._lock:
                sending = self._sending.get(path)
                # No sender: none yet, or one that stored its answer since the look above (it does so
                # before it leaves `_sending`), so the entry is looked up again here, under the lock.
                if sending is None and (cached := _entry(path)) is not None:
                    self.stats.hits += 1
                    return cached
                if sending is None:
                    self._sending[path] = threading.Event()
                    self.stats.misses += 1  # a request sent to the backend, answered or not
                    break
            sending.wait()  # then its answer is stored; if it failed, this caller sends the request itself
        try:
            return self._send(request, path)
        finally:
            with self._lock:
                self._sending.pop(path).set()

    def _send(self, request: ChatRequest, path: Path) -> ChatResponse:
        response = self.inner.chat(request)  # failures are not cached: a rerun retries them
        path.parent.mkdir(parents=True, exist_ok=True)
        body = {"template": request.template, "backend": self.inner.name, "model": response.model,
                "text": response.text,
                "usage": {"prompt_tokens": response.usage.prompt_tokens,
                          "completion_tokens": response.usage.completion_tokens}}
        atomic_write(path, json.dumps(body, sort_keys=True).encode())
        return response


#: The largest cache entry read: an answer and its template name, a few kilobytes.
MAX_ENTRY_BYTES = 16 << 20


def _entry(path: Path) -> ChatResponse | None:
    """The answer stored at `path`; None where there is none or it is not a whole entry (cut short,
    overwritten, a device or a folder there): a miss, so the request is sent again and stored anew."""
    try:
        doc = json.loads(read_bounded(path, MAX_ENTRY_BYTES))
    except (OSError, ValueError):  # ValueError: JSONDecodeError, or bytes that are not UTF-8
        return None
    if not isinstance(doc, dict) or not isinstance(doc.get("text"), str):
        return None
    usage = doc.get("usage", {})
    if not isinstance(usage, dict):
        return None
    tokens = [usage.get(k, 0) for k in ("prompt_tokens", "completion_tokens")]
    if not all(isinstance(t, int) and not isinstance(t, bool) and t >= 0 for t in tokens):
        return None
    model = doc.get("model", "")
    return ChatResponse(doc["text"], Usage(*tokens), model if isinstance(model, str) else "", cached=True)
