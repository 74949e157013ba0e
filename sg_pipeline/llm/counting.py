"""Counting the calls made through an LLM and those that failed for good, per prompt template.

The pipeline records a failed call where it happens (on the node it was for) and goes on; this
wrapper counts them all in one place, so a run can report one number and gate on it.
"""

from __future__ import annotations

import threading

from sg_pipeline.errors import LLMError
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse


def failure_gate(calls: int, failed: int, max_failures: float) -> str | None:
    """Why `failed` of `calls` LLM calls fail a quality gate that allows a share `max_failures` of
    failed calls, in [0, 1]; None when they pass (and when there were no calls). The one rule of
    every command that gates on its LLM (run, build, eval-polling, eval-queries)."""
    if not calls or failed / calls <= max_failures:
        return None
    return (f"{failed} of {calls} LLM calls failed after retries ({failed / calls:.0%}), more than "
            f"max_llm_failures {max_failures:g}")


class CountingLLM:
    """Wraps `inner`; counts every `chat` call and every one that raised `LLMError`.

    Thread-safe: the pipeline fans calls out over threads.
    """

    def __init__(self, inner: LLM) -> None:
        self.inner = inner
        self._lock = threading.Lock()
        self._calls: dict[str, list[int]] = {}  # template -> [calls, failed]

    @property
    def name(self) -> str:
        return self.inner.name

    def chat(self, request: ChatRequest) -> ChatResponse:
        failed = 0
        try:
            return self.inner.chat(request)
        except LLMError:
            failed = 1
            raise
        finally:
            with self._lock:
                row = self._calls.setdefault(request.template or "", [0, 0])
                row[0] += 1
                row[1] += failed

    def counts(self) -> dict:
        """``calls``, ``failed`` (after retries), ``failed_share`` and the same per template."""
        with self._lock:
            rows = {k: tuple(v) for k, v in sorted(self._calls.items())}
        calls = sum(c for c, _ in rows.values())
        failed = sum(f for _, f in rows.values())
        return {"calls": calls, "failed": failed, "failed_share": failed / calls if calls else 0.0,
                "by_template": {k: {"calls": c, "failed": f} for k, (c, f) in rows.items()}}
