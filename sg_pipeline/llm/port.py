"""The LLM port: what the pipeline asks of any LLM, real or mock.

A backend has a `name` (its identity in cache keys: model and endpoint, or the mock and its
settings) and one method, `chat`. Requests are plain frozen data, so the same request always has
the same cache key; images travel as PNG bytes and enter the key by their hash.
"""

from __future__ import annotations

import base64
import hashlib
import json
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable


@dataclass(frozen=True)
class Message:
    """One chat message.

    Attributes
    ----------
    role : str
        ``"system"``, ``"user"`` or ``"assistant"``.
    text : str
        The message text.
    images : tuple of bytes
        PNG-encoded images sent with the text (for a vision-language model).
    """

    role: str
    text: str
    images: tuple[bytes, ...] = ()

    def to_openai(self) -> dict:
        """The message in the OpenAI chat-completions wire format."""
        if not self.images:
            return {"role": self.role, "content": self.text}
        parts: list[dict] = [{"type": "text", "text": self.text}]
        for png in self.images:
            url = "data:image/png;base64," + base64.b64encode(png).decode()
            parts.append({"type": "image_url", "image_url": {"url": url}})
        return {"role": self.role, "content": parts}

    @classmethod
    def from_openai(cls, msg: dict) -> Message:
        """Inverse of `to_openai` (the mock server's side of the wire)."""
        content = msg.get("content", "")
        if isinstance(content, str):
            return cls(str(msg.get("role", "user")), content)
        texts, images = [], []
        for part in content or []:
            if part.get("type") == "text":
                texts.append(str(part.get("text", "")))
            elif part.get("type") == "image_url":
                url = str(part.get("image_url", {}).get("url", ""))
                if url.startswith("data:") and "," in url:
                    images.append(base64.b64decode(url.split(",", 1)[1]))
        return cls(str(msg.get("role", "user")), "\n".join(texts), tuple(images))


@dataclass(frozen=True)
class ChatRequest:
    """A chat-completion request.

    Attributes
    ----------
    messages : tuple of Message
        The conversation, system message first.
    temperature : float
        Sampling temperature (the paper uses 0.1).
    seed : int or None
        Sampling seed, sent where the server supports it; polling rounds differ by their seed.
    max_tokens : int
        Upper bound on the answer's length.
    template : str
        ``"name@version"`` of the prompt template that made it; part of the cache key, so a
        changed template never reuses old answers.
    """

    messages: tuple[Message, ...]
    temperature: float = 0.1
    seed: int | None = None
    max_tokens: int = 256
    template: str = ""

    @property
    def prompt(self) -> str:
        """The text of the last user message (what mocks read)."""
        for m in reversed(self.messages):
            if m.role == "user":
                return m.text
        return ""

    def key(self, backend: str) -> str:
        """Hex SHA-256 identifying this request to `backend`; never includes credentials."""
        doc = {
            "backend": backend,
            "template": self.template,
            "temperature": self.temperature,
            "seed": self.seed,
            "max_tokens": self.max_tokens,
            "messages": [{"role": m.role, "text": m.text,
                          "images": [hashlib.sha256(i).hexdigest() for i in m.images]} for m in self.messages],
        }
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class Usage:
    """Token counts of one answer, as the server reports them."""

    prompt_tokens: int = 0
    completion_tokens: int = 0


@dataclass(frozen=True)
class ChatResponse:
    """An answer.

    Attributes
    ----------
    text : str
        The assistant's message text, unparsed.
    usage : Usage
        Token counts.
    model : str
        The model that answered.
    cached : bool
        True when it came from the on-disk cache (no request was sent).
    """

    text: str
    usage: Usage = field(default_factory=Usage)
    model: str = ""
    cached: bool = False


@runtime_checkable
class LLM(Protocol):
    """Any chat LLM: the real HTTP client, a mock, or a wrapper (cache, recorder)."""

    @property
    def name(self) -> str:
        """Identity of the backend for cache keys (model and endpoint, or mock and settings)."""
        ...

    def chat(self, request: ChatRequest) -> ChatResponse:
        """Answer `request`, or raise `sg_pipeline.errors.LLMError` once retries are spent."""
        ...
