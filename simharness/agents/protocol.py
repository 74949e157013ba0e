"""The contract between the task study and an agent: what it is built with, told, and reports.

A task agent is built once per study arm from an `AgentSetup` (the scene graph and map it acts on,
the LLM port, its robot and camera) and then, episode after episode, told a `Task`
(`TaskAgent.reset`) and asked for one action per step (`TaskAgent.act`, the actions of
`simharness.sim.actions`) with the observations it named in `TaskAgent.observations`. After the
episode the study asks for its `AgentReport`: what it searched for and why it gave up, if it did,
which splits the failures into their causes. Nothing of the ground truth reaches an agent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from sensors.camera import Intrinsics
from sg_pipeline.graph import SceneGraph
from sg_pipeline.llm.port import LLM
from sg_pipeline.search import SearchConfig
from simharness.agents.maps import AgentMap
from simharness.sim.robot import RobotConfig


@dataclass(frozen=True, eq=False)
class AgentSetup:
    """What an agent is built with.

    Attributes
    ----------
    graph : SceneGraph
        The scene graph it acts on (a built one, or the ground-truth graph of an oracle arm).
    map : AgentMap
        Where it may drive.
    llm : LLM
        The port it searches the graph through.
    robot : RobotConfig
        Its body and camera mount.
    intrinsics : Intrinsics
        Its camera.
    search : SearchConfig
        How a search runs (steps, tokens, temperature, seed).
    margin : float
        The world's collision margin (m): poses closer than this to an obstacle count as collisions.
    """

    graph: SceneGraph
    map: AgentMap
    llm: LLM
    robot: RobotConfig
    intrinsics: Intrinsics
    search: SearchConfig = SearchConfig()
    margin: float = 0.01


@dataclass(frozen=True)
class Task:
    """One episode's task as the agent is told it.

    Attributes
    ----------
    text : str
        The query in words ("Find the red chair.", "Go to the kitchen.").
    form : str
        The answer's form for the search: ``nodes`` (objects or rooms) or ``path`` (rooms to pass).
    success_distance : float
        Metres from the target's footprint within which a STOP counts (inside the room for a room).
    max_steps : int
        Actions the episode allows; it ends without success after them.
    """

    text: str
    form: str = "nodes"
    success_distance: float = 1.0
    max_steps: int = 500


@dataclass(frozen=True)
class AgentReport:
    """What an agent says of its last episode; None where it does not say.

    Attributes
    ----------
    answer : tuple of str or None
        The graph nodes its search answered (best first; empty for "none").
    target : str or None
        The node it drove to.
    search_failure : str or None
        Why its search gave no answer (``sg_pipeline.search.FAILURES`` reason and detail).
    gave_up : str or None
        ``"no_path"`` (no way to the target on its map) or ``"stuck"`` (blocked over and over).
    calls, prompt_tokens, completion_tokens : int
        LLM use of the episode as the agent counted it (the study counts at the port as well).
    """

    answer: tuple[str, ...] | None = None
    target: str | None = None
    search_failure: str | None = None
    gave_up: str | None = None
    calls: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0


@runtime_checkable
class TaskAgent(Protocol):
    """An agent the task study can run (see the module docstring).

    A class with these members, built as ``Class(setup)``, plugs in by its import path
    (``simharness eval-tasks --agent mypackage.module:Class``).
    """

    #: The env observations it needs (`simharness.sim.nav_env.OBSERVATIONS`); rgb and depth cost a render a step.
    observations: tuple[str, ...]

    def reset(self, task: Task) -> None:
        """Start an episode (the first observation follows in `act`)."""
        ...

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> int:
        """The next action (`simharness.sim.actions`) given the latest observation and info."""
        ...

    def report(self) -> AgentReport:
        """What it did in the episode that just ended."""
        ...
