"""The OpenAI-compatible client against the mock server over a real loopback socket.

Retries, timeouts, garbage, auth, concurrency and key hygiene, each with faults injected by
the harness's mock server (the `mock_llm_server` fixture). Two checks (an HTTP-date ``Retry-After``, a server echoing the key
back) need answers the mock never gives and use `httpx.MockTransport` instead.
"""

from __future__ import annotations

import logging
import threading
import time
from contextlib import contextmanager
from datetime import datetime, timedelta, timezone
from email.utils import format_datetime

import httpx
import pytest

from sg_pipeline.errors import ConfigError, LLMError, LLMHTTPError, LLMResponseError, LLMTimeout
from sg_pipeline.llm.batch import chat_many
from sg_pipeline.llm.cache import CachedLLM
from sg_pipeline.llm.openai_client import OpenAIChatClient, OpenAIConfig
from sg_pipeline.llm.port import ChatRequest, ChatResponse, Message, Usage

KEY = "sk-test-SECRET-12345"
# Not a real image decoder's concern: what matters is that every byte value survives the wire.
PNG = b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 3


class EchoLLM:
    """Answers ``echo: <prompt>`` and records every request it was asked."""

    name = "test:echo"

    def __init__(self) -> None:
        self.seen: list[ChatRequest] = []
        self._lock = threading.Lock()

    def chat(self, request: ChatRequest) -> ChatResponse:
        with self._lock:
            self.seen.append(request)
        text = f"echo: {request.prompt}"
        return ChatResponse(text, Usage(len(request.prompt.split()), len(text.split())), "echo-1")


class BrokenLLM:
    name = "test:broken"

    def chat(self, request: ChatRequest) -> ChatResponse:
        raise RuntimeError("backend exploded on purpose")


class SleepRecorder:
    """A `sleep` that records its arguments and returns at once."""

    def __init__(self) -> None:
        self.calls: list[float] = []

    def __call__(self, seconds: float) -> None:
        self.calls.append(seconds)


def ask(prompt: str, **kw) -> ChatRequest:
    return ChatRequest(messages=(Message("system", "You label rooms."), Message("user", prompt)), **kw)


def config(server, **kw) -> OpenAIConfig:
    """The client's settings for the mock `server`, with `kw` changed."""
    base = dict(base_url=server.url, model="echo-model", api_key_env=None, timeout_s=2.0,
                max_retries=2, backoff_s=0.01, max_backoff_s=0.05)
    return OpenAIConfig(**(base | kw))


@pytest.fixture
def served(mock_llm_server):
    """``with served(faults, backend, api_key_env) as (server, backend)``: the mock server answering
    with `backend` (a fresh `EchoLLM` by default) and injecting `faults` (a dict of fault settings)."""
    @contextmanager
    def serve(faults: dict | None = None, backend=None, api_key_env: str | None = None):
        backend = backend or EchoLLM()
        with mock_llm_server(backend, api_key_env=api_key_env, **(faults or {})) as server:
            yield server, backend

    return serve


def test_plain_call_returns_text_model_usage_and_sends_the_request_as_built(served):
    with served() as (server, backend), OpenAIChatClient(config(server)) as client:
        answer = client.chat(ask("what room has a bed and a wardrobe", temperature=0.3, seed=7, max_tokens=99))
        image_req = ChatRequest(messages=(Message("user", "which room is this?", (PNG, PNG[::-1])),), seed=3)
        client.chat(image_req)
        no_seed = OpenAIChatClient(config(server, send_seed=False))
        no_seed.chat(ask("no seed please", seed=11))
        no_seed.close()

    assert answer == ChatResponse("echo: what room has a bed and a wardrobe", Usage(8, 9), "echo-1")
    first, second, third = backend.seen
    assert (first.temperature, first.seed, first.max_tokens) == (0.3, 7, 99)
    assert first.messages == (Message("system", "You label rooms."),
                              Message("user", "what room has a bed and a wardrobe"))
    assert second.messages == image_req.messages and second.messages[0].images == (PNG, PNG[::-1])
    assert third.seed is None
    assert client.stats.snapshot() == {
        "requests_sent": 2, "calls_ok": 2, "calls_failed": 0, "retries": 0, "prompt_tokens": 8 + 4,
        "completion_tokens": 9 + 5, "timeouts": 0, "connection_errors": 0, "bad_responses": 0,
        "by_status": {200: 2}}
    assert server.stats.ok == 3 and server.stats.requests == 3


