"""Query sets from ground truth, the ground-truth graph, the query study with its mocks, eval-queries.

The expected answers are checked here against scene.json with the test's own reading of the
criteria, not the generator's code, and that check is shown to catch tampered answers.
"""

import json
from collections import defaultdict

import pytest

from scenes.io import dumps
from scenes.spec import preset
from sg_pipeline.errors import LLMError
from sg_pipeline.graph import Layer
from sg_pipeline.llm.port import ChatResponse
from simharness.cli import main
from simharness.evaluation.gt_graph import gt_graph
from simharness.evaluation.queries.generate import QUERY_TYPES, Query, QuerySet, generate_queries
from simharness.evaluation.queries.study import QueryStudyConfig, SearchBackend, case_from_doc, run_study

SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def docs(generated):
    """scene.json documents of three two-floor apartments, as written to disk."""
    scenes = generated.get([preset("two-floor", seed=s) for s in SEEDS], check=False)
    return {s: json.loads(dumps(scene)) for s, scene in zip(SEEDS, scenes)}


def walkable(doc: dict) -> dict[str, set[str]]:
    """The test's own door graph: doors and openings between two rooms, and stair flights."""
    adj = defaultdict(set)
    for d in doc["doors"]:
        a, b = d["rooms"]
        if d.get("kind", "door") in ("door", "opening") and "outside" not in (a, b):
            adj[a].add(b)
            adj[b].add(a)
    for s in doc.get("stairs", []):
        a, b = s["rooms"]
        adj[a].add(b)
        adj[b].add(a)
    return adj


def connected(adj, a, b) -> bool:
    seen, todo = {a}, [a]
    while todo:
        for n in adj[todo.pop()]:
            if n not in seen:
                seen.add(n)
                todo.append(n)
    return b in seen


def problems(q: Query, doc: dict) -> list[str]:
    """What is wrong with a query's expected answer, read from scene.json by the test's own rules."""
    rooms = {r["id"]: r for r in doc["rooms"]}
    floor = {f["id"]: f["index"] for f in doc["floors"]}
    objs = {o["id"]: o for o in doc["objects"]}
    c = q.criteria
    out = []

    def in_rooms(r):
        return (c["room_label"] in (rooms[r].get("labels") or [rooms[r]["label"]])
                and floor[rooms[r]["floor"]] == c["floor"])

    def fits(o):
        sup = objs.get(o.get("support"))
        return all((
            "category" not in c or o["category"] == c["category"],
            "color" not in c or o["color"] == c["color"],
            "state" not in c or o["state"] == c["state"],
            "affordances" not in c or bool(set(c["affordances"]) & set(o["affordances"])),
            "relation" not in c or (o["relation"] == c["relation"] and sup is not None
                                    and sup["category"] == c["support"]),
            "room_label" not in c or in_rooms(o["room"]),
        ))

    right = sorted(o["id"] for o in doc["objects"] if fits(o))
    if q.type == "none":
        if right:
            out.append(f"{q.id} {q.text!r}: there is such an object: {right}")
        if q.objects:
            out.append(f"{q.id}: a none query lists objects {q.objects}")
    elif q.type == "count":
        if q.count != len(right) or not right:
            out.append(f"{q.id} {q.text!r}: count {q.count}, scene.json has {len(right)}")
    elif q.type == "room":
        want = sorted(r for r in rooms if in_rooms(r))
        if sorted(q.rooms) != want or not want:
            out.append(f"{q.id} {q.text!r}: rooms {q.rooms}, scene.json has {want}")
    elif q.type == "plan":
        adj = walkable(doc)
        for end, room in (("start", q.start), ("goal", q.goal)):
            r = rooms[room]
            if (r["label"], floor[r["floor"]]) != (c[f"{end}_label"], c[f"{end}_floor"]):
                out.append(f"{q.id}: {end} {room} is not the {c[f'{end}_label']} on floor {c[f'{end}_floor']}")
            same = [x for x in rooms if rooms[x]["label"] == r["label"] and rooms[x]["floor"] == r["floor"]]
            if len(same) != 1:
                out.append(f"{q.id}: the {end} is ambiguous: {same}")
        if not connected(adj, q.start, q.goal):
            out.append(f"{q.id}: no way from {q.start} to {q.goal}")
    else:
        if sorted(q.objects) != right or not right:
            out.append(f"{q.id} {q.text!r}: objects {sorted(q.objects)}, scene.json has {right}")
        if q.type == "task" and sorted(q.rooms) != sorted({objs[o]["room"] for o in right}):
            out.append(f"{q.id}: rooms {q.rooms} are not the rooms of its objects")
    if "category" in c and q.type not in ("none",):
        wrong = [d for d in q.distractors if objs[d]["category"] != c["category"] or d in q.objects]
        if wrong:
            out.append(f"{q.id}: distractors {wrong} are not other objects of class {c['category']}")
    if q.type == "hierarchical" and not q.distractors:
        out.append(f"{q.id}: no object of the same class elsewhere")
    for word in (c.get("category"), c.get("color"), c.get("room_label", "").replace("_", " ") or None):
        if word and q.type != "count" and word not in q.text:
            out.append(f"{q.id}: the text {q.text!r} does not say {word!r}")
    return out


