"""Task agents by name, and users' own by import path.

`AGENTS` holds the built-in agents (``graph``: `simharness.agents.graph_agent.GraphAgent`). Any
other name of the form ``module:Class`` is imported: a class built as ``Class(setup)`` with the
members of `simharness.agents.protocol.TaskAgent` (``observations``, ``reset``, ``act``,
``report``), so a user's agent runs in the study without a change here.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from simharness.agents.graph_agent import GraphAgent
from simharness.agents.protocol import AgentSetup, TaskAgent
from simharness.errors import UsageError, did_you_mean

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
    module, sep, attr = name.partition(":")
    if not sep or not module or not attr:
        raise UsageError(f"unknown agent {name!r}.{did_you_mean(name, AGENTS)} Known: {', '.join(AGENTS)}, or "
                         "MODULE:CLASS for your own")
    try:
        mod = importlib.import_module(module)
    except Exception as e:
        raise UsageError(f"agent {name!r}: module {module!r} does not import ({type(e).__name__}: {e})") from None
    cls = getattr(mod, attr, None)
    if cls is None:
        names = [n for n in vars(mod) if not n.startswith("_")]
        raise UsageError(f"agent {name!r}: module {module!r} has no {attr!r}.{did_you_mean(attr, names)}")
    missing = [m for m in _MEMBERS if not hasattr(cls, m)]
    if missing or not callable(cls):
        raise UsageError(f"agent {name!r}: {attr} lacks {', '.join(missing) or 'a constructor'}; an agent class has "
                         f"{', '.join(_MEMBERS)} (simharness.agents.protocol.TaskAgent) and is built as Class(setup)")
    return cls


def make_agent(name: str, setup: AgentSetup) -> TaskAgent:
    """Agent `name` (see `agent_factory`) built for `setup`."""
    agent = agent_factory(name)(setup)
    if not isinstance(agent, TaskAgent):
        raise UsageError(f"agent {name!r}: a {type(agent).__name__} lacks members of the TaskAgent protocol "
                         f"({', '.join(m for m in _MEMBERS if not hasattr(agent, m))})")
    return agent