def test_model_list_and_malformed_bodies_are_answered_like_openai(served):
    with served() as (server, _), httpx.Client() as http:
        models = http.get(f"{server.url}/models").json()
        not_json = http.post(f"{server.url}/chat/completions", content=b"{nope")
        no_messages = http.post(f"{server.url}/chat/completions", json={"model": "m", "messages": []})
        bad_seed = http.post(f"{server.url}/chat/completions",
                             json={"messages": [{"role": "user", "content": "hi"}], "seed": "seven"})
        unknown = http.post(f"{server.url}/completions", json={})
    assert models["data"][0]["id"] == "test:echo"
    assert not_json.status_code == 400 and "not JSON" in not_json.json()["error"]["message"]
    assert no_messages.status_code == 400 and "'messages'" in no_messages.json()["error"]["message"]
    assert bad_seed.status_code == 400 and "'seed'" in bad_seed.json()["error"]["message"]
    assert unknown.status_code == 404
    assert server.stats.bad_requests == 4


def test_429_is_retried_after_the_servers_retry_after(served):
    sleep = SleepRecorder()
    faults = dict(p_429=1.0, fault_attempts=1, retry_after_s=0.05)
    with served(faults) as (server, _), OpenAIChatClient(config(server, max_backoff_s=1.0), sleep=sleep) as client:
        answers = [client.chat(ask(f"room {i}")) for i in range(3)]
    assert [a.text for a in answers] == ["echo: room 0", "echo: room 1", "echo: room 2"]
    assert sleep.calls == [0.05] * 3  # Retry-After, not the 0.01 s backoff
    assert client.stats.retries == 3 and client.stats.requests_sent == 6
    assert client.stats.by_status == {429: 3, 200: 3}
    assert server.stats.faults["429"] == 3 and server.stats.ok == 3


def test_retry_after_is_capped_by_max_backoff(served):
    sleep = SleepRecorder()
    faults = dict(p_429=1.0, fault_attempts=1, retry_after_s=30.0)
    with served(faults) as (server, _), OpenAIChatClient(config(server, max_backoff_s=0.2), sleep=sleep) as client:
        client.chat(ask("kitchen?"))
    assert sleep.calls == [0.2]


def test_retry_after_as_an_http_date_is_honoured():
    sleep = SleepRecorder()
    now = datetime(2026, 12, 25, 6, 0, 0, tzinfo=timezone.utc)  # the client's clock, fixed: no wall-clock race
    answers = iter([
        httpx.Response(503, headers={"Retry-After": format_datetime(now + timedelta(seconds=3), usegmt=True)},
                       text="busy"),
        httpx.Response(200, json={"model": "m", "choices": [{"message": {"content": "ok"}}]}),
    ])
    cfg = OpenAIConfig("http://llm.invalid/v1", "m", api_key_env=None, backoff_s=0.01)
    with OpenAIChatClient(cfg, transport=httpx.MockTransport(lambda req: next(answers)), sleep=sleep,
                          now=lambda: now) as client:
        answer = client.chat(ask("hall?"))
    assert answer == ChatResponse("ok", Usage(0, 0), "m")  # absent usage counts 0
    assert sleep.calls == [3.0]


def test_500_is_retried_with_doubling_backoff_then_given_up(served):
    sleep = SleepRecorder()
    with served(dict(p_500=1.0, fault_attempts=3)) as (server, _):
        with OpenAIChatClient(config(server, max_retries=4, max_backoff_s=0.03), sleep=sleep) as client:
            assert client.chat(ask("bathroom?")).text == "echo: bathroom?"
    assert sleep.calls == [0.01, 0.02, 0.03]
    assert server.stats.faults["500"] == 3 and server.stats.ok == 1

    with served(dict(p_500=1.0)) as (server, _), OpenAIChatClient(config(server)) as client:
        with pytest.raises(LLMHTTPError) as info:
            client.chat(ask("bathroom?"))
    assert info.value.status == 500 and "injected" in str(info.value)
    assert client.stats.requests_sent == 3 and client.stats.retries == 2 and client.stats.calls_failed == 1


def test_a_backend_that_raises_becomes_a_500_with_its_message(served):
    with served(backend=BrokenLLM()) as (server, _), OpenAIChatClient(config(server, max_retries=0)) as client:
        with pytest.raises(LLMHTTPError) as info:
            client.chat(ask("garage?"))
    assert info.value.status == 500 and "backend exploded on purpose" in str(info.value)
    assert server.stats.backend_errors == 1


def test_stalls_longer_than_the_timeout_raise_llm_timeout(served):
    faults = dict(p_timeout=1.0, timeout_s=30.0)
    start = time.monotonic()
    with served(faults) as (server, _), OpenAIChatClient(config(server, timeout_s=0.3, max_retries=1)) as client:
        with pytest.raises(LLMTimeout):
            client.chat(ask("office?"))
    assert client.stats.requests_sent == 2 and client.stats.timeouts == 2
    assert server.stats.faults["timeout"] == 2
    # The server answers after its stall, so a client that waited would have had an answer, not a
    # timeout; and waiting out the 30 s stalls would take a minute, where the client gives up after
    # 2 x 0.3 s plus backoff (a bound far from both, however busy the machine).
    assert time.monotonic() - start < 10.0


