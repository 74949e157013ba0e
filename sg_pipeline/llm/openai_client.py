"""The real LLM backend: a client for OpenAI-compatible chat-completion servers over httpx.

Works with OpenAI itself and with the servers that copy its wire format (vLLM, Ollama,
llama.cpp's server, other vendors' compatible endpoints). One `OpenAIChatClient` holds one
`httpx.Client`, bounds how many requests it has in flight, retries transient failures with
exponential backoff, and counts what it sent. The API key is read from an environment variable
once and never appears in the client's name, repr, stats, log lines or error messages.
"""

from __future__ import annotations

import email.utils
import json
import logging
import math
import os
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from types import TracebackType
from urllib.parse import urlsplit

import httpx

from sg_pipeline.errors import ConfigError, LLMError, LLMHTTPError, LLMResponseError, LLMTimeout
from sg_pipeline.llm.port import ChatRequest, ChatResponse, Usage

log = logging.getLogger(__name__)

#: Statuses worth another attempt: rate limits, request timeouts and server-side failures.
RETRY_STATUSES = frozenset({408, 429}) | frozenset(range(500, 600))
#: Statuses whose ``Retry-After`` header is honoured.
RETRY_AFTER_STATUSES = frozenset({429, 503})
#: How much of an error response's body goes into the exception message.
BODY_SNIPPET_CHARS = 200
_REDACTED = "[REDACTED]"


@dataclass(frozen=True)
class OpenAIConfig:
    """Where and how to reach an OpenAI-compatible chat-completions server.

    Attributes
    ----------
    base_url : str
        The API root, e.g. ``https://api.openai.com/v1`` or ``http://127.0.0.1:8000/v1``;
        requests go to ``{base_url}/chat/completions``. Must be http(s), without credentials,
        query or fragment.
    model : str
        The model name the server knows, e.g. ``gpt-4o-mini`` or a vLLM served model name.
    api_key_env : str or None
        Name of the environment variable that holds the API key (never the key itself), sent as
        ``Authorization: Bearer <key>``. None: send no key (local servers).
    timeout_s : float
        Seconds to wait for each network step (connect, send, each read) of one attempt.
    max_retries : int
        Attempts after the first one on timeouts, connection errors, HTTP 408/429/5xx and
        unparseable answers; 0 disables retrying.
    backoff_s : float
        Wait before the first retry; doubles on each further retry, up to `max_backoff_s`.
    max_backoff_s : float
        Upper bound on any wait between attempts, including one asked for by ``Retry-After``.
    max_concurrency : int
        Most requests this client has in flight at once, however many threads call it.
    send_seed : bool
        Send the request's seed; set False for servers that reject the ``seed`` field.
    """

    base_url: str
    model: str
    api_key_env: str | None = "OPENAI_API_KEY"
    timeout_s: float = 60.0
    max_retries: int = 4
    backoff_s: float = 0.5
    max_backoff_s: float = 20.0
    max_concurrency: int = 4
    send_seed: bool = True

    def __post_init__(self) -> None:
        url = urlsplit(self.base_url) if isinstance(self.base_url, str) else None
        if url is None or url.scheme not in ("http", "https") or not url.hostname:
            raise ConfigError(f"base_url={safe_url(self.base_url)!r}: expected an http:// or https:// URL with a "
                              "host, e.g. 'http://127.0.0.1:8000/v1'")
        if url.username is not None or url.password is not None:
            # The URL goes into `name` and from there into cache files; credentials must not.
            raise ConfigError("base_url: must not carry credentials (user:password@); "
                              "put the key in an environment variable and name it in api_key_env")
        if url.query or url.fragment:
            # A query is where keys end up by mistake (?key=...): it is never echoed.
            raise ConfigError(f"base_url={safe_url(self.base_url)!r}: must not have a query or fragment (not "
                              "shown), since '/chat/completions' is appended to it; put a key in an environment "
                              "variable and name it in api_key_env")
        if not isinstance(self.model, str) or not self.model.strip():
            raise ConfigError(f"model={self.model!r}: expected a non-empty model name")
        if self.api_key_env == "":
            # An empty name is how a command line says "no key" (a local server without authentication).
            object.__setattr__(self, "api_key_env", None)
        if self.api_key_env is not None and not isinstance(self.api_key_env, str):
            raise ConfigError(f"api_key_env={self.api_key_env!r}: expected an environment variable name, "
                              "or None (or '') for no key")
        if not _positive(self.timeout_s):
            raise ConfigError(f"timeout_s={self.timeout_s!r}: expected a number of seconds > 0")
        if not _whole(self.max_retries) or self.max_retries < 0:
            raise ConfigError(f"max_retries={self.max_retries!r}: expected an integer >= 0")
        if not _non_negative(self.backoff_s):
            raise ConfigError(f"backoff_s={self.backoff_s!r}: expected a number of seconds >= 0")
        if not _non_negative(self.max_backoff_s):
            raise ConfigError(f"max_backoff_s={self.max_backoff_s!r}: expected a number of seconds >= 0")
        if not _whole(self.max_concurrency) or self.max_concurrency < 1:
            raise ConfigError(f"max_concurrency={self.max_concurrency!r}: expected an integer >= 1")