def test_query_sets_have_every_type_and_at_least_50_queries_per_two_floor_apartment(docs):
    for s, doc in docs.items():
        qs = generate_queries(doc, seed=s)
        types = {q.type for q in qs.queries}
        assert len(types) >= 8 and types <= set(QUERY_TYPES), types
        assert len(qs.queries) >= 50
        assert len({q.text for q in qs.queries}) == len(qs.queries)
        assert [q.id for q in qs.queries] == [f"q{i}" for i in range(len(qs.queries))]


def test_every_expected_answer_holds_in_scene_json(docs):
    found = []
    for s, doc in docs.items():
        for q in generate_queries(doc, seed=s).queries:
            found += problems(q, doc)
    assert found == []


def test_the_answer_check_catches_tampered_answers(docs):
    doc = docs[1]
    qs = generate_queries(doc, seed=1).queries
    first = {t: next(q for q in qs if q.type == t) for t in ("hierarchical", "none", "count", "room", "plan")}
    present = doc["objects"][0]["category"]
    tampered = [
        Query(**{**first["hierarchical"].__dict__, "objects": first["hierarchical"].distractors[:1]}),
        Query(**{**first["none"].__dict__, "criteria": {"category": present, "absent": True}}),
        Query(**{**first["count"].__dict__, "count": first["count"].count + 1}),
        Query(**{**first["room"].__dict__, "rooms": ("R0", "R1", "R2")}),
        Query(**{**first["plan"].__dict__, "start": first["plan"].goal}),
    ]
    assert all(problems(q, doc) for q in tampered)


def test_query_sets_are_seeded_versioned_and_round_trip(docs, tmp_path):
    doc = docs[2]
    a, b = generate_queries(doc, seed=5), generate_queries(doc, seed=5)
    assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())
    assert a.to_dict()["schema"] == "simharness.evaluation.queries/1" and a.to_dict()["generator"] == 1
    assert [q.text for q in generate_queries(doc, seed=6).queries] != [q.text for q in a.queries]
    a.write(tmp_path / "q.json")
    assert QuerySet.read(tmp_path / "q.json") == a


def test_fields_scene_json_may_grow_are_ignored(docs):
    doc = json.loads(json.dumps(docs[1]))
    doc["windows"] = [{"id": "W0", "room": "R1", "center": [0, 0, 1], "width": 1, "height": 1, "sill": 0.9}]
    doc["objects"][0]["material"] = "velvet"
    doc["objects"][0]["sparkle"] = 3
    doc["doors"].append({"id": "D99", "rooms": ["R1", "outside"], "center": [0, 0, 1], "width": 0.9,
                         "kind": "entrance"})
    qs = generate_queries(doc, seed=1)
    assert all(problems(q, doc) == [] for q in qs.queries)
    g = gt_graph(doc)
    assert "velvet" in g.g.nodes[doc["objects"][0]["id"]]["description"]
    assert "outside" not in g.g


