"""Exploration policies by name, and users' own by import path.

`EXPLORERS` holds the built-in policies that act on the robot's own map: ``frontier`` and
``frontier-places`` (`simharness.agents.frontier`) and ``random`` (`simharness.agents.random_explorer`).
The ground-truth tour, replayed as a reference, is an oracle and is built by the harness
(`simharness.evaluation.exploration`), never here. Any other name of the form ``module:Class`` is
imported: a class built as ``Class(setup)`` (an `simharness.agents.exploration.ExploreSetup`) with
the members of `simharness.agents.exploration.ExplorationPolicy` (``act``, ``report``).
"""

from __future__ import annotations

from collections.abc import Callable

from simharness.agents.exploration import ExplorationPolicy, ExploreSetup
from simharness.agents.frontier import FrontierExplorer, PlacesFrontierExplorer
from simharness.agents.random_explorer import RandomExplorer
from simharness.agents.plugins import import_class
from simharness.errors import UsageError

#: Policy factories ``(setup) -> policy`` by name.
EXPLORERS: dict[str, Callable[[ExploreSetup], ExplorationPolicy]] = {
    "frontier": FrontierExplorer, "frontier-places": PlacesFrontierExplorer, "random": RandomExplorer}
_MEMBERS = ("act", "report")


def explorer_factory(name: str, known: tuple[str, ...] = ()) -> Callable[[ExploreSetup], ExplorationPolicy]:
    """The factory of policy `name`: a key of `EXPLORERS`, or ``module:Class`` imported.

    `known` names the harness's own entries beside them (for the error's list). Raises
    `UsageError` naming the policy and what is valid: an unknown name, a module that does not
    import, a class it lacks, or a class without the protocol's members.
    """
    if name in EXPLORERS:
        return EXPLORERS[name]
    return import_class("policy", name, _MEMBERS, "simharness.agents.exploration.ExplorationPolicy",
                        (*EXPLORERS, *known))


def make_explorer(name: str, setup: ExploreSetup, known: tuple[str, ...] = ()) -> ExplorationPolicy:
    """Policy `name` (see `explorer_factory`) built for `setup`."""
    policy = explorer_factory(name, known)(setup)
    if not isinstance(policy, ExplorationPolicy):
        raise UsageError(f"policy {name!r}: a {type(policy).__name__} lacks members of the ExplorationPolicy "
                         f"protocol ({', '.join(m for m in _MEMBERS if not hasattr(policy, m))})")
    return policy
