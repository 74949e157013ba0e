"""An OpenAI-compatible chat-completions server on loopback, backed by any `LLM`, with fault injection.

It lets the real HTTP client (`sg_pipeline.llm.openai_client`) and anything built on it run
against a mock backend over a real socket, and injects the failures real servers produce: rate
limits (429 with ``Retry-After``), server errors (500), stalls longer than the client's timeout,
and 200 answers that are not chat completions. Which fault a request gets is decided from a hash
of the seed, the request body and how often the server has seen that same body, so a run's
faults do not depend on thread scheduling and a retried request can succeed on a later attempt.

The server only ever binds a loopback address: it has no TLS, and its optional API-key check
exists to test clients, not to protect anything.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import json
import logging
import math
import os
import socket
import threading
from dataclasses import dataclass, field, fields
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from types import TracebackType

from sg_pipeline.llm.openai_client import env_name_text
from sg_pipeline.llm.port import LLM, ChatRequest, Message
from simharness.errors import UsageError

log = logging.getLogger(__name__)

#: Names of the injected fault kinds, as counted in `MockServerStats.faults`.
FAULT_KINDS = ("429", "500", "timeout", "garbage")
#: The forms a garbage answer takes, as counted in `MockServerStats.garbage_forms`.
GARBAGE_FORMS = ("not-json", "no-choices", "truncated")


@dataclass(frozen=True)
class FaultConfig:
    """Which failures the mock server injects, and how often.

    Each chat-completion attempt gets at most one fault; the probabilities are of disjoint
    outcomes, so they must sum to at most 1 (the rest of the attempts are answered normally).

    Attributes
    ----------
    latency_s : float
        Seconds added before every answer, faulty or not.
    p_429 : float
        Probability of ``429 Too Many Requests`` with ``Retry-After: <retry_after_s>``.
    p_500 : float
        Probability of ``500 Internal Server Error``.
    p_timeout : float
        Probability of stalling `timeout_s` before answering (meant to exceed the client's
        timeout, so the client gives up first).
    p_garbage : float
        Probability of a 200 whose body is not a chat completion: by turns non-JSON text, JSON
        without ``choices``, or truncated JSON.
    retry_after_s : float
        The ``Retry-After`` value sent with a 429, in seconds.
    timeout_s : float
        How long a stall lasts, in seconds.
    seed : int
        Seeds the fault draws; the same seed and requests give the same faults.
    fault_attempts : int or None
        Inject faults only into the first `fault_attempts` attempts of each distinct request
        body, answering later ones normally (e.g. 1 with ``p_429=1.0``: every request is
        rate-limited once, then succeeds). None: every attempt may get a fault.
    """

    latency_s: float = 0.0
    p_429: float = 0.0
    p_500: float = 0.0
    p_timeout: float = 0.0
    p_garbage: float = 0.0
    retry_after_s: float = 0.05
    timeout_s: float = 2.0
    seed: int = 0
    fault_attempts: int | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("p_"):
                if not _number(value) or not 0.0 <= value <= 1.0:
                    raise UsageError(f"{f.name}={value!r}: expected a probability in [0, 1]")
            elif f.name.endswith("_s"):
                if not _number(value) or value < 0:
                    raise UsageError(f"{f.name}={value!r}: expected a number of seconds >= 0")
        total = self.p_429 + self.p_500 + self.p_timeout + self.p_garbage
        if total > 1.0 + 1e-9:
            raise UsageError(f"p_429 + p_500 + p_timeout + p_garbage = {total:g}: the fault probabilities "
                             "must sum to at most 1")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise UsageError(f"seed={self.seed!r}: expected an integer")
        if self.fault_attempts is not None and (
                not isinstance(self.fault_attempts, int) or isinstance(self.fault_attempts, bool)
                or self.fault_attempts < 0):
            raise UsageError(f"fault_attempts={self.fault_attempts!r}: expected an integer >= 0, or None")


def _number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass
class MockServerStats:
    """What the server received and answered; updated under a lock from the handler threads.

    Attributes
    ----------
    requests : int
        HTTP requests received, on any path.
    ok : int
        Chat completions answered normally (200 with a completion).
    bad_requests : int
        Requests answered 400 (malformed body) or 404 (unknown path).
    unauthorized : int
        Requests answered 401 (missing or wrong API key).
    backend_errors : int
        Chat completions answered 500 because the backend raised.
    faults : dict of str to int
        Injected faults per kind (`FAULT_KINDS`).
    garbage_forms : dict of str to int
        Garbage answers per form (`GARBAGE_FORMS`).
    in_flight : int
        Chat completions being handled now.
    max_in_flight : int
        Most chat completions handled at once so far; a request counts from when its body has
        been read until just before its answer is written, so a client's next request (sent
        after it read an answer) never overlaps the previous one here.
    """

    requests: int = 0
    ok: int = 0
    bad_requests: int = 0
    unauthorized: int = 0
    backend_errors: int = 0
    faults: dict[str, int] = field(default_factory=lambda: dict.fromkeys(FAULT_KINDS, 0))
    garbage_forms: dict[str, int] = field(default_factory=lambda: dict.fromkeys(GARBAGE_FORMS, 0))
    in_flight: int = 0
    max_in_flight: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def add(self, **counts: int) -> None:
        """Add `counts` to the named counters."""
        with self._lock:
            for name, n in counts.items():
                setattr(self, name, getattr(self, name) + n)

    def fault(self, kind: str, form: str | None = None) -> None:
        """Count one injected fault of `kind` (and its garbage `form`)."""
        with self._lock:
            self.faults[kind] += 1
            if form is not None:
                self.garbage_forms[form] += 1

    def enter(self) -> None:
        with self._lock:
            self.in_flight += 1
            self.max_in_flight = max(self.max_in_flight, self.in_flight)

    def leave(self) -> None:
        with self._lock:
            self.in_flight -= 1


def _loopback_host(host: str) -> tuple[str, socket.AddressFamily]:
    """The address to bind for `host` and its family, or UsageError unless it is loopback."""
    if host == "localhost":
        # Bind the address itself: a resolver could map "localhost" elsewhere.
        return "127.0.0.1", socket.AF_INET
    try:
        addr = ipaddress.ip_address(host)
    except ValueError:
        addr = None
    if addr is None or not addr.is_loopback:
        raise UsageError(f"host={host!r}: the mock LLM server listens on loopback only; "
                         "use 127.0.0.1 (or another 127.x.y.z), ::1 or localhost")
    return str(addr), socket.AF_INET6 if addr.version == 6 else socket.AF_INET


class MockLLMServer:
    """Serves `backend` as an OpenAI-compatible API on a loopback port, injecting `faults`.

    The socket is bound on construction, so `url` is known at once (with ``port=0`` the OS picks
    a free port); `start` serves from a daemon thread, `serve_forever` in the foreground, and
    `stop` (or leaving the ``with`` block) releases the port.

    Parameters
    ----------
    backend : LLM
        Answers the chat completions.
    faults : FaultConfig
        Failures to inject.
    host : str
        A loopback address: 127.0.0.0/8, ``::1`` or ``localhost``.
    port : int
        Port to bind; 0 for any free one.
    api_key_env : str or None
        If set, the name of an environment variable whose value requests must carry as
        ``Authorization: Bearer <value>`` (else 401).

    Notes
    -----
    Endpoints: ``POST /v1/chat/completions`` (a malformed body gets 400, a backend that raises
    500, both with an OpenAI-style error object) and ``GET /v1/models`` (lists the backend's name).
    """

    def __init__(self, backend: LLM, faults: FaultConfig = FaultConfig(), host: str = "127.0.0.1",
                 port: int = 0, api_key_env: str | None = None) -> None:
        address, family = _loopback_host(host)
        if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
            raise UsageError(f"port={port!r}: expected an integer in 0..65535 (0: any free port)")
        self.backend = backend
        self.faults = faults
        self.stats = MockServerStats()
        self._key: str | None = None
        if api_key_env is not None:
            self._key = os.environ.get(api_key_env)
            if not self._key:
                raise UsageError(f"api_key_env={env_name_text(api_key_env)}: that environment variable is unset "
                                 "or empty; set it to the key clients must send")
        self._seen: dict[bytes, int] = {}
        self._seen_lock = threading.Lock()
        # Wakes stalled handlers on stop, so stopping never waits out a stall.
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._httpd = _Server((address, port), family, self)
        self._host = f"[{address}]" if family == socket.AF_INET6 else address

    @property
    def url(self) -> str:
        """The API root to give a client, e.g. ``http://127.0.0.1:54321/v1``."""
        return f"http://{self._host}:{self._httpd.server_address[1]}/v1"

    def start(self) -> MockLLMServer:
        """Serve from a daemon thread; returns self."""
        if self._thread is not None:
            raise UsageError("MockLLMServer.start: the server is already running")
        # A short poll interval: stop() waits up to one interval for the serve loop to notice.
        self._thread = threading.Thread(target=self._httpd.serve_forever, kwargs={"poll_interval": 0.02},
                                        name=f"mock-llm {self.url}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving and release the port; requests still being handled are cut off."""
        self._stopping.set()
        if self._thread is not None:
            # shutdown() waits for the serve loop, so only call it when one is running.
            self._httpd.shutdown()
            self._thread.join()
            self._thread = None
        self._httpd.server_close()

    def serve_forever(self) -> None:
        """Serve in the foreground until KeyboardInterrupt, then release the port."""
        try:
            self._httpd.serve_forever()
        except KeyboardInterrupt:
            log.info("mock LLM server at %s: interrupted, stopping", self.url)
        finally:
            self._stopping.set()
            self._httpd.server_close()

    def __enter__(self) -> MockLLMServer:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()

    def authorized(self, header: str | None) -> bool:
        """Whether an ``Authorization`` header value passes the key check."""
        if self._key is None:
            return True
        return header is not None and hmac.compare_digest(header.encode(), f"Bearer {self._key}".encode())

    def draw_fault(self, body: bytes) -> tuple[str | None, str | None, int]:
        """The fault kind (or None), garbage form (or None) and attempt number for this body."""
        digest = hashlib.sha256(body).digest()
        with self._seen_lock:
            attempt = self._seen.get(digest, 0)
            self._seen[digest] = attempt + 1
        f = self.faults
        if f.fault_attempts is not None and attempt >= f.fault_attempts:
            return None, None, attempt
        h = hashlib.sha256(f"{f.seed}:{attempt}:".encode() + digest).digest()
        u = int.from_bytes(h[:8], "big") / 2 ** 64
        for kind, p in zip(FAULT_KINDS, (f.p_429, f.p_500, f.p_timeout, f.p_garbage)):
            if u < p:
                form = GARBAGE_FORMS[h[8] % len(GARBAGE_FORMS)] if kind == "garbage" else None
                return kind, form, attempt
            u -= p
        return None, None, attempt

    def wait(self, seconds: float) -> None:
        """Sleep `seconds`, or less if the server is stopping."""
        if seconds > 0:
            self._stopping.wait(seconds)


class _Server(ThreadingHTTPServer):
    daemon_threads = True  # a stalled handler must not keep the process alive or block stop()

    def __init__(self, address: tuple[str, int], family: socket.AddressFamily, mock: MockLLMServer) -> None:
        self.address_family = family
        self.mock = mock
        super().__init__(address, _Handler)

    def handle_error(self, request: object, client_address: object) -> None:
        # socketserver prints these to stderr; a client dropping a connection is routine here.
        log.debug("mock LLM server: error handling a request from %s", client_address, exc_info=True)


class _Answer:
    """A response to write: status, JSON-able or raw body, extra headers."""

    def __init__(self, status: int, body: object, headers: dict[str, str] | None = None) -> None:
        self.status = status
        self.raw = body if isinstance(body, bytes) else json.dumps(body).encode()
        self.headers = headers or {}


def _error(status: int, message: str, kind: str, code: str | None = None) -> _Answer:
    return _Answer(status, {"error": {"message": message, "type": kind, "param": None, "code": code}})


def _parse_request(body: bytes) -> tuple[ChatRequest, str | None]:
    """The `ChatRequest` in an OpenAI request body and its ``model``; ValueError if malformed."""
    try:
        doc = json.loads(body)
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"request body is not JSON: {e}") from e
    if not isinstance(doc, dict):
        raise ValueError(f"request body must be a JSON object, got {type(doc).__name__}")
    messages = doc.get("messages")
    if not isinstance(messages, list) or not messages or not all(isinstance(m, dict) for m in messages):
        raise ValueError("'messages' must be a non-empty array of message objects")
    try:
        parsed = tuple(Message.from_openai(m) for m in messages)
    except (TypeError, ValueError, AttributeError) as e:  # bad content parts, bad base64
        raise ValueError(f"'messages' has a malformed message: {e}") from e
    defaults = ChatRequest(messages=())
    temperature = doc.get("temperature", defaults.temperature)
    seed = doc.get("seed")
    max_tokens = doc.get("max_tokens", defaults.max_tokens)
    if not _number(temperature):
        raise ValueError(f"'temperature' must be a number, got {temperature!r}")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool)):
        raise ValueError(f"'seed' must be an integer or absent, got {seed!r}")
    if not isinstance(max_tokens, int) or isinstance(max_tokens, bool) or max_tokens < 1:
        raise ValueError(f"'max_tokens' must be a positive integer, got {max_tokens!r}")
    model = doc.get("model")
    return (ChatRequest(messages=parsed, temperature=float(temperature), seed=seed, max_tokens=max_tokens),
            model if isinstance(model, str) else None)


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"  # keep-alive, as real servers and httpx's pool expect
    timeout = 30  # idle keep-alive connections are closed after this many seconds
    # Headers and body go out in separate writes; with Nagle's algorithm on, the client's delayed
    # ACK would hold the body back ~40 ms per answer.
    disable_nagle_algorithm = True
    server_version = "simharness-mock-llm"

    @property
    def mock(self) -> MockLLMServer:
        return self.server.mock  # type: ignore[attr-defined] (set by _Server)

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 (the base class's name)
        log.debug("%s %s", self.address_string(), format % args)

    def do_GET(self) -> None:  # noqa: N802 (http.server's naming)
        self.mock.stats.add(requests=1)
        if not self.mock.authorized(self.headers.get("Authorization")):
            self._unauthorized()
        elif self.path.rstrip("/") == "/v1/models":
            self._send(_Answer(200, {"object": "list", "data": [
                {"id": self.mock.backend.name, "object": "model", "created": 0, "owned_by": "simharness"}]}))
        else:
            self._not_found()

    def do_POST(self) -> None:  # noqa: N802
        mock = self.mock
        mock.stats.add(requests=1)
        try:
            length = int(self.headers.get("Content-Length", ""))
            if length < 0:
                raise ValueError(length)
        except ValueError:
            mock.stats.add(bad_requests=1)
            self.close_connection = True  # the body's end is unknown, so the stream is unusable
            self._send(_error(400, "a Content-Length header >= 0 is required", "invalid_request_error"))
            return
        body = self.rfile.read(length)
        if not mock.authorized(self.headers.get("Authorization")):
            self._unauthorized()
        elif self.path.rstrip("/") != "/v1/chat/completions":
            self._not_found()
        else:
            mock.stats.enter()
            try:
                answer = self._chat(body)
            finally:
                mock.stats.leave()
            self._send(answer)

    def _chat(self, body: bytes) -> _Answer:
        mock = self.mock
        mock.wait(mock.faults.latency_s)
        try:
            request, model = _parse_request(body)
        except ValueError as e:
            mock.stats.add(bad_requests=1)
            return _error(400, str(e), "invalid_request_error")
        kind, form, attempt = mock.draw_fault(body)
        if kind is not None:
            mock.stats.fault(kind, form)
        if kind == "429":
            return _Answer(429, {"error": {"message": "Rate limit reached (injected)", "type": "rate_limit_error",
                                           "param": None, "code": "rate_limit_exceeded"}},
                           {"Retry-After": f"{mock.faults.retry_after_s:g}"})
        if kind == "500":
            return _error(500, "The server had an error processing your request (injected)", "server_error")
        if kind == "timeout":
            mock.wait(mock.faults.timeout_s)
        try:
            reply = mock.backend.chat(request)
        except Exception as e:  # any backend failure becomes a 500, as a real server's would
            mock.stats.add(backend_errors=1)
            log.debug("backend %s raised: %r", mock.backend.name, e)
            return _error(500, f"backend {mock.backend.name} failed: {type(e).__name__}: {e}", "server_error")
        completion = {
            "id": "chatcmpl-" + hashlib.sha256(body + f":{attempt}".encode()).hexdigest()[:24],
            "object": "chat.completion", "created": 0, "model": reply.model or model or mock.backend.name,
            "choices": [{"index": 0, "message": {"role": "assistant", "content": reply.text},
                         "finish_reason": "stop"}],
            "usage": {"prompt_tokens": reply.usage.prompt_tokens, "completion_tokens": reply.usage.completion_tokens,
                      "total_tokens": reply.usage.prompt_tokens + reply.usage.completion_tokens},
        }
        if kind == "garbage":
            return _Answer(200, _garbage(form, completion))
        if kind is None:
            mock.stats.add(ok=1)
        return _Answer(200, completion)

    def _unauthorized(self) -> None:
        self.mock.stats.add(unauthorized=1)
        # Never echo the key that was sent: the point is to test that clients do not leak it.
        self._send(_error(401, "Incorrect or missing API key (expected 'Authorization: Bearer <key>')",
                          "invalid_request_error", "invalid_api_key"))

    def _not_found(self) -> None:
        self.mock.stats.add(bad_requests=1)
        self._send(_error(404, f"unknown endpoint {self.command} {self.path}; this server has "
                               "POST /v1/chat/completions and GET /v1/models", "invalid_request_error"))

    def _send(self, answer: _Answer) -> None:
        try:
            self.send_response(answer.status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(answer.raw)))
            for name, value in answer.headers.items():
                self.send_header(name, value)
            self.end_headers()
            self.wfile.write(answer.raw)
        except (BrokenPipeError, ConnectionResetError):
            # The client gave up (its timeout ran out during a stall); nobody is left to answer.
            self.close_connection = True


def _garbage(form: str | None, completion: dict) -> bytes:
    """A 200 body that is not a chat completion, in one of `GARBAGE_FORMS`."""
    if form == "not-json":
        return b"<html><body>502 Bad Gateway (injected garbage)</body></html>"
    if form == "no-choices":
        return json.dumps({k: v for k, v in completion.items() if k != "choices"}).encode()
    full = json.dumps(completion).encode()
    return full[: len(full) // 2]