def test_the_ground_truth_graph_mirrors_scene_json(docs):
    doc = docs[1]
    g = gt_graph(doc)
    assert len(g.nodes(Layer.OBJECTS)) == len(doc["objects"]) and len(g.nodes(Layer.ROOMS)) == len(doc["rooms"])
    assert [f["label"] for f in g.nodes(Layer.FLOORS)] == [f"floor {f['index']}" for f in doc["floors"]]
    on = [o for o in doc["objects"] if o["relation"]]
    assert on
    for o in on:
        assert g.g.edges[o["id"], o["support"]] == {"kind": o["relation"], "subject": o["id"]}
    for o in doc["objects"]:
        assert g.g.edges[o["id"], o["room"]]["kind"] == "parent"
        assert g.g.nodes[o["id"]]["attributes"]["affordances"] == o["affordances"]
    adjacent = {tuple(sorted((a, b))) for a, b, d in g.g.edges(data=True) if d["kind"] == "adjacent"}
    assert adjacent == {tuple(sorted((a, b))) for a, ns in walkable(doc).items() for b in ns}


def study(docs, name, seeds=SEEDS, **kw):
    config = QueryStudyConfig(**kw)
    cases = [case_from_doc(f"seed{s}", docs[s], config) for s in seeds]
    return run_study(cases, SearchBackend(name), config)


def test_the_oracle_succeeds_on_every_query_type_of_the_ground_truth_graph(docs):
    result = study(docs, "oracle")
    for variant in result.config.variants:
        s = result.summary("gt", variant)
        assert set(s["per_type"]) == set(QUERY_TYPES)
        assert s["per_type"] == {t: 1.0 for t in QUERY_TYPES} and s["failures"] == {}
        assert s["r_at_1"] == s["mrr"] == 1.0 and s["levels"] == {"floor": 1.0, "room": 1.0, "object": 1.0}
        assert s["calls_per_query"] == 1.0


def test_descriptions_raise_the_simulated_models_success(docs):
    from simharness.llm.backends import LLMOptions

    config = QueryStudyConfig(variants=("full", "no-object-descriptions", "no-room-descriptions"))
    cases = [case_from_doc(f"seed{s}", docs[s], config) for s in SEEDS]
    # No faults, so every difference is the descriptions'.
    result = run_study(cases, SearchBackend("prior", LLMOptions(hallucination_rate=0, malformed_rate=0)), config)
    full, no_obj, no_room = (result.summary("gt", v) for v in config.variants)
    assert full["per_type"]["attribute"] > no_obj["per_type"]["attribute"]
    assert full["success"] > no_obj["success"]
    # A second function of a room is only in its description.
    main_label = {(c.key, r["id"]): r["label"] for c in cases for r in c.doc["rooms"]}
    second = [(c.key, q.id) for c in cases for q in c.queries.queries
              if q.type == "room" and all(main_label[(c.key, r)] != q.criteria["room_label"] for r in q.rooms)]
    assert second
    ok = {(r["scene"], r["query"], r["variant"]): r["success"] for r in result.rows}
    assert all(ok[(k, i, "full")] for k, i in second)
    assert not any(ok[(k, i, "no-room-descriptions")] for k, i in second)
    assert full["success"] > no_room["success"]
    effects = result.effects()
    assert effects["object_descriptions"]["difference"] > 0 and effects["room_descriptions"]["difference"] > 0


class Garbage:
    """A search model that answers every query wrongly, each in its own way."""

    name = "garbage"
    REPLIES = ("no JSON here", '{"action": "answer", "nodes": ["O9999"]}', '{"action": "expand", "node": "R999"}',
               '{"action": "dance"}', '{"action": "expand", "node": "F0"}', '{"action": "answer", "count": "lots"}',
               "raise")

    def __init__(self):
        self.n = 0

    def chat(self, request):
        import hashlib

        i = int(hashlib.sha256(request.prompt.split("Scene graph:")[0].encode()).hexdigest(), 16) % len(self.REPLIES)
        self.n += 1
        if self.REPLIES[i] == "raise":
            raise LLMError("the server failed after 4 retries")
        return ChatResponse(self.REPLIES[i])


