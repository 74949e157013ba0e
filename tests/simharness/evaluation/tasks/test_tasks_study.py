"""The task study run end to end on tiny flats: the fault classes (a node moved, garbage from the
LLM, a doorway blocked in the map), the same bytes on one thread and two, and its outputs."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from scenes import ApartmentSpec
from scenes.io import dumps
from sg_pipeline.llm.port import ChatRequest, ChatResponse
from simharness.agents.maps import OCCUPIED, AgentMap, FloorGrid
from simharness.evaluation.gt_graph import gt_graph
from simharness.evaluation.queries.score import Resolver
from simharness.evaluation.tasks import report
from simharness.evaluation.tasks.episodes import EpisodeConfig
from simharness.evaluation.tasks.maps import oracle_map
from simharness.evaluation.tasks.study import (TaskCase, TaskStudyConfig, oracle_replies, run_task_study,
                                              search_llms)
from simharness.llm.mocks.reading import respond
from simharness.llm.mocks.search_oracle import SearchOracleLLM
from simharness.sim.world import World

SPECS = [ApartmentSpec(seed=1, floors=1, rooms=3), ApartmentSpec(seed=2, floors=1, rooms=3)]
SMALL = EpisodeConfig(per_type=2)
GT_ARM = ("gt-graph/oracle-map",)


def make_case(scene, key: str) -> TaskCase:
    doc = json.loads(dumps(scene))
    return TaskCase(key, scene, doc, {"gt": (gt_graph(doc), Resolver.identity(doc))})


@pytest.fixture(scope="module")
def cases(generated):
    return [make_case(s, f"seed{spec.seed}") for spec, s in zip(SPECS, generated.get(SPECS))]


def oracle(case, graph, episodes):
    return SearchOracleLLM(oracle_replies(case, graph, episodes))


class Garbage:
    """An LLM that answers every request with prose, no JSON."""

    name = "mock:garbage@1"

    def chat(self, request: ChatRequest) -> ChatResponse:
        return respond("I think the answer might be somewhere in the house, good luck!", request, "garbage")


def test_same_bytes_on_one_thread_and_two(cases, tmp_path):
    llms, _ = search_llms("prior")
    outs = []
    for threads in (1, 2):
        result = run_task_study(cases, llms, TaskStudyConfig(episodes=EpisodeConfig(per_type=1), arms=GT_ARM,
                                                             threads=threads))
        report.write(result, tmp_path / f"t{threads}")
        outs.append(tmp_path / f"t{threads}")
    for name in ("episodes.jsonl", "results.json"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    rows = [json.loads(line) for line in (outs[0] / "episodes.jsonl").read_text().splitlines()]
    doc = json.loads((outs[0] / "results.json").read_text())
    assert {r["scene"] for r in rows} == {"seed1", "seed2"} and len(rows) == 2 * doc["episodes"]
    assert list(doc["arms"]) == ["gt-graph/oracle-map/prior", "gt-graph/oracle-map/oracle"]
    assert doc["oracle_arm"] == "gt-graph/oracle-map/oracle" and doc["schema"] == "simharness.eval_tasks/1"
    oracle_arm = doc["arms"]["gt-graph/oracle-map/oracle"]
    assert oracle_arm["success"] >= 0.8 and oracle_arm["calls"] == 1.0
    assert sum(oracle_arm["failures"].values()) == round((1 - oracle_arm["success"]) * oracle_arm["episodes"])
    md = (outs[0] / "report.md").read_text()
    assert "| gt-graph/oracle-map/oracle |" in md and "## Why episodes failed" in md
    assert (outs[0] / "paths-seed1.png").read_bytes()[:4] == b"\x89PNG"
    assert (outs[0] / "episode-sets" / "seed2.json").exists()


def test_a_node_moved_two_metres_is_classed_as_localisation(cases):
    case = cases[0]
    first = run_task_study([case], {"oracle": oracle}, TaskStudyConfig(episodes=SMALL, arms=GT_ARM))
    row = next(r for r in first.rows if r["success"] and len(r["objects"]) == 1)
    moved = copy.deepcopy(case.graphs["gt"][0])
    node = moved.g.nodes[row["objects"][0]]
    shift = np.array([2.0, 0.0, 0.0])
    box = np.asarray(node["bbox"]["aabb"]) + shift
    node["bbox"] = {**node["bbox"], "aabb": box.tolist(), "center": box.mean(axis=0).tolist()}
    node["position"] = (np.asarray(node["position"]) + shift).tolist()
    broken = TaskCase(case.key, case.scene, case.doc, {"gt": (moved, case.graphs["gt"][1])})
    again = run_task_study([broken], {"oracle": oracle}, TaskStudyConfig(episodes=SMALL, arms=GT_ARM))
    after = next(r for r in again.rows if r["episode"] == row["episode"])
    assert not after["success"] and after["failure"] == "localisation" and after["target"] == row["objects"][0]


def test_garbage_from_the_llm_is_classed_as_search_failed(cases):
    result = run_task_study(cases[:1], {"garbage": lambda c, g, e: Garbage()},
                            TaskStudyConfig(episodes=SMALL, arms=GT_ARM))
    assert result.rows and {r["failure"] for r in result.rows} == {"search_failed"}
    assert all(r["search_failure"].startswith("no_json: ") and r["calls"] == 1 and r["steps"] == 1
               for r in result.rows)


def test_a_blocked_doorway_in_the_built_map_is_classed_as_no_path(cases):
    case = cases[0]
    with World(case.scene) as world:
        truth = oracle_map(world)
    rooms = [e for e in run_task_study([case], {"oracle": oracle},
                                       TaskStudyConfig(episodes=SMALL, arms=GT_ARM)).episode_sets[0].episodes
             if e.type == "room"]
    goal = rooms[0].rooms[0]
    floor = truth.floors[0]
    states = floor.states.copy()
    for d in case.scene.doors:
        if goal in d.rooms:
            x, y = d.center[:2]
            half = d.width / 2 + 0.1
            rows_, cols = np.indices(states.shape)
            c = floor.centres(rows_.ravel(), cols.ravel())
            near = (np.abs(c[:, 0] - x) <= half) & (np.abs(c[:, 1] - y) <= half)
            states[near.reshape(states.shape)] = OCCUPIED
    blocked = AgentMap((FloorGrid(0, floor.elevation, floor.origin, floor.resolution, states, floor.band),), "built")
    built = TaskCase(case.key, case.scene, case.doc, dict(case.graphs), {"built": blocked})
    result = run_task_study([built], {"oracle": oracle}, TaskStudyConfig(episodes=SMALL, arms=("gt-graph/built-map",)))
    row = next(r for r in result.rows if r["episode"] == rooms[0].id)
    assert row["arm"] == "gt-graph/built-map/oracle" and not row["success"] and row["failure"] == "no_path"
