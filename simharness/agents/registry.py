"""Task agents by name, and users' own by import path.

`AGENTS` holds the built-in agents (``graph``: `simharness.agents.graph_agent.GraphAgent`). Any
other name of the form ``module:Class`` is imported: a class built as ``Class(setup)`` with the
members of `simharness.agents.protocol.TaskAgent` (``observations``, ``reset``, ``act``,
``report``), so a user's agent runs in the study without a change here.
"""

from __future__ import annotations

from collections.abc import Callable

from simharness.agents.graph_agent import GraphAgent
from simharness.agents.protocol import AgentSetup, TaskAgent
from simharness.agents.plugins import import_class
from simharness.errors import UsageError

#: Agent factories ``(setup) -> agent`` by name.
AGENTS: dict[str, Callable[[AgentSetup], TaskAgent]] = {"graph": GraphAgent}
#: The forms of the names `make_agent` takes, as help and errors show them.
AGENT_NAMES = (*AGENTS, "MODULE:CLASS")
_MEMBERS = ("observations", "reset", "act", "report")


def agent_factory(name: str) -> Callable[[AgentSetup], TaskAgent]:
    """The factory of agent `name`: a key of `AGENTS`, or ``module:Class`` imported.

    Raises `UsageError` naming the agent and what is valid: an unknown name, a module that does not
    import, a class it lacks, or a class without the protocol's members.
    """
    if name in AGENTS:
        return AGENTS[name]
    return import_class("agent", name, _MEMBERS, "simharness.agents.protocol.TaskAgent", tuple(AGENTS))


def make_agent(name: str, setup: AgentSetup) -> TaskAgent:
    """Agent `name` (see `agent_factory`) built for `setup`."""
    agent = agent_factory(name)(setup)
    if not isinstance(agent, TaskAgent):
        raise UsageError(f"agent {name!r}: a {type(agent).__name__} lacks members of the TaskAgent protocol "
                         f"({', '.join(m for m in _MEMBERS if not hasattr(agent, m))})")
    return agent
