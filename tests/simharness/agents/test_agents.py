"""Agents: the registry and a user's agent by import path, and the audit that no ground truth reaches
a policy (imports, files opened, the observation and info keys it is handed)."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from audit import imports, traced_opens

from scenes import ApartmentSpec
from scenes.io import dumps, write_scene
from simharness.agents.graph_agent import GraphAgent
from simharness.agents.protocol import AgentReport, AgentSetup, Task, TaskAgent
from simharness.agents.registry import AGENTS, agent_factory, make_agent
from simharness.errors import UsageError
from simharness.evaluation.gt_graph import gt_graph
from simharness.evaluation.queries.score import Resolver
from simharness.evaluation.tasks.episodes import EpisodeConfig
from simharness.evaluation.tasks.study import TaskCase, TaskStudyConfig, oracle_replies, run_task_study
from simharness.llm.mocks.search_oracle import SearchOracleLLM

ROOT = Path(__file__).resolve().parents[3]
SPEC = ApartmentSpec(seed=1, floors=1, rooms=3)  # the session's flat (tests/conftest.py)
#: What agents may import of simharness's world: the robot, the actions and an exploring robot's commands,
#: the grid graph (none reads a scene).
SIM_ALLOWED = {"simharness.sim.robot", "simharness.sim.actions", "simharness.sim.commands", "simharness.sim.grid"}
FORBIDDEN = ("scenes", "simharness.evaluation", "simharness.sim", "simharness.interop", "simharness.run")
SMALL = EpisodeConfig(per_type=2)


@pytest.fixture(scope="module")
def case(generated):
    scene = generated.one(SPEC)
    doc = json.loads(dumps(scene))
    return TaskCase("seed1", scene, doc, {"gt": (gt_graph(doc), Resolver.identity(doc))})


def ground_truth_imports(path: str, source: str) -> list[str]:
    """``path:line module`` of every import in `source` of a module that reads ground truth."""
    return [f"{path}:{line} {module}" for line, module, _ in imports(source)
            if module.startswith(FORBIDDEN) and module not in SIM_ALLOWED]


def test_agents_import_nothing_that_reads_ground_truth():
    found = []
    for path in sorted((ROOT / "simharness" / "agents").rglob("*.py")):
        found += ground_truth_imports(path.relative_to(ROOT).as_posix(), path.read_text())
    assert found == []
    # The check sees one: a planted import of the scene model, of the world, of the scorer.
    assert ground_truth_imports("x.py", "import numpy\nfrom scenes.model import Scene\n") == ["x.py:2 scenes.model"]
    assert ground_truth_imports("y.py", "from simharness.sim.world import World") == ["y.py:1 simharness.sim.world"]
    assert ground_truth_imports("z.py", "import simharness.evaluation.scoring") == ["z.py:1 simharness.evaluation.scoring"]
    assert ground_truth_imports("w.py", "from simharness.sim.robot import RobotConfig") == []


class Recording(GraphAgent):
    """The graph agent, keeping what it is handed each step."""

    seen: list[tuple[dict, dict]] = []

    def act(self, observation, info):
        Recording.seen.append((dict(observation), dict(info)))
        return super().act(observation, info)


def test_a_policy_is_handed_no_ground_truth(case, tmp_path, monkeypatch):
    """Run the study with a recording agent: it opens no ground-truth file and gets only its own
    observations and the step's flags; a privileged env would hand it the truth (and the check says so)."""
    write_scene(case.scene, tmp_path / "scene")  # scene files on disk, for the trace to catch a read of them
    monkeypatch.setitem(AGENTS, "recording", Recording)
    Recording.seen = []
    llms = {"oracle": lambda c, g, e: SearchOracleLLM(oracle_replies(c, g, e))}
    config = TaskStudyConfig(episodes=SMALL, agent="recording", arms=("gt-graph/oracle-map",))
    original_act = Recording.act
    opened_by_agent: list[str] = []

    def traced_act(self, observation, info):
        with traced_opens() as opened:
            out = original_act(self, observation, info)
        opened_by_agent.extend(opened)
        return out

    monkeypatch.setattr(Recording, "act", traced_act)
    result = run_task_study([case], llms, config)
    assert len(result.rows) >= 10 and Recording.seen
    assert not [p for p in opened_by_agent if p.endswith(("scene.json", "scene.glb", ".png"))]
    keys = {frozenset(o) for o, _ in Recording.seen}
    assert keys == {frozenset(GraphAgent.observations)} == {frozenset({"pose", "camera_pose", "goal"})}
    assert {frozenset(i) for _, i in Recording.seen} == {frozenset({"collided", "floor_changed", "invalid_action"})}
    assert all(isinstance(v, (bool, str, np.ndarray)) for o, i in Recording.seen for v in (*o.values(), *i.values()))
    # The check catches truth handed over: the privileged env's info carries the true pose and room.
    from simharness.sim.nav_env import ApartmentNavEnv

    env = ApartmentNavEnv(case.scene, observations=GraphAgent.observations, privileged=True)
    _, info = env.reset(seed=0)
    env.close()
    assert set(info) - {"collided", "floor_changed", "invalid_action"} == {"privileged"}


