"""An on-disk response cache in front of any LLM: a rerun sends nothing and repeats exactly.

One JSON file per request, named by `ChatRequest.key` and sharded by its first two hex digits.
Files hold the answer and the template name only: no headers, no credentials. Writes are atomic,
so a run killed half-way leaves a cache that the next run resumes from.
"""

from __future__ import annotations

import json
import os
import threading
from dataclasses import dataclass
from pathlib import Path

from sensors.dataset import atomic_write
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

    @property
    def name(self) -> str:
        return self.inner.name

    def path(self, request: ChatRequest) -> Path:
        key = request.key(self.inner.name)
        return self.directory / key[:2] / f"{key}.json"

    def chat(self, request: ChatRequest) -> ChatResponse:
        path = self.path(request)
        try:
            doc = json.loads(path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            doc = None
        if doc is not None:
            with self._lock:
                self.stats.hits += 1
            u = doc.get("usage", {})
            return ChatResponse(doc["text"], Usage(u.get("prompt_tokens", 0), u.get("completion_tokens", 0)),
                                doc.get("model", ""), cached=True)
        with self._lock:
            self.stats.misses += 1  # a request sent to the backend, answered or not
        response = self.inner.chat(request)  # failures are not cached: a rerun retries them
        path.parent.mkdir(parents=True, exist_ok=True)
        body = {"template": request.template, "backend": self.inner.name, "model": response.model,
                "text": response.text,
                "usage": {"prompt_tokens": response.usage.prompt_tokens,
                          "completion_tokens": response.usage.completion_tokens}}
        atomic_write(path, json.dumps(body, sort_keys=True).encode())
        return response