def test_garbage_answers_raise_llm_response_error_after_retries(served):
    with served(dict(p_garbage=1.0)) as (server, _), OpenAIChatClient(config(server)) as client:
        with pytest.raises(LLMResponseError, match="not a chat completion"):
            client.chat(ask("laundry?"))
        assert client.stats.requests_sent == 3
        for i in range(9):
            with pytest.raises(LLMResponseError):
                client.chat(ask(f"closet {i}?"))
    assert client.stats.bad_responses == 30 and client.stats.by_status == {200: 30}
    # Every form of garbage came up and was recognised as such.
    assert sum(server.stats.garbage_forms.values()) == 30 and min(server.stats.garbage_forms.values()) > 0

    with served(dict(p_garbage=1.0, fault_attempts=1)) as (server, _), OpenAIChatClient(config(server)) as c:
        assert c.chat(ask("pantry?")).text == "echo: pantry?"


def test_a_wrong_key_fails_at_once_with_401_and_no_key_in_the_message(served, monkeypatch):
    monkeypatch.setenv("SIMHARNESS_TEST_KEY", KEY)
    monkeypatch.setenv("SIMHARNESS_WRONG_KEY", "sk-wrong-KEY-999")
    with served(api_key_env="SIMHARNESS_TEST_KEY") as (server, backend):
        with OpenAIChatClient(config(server, api_key_env="SIMHARNESS_WRONG_KEY")) as client:
            with pytest.raises(LLMHTTPError) as info:
                client.chat(ask("attic?"))
        with OpenAIChatClient(config(server)) as keyless, pytest.raises(LLMHTTPError):
            keyless.chat(ask("attic?"))
    assert info.value.status == 401
    assert client.stats.requests_sent == 1 and client.stats.retries == 0
    assert "sk-wrong-KEY-999" not in str(info.value) and KEY not in str(info.value)
    assert server.stats.unauthorized == 2 and backend.seen == []


def test_client_concurrency_is_bounded_and_answers_keep_their_order(served):
    reqs = [ask(f"room number {i}") for i in range(16)]
    with served(dict(latency_s=0.2)) as (server, _):
        with OpenAIChatClient(config(server, max_concurrency=3)) as client:
            start = time.monotonic()
            results = chat_many(client, reqs, concurrency=8)
            elapsed = time.monotonic() - start
    assert [r.text for r in results] == [f"echo: room number {i}" for i in range(16)]
    assert server.stats.max_in_flight == 3
    assert elapsed >= 6 * 0.2 - 0.05  # ceil(16 / 3) rounds of 0.2 s


def run_mixed(served) -> tuple[list, OpenAIChatClient, object]:
    # The stalls last until the server stops, and the client gives up after 1.5 s: a loaded machine
    # that answers a request slowly (the suite runs on every core) cannot make it one more timeout.
    faults = dict(p_429=0.2, p_500=0.2, p_garbage=0.1, p_timeout=0.1, timeout_s=60.0,
                  retry_after_s=0.01, seed=5)
    reqs = [ask(f"label room {i}") for i in range(30)]
    with served(faults) as (server, _):
        with OpenAIChatClient(config(server, timeout_s=1.5, max_retries=1, max_concurrency=8)) as client:
            results = chat_many(client, reqs, concurrency=8)
    return results, client, server


def test_mixed_faults_come_back_as_values_and_repeat_exactly(served):
    results, client, server = run_mixed(served)
    errors = [i for i, r in enumerate(results) if isinstance(r, LLMError)]
    answers = [i for i, r in enumerate(results) if isinstance(r, ChatResponse)]
    assert len(errors) + len(answers) == 30 and 0 < len(errors) < 30
    assert all(results[i].text == f"echo: label room {i}" for i in answers)
    assert {type(results[i]) for i in errors} <= {LLMHTTPError, LLMTimeout, LLMResponseError}
    assert (client.stats.calls_ok, client.stats.calls_failed) == (len(answers), len(errors))
    assert client.stats.requests_sent == server.stats.requests == sum(server.stats.faults.values()) + server.stats.ok
    assert all(server.stats.faults[kind] > 0 for kind in ("429", "500", "timeout", "garbage"))

    # Faults follow the requests, not the thread schedule: a second run fails the same ones.
    again, _, server2 = run_mixed(served)
    assert [i for i, r in enumerate(again) if isinstance(r, LLMError)] == errors
    assert server2.stats.faults == server.stats.faults