def test_a_users_agent_plugs_in_by_import_path(case, tmp_path, monkeypatch):
    (tmp_path / "my_agents.py").write_text(textwrap.dedent('''
        from simharness.agents.protocol import AgentReport
        from simharness.sim.actions import STOP

        class StopAtOnce:
            """Says nothing of a search and stops where it starts."""
            observations = ("pose",)

            def __init__(self, setup):
                self.setup = setup

            def reset(self, task):
                self.task = task

            def act(self, observation, info):
                return STOP

            def report(self):
                return AgentReport()

        class NoReport:
            observations = ("pose",)
            def __init__(self, setup): pass
            def reset(self, task): pass
            def act(self, observation, info): return 0
        '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    factory = agent_factory("my_agents:StopAtOnce")
    assert factory.__name__ == "StopAtOnce"
    config = TaskStudyConfig(episodes=SMALL, agent="my_agents:StopAtOnce", arms=("gt-graph/oracle-map",))
    llms = {"oracle": lambda c, g, e: SearchOracleLLM(oracle_replies(c, g, e))}
    result = run_task_study([case], llms, config)
    rows = result.rows
    assert rows and all(r["steps"] == 1 and r["stopped"] and not r["success"] for r in rows)
    assert {r["failure"] for r in rows} == {"stopped_outside"}  # it said nothing: classed by what it did
    assert all(r["answer"] is None and r["calls"] == 0 for r in rows)
    with pytest.raises(UsageError, match=r"agent 'my_agents:NoReport': NoReport lacks report"):
        agent_factory("my_agents:NoReport")
    with pytest.raises(UsageError, match=r"module 'no_such_module' does not import \(ModuleNotFoundError"):
        agent_factory("no_such_module:Agent")
    with pytest.raises(UsageError, match=r"module 'my_agents' has no 'StopAtOnc'. Did you mean 'StopAtOnce'\?"):
        agent_factory("my_agents:StopAtOnc")
    with pytest.raises(UsageError, match=r"unknown agent 'grap'. Did you mean 'graph'\? Known: graph, or MODULE:CLASS"):
        agent_factory("grap")


def test_the_graph_agent_gives_up_with_a_reason_and_reports_its_search(case):
    from simharness.evaluation.tasks.maps import oracle_map
    from simharness.sim.nav_env import ApartmentNavEnv

    env = ApartmentNavEnv(case.scene, observations=GraphAgent.observations)
    graph = case.graphs["gt"][0]
    room = case.scene.rooms[0]
    try:
        setup = AgentSetup(graph, oracle_map(env.world), SearchOracleLLM({"Go to it.": {"nodes": [room.id]}}),
                           env.robot, env.intrinsics)
        agent = make_agent("graph", setup)
        assert isinstance(agent, TaskAgent)
        with pytest.raises(UsageError, match=r"act\(\) before reset\(\)"):
            GraphAgent(setup).act({}, {})
        agent.reset(Task("Go to it."))
        assert agent.report() == AgentReport(answer=(room.id,), calls=1, prompt_tokens=agent.report().prompt_tokens,
                                             completion_tokens=agent.report().completion_tokens)
        agent.reset(Task("Something the oracle does not know."))
        assert agent.report().search_failure.startswith("llm_error: ")
        obs, info = env.reset(seed=2)
        assert agent.act(obs, info) == 0  # no answer: it stops at once
    finally:
        env.close()
