"""Many requests at once, with bounded concurrency; failures come back as values, not exceptions."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

from sg_pipeline.errors import LLMError
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse


def chat_many(llm: LLM, requests: Sequence[ChatRequest], *, concurrency: int = 4,
              progress: Callable[[int], None] | None = None) -> list[ChatResponse | LLMError]:
    """Answers in the order of `requests`; an `LLMError` in place of each call that failed for good.

    `progress`, if given, is called with 1 after each finished request (from worker threads).
    """
    def one(req: ChatRequest) -> ChatResponse | LLMError:
        try:
            return llm.chat(req)
        except LLMError as e:
            return e
        finally:
            if progress is not None:
                progress(1)

    if concurrency <= 1 or len(requests) <= 1:
        return [one(r) for r in requests]
    pool = ThreadPoolExecutor(max_workers=concurrency)
    try:
        return list(pool.map(one, requests))
    finally:
        # Not `with`: a caller interrupted (Ctrl-C) must not wait for every request still queued to be
        # sent, or for the ones in flight (each up to its timeout); they are dropped.
        pool.shutdown(wait=False, cancel_futures=True)