#: What an environment variable name looks like by convention; anything else may be a key pasted
#: in its place, and is not echoed.
_ENV_NAME = re.compile(r"[A-Z_][A-Z0-9_]{0,63}")


def env_name_text(name: str) -> str:
    """`name` quoted for a message if it looks like a variable name, else a note that hides it."""
    if _ENV_NAME.fullmatch(name):
        return repr(name)
    return ("(not shown: not an UPPER_CASE variable name, so perhaps the key itself; give the NAME of the "
            "variable that holds the key)")


def safe_url(url: object) -> str:
    """`url` without what may hold a secret (user:password@, query, fragment), for messages."""
    if not isinstance(url, str):
        return repr(url)
    parts = urlsplit(url)
    host = parts.hostname or ""
    try:
        port = parts.port
    except ValueError:  # a port that is not a number
        port = None
    if port is not None:
        host = f"{host}:{port}"
    scheme = f"{parts.scheme}://" if parts.scheme else ""
    return f"{scheme}{host}{parts.path}" if (scheme or host) else url.split("?", 1)[0].split("#", 1)[0].split("@")[-1]


def _whole(x: object) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _non_negative(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x >= 0


def _positive(x: object) -> bool:
    return _non_negative(x) and x > 0


@dataclass
class ClientStats:
    """What one client sent and got back; updated under a lock, so safe to share between threads.

    Attributes
    ----------
    requests_sent : int
        HTTP attempts, retries included.
    calls_ok, calls_failed : int
        `chat` calls that returned an answer / raised (after their retries).
    retries : int
        Attempts after a call's first.
    prompt_tokens, completion_tokens : int
        Sums over successful calls of the server's reported usage.
    timeouts, connection_errors, bad_responses : int
        Attempts that timed out / failed to connect or broke off / got a 2xx that was not a
        chat completion.
    by_status : dict of int to int
        Attempts per HTTP status of the answer.
    """

    requests_sent: int = 0
    calls_ok: int = 0
    calls_failed: int = 0
    retries: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    timeouts: int = 0
    connection_errors: int = 0
    bad_responses: int = 0
    by_status: dict[int, int] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def add(self, *, status: int | None = None, **counts: int) -> None:
        """Add `counts` to the named counters and, if given, count one answer with `status`."""
        with self._lock:
            for name, n in counts.items():
                setattr(self, name, getattr(self, name) + n)
            if status is not None:
                self.by_status[status] = self.by_status.get(status, 0) + 1

    def snapshot(self) -> dict:
        """A consistent copy of every counter, for reports."""
        with self._lock:
            return {"requests_sent": self.requests_sent, "calls_ok": self.calls_ok,
                    "calls_failed": self.calls_failed, "retries": self.retries,
                    "prompt_tokens": self.prompt_tokens, "completion_tokens": self.completion_tokens,
                    "timeouts": self.timeouts, "connection_errors": self.connection_errors,
                    "bad_responses": self.bad_responses, "by_status": dict(self.by_status)}


class _Retryable(Exception):
    """One failed attempt that another attempt may fix."""

    def __init__(self, error: LLMError, retry_after: float | None = None) -> None:
        super().__init__(str(error))
        self.error = error
        self.retry_after = retry_after


class OpenAIChatClient:
    """An `LLM` backed by an OpenAI-compatible ``/chat/completions`` endpoint.

    Parameters
    ----------
    config : OpenAIConfig
        Endpoint, model, key variable, timeouts, retry and concurrency limits.
    transport : httpx.BaseTransport or None
        Replaces httpx's network transport (tests use `httpx.MockTransport`).
    sleep : callable
        Waits between attempts; tests pass a recorder to check the waits without waiting.
    now : callable
        The current time, UTC, for a ``Retry-After`` given as an HTTP date; tests pass a fixed clock.

    Raises
    ------
    ConfigError
        When `config.api_key_env` names a variable that is unset or empty.
    """

    def __init__(self, config: OpenAIConfig, *, transport: httpx.BaseTransport | None = None,
                 sleep: Callable[[float], None] = time.sleep,
                 now: Callable[[], datetime] = lambda: datetime.now(timezone.utc)) -> None:
        self.config = config
        self._now = now
        self._base = config.base_url.rstrip("/")
        self._url = f"{self._base}/chat/completions"
        self._sleep = sleep
        self._key = ""
        if config.api_key_env is not None:
            self._key = os.environ.get(config.api_key_env, "")
            if not self._key:
                raise ConfigError(f"api_key_env={env_name_text(config.api_key_env)}: that environment variable is "
                                  "unset or empty; set it to the API key, or use api_key_env=None (--llm-api-key-env "
                                  "'') for a server without authentication")
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self._key:
            headers["Authorization"] = f"Bearer {self._key}"
        self._http = httpx.Client(
            headers=headers, transport=transport, timeout=httpx.Timeout(config.timeout_s),
            # The semaphore already bounds requests in flight; a pool that size never makes one wait.
            limits=httpx.Limits(max_connections=config.max_concurrency,
                                max_keepalive_connections=config.max_concurrency))
        self._slots = threading.BoundedSemaphore(config.max_concurrency)
        self.stats = ClientStats()

    @property
    def name(self) -> str:
        """``openai:<model>@<base_url>``: the backend's identity in cache keys (no key in it)."""
        return f"openai:{self.config.model}@{self._base}"

    def __repr__(self) -> str:
        return f"OpenAIChatClient({self.name!r}, max_concurrency={self.config.max_concurrency})"

    def chat(self, request: ChatRequest) -> ChatResponse:
        """Answer `request`, retrying transient failures.

        Raises
        ------
        LLMTimeout
            The last attempt timed out.
        LLMHTTPError
            The server answered an error status: at once for one not worth retrying (400, 401,
            404, ...), else after the last retry.
        LLMResponseError
            The last attempt's answer was not a chat completion.
        LLMError
            The last attempt could not connect or the connection broke off.
        """
        cfg = self.config
        # Serialised once, so every attempt sends the same bytes.
        body = json.dumps(self._payload(request)).encode()
        for attempt in range(cfg.max_retries + 1):
            try:
                response = self._attempt(body)
            except _Retryable as failure:
                error = failure.error
                if attempt == cfg.max_retries:
                    break
                if failure.retry_after is not None:
                    delay = min(failure.retry_after, cfg.max_backoff_s)
                else:
                    delay = min(cfg.backoff_s * 2 ** attempt, cfg.max_backoff_s)
                log.debug("retry %d/%d for %s in %.3f s: %s", attempt + 1, cfg.max_retries, self.name, delay, error)
                self.stats.add(retries=1)
                self._sleep(delay)
                continue
            except LLMError as e:
                self.stats.add(calls_failed=1)
                log.warning("%s: call failed without retry: %s", self.name, e)
                raise
            self.stats.add(calls_ok=1, prompt_tokens=response.usage.prompt_tokens,
                           completion_tokens=response.usage.completion_tokens)
            return response
        self.stats.add(calls_failed=1)
        log.warning("%s: call failed after %d attempts: %s", self.name, cfg.max_retries + 1, error)
        raise error

    def close(self) -> None:
        """Close the connection pool; the client cannot be used afterwards."""
        self._http.close()

    def __enter__(self) -> OpenAIChatClient:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _payload(self, request: ChatRequest) -> dict:
        payload = {"model": self.config.model, "messages": [m.to_openai() for m in request.messages],
                   "temperature": request.temperature, "max_tokens": request.max_tokens}
        if self.config.send_seed and request.seed is not None:
            payload["seed"] = request.seed
        return payload

    def _attempt(self, body: bytes) -> ChatResponse:
        """One HTTP attempt: the answer, `_Retryable`, or a final `LLMError`."""
        where = f"POST {self._url} (model {self.config.model})"
        with self._slots:
            self.stats.add(requests_sent=1)
            try:
                r = self._http.post(self._url, content=body)
            except httpx.TimeoutException as e:
                self.stats.add(timeouts=1)
                raise _Retryable(LLMTimeout(f"{where}: no answer within timeout_s={self.config.timeout_s} "
                                            f"({type(e).__name__}: {self._redact(str(e))})")) from e
            except httpx.TransportError as e:
                self.stats.add(connection_errors=1)
                raise _Retryable(LLMError(f"{where}: connection failed "
                                          f"({type(e).__name__}: {self._redact(str(e))})")) from e
            except httpx.RequestError as e:  # e.g. a body that does not decode
                self.stats.add(bad_responses=1)
                raise _Retryable(LLMResponseError(f"{where}: unreadable answer "
                                                  f"({type(e).__name__}: {self._redact(str(e))})")) from e
        self.stats.add(status=r.status_code)
        if not r.is_success:
            error = LLMHTTPError(r.status_code, f"{where}: HTTP {r.status_code} {r.reason_phrase}: "
                                                f"{self._snippet(r.text)}")
            if r.status_code not in RETRY_STATUSES:
                raise error
            retry_after = None
            if r.status_code in RETRY_AFTER_STATUSES:
                retry_after = parse_retry_after(r.headers.get("Retry-After"), self._now())
            raise _Retryable(error, retry_after)
        try:
            return self._parse(r.json())
        except (ValueError, KeyError, IndexError, TypeError) as e:  # JSONDecodeError is a ValueError
            self.stats.add(bad_responses=1)
            raise _Retryable(LLMResponseError(
                f"{where}: HTTP {r.status_code} but not a chat completion "
                f"({type(e).__name__}: {self._redact(str(e))}); body: {self._snippet(r.text)}")) from e

    def _parse(self, doc: object) -> ChatResponse:
        if not isinstance(doc, dict):
            raise TypeError(f"expected a JSON object, got {type(doc).__name__}")
        text = doc["choices"][0]["message"]["content"]
        if not isinstance(text, str):
            raise TypeError(f"choices[0].message.content is {type(text).__name__}, expected a string")
        usage = doc.get("usage") or {}
        if not isinstance(usage, dict):
            raise TypeError(f"usage is {type(usage).__name__}, expected an object")
        model = doc.get("model")
        return ChatResponse(text, Usage(int(usage.get("prompt_tokens") or 0), int(usage.get("completion_tokens") or 0)),
                            model if isinstance(model, str) and model else self.config.model)

    def _redact(self, text: str) -> str:
        # A misbehaving server or proxy could echo the Authorization header back.
        return text.replace(self._key, _REDACTED) if self._key else text

    def _snippet(self, text: str) -> str:
        # Redact before cutting, so a cut never leaves part of the key behind.
        flat = " ".join(self._redact(text).split())
        return flat if len(flat) <= BODY_SNIPPET_CHARS else flat[:BODY_SNIPPET_CHARS] + "..."


def parse_retry_after(value: str | None, now: datetime | None = None) -> float | None:
    """Seconds to wait from a ``Retry-After`` header (delay seconds, or an HTTP-date counted from `now`,
    UTC, the current time where None); None if absent or bad."""
    if value is None or not value.strip():
        return None
    try:
        seconds = float(value)
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(value)
        except (TypeError, ValueError):
            return None
        if when.tzinfo is None:
            when = when.replace(tzinfo=timezone.utc)
        seconds = (when - (now or datetime.now(timezone.utc))).total_seconds()
    return max(0.0, seconds) if math.isfinite(seconds) else None
