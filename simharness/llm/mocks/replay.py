"""`replay`: answers recorded from a real backend, keyed by request, for CI without network.

A recording is a JSON-lines file: a header ``{"backend": name}`` and then one line per answer,
``{"key", "template", "temperature", "text", "model", "usage"}``, and for room classification and
polling (templates ``room_classify*``, ``room_poll*``) ``prompt``, the user message asked, which
`simharness.llm.mocks.rates` reads (older recordings lack it; other prompts, such as a graph
search's, are long and are left out). `RecordingLLM` writes one
around any backend; `ReplayLLM` takes the recorded backend's name, so its requests have the
recorded keys. Recordings hold prompts and answers only: never headers or credentials.
"""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path

from sg_pipeline.errors import ReplayMissError
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Usage
from sensors.files import read_bounded
from simharness.errors import UsageError

#: Templates whose prompts a recording keeps (the room answers `simharness.llm.mocks.rates` reads).
_PROMPTS_KEPT = ("room_classify", "room_poll")


class RecordingLLM:
    """Wraps `inner` and appends every answer it gives to the recording at `path`."""

    def __init__(self, inner: LLM, path: str | os.PathLike) -> None:
        self.inner = inner
        self.path = Path(path)
        self._lock = threading.Lock()
        if self.path.exists():
            header = _header(self.path)
            if header != inner.name:
                raise UsageError(f"recording {self.path} is of backend {header!r}, not {inner.name!r}: "
                                 "record into a new file")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(json.dumps({"backend": inner.name}) + "\n")

    @property
    def name(self) -> str:
        return self.inner.name

    def chat(self, request: ChatRequest) -> ChatResponse:
        r = self.inner.chat(request)
        line = {"key": request.key(self.inner.name), "template": request.template,
                "temperature": request.temperature, "text": r.text, "model": r.model,
                "usage": {"prompt_tokens": r.usage.prompt_tokens, "completion_tokens": r.usage.completion_tokens}}
        if request.template.startswith(_PROMPTS_KEPT):
            line["prompt"] = request.prompt
        with self._lock, self.path.open("a") as f:
            f.write(json.dumps(line, sort_keys=True) + "\n")
        return r


class ReplayLLM:
    """Answers from a recording; a request it has not seen raises `ReplayMissError`."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise UsageError(f"no recording at {self.path}; make one with --record FILE on a real backend")
        self._name = _header(self.path)
        self.answers: dict[str, dict] = {}
        for i, line in enumerate(_lines(self.path)[1:], start=2):
            doc = _answer(line, f"{self.path}:{i}")
            self.answers[doc["key"]] = doc

    @property
    def name(self) -> str:
        return self._name

    def chat(self, request: ChatRequest) -> ChatResponse:
        doc = self.answers.get(request.key(self._name))
        if doc is None:
            raise ReplayMissError(f"replay {self.path.name}: no recorded answer for this {request.template or 'request'} "
                                  f"({len(self.answers)} recorded); re-record with --record")
        u = doc.get("usage", {})
        return ChatResponse(doc["text"], Usage(u.get("prompt_tokens", 0), u.get("completion_tokens", 0)),
                            doc.get("model", ""))


def _lines(path: Path) -> list[str]:
    """The lines of the recording at `path`, read bounded; `UsageError` naming it where it cannot be."""
    try:
        return read_bounded(path).decode().splitlines()
    except OSError as e:
        raise UsageError(f"recording {path}: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise UsageError(f"recording {path} is not text (UTF-8): {e}") from None


def _header(path: Path) -> str:
    lines = _lines(path)
    try:
        doc = json.loads(lines[0]) if lines else None
    except ValueError:
        doc = None
    if not isinstance(doc, dict) or not isinstance(doc.get("backend"), str):
        raise UsageError(f"{path} is not a recording (its first line must be {{\"backend\": NAME}})")
    return doc["backend"]


def _answer(line: str, where: str) -> dict:
    """One recorded answer, checked: a key and a text (strings), a model (a string) and usage (token
    counts) where given; `UsageError` naming the line otherwise."""
    try:
        doc = json.loads(line)
    except ValueError as e:
        raise UsageError(f"{where}: not a recorded answer (not JSON: {e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("key"), str) or not isinstance(doc.get("text"), str):
        raise UsageError(f"{where}: not a recorded answer (an object with a string 'key' and 'text')")
    usage = doc.get("usage", {})
    if not isinstance(usage, dict) or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0
                                              for v in usage.values()):
        raise UsageError(f"{where}: 'usage' = {usage!r} is not token counts (integers >= 0)")
    if not isinstance(doc.get("model", ""), str):
        raise UsageError(f"{where}: 'model' = {doc['model']!r} is not a string")
    return doc