def test_the_key_never_leaks(served, monkeypatch, tmp_path, caplog):
    monkeypatch.setenv("SIMHARNESS_TEST_KEY", KEY)
    caplog.set_level(logging.DEBUG)
    faults = dict(p_429=0.5, p_500=0.5, fault_attempts=1)
    with served(faults, api_key_env="SIMHARNESS_TEST_KEY") as (server, _):
        client = OpenAIChatClient(config(server, api_key_env="SIMHARNESS_TEST_KEY"))
        cached = CachedLLM(client, tmp_path)
        first = [cached.chat(ask(f"den {i}")) for i in range(3)]
        second = [cached.chat(ask(f"den {i}")) for i in range(3)]
        echoing = OpenAIChatClient(config(server, max_retries=0, api_key_env="SIMHARNESS_TEST_KEY"),
                                   transport=httpx.MockTransport(_echo_headers))
        with echoing, pytest.raises(LLMHTTPError) as info:
            echoing.chat(ask("den?"))
        client.close()
    assert [r.text for r in first] == [r.text for r in second] and all(r.cached for r in second)
    assert client.stats.retries == 3
    assert info.value.status == 400 and "Bearer [REDACTED]" in str(info.value)
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert len(written) == 3
    for text in [repr(client), client.name, repr(client.stats), str(client.stats.snapshot()), str(info.value),
                 caplog.text, *(p.read_text() for p in written)]:
        assert KEY not in text


def _echo_headers(request: httpx.Request) -> httpx.Response:
    return httpx.Response(400, text=f"bad request; you sent Authorization: {request.headers['Authorization']}")


def test_a_missing_key_variable_is_a_config_error_naming_it(monkeypatch):
    monkeypatch.delenv("SIMHARNESS_MISSING_KEY", raising=False)
    with pytest.raises(ConfigError, match="SIMHARNESS_MISSING_KEY"):
        OpenAIChatClient(OpenAIConfig("http://127.0.0.1:1/v1", "m", api_key_env="SIMHARNESS_MISSING_KEY"))


def test_connection_refused_is_retried_then_an_llm_error(served):
    with served() as (server, _):
        url = server.url
    # The server is stopped, so nothing listens on its port any more.
    client = OpenAIChatClient(OpenAIConfig(url, "m", api_key_env=None, max_retries=1, backoff_s=0.01))
    with pytest.raises(LLMError, match="connection failed"):
        client.chat(ask("porch?"))
    assert client.stats.connection_errors == 2


@pytest.mark.parametrize(("kw", "field"), [
    ({"base_url": "ftp://host/v1"}, "base_url"), ({"base_url": "http://user:pw@host/v1"}, "base_url"),
    ({"timeout_s": 0}, "timeout_s"), ({"max_retries": -1}, "max_retries"),
    ({"max_concurrency": 0}, "max_concurrency"), ({"model": ""}, "model"),
])
def test_openai_config_errors_name_the_field(kw, field):
    with pytest.raises(ConfigError, match=field):
        OpenAIConfig(**({"base_url": "http://127.0.0.1:8000/v1", "model": "m"} | kw))


def test_an_empty_key_variable_name_means_no_key():
    assert OpenAIConfig(base_url="http://127.0.0.1:8000/v1", model="m", api_key_env="").api_key_env is None


def test_a_key_pasted_in_place_of_its_variable_name_or_into_the_url_is_not_echoed(monkeypatch):
    from sg_pipeline.errors import ConfigError

    monkeypatch.delenv("SIMHARNESS_UNSET_KEY", raising=False)
    with pytest.raises(ConfigError, match="'SIMHARNESS_UNSET_KEY': that environment variable is unset"):
        OpenAIChatClient(OpenAIConfig(base_url="http://127.0.0.1:8000/v1", model="m",
                                      api_key_env="SIMHARNESS_UNSET_KEY"))
    with pytest.raises(ConfigError) as e:
        OpenAIChatClient(OpenAIConfig(base_url="http://127.0.0.1:8000/v1", model="m", api_key_env="sk-live-abc123XYZ"))
    assert "abc123XYZ" not in str(e.value) and "not shown" in str(e.value)
    with pytest.raises(ConfigError) as e:
        OpenAIConfig(base_url="https://api.example.com:8443/v1?key=sk-abc123XYZ#frag", model="m")
    assert "abc123XYZ" not in str(e.value) and "'https://api.example.com:8443/v1'" in str(e.value)
    with pytest.raises(ConfigError) as e:
        OpenAIConfig(base_url="api.example.com/v1?key=sk-abc123XYZ", model="m")
    assert "abc123XYZ" not in str(e.value)
