"""SayPlan-style search over a scene graph: the view it shows, its steps, and every way a reply can fail."""

import json
import re

import pytest

from sg_pipeline.errors import ConfigError, LLMError
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.llm.port import ChatRequest, ChatResponse, Usage
from sg_pipeline.search import FAILURES, GraphView, SearchConfig, SearchTask, parse_reply, search_many


def small_graph(subject: bool = True) -> SceneGraph:
    """B0 > F0 > R0 (kitchen: table O1 with cup O2 on it), R1 (no label, described: O3 bed)."""
    g = SceneGraph()
    g.add_node("B0", Layer.BUILDING, "building", [0, 0, 0], label="building")
    g.add_node("F0", Layer.FLOORS, "floor", [0, 0, 0], label="floor 0", index=0)
    g.add_node("R0", Layer.ROOMS, "room", [1, 1, 0], label="kitchen", description="A kitchen.")
    g.add_node("R1", Layer.ROOMS, "room", [4, 1, 0], label=None, description="A room to sleep and store things in.")
    g.add_node("O1", Layer.OBJECTS, "object", [1, 1, 0.4], label="dining table", description="A black dining table.",
               attributes={"state": None, "affordances": ["eat at"], "attributes": ["black"]},
               bbox={"extents": [1.6, 0.9, 0.75]})
    g.add_node("O2", Layer.OBJECTS, "object", [1, 1, 0.8], label="cup", description="A red cup, empty.",
               attributes={"state": "empty", "affordances": ["drink from"], "attributes": ["red"]},
               bbox={"extents": [0.08, 0.08, 0.1]})
    g.add_node("O3", Layer.OBJECTS, "object", [4, 1, 0.3], label="bed", description="", attributes={})
    for a, b in (("F0", "B0"), ("R0", "F0"), ("R1", "F0"), ("O1", "R0"), ("O2", "R0"), ("O3", "R1")):
        g.add_edge(a, b, "parent")
    g.add_edge("R0", "R1", "adjacent")
    # Added table first, as an undirected graph.json gives it back: only `subject` (or, without it,
    # the heights) tells that the cup is on the table.
    g.add_edge("O1", "O2", "on", **({"subject": "O2"} if subject else {}))
    return g


class Scripted:
    """An LLM that answers each query with its own list of replies, in order (the last one repeats)."""

    def __init__(self, replies: dict[str, list], usage: Usage = Usage(100, 10)) -> None:
        self.replies = replies
        self.usage = usage
        self.prompts: list[str] = []
        self.step: dict[str, int] = {}

    @property
    def name(self) -> str:
        return "scripted"

    def chat(self, request: ChatRequest) -> ChatResponse:
        q = re.search(r"^Query: (.+)$", request.prompt, re.M).group(1)
        self.prompts.append(request.prompt)
        i = self.step.get(q, 0)
        self.step[q] = i + 1
        reply = self.replies[q][min(i, len(self.replies[q]) - 1)]
        if isinstance(reply, Exception):
            raise reply
        return ChatResponse(reply if isinstance(reply, str) else json.dumps(reply), self.usage)


def graph_in(prompt: str) -> dict:
    return json.loads(re.search(r"^Scene graph: (.+)$", prompt, re.M).group(1))


def test_the_collapsed_view_shows_floors_rooms_and_adjacency_but_no_objects():
    view = GraphView(small_graph())
    doc = json.loads(view.serialise(set(), SearchConfig()))
    assert doc["id"] == "B0" and [f["id"] for f in doc["floors"]] == ["F0"]
    rooms = doc["floors"][0]["rooms"]
    assert [(r["id"], r["label"], r["adjacent"], r["objects"]) for r in rooms] == [
        ("R0", "kitchen", ["R1"], "collapsed"), ("R1", None, ["R0"], "collapsed")]
    assert rooms[1]["description"] == "A room to sleep and store things in."


def test_descriptions_are_shown_or_hidden_per_layer():
    view = GraphView(small_graph())
    full = json.loads(view.serialise({"R0"}, SearchConfig()))
    cup = full["floors"][0]["rooms"][0]["objects"][1]
    assert cup == {"id": "O2", "label": "cup", "on": "O1", "description": "A red cup, empty.", "state": "empty",
                   "affordances": ["drink from"], "attributes": ["red"]}
    bare = json.loads(view.serialise({"R0"}, SearchConfig(object_descriptions=False, room_descriptions=False)))
    r0 = bare["floors"][0]["rooms"][0]
    assert r0["objects"][1] == {"id": "O2", "label": "cup", "on": "O1"}
    assert "description" not in r0 and "description" not in bare["floors"][0]["rooms"][1]


def test_an_on_edge_without_subject_reads_the_higher_object_as_on_the_lower():
    view = GraphView(small_graph(subject=False))
    assert view.relations == {"O2": {"on": "O1"}}


