"""The mock LLM server's own guards: it binds loopback only, and its fault settings are checked by name.

Its protocol, faults and statistics are exercised by the client tests (tests/sg_pipeline/llm).
"""

from __future__ import annotations

import pytest

from simharness.errors import UsageError
from simharness.llm.mock_server import FaultConfig, MockLLMServer


class Silent:
    """A backend that is never asked: these tests only start and stop the server."""

    name = "test:silent"

    def chat(self, request):
        raise AssertionError("no request was expected")


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.10", "::", "example.com"])
def test_the_mock_server_listens_on_loopback_only(host):
    with pytest.raises(UsageError, match="loopback"):
        MockLLMServer(Silent(), host=host)


def test_localhost_is_bound_as_127_0_0_1():
    with MockLLMServer(Silent(), host="localhost") as server:
        assert server.url.startswith("http://127.0.0.1:")


@pytest.mark.parametrize(("kw", "field"), [
    ({"p_429": 1.5}, "p_429"), ({"p_garbage": -0.1}, "p_garbage"), ({"latency_s": -1.0}, "latency_s"),
    ({"p_500": 0.6, "p_timeout": 0.6}, "p_timeout"), ({"fault_attempts": -1}, "fault_attempts"),
])
def test_fault_config_errors_name_the_field(kw, field):
    with pytest.raises(UsageError, match=field):
        FaultConfig(**kw)
