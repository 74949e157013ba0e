"""LLM backends by name, like any other backend kind: mocks and the real HTTP client.

Names: ``oracle``, ``prior`` (or ``prior:PROFILE``, `simharness.llm.mocks.prior.PROFILES`: ``weak``,
``strong``), ``replay:PATH`` (a recording), ``openai:MODEL`` (an
OpenAI-compatible endpoint, `LLMOptions.base_url`), or the endpoint URL itself
(``http://127.0.0.1:8000/v1``, with `LLMOptions.model`). `BACKENDS` registers each by the part
before its first colon (``replay``, ``openai``, ``http``, ``https``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from sg_pipeline.llm.port import LLM
from simharness.errors import UsageError, check_range, did_you_mean
from simharness.llm.mocks import OracleLLM, PriorLLM, ReplayLLM, RoomTruth
from simharness.llm.mocks.prior import profile


@dataclass(frozen=True)
class LLMOptions:
    """Settings of the backend chosen with ``--llm``.

    Attributes
    ----------
    base_url : str or None
        Endpoint of ``openai:MODEL`` (default https://api.openai.com/v1).
    model : str or None
        Model name sent to a backend given by its URL.
    api_key_env : str or None
        Name of the environment variable that holds the API key; never the key itself ('' for none).
    timeout_s : float
        Per-request timeout of the HTTP client, seconds.
    max_retries : int
        Retries of a failed HTTP request (429, 5xx, timeouts, garbage) before it counts as failed.
    max_backoff_s : float
        Longest wait between retries in seconds, also for a server's Retry-After on 429 and 503.
    hallucination_rate : float or None
        `prior` mocks: share of answers naming a room type outside any home list; unset: the
        profile's (``prior`` 0.005).
    malformed_rate : float or None
        `prior` mocks: share of malformed answers; unset: the profile's (``prior`` 0.005).
    hedge_rate : float or None
        `prior` mock: share of answers hedging between two close types; unset: the profile's
        (``prior`` 0.3). Measure all three on a recording of your model: ``simharness mock-llm rates``.
    """

    base_url: str | None = None
    model: str | None = None
    api_key_env: str | None = "OPENAI_API_KEY"
    timeout_s: float = 60.0
    max_retries: int = 4
    max_backoff_s: float = 20.0
    hallucination_rate: float | None = None
    malformed_rate: float | None = None
    hedge_rate: float | None = None

    def __post_init__(self) -> None:
        check_range("llm timeout_s", self.timeout_s, 0.0, 3600.0, above=True, unit="seconds")
        check_range("llm max_retries", self.max_retries, 0, 20, integer=True)
        check_range("llm max_backoff_s", self.max_backoff_s, 0.0, 3600.0, unit="seconds")
        for name in ("hallucination_rate", "malformed_rate", "hedge_rate"):
            if getattr(self, name) is not None:  # None: the mock's own profile
                check_range(f"llm {name}", getattr(self, name), 0.0, 1.0)


def _oracle(name: str, o: LLMOptions, truth: Mapping[str, RoomTruth] | None) -> LLM:
    if truth is None:
        raise UsageError("the oracle mock needs ground truth: use it with --seeds or --stanford")
    return OracleLLM(truth)


def _prior(name: str, o: LLMOptions, truth) -> LLM:
    return PriorLLM(profile(name.partition(":")[2] or "default", hallucination_rate=o.hallucination_rate,
                            malformed_rate=o.malformed_rate, hedge_rate=o.hedge_rate))


def _replay(name: str, o: LLMOptions, truth) -> LLM:
    arg = name.partition(":")[2]
    if not arg:
        raise UsageError("replay needs its recording: --llm replay:PATH")
    return ReplayLLM(arg)


def _openai(name: str, o: LLMOptions, truth) -> LLM:
    from sg_pipeline.llm.openai_client import OpenAIChatClient, OpenAIConfig

    arg = name.partition(":")[2]
    if not arg:
        raise UsageError("openai needs a model: --llm openai:MODEL")
    return OpenAIChatClient(OpenAIConfig(base_url=o.base_url or "https://api.openai.com/v1", model=arg,
                                         api_key_env=o.api_key_env, timeout_s=o.timeout_s, max_retries=o.max_retries,
                                         max_backoff_s=o.max_backoff_s))


def _url(name: str, o: LLMOptions, truth) -> LLM:
    from sg_pipeline.llm.openai_client import OpenAIChatClient, OpenAIConfig, safe_url

    if not o.model:
        raise UsageError(f"a backend given by URL ({safe_url(name)}) needs --llm-model")
    return OpenAIChatClient(OpenAIConfig(base_url=name, model=o.model, api_key_env=o.api_key_env,
                                         timeout_s=o.timeout_s, max_retries=o.max_retries,
                                         max_backoff_s=o.max_backoff_s))


#: Backend factories ``(name, options, truth)`` by the part of the name before its first colon.
BACKENDS: dict[str, Callable[[str, LLMOptions, Mapping[str, RoomTruth] | None], LLM]] = {
    "oracle": _oracle, "prior": _prior, "replay": _replay, "openai": _openai, "http": _url, "https": _url,
}

#: The forms of the names `make_llm` takes, as help and errors show them.
LLM_NAMES: tuple[str, ...] = ("oracle", "prior", "prior:weak|strong", "replay:PATH", "openai:MODEL",
                              "http(s)://HOST/v1")


def make_llm(name: str, options: LLMOptions = LLMOptions(), truth: Mapping[str, RoomTruth] | None = None) -> LLM:
    """The backend called `name` (see the module docstring)."""
    kind = name.partition(":")[0]
    if kind not in BACKENDS:
        raise UsageError(f"unknown LLM backend {name!r}.{did_you_mean(kind, BACKENDS)} Known: {', '.join(LLM_NAMES)}")
    return BACKENDS[kind](name, options, truth)