def test_a_search_expands_contracts_and_answers():
    llm = Scripted({"Find the cup.": [{"action": "expand", "node": "R0"}, {"action": "contract", "node": "R0"},
                                      {"action": "answer", "nodes": ["O2"]}]})
    [r] = search_many(llm, small_graph(), [SearchTask("q0", "Find the cup.")])
    assert (r.failure, r.nodes, r.calls, r.expanded) == (None, ("O2",), 3, 1)
    assert r.actions == ("expand R0 (2 objects)", "contract R0", "answer O2")
    assert (r.prompt_tokens, r.completion_tokens) == (300, 30)
    # The second prompt shows R0's objects, the third hides them again, and both remember the steps.
    shown = [graph_in(p)["floors"][0]["rooms"][0]["objects"] for p in llm.prompts]
    assert shown[0] == "collapsed" and [o["id"] for o in shown[1]] == ["O1", "O2"] and shown[2] == "collapsed"
    assert "Previous actions: expand R0 (2 objects); contract R0" in llm.prompts[2]
    assert "Steps left: 8" in llm.prompts[0] and "Steps left: 6" in llm.prompts[2]


def test_expanding_a_floor_opens_all_its_rooms_and_counts_are_answers():
    llm = Scripted({"How many beds?": [{"action": "expand", "node": "F0"},
                                       {"action": "answer", "count": 1, "nodes": ["O3"]}]})
    [r] = search_many(llm, small_graph(), [SearchTask("q", "How many beds?", "count")])
    assert (r.failure, r.count, r.nodes, r.expanded) == (None, 1, ("O3",), 2)


def test_paths_and_none_answers():
    llm = Scripted({"Route?": ['```json\n{"action": "answer", "path": ["R0", "R1"]}\n```'],
                    "A piano?": ['Sure. {"action": "answer", "nodes": []} Hope that helps.']})
    a, b = search_many(llm, small_graph(), [SearchTask("a", "Route?", "path"), SearchTask("b", "A piano?")])
    assert (a.failure, a.path) == (None, ("R0", "R1"))
    assert (b.failure, b.nodes) == (None, ())
    assert b.signature() == json.dumps([[], None, []])


GARBAGE = {
    "prose": ("I would look in the kitchen.", "no_json"),
    "empty": ("", "no_json"),
    "truncated": ('{"action": "answer", "nodes": ["O', "no_json"),
    "list": ('["O2"]', "bad_action"),
    "verb": ('{"action": "fly", "node": "R0"}', "bad_action"),
    "ghost object": ('{"action": "answer", "nodes": ["O99"]}', "unknown_node"),
    "ghost room": ('{"action": "expand", "node": "R42"}', "unknown_node"),
    "object as room": ('{"action": "expand", "node": "O2"}', "unknown_node"),
    "ids not strings": ('{"action": "answer", "nodes": [2]}', "bad_answer"),
    "loops": ('{"action": "expand", "node": "R0"}', "too_many_steps"),
    "down": (LLMError("server said 500 five times"), "llm_error"),
}


@pytest.mark.parametrize("case", sorted(GARBAGE))
def test_every_malformed_or_hallucinated_reply_is_a_failed_search_with_its_reason(case):
    reply, reason = GARBAGE[case]
    [r] = search_many(Scripted({"Find the cup.": [reply]}), small_graph(), [SearchTask("q", "Find the cup.")],
                      SearchConfig(max_steps=4))
    assert r.reason == reason and reason in FAILURES
    assert r.nodes == () and r.signature() == f"failed:{reason}"
    assert r.calls == (4 if reason == "too_many_steps" else 1)


def test_bad_counts_and_paths_fail_with_their_reason():
    llm = Scripted({"n": [{"action": "answer", "count": "two"}], "m": [{"action": "answer", "count": True}],
                    "p": [{"action": "answer", "path": ["R0", "O2"]}], "e": [{"action": "answer", "path": []}]})
    tasks = [SearchTask("n", "n", "count"), SearchTask("m", "m", "count"), SearchTask("p", "p", "path"),
             SearchTask("e", "e", "path")]
    assert [r.reason for r in search_many(llm, small_graph(), tasks)] == [
        "bad_answer", "bad_answer", "unknown_node", "bad_answer"]


def test_the_token_budget_ends_a_search():
    llm = Scripted({"q": [{"action": "expand", "node": "R0"}]}, usage=Usage(700, 20))
    [r] = search_many(llm, small_graph(), [SearchTask("q", "q")], SearchConfig(max_tokens=1000))
    assert r.reason == "token_budget" and r.calls == 2 and "1440 tokens spent" in r.failure


def test_parse_reply_never_raises():
    assert parse_reply('```\n{"action": "expand", "node": "R1"}\n```') == {"action": "expand", "node": "R1"}
    assert parse_reply(None).startswith("no_json")
    assert parse_reply("{{{").startswith("no_json")
    assert parse_reply('{"no": "action"}').startswith("bad_action")


def test_search_settings_are_checked():
    with pytest.raises(ConfigError, match="max_steps = 0"):
        SearchConfig(max_steps=0)
    with pytest.raises(ConfigError, match="form 'list'"):
        SearchTask("q", "q", "list")