class GarbageBackend:
    in_process = True

    def __init__(self):
        self.llm = Garbage()

    def for_case(self, case, graph):
        return self.llm

    def stats(self, calls):
        return {"backend": "garbage", "calls": calls, "cached": 0, "sent": calls}


def test_garbage_answers_are_failed_queries_with_their_reason_never_a_crash(docs):
    config = QueryStudyConfig(variants=("full",), max_steps=3)
    cases = [case_from_doc("seed1", docs[1], config)]
    result = run_study(cases, GarbageBackend(), config)
    s = result.summary("gt", "full")
    rows = result.rows
    assert len(rows) == len(cases[0].queries.queries)
    # "none" queries are right only with an empty answer, which garbage never gives.
    assert s["success"] == 0.0
    reasons = {r["reason"] for r in rows}
    assert {"no_json", "unknown_node", "bad_action", "too_many_steps", "llm_error"} <= reasons
    assert all(r["failure"] and r["reason"] == r["failure"].split(":")[0] for r in rows)
    assert sum(s["failures"].values()) == len(rows)


def test_stability_over_repeats(docs):
    result = study(docs, "prior", seeds=(1,), variants=("full",), repeats=3, temperature=1.0)
    s = result.summary("gt", "full")
    assert s["searches"] == 3 * s["queries"]
    assert 0.5 < s["stability"] < 1.0
    assert study(docs, "oracle", seeds=(1,), variants=("full",), repeats=2).summary("gt", "full")["stability"] == 1.0


def test_eval_queries_writes_the_report_and_a_rerun_sends_nothing(tmp_path, capsys):
    out = tmp_path / "eq"
    args = ["eval-queries", "--seeds", "1-2", "--llm", "prior", "--out", str(out), "--quiet"]
    assert main(args) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["schema"] == "simharness.eval_queries/1" and doc["scenes"] == ["seed1", "seed2"]
    assert set(doc["summary"]["gt"]) == {"full", "no-object-descriptions", "no-room-descriptions", "no-descriptions"}
    assert doc["llm"]["sent"] > 0
    report = (out / "report.md").read_text()
    assert "## Success per query type: gt graph" in report and "| hierarchical |" in report
    assert (out / "success_gt.png").read_bytes()[:4] == b"\x89PNG" and (out / "tokens.png").exists()
    first = (out / "results.json").read_bytes()
    capsys.readouterr()
    assert main(args) == 0
    again = json.loads((out / "results.json").read_text())
    assert again["llm"]["sent"] == 0 and again["llm"]["cached"] == again["llm"]["calls"] == doc["llm"]["calls"]
    assert again["rows"] == doc["rows"]
    assert "sent: 0" in capsys.readouterr().out
    assert len(first) > 0


@pytest.mark.parametrize("args, message", [
    (["--llm", "prior"], "give exactly one of --seeds"),
    (["--seeds", "1", "--llm", "prior", "--variants", "full,no-rooms"], "'no-rooms' is not a variant"),
    (["--seeds", "1", "--llm", "prior", "--graph", "g.json"], "--graph goes with --scene"),
    (["--seeds", "1", "--llm", "promp"], "unknown LLM backend 'promp'"),
    (["--seeds", "1", "--llm", "prior", "--repeats", "0"], "repeats = 0"),
    (["--scene", "nowhere/scene.json", "--llm", "prior"], "no scene file at nowhere/scene.json"),
])
def test_eval_queries_bad_input_exits_2_naming_the_value(args, message, tmp_path, capsys):
    assert main(["eval-queries", *args, "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_every_search_mock_of_the_registry_searches(docs):
    from simharness.evaluation.queries.study import SEARCH_MOCKS

    for name in SEARCH_MOCKS:
        s = study(docs, name, seeds=(1,), variants=("full",), per_type=2).summary("gt", "full")
        assert s["queries"] == 20 and s["success"] > 0.5, name
